"""Strategy 1 in the loop: the known load shared along the plan (distribution/load_sharing.py,
known_load_strategy.py; supervisor.py), the leader's feed-forward, and the whole graph's
laws in one loop."""

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.compensation import SaturationCompensation
from dualarm_control.distribution.known_load_strategy import KnownLoadStrategy
from dualarm_control.distribution.load_sharing import KnownLoad, LoadSharing
from dualarm_control.distribution.spatial import about_origin, in_frame
from dualarm_control.position_control import DELTA_PAPER, LeaderController
from dualarm_control.supervisor import (
    Supervisor,
    SupervisorInputs,
    SupervisorSettings,
    TrackingInput,
)
from dualarm_control.trajectory import JointSample
from dualarm_sim.closed_loop import run_scenario, scenario_values

SCENARIOS = Path(__file__).resolve().parents[1] / 'scenarios'


@pytest.fixture
def cell(held_cell):
    """The default cell (8 kg bar, gravity) at rest in its start pose, and its true load."""
    plant, leader, follower = held_cell
    config = plant.config
    graspMload = config.loadMfollower_grasp.inverse()
    inertia = graspMload.rotation @ np.asarray(config.load.inertia) @ graspMload.rotation.T
    load = KnownLoad(config.load.mass, graspMload.translation, inertia)
    return plant, load, (leader, follower)


def test_in_frame_undoes_about_origin_and_matches_pinocchio():
    rng = np.random.default_rng(3)
    worldMframe = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    at_origin = rng.normal(size=6)
    local = in_frame(at_origin, worldMframe)
    assert_allclose(local, worldMframe.actInv(pin.Force(at_origin[:3], at_origin[3:])).vector,
                    atol=1e-12)
    at_point = np.concatenate([worldMframe.rotation @ local[:3],
                               worldMframe.rotation @ local[3:]])
    assert_allclose(about_origin(at_point, worldMframe.translation), at_origin, atol=1e-12)


def test_at_rest_the_shares_hold_the_weight_up(cell):
    plant, load, (leader, follower) = cell
    state = plant.state
    q1, q2 = state.arms['leader'].q, state.arms['follower'].q
    zero = np.zeros(6)
    share = LoadSharing(leader, follower).step(load, q1, zero, JointSample(q1, zero, zero),
                                               q2, zero)
    weight = load.mass * np.asarray(plant.config.gravity)
    assert_allclose(share.object_wrench, np.concatenate([-weight, np.zeros(3)]), atol=1e-9)
    assert_allclose(share.leader_wrench[:3] + share.follower_wrench[:3], -weight, atol=1e-9)
    assert share.distribution.feasible and share.distribution.solver == 'closed_form'
    # both arms carry some of it: the optimum is not "the leader alone"
    assert 0.2 < share.follower_wrench[2] / -weight[2] < 0.8


def test_leader_feedforward_adds_the_transposed_sensor_jacobian(cell):
    _, _, (leader, _) = cell
    rng = np.random.default_rng(5)
    q, qd = rng.normal(size=6), rng.normal(size=6)
    desired = JointSample(q + 0.01, qd, rng.normal(size=6))
    law = LeaderController(leader)
    wrench = rng.normal(size=6) * [10, 10, 10, 1, 1, 1]
    without, with_ff = law.update(q, qd, desired), law.update(q, qd, desired, wrench)
    jacobian = leader.jacobian(q, leader.sensor_frame, 'local')
    assert_allclose(with_ff.torque_required - without.torque_required, jacobian.T @ wrench,
                    atol=1e-9)


def test_handover_fades_the_share_in_then_strategy_two_starts_afresh(cell):
    plant, load, (leader, follower) = cell
    state = plant.state
    q1, q2 = state.arms['leader'].q, state.arms['follower'].q
    zero = np.zeros(6)
    fallback = SaturationCompensation(DELTA_PAPER, 1e-3)
    strategy = KnownLoadStrategy(LoadSharing(leader, follower), fallback, handover_steps=4)
    jacobian, limit = leader.jacobian(q1), leader.torque_limits
    reference = JointSample(q1, zero, zero)
    overload = limit * 1.2                      # Strategy 2 acts and integrates
    error = np.array([0.0, 0.0, 1e-3])
    tracked = {'jacobian1': jacobian, 'error': error, 'torque_required': overload,
               'torque_limit': limit}
    before = strategy.step(q1, zero, reference, q2, zero, **tracked)
    assert before.share is None and before.handover == 0.0
    assert np.linalg.norm(before.follower_wrench) > 0 and not before.leader_wrench.any()
    strategy.set_load(load)
    fractions, steps = [], []
    for _ in range(6):
        step = strategy.step(q1, zero, reference, q2, zero, **tracked)
        fractions.append(step.handover)
        steps.append(step)
    assert fractions == [0.25, 0.5, 0.75, 1.0, 1.0, 1.0]
    f2 = about_origin(steps[0].share.follower_wrench,
                      follower.placement(q2, follower.sensor_frame).translation)
    f1 = about_origin(steps[0].share.leader_wrench,
                      leader.placement(q1, leader.sensor_frame).translation)
    point = leader.placement(q1).translation
    assert_allclose(steps[0].follower_wrench,
                    0.25 * f2 + 0.75 * about_origin(steps[0].fallback.follower_wrench, point),
                    atol=1e-9)
    assert_allclose(steps[0].leader_wrench, 0.25 * f1, atol=1e-12)
    assert_allclose(steps[3].follower_wrench, f2, atol=1e-9)     # the split alone
    # then Strategy 2 from nothing integrated, on top of the split
    fresh = SaturationCompensation(DELTA_PAPER, 1e-3)
    fresh.update(jacobian, error, overload, limit)
    expected = about_origin(fresh.update(jacobian, error, overload, limit).follower_wrench,
                            point)
    assert_allclose(steps[5].follower_wrench - f2, expected, atol=1e-9)


def test_a_step_shares_its_kinematics_and_refuses_another_steps(cell):
    plant, load, (leader, follower) = cell
    state = plant.state
    q1, q2 = state.arms['leader'].q, state.arms['follower'].q
    rng = np.random.default_rng(8)
    qd1, qd2 = rng.normal(scale=0.1, size=6), rng.normal(scale=0.1, size=6)
    reference = JointSample(q1 + 1e-3, qd1, rng.normal(size=6))
    sharing = LoadSharing(leader, follower)
    alone = sharing.step(load, q1, qd1, reference, q2, qd2)
    shared = sharing.step(load, q1, qd1, reference, q2, qd2,
                          (leader.kinematics(q1), follower.kinematics(q2)))
    for a, b in ((alone.object_wrench, shared.object_wrench),
                 (alone.follower_wrench, shared.follower_wrench),
                 (alone.distribution.torques[1], shared.distribution.torques[1])):
        assert np.array_equal(a, b)
    with pytest.raises(ValueError, match='kinematics'):
        sharing.step(load, q1, qd1, reference, q2, qd2,
                     (leader.kinematics(q1), follower.kinematics(q2 + 1e-9)))
    with pytest.raises(ValueError, match='kinematics'):
        sharing.step(load, q1, qd1, reference, q2, qd2,
                     (follower.kinematics(q1), follower.kinematics(q2)))
    with pytest.raises(ValueError, match='qd2'):
        sharing.step(load, q1, qd1, reference, q2, np.full(6, np.nan))
    with pytest.raises(ValueError, match='reference.qdd'):
        sharing.step(load, q1, qd1, JointSample(q1, qd1, np.zeros(5)), q2, qd2)


def test_supervisor_uses_an_estimate_only_after_its_latency(cell):
    plant, load, (leader, follower) = cell
    state = plant.state
    q1, q2 = state.arms['leader'].q, state.arms['follower'].q
    zero = np.zeros(6)
    supervisor = Supervisor(leader, follower, SupervisorSettings(
        strategy='load_estimation', fallback='none', estimate_latency=0.05,
        handover_time=1e-3))
    tracking = TrackingInput(np.zeros(3), zero, leader.torque_limits, np.zeros(6, bool))
    supervisor.offer_load(10_000_000, load)              # data up to t = 10 ms
    known = []
    for k in range(70):
        output = supervisor.step(SupervisorInputs(k * 1_000_000, q1, zero, q1, zero, tracking,
                                                  q2, zero, zero, zero))
        known.append(output.strategy1.share is not None)
    assert known.index(True) == 60                       # 10 ms + 50 ms
    assert all(known[60:])
    assert output.leader_wrench[2] > 0 and output.follower_wrench[2] > 0   # both lift


def test_supervisor_settings_refuse_unknown_names():
    for name in ('strategy', 'direction', 'fallback'):
        with pytest.raises(ValueError, match=name):
            SupervisorSettings(**{name: 'bogus'})


def test_paper_load_is_carried_within_the_limits_once_known():
    """The paper's 8 kg panel (Section 4): Strategy 1 against none, every node's law."""
    values = scenario_values(SCENARIOS / 'paper_section4.yaml')
    none = run_scenario(values, strategy='none')
    known = run_scenario(values, strategy='load_estimation')
    assert none['leader_torque_over_limit_max'] > 1.5        # joint 6 saturates
    assert known['load_known_at_s'] is not None and known['load_known_at_s'] < 1.5
    # Strategy 2 holds it until then, the distribution after, well inside every limit
    assert known['leader_torque_over_limit_max'] < 0.97
    assert known['leader_torque_over_limit_max_load_known'] < 0.6
    # with its share fed forward the leader tracks within delta
    assert known['leader_position_error_max_m_load_known'] < DELTA_PAPER
    assert abs(known['final_estimate'].mass - 8.0) < 0.08
