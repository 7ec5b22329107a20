"""The parameters each of this package's nodes declares: its core's table, then its health's.

One map for the four control nodes and the ros2_control adapter; the simulator adds its
plant's (dualarm_sim.scenario_check.node_parameters), and the scenario check, the nodes
and the twin all read these.
"""

from __future__ import annotations

from dualarm_control.config import ParameterSpec
from dualarm_control.estimation.estimator_settings import estimator_parameters
from dualarm_control.exchange import INPUT_PARAMETERS, WATCHDOG_PARAMETERS
from dualarm_control.force_control import FOLLOWER_PARAMETERS
from dualarm_control.position_control import LEADER_PARAMETERS
from dualarm_control.ros2_control_mapping import ADAPTER_PARAMETERS
from dualarm_control.supervisor import supervisor_parameters


def control_node_parameters() -> dict[str, tuple[ParameterSpec, ...]]:
    """Return each control node by name with the specs it declares."""
    return {   # each node's own table, then what its NodeHealth declares
        'leader_position_controller': LEADER_PARAMETERS + INPUT_PARAMETERS,
        'follower_force_controller': FOLLOWER_PARAMETERS + INPUT_PARAMETERS,
        'compensation_supervisor': supervisor_parameters() + WATCHDOG_PARAMETERS
        + INPUT_PARAMETERS,
        'load_estimator': estimator_parameters() + WATCHDOG_PARAMETERS + INPUT_PARAMETERS,
        'ros2_control_adapter': ADAPTER_PARAMETERS + INPUT_PARAMETERS,
    }
