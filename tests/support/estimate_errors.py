"""A recorded run's converged load estimates against the simulator's true load (issue 19, 5)."""

from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np

from dualarm_msgs.msg import LoadEstimate
from dualarm_sim.bringup.bag import bag_file
from dualarm_sim.closed_loop import scenario_values
from dualarm_sim.plant import DualArmPlant
from dualarm_sim.simulator_parameters import simulator_settings


def converged_z(run: Path, scenario: Path) -> np.ndarray:
    """Return (n, 10): each converged /load_estimate's error over its std, per parameter.

    ``run``: the recording's folder (what run_cell.py's --report writes as ``run``); the
    truth is the scenario's load in the follower's sensor frame, as the estimator's L.
    """
    plant = DualArmPlant(simulator_settings(scenario_values(scenario)['plant_simulator']).plant)
    truth = plant.true_load_parameters('follower')[3]
    z = []
    with open(bag_file(run), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, _, _, estimate in reader.iter_decoded_messages(topics=['/load_estimate']):
            if estimate.status == LoadEstimate.STATUS_CONVERGED:
                std = np.sqrt(np.diag(np.reshape(estimate.parameter_covariance, (10, 10))))
                z.append((np.asarray(estimate.parameters) - truth) / std)
    return np.array(z).reshape(-1, 10)
