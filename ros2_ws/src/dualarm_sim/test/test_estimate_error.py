"""An estimate that knows its error (issue 19, item 5), on the twin's scenarios.

Each published estimate whose status is converged is compared with the plant's true load:
its error over its reported standard deviation, per parameter, z = (L - L_true) / std. On
the noise-free scenarios the error is model error only (the differentiation's, the
plant's discretisation, a handover's transient), which the std must cover as well as the
sensor noise of the noisy ones: the residuals' serial correlation, the drift check and the
solution's sensitivity to the differentiation window (model_sensitivity) are how.
"""

import numpy as np
import pytest

from dualarm_control.estimation.estimate_status import CONVERGED
from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.closed_loop import run_scenario, scenario_values
from dualarm_sim.plant import DualArmPlant
from dualarm_sim.simulator_parameters import simulator_settings

RUNS = (('paper_section4', 0), ('light_load', 0), ('lift_and_carry', 0),
        ('heavy_gravity', 0), ('ur5_pair', 0), ('ur5_pair', 1), ('estimation', 0),
        ('estimation', 1), ('identification', 0), ('identification', 1))


def converged_z(name, seed, estimator=None, plant=None):
    """Return (n, 10) z of a run's converged estimates and the run's summary."""
    values = scenario_values(scenario_path(name))
    values['plant_simulator']['seed'] = seed
    values['plant_simulator'].update(plant or {})
    values['load_estimator'].update(estimator or {})
    truth = DualArmPlant(simulator_settings(values['plant_simulator']).plant
                         ).true_load_parameters('follower')[3]
    estimates = []
    summary = run_scenario(values, on_step=lambda record: estimates.append(record.estimate)
                           if record.estimate is not None else None)
    z = [(e.raw_parameters - truth) / e.std for e in estimates if e.status == CONVERGED]
    return np.array(z).reshape(-1, 10), summary


@pytest.fixture(scope='module')
def z_of_runs():
    return {run: converged_z(*run)[0] for run in RUNS}


def test_converged_masses_are_within_three_of_their_standard_deviations(z_of_runs):
    for run, z in z_of_runs.items():
        assert len(z) >= 10, run                      # every scenario converges
        assert np.max(np.abs(z[:, 0])) <= 3.0, run


def test_95_percent_of_the_converged_parameters_are_within_three(z_of_runs):
    pooled = np.abs(np.concatenate(list(z_of_runs.values())))
    assert np.mean(pooled <= 3.0) >= 0.95
    # and the std is not just wide: over the noisy runs the errors are about one std
    noisy = np.concatenate([z for (name, _), z in z_of_runs.items()
                            if name in ('ur5_pair', 'estimation', 'identification')])
    assert 0.5 < np.sqrt(np.mean(np.square(noisy))) < 1.5


def test_the_handover_transient_is_covered_by_the_drift_check():
    # lift_and_carry: Strategy 1 takes the converged estimate at 1.8 s and the arms jerk
    # back onto the path (50x the path's jerk); the estimate moves by 1.5e-3 of the mass
    # within 0.3 s, more than batch means of the ring's residuals see
    without, _ = converged_z('lift_and_carry', 0, {'drift_window': 0.0})
    assert np.max(np.abs(without[:, 0])) > 3.0


def test_the_differentiation_s_model_error_is_covered_by_its_sensitivity():
    # identification: over its Fourier path the sensors' offsets are nearly collinear with
    # the mass, and the Savitzky-Golay window's error (1e-3 of the 2e-3 kg, noise-free)
    # reaches it; the residuals cannot show what the columns absorb
    without, _ = converged_z('identification', 0, {'model_sensitivity': False})
    assert np.max(np.abs(without[:, 0])) > 3.0


def test_a_bump_against_the_load_is_gated_not_averaged_in():
    # a collision: 20 N up at the bar's centre of mass for 0.2 s, 3 s into the excitation;
    # the wrists do not measure it, so its samples' residuals are the bump itself
    plant = {'duration': 5.0}
    bump = {'load_push': [0.0, 0.0, 20.0], 'load_push_window': [3.0, 0.2], **plant}
    calm, calm_summary = converged_z('estimation', 0, plant=plant)
    bumped, summary = converged_z('estimation', 0, plant=bump)
    assert len(bumped) >= 10 and np.max(np.abs(bumped[:, 0])) <= 3.0
    estimate, reference = summary['final_estimate'], calm_summary['final_estimate']
    assert 150 <= estimate.rejected_outliers <= 250 and reference.rejected_outliers < 10
    assert abs(estimate.raw_parameters[0] - reference.raw_parameters[0]) < estimate.std[0]
