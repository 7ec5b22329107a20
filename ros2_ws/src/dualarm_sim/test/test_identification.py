"""The designed excitation (trajectory fourier) against the old one (issue 19, item 6).

On the default cell: the stored design stays within both arms' joint position, velocity
and torque limits (the follower closing the chain by inverse kinematics, either arm
carrying the whole 4 kg bar), its regressor is better conditioned and more informative
than the faded sines' over the first second (noise alone would leave the bar's estimate
well inside the targets at 0.5 s), and in the twin (the estimation scenario,
lockstep, one seed) it identifies the bar within the targets by 1 s, on pinocchio's plant
and on MuJoCo's.
"""

import numpy as np
import pytest

from dualarm_control.excitation.design_cell import design_cell
from dualarm_control.excitation.design_file import load_design
from dualarm_control.excitation.information import (
    condition_number,
    log_det,
    parameter_information,
    predicted_errors,
)
from dualarm_control.trajectory import (
    EXCITATION_AMPLITUDES,
    EXCITATION_FREQUENCIES,
    EXCITATION_PHASES,
    PAPER_Q_I_DEG,
    ExcitationTrajectory,
    FourierTrajectory,
)
from dualarm_sim import identification
from dualarm_sim.plant import PlantConfig

NOISE = (0.05, 0.05, 0.05, 0.002, 0.002, 0.002)      # [N, N m], scenarios/estimation.yaml
BAR = identification.LOADS[0]
Q_I = np.deg2rad(PAPER_Q_I_DEG)


@pytest.fixture(scope='module')
def cell():
    return design_cell(PlantConfig(), NOISE, NOISE, BAR.mass, BAR.inertia)


@pytest.fixture(scope='module')
def paths():
    return {'fourier': FourierTrajectory.from_design(load_design(), 1.0, Q_I),
            'excitation': ExcitationTrajectory(Q_I, EXCITATION_AMPLITUDES,
                                               EXCITATION_FREQUENCIES, EXCITATION_PHASES,
                                               10.0, 1.0)}


def test_the_design_stays_within_both_arms_limits(cell, paths):
    figures = cell.figures(paths['fourier'], np.arange(0.0, 1.0, 1e-3))
    assert figures.closure < 1e-8                        # the follower closes the chain
    assert figures.leader_torque <= 0.8 and figures.follower_torque <= 0.8
    assert figures.leader_velocity <= 0.85 and figures.follower_velocity <= 0.85
    assert figures.leader_position_margin >= 0.03
    assert figures.follower_position_margin >= 0.03


def test_the_design_is_better_conditioned_than_the_old_excitation(cell, paths):
    information = {name: {t: cell.information(path, t, step=2) for t in (0.5, 1.0)}
                   for name, path in paths.items()}
    new, old = information['fourier'], information['excitation']
    for t in (0.5, 1.0):
        assert condition_number(new[t]) < condition_number(old[t]) / 2, t
        # D-optimality: det of the information on L (offsets eliminated) 1e3 times larger
        assert log_det(parameter_information(new[t])) > log_det(
            parameter_information(old[t])) + np.log(1e3), t
    # and sensor noise alone would leave the bar's estimate at 0.5 s far inside the targets
    noise_only = predicted_errors(new[0.5], cell.load_parameters)
    for key, limit in identification.TARGETS.items():
        assert noise_only[key] < limit / 5, (key, noise_only)


@pytest.mark.parametrize('physics', ['pinocchio', 'mujoco'])
def test_the_twin_identifies_the_bar_within_the_targets_by_1_s(physics):
    """On either plant: on MuJoCo's the sensors are MuJoCo's own force/torque sensors."""
    history = identification.run(BAR, {'trajectory': 'fourier', 'fourier_duration': 10.0},
                                 seed=0, duration=1.02, publish_period=0.05, physics=physics)
    errors = identification.at(history, 1.0)
    for key, limit in identification.TARGETS.items():
        assert errors[key] <= limit, (key, errors)
