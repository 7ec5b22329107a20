"""Strategy 1's known-load distribution (the distribution/ subpackage): Eqs. 30-34, 53-54."""

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.distribution.optimal_distribution import distribute, distribute_for_motion
from dualarm_control.distribution.spatial import (
    grasp_matrix,
    internal_wrench_basis,
    object_wrench,
)
from dualarm_control.paper_section4 import distribution_matrix
from dualarm_sim.plant import DualArmPlant

ROLES = ('leader', 'follower')


def random_inertia(rng):
    # a rigid body's inertia: R diag(principal moments) R^T, the triangle inequality met
    moments = rng.uniform(0.05, 0.3, size=3)
    rotation = pin.exp3(rng.normal(size=3))
    return rotation @ np.diag(moments) @ rotation.T


@pytest.fixture
def problem():
    """Two 6-joint arms with random grasp Jacobians, an 8 kg load accelerating."""
    rng = np.random.default_rng(7)
    r1, r2 = rng.normal(scale=0.3, size=3), rng.normal(scale=0.3, size=3)
    f0 = object_wrench(8.0, random_inertia(rng), rng.normal(size=3), rng.normal(size=3),
                       rng.normal(size=3))
    return {
        'f0': f0, 'w': grasp_matrix(r1, r2),
        'jacobians': [rng.normal(scale=0.5, size=(6, 6)) for _ in range(2)],
        'biases': [rng.normal(scale=5.0, size=6) for _ in range(2)],
        'torque_limits': [np.full(6, 1e3), np.full(6, 1e3)],
    }


def check_split(result, f0, w):
    forces = result.wrenches.reshape(12)
    assert_allclose(w @ forces, f0, atol=1e-10)                             # Eq. 53
    basis = internal_wrench_basis(w)
    assert_allclose(forces - np.linalg.pinv(w) @ f0, basis @ result.internal_wrench,
                    atol=1e-10)


# --- Eqs. 53-54: the grasp matrix and its null space ------------------------------------
def test_grasp_matrix_sums_the_wrenches_about_the_centre_of_mass():
    rng = np.random.default_rng(1)
    r1, r2 = rng.normal(size=3), rng.normal(size=3)
    f1, n1, f2, n2 = rng.normal(size=(4, 3))
    total = grasp_matrix(r1, r2) @ np.concatenate([f1, n1, f2, n2])
    assert_allclose(total[:3], f1 + f2, atol=1e-14)
    assert_allclose(total[3:], n1 + n2 + np.cross(r1, f1) + np.cross(r2, f2), atol=1e-14)


def test_grasp_matrix_is_eq_54_with_eq_55_and_eq_53_at_the_centre():
    # Eq. 55's S1, S2 are [r x] with r1 = (0, -1, 0), r2 = (0, 4, 0)
    assert_allclose(grasp_matrix([0.0, -1.0, 0.0], [0.0, 4.0, 0.0]), distribution_matrix(),
                    atol=0.0)
    assert_allclose(grasp_matrix(np.zeros(3), np.zeros(3)), np.hstack([np.eye(6)] * 2))


def test_internal_wrenches_cancel_on_the_load():
    rng = np.random.default_rng(2)
    r1, r2 = rng.normal(size=3), rng.normal(size=3)
    w = grasp_matrix(r1, r2)
    basis = internal_wrench_basis(w)
    assert basis.shape == (12, 6)
    assert_allclose(w @ basis, np.zeros((6, 6)), atol=1e-12)
    assert np.linalg.matrix_rank(basis) == 6
    # z is arm 1's internal wrench at grasp 1; arm 2's is -z referred to grasp 1
    z = rng.normal(size=6)
    arm2 = (basis @ z)[6:]
    assert_allclose(basis[:6] @ z, z)
    assert_allclose(arm2[:3], -z[:3], atol=1e-12)
    assert_allclose(arm2[3:] + np.cross(r2 - r1, arm2[:3]), -z[3:], atol=1e-12)


# --- Eqs. 33-34: the load's wrench ---------------------------------------------------------
def test_a_load_at_rest_needs_its_weight_held_up():
    f0 = object_wrench(8.0, np.diag([0.02, 0.17, 0.17]), np.zeros(3), np.zeros(3),
                       np.zeros(3))
    assert_allclose(f0, [0.0, 0.0, 8.0 * 9.81, 0.0, 0.0, 0.0], atol=1e-12)


def test_object_wrench_matches_rnea_of_a_free_body():
    rng = np.random.default_rng(3)
    mass, com, inertia_body = 3.7, rng.normal(scale=0.2, size=3), random_inertia(rng)
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), 'body')
    model.appendBodyToJoint(joint, pin.Inertia(mass, com, inertia_body), pin.SE3.Identity())
    bodyMcom = pin.SE3(np.eye(3), com)
    model.addFrame(pin.Frame('com', joint, bodyMcom, pin.FrameType.OP_FRAME))
    data = model.createData()
    for _ in range(5):
        q = pin.randomConfiguration(model, -np.ones(7), np.ones(7))
        v, a = rng.normal(size=6), rng.normal(size=6)         # body frame, spatial
        body_wrench = pin.Force(pin.rnea(model, data, q, v, a))   # at the body origin
        com_wrench = bodyMcom.actInv(body_wrench)                 # at the CoM, body axes
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        frame = model.getFrameId('com')
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        rotation = data.oMf[frame].rotation
        acceleration = pin.getFrameClassicalAcceleration(model, data, frame, world)
        velocity = pin.getFrameVelocity(model, data, frame, world)
        f0 = object_wrench(mass, rotation @ inertia_body @ rotation.T, acceleration.linear,
                           velocity.angular, acceleration.angular, model.gravity.linear)
        assert_allclose(f0[:3], rotation @ com_wrench.linear, atol=1e-9)
        assert_allclose(f0[3:], rotation @ com_wrench.angular, atol=1e-9)


# --- the split -----------------------------------------------------------------------------
def test_unconstrained_split_is_the_weighted_least_squares_optimum(problem):
    result = distribute(**problem)
    assert result.solver == 'closed_form' and result.feasible
    assert result.active_bounds == []
    check_split(result, problem['f0'], problem['w'])
    qp = distribute(**problem, solver='quadprog')
    assert qp.solver == 'quadprog' and qp.active_bounds == []
    assert_allclose(qp.wrenches, result.wrenches, atol=1e-9)
    assert_allclose(qp.internal_wrench, result.internal_wrench, atol=1e-9)
    rng = np.random.default_rng(4)
    for scale in np.geomspace(1e-2, 1e2, 100):
        other = distribute(**problem, internal_wrench=result.internal_wrench
                           + scale * rng.normal(size=6))
        assert other.solver == 'fixed'
        assert other.cost > result.cost


def test_torques_are_the_bias_plus_the_transposed_jacobian_times_the_wrench(problem):
    result = distribute(**problem)
    for i in (0, 1):
        assert_allclose(result.torques[i], problem['biases'][i]
                        + problem['jacobians'][i].T @ result.wrenches[i], atol=1e-12)
        assert_allclose(result.margins[i],
                        problem['torque_limits'][i] - np.abs(result.torques[i]))
    cost = sum(np.sum((result.torques[i] / problem['torque_limits'][i]) ** 2) for i in (0, 1))
    assert result.cost == pytest.approx(cost, rel=1e-12)


def test_zero_internal_wrench_is_the_minimum_norm_split(problem):
    result = distribute(**problem, internal_wrench=np.zeros(6))
    assert_allclose(result.wrenches.reshape(12), np.linalg.pinv(problem['w']) @ problem['f0'],
                    atol=1e-12)
    assert result.cost >= distribute(**problem).cost


@pytest.mark.parametrize('fraction', [0.3, 0.9])
def test_a_tight_limit_is_met_at_higher_cost(problem, fraction):
    free = distribute(**problem)
    arm, joint = 1, int(np.argmax(np.abs(free.torques[1])))
    limits = [limit.copy() for limit in problem['torque_limits']]
    limits[arm][joint] = fraction * abs(free.torques[arm][joint])
    # the free split's weights: only the limit changes
    tight = dict(problem, torque_limits=limits,
                 weights=[1.0 / limit for limit in problem['torque_limits']])
    result = distribute(**tight)
    assert result.solver == 'quadprog' and result.feasible
    check_split(result, problem['f0'], problem['w'])
    assert min(margin.min() for margin in result.margins) >= -1e-9
    assert result.min_margin >= -1e-9
    sign = int(np.sign(free.torques[arm][joint]))
    assert (arm, joint, sign) in result.active_bounds
    assert abs(result.torques[arm][joint]) == pytest.approx(limits[arm][joint], rel=1e-9)
    assert result.cost >= free.cost
    # no feasible perturbation does better
    rng = np.random.default_rng(5)
    tried = 0
    for scale in np.geomspace(1e-3, 1e1, 200):
        other = distribute(**tight, internal_wrench=result.internal_wrench
                           + scale * rng.normal(size=6))
        if other.feasible:
            tried += 1
            assert other.cost >= result.cost - 1e-12
    assert tried > 10


def test_infeasible_limits_give_the_least_violating_split(problem):
    # one limit for every joint at half the mean torque of the best unlimited split, and a
    # cost (the plain torque norm) that is not the violation: the slack must beat the cost
    weights = [np.ones(6), np.ones(6)]
    free = distribute(**dict(problem, weights=weights))
    limits = [np.full(6, 0.5 * np.abs(np.concatenate(free.torques)).mean())] * 2
    heavy = dict(problem, torque_limits=limits, weights=weights)
    result = distribute(**heavy)
    assert result.solver == 'quadprog_slack'
    assert not result.feasible
    assert result.min_margin < 0 and result.violations.max() > 0
    assert result.violations.shape == (2,)
    assert_allclose(result.violations, [max(0.0, -m.min()) for m in result.margins])
    check_split(result, heavy['f0'], heavy['w'])          # the load is still carried
    assert result.active_bounds                           # the violated limits

    def squared_violation(r):
        return sum(np.sum(np.maximum(0.0, -m) ** 2) for m in r.margins)

    least = squared_violation(result)
    assert squared_violation(distribute(**heavy, internal_wrench=free.internal_wrench)
                             ) > least * 1.01
    rng = np.random.default_rng(6)
    for scale in np.geomspace(1e-4, 1e1, 50):
        other = distribute(**heavy, internal_wrench=result.internal_wrench
                           + scale * rng.normal(size=6))
        assert not other.feasible
        assert squared_violation(other) >= least * (1.0 - 1e-6)


def test_bad_input_is_refused_by_name(problem):
    with pytest.raises(ValueError, match='f0'):
        distribute(**dict(problem, f0=np.array([0.0, 0, np.nan, 0, 0, 0])))
    jacobians = [problem['jacobians'][0], np.zeros((5, 6))]
    with pytest.raises(ValueError, match=r'jacobians\[1\]'):
        distribute(**dict(problem, jacobians=jacobians))
    with pytest.raises(ValueError, match=r'biases\[0\]'):
        distribute(**dict(problem, biases=[np.zeros(5), np.zeros(6)]))
    with pytest.raises(ValueError, match=r'torque_limits\[1\]'):
        distribute(**dict(problem, torque_limits=[np.ones(6), -np.ones(6)]))
    with pytest.raises(ValueError, match='jacobians'):
        distribute(**dict(problem, jacobians=problem['jacobians'][:1]))
    with pytest.raises(ValueError, match='w'):
        distribute(**dict(problem, w=np.hstack([np.eye(6), np.zeros((6, 6))])))
    with pytest.raises(ValueError, match='internal_wrench'):
        distribute(**problem, internal_wrench=np.zeros(3))
    with pytest.raises(ValueError, match='angular_velocity'):
        object_wrench(1.0, np.eye(3), np.zeros(3), [0.0, np.inf, 0.0], np.zeros(3))
    with pytest.raises(ValueError, match='mass'):
        object_wrench(0.0, np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))


# --- two PUMA 560s holding the plant's 8 kg load -------------------------------------------
@pytest.fixture(scope='module')
def cell():
    plant = DualArmPlant()
    plant.reset()
    return plant


def rnea_with_the_load(arm, frame, q, qd, qdd, wrench_on_load):
    """Independent T = RNEA(q, qd, qdd) with the load's wrench -F on the grasp frame."""
    model = arm.model
    data = model.createData()
    frame_id = model.getFrameId(frame)
    pin.framesForwardKinematics(model, data, q)
    rotation = data.oMf[frame_id].rotation
    on_arm = pin.Force(rotation.T @ -wrench_on_load[:3], rotation.T @ -wrench_on_load[3:])
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    fext[model.frames[frame_id].parentJoint] = model.frames[frame_id].placement.act(on_arm)
    return pin.rnea(model, data, q, qd, qdd, fext)


@pytest.mark.parametrize('moving', [False, True])
def test_puma_torques_match_rnea_with_the_load_force(cell, moving):
    arms = [cell.arms[role] for role in ROLES]
    q = [cell.state.arms[role].q for role in ROLES]
    rng = np.random.default_rng(8)
    # a motion the closed chain need not allow: T = B + J^T F holds for any (q, qd, qdd)
    qd = [rng.normal(size=6) if moving else np.zeros(6) for _ in ROLES]
    qdd = [rng.normal(size=6) if moving else np.zeros(6) for _ in ROLES]
    load = cell.config.load
    worldMload = cell.load_placement()
    rotation = worldMload.rotation
    f0 = object_wrench(load.mass, rotation @ np.asarray(load.inertia) @ rotation.T,
                       np.zeros(3), np.zeros(3), np.zeros(3), cell.config.gravity)
    result = distribute_for_motion(arms, q, qd, qdd, worldMload.translation, f0)
    assert result.feasible
    # the grasp geometry from the plant's configuration, not from the arms' kinematics
    w = grasp_matrix(rotation @ cell.config.loadMleader_grasp.translation,
                     rotation @ cell.config.loadMfollower_grasp.translation)
    assert_allclose(w @ result.wrenches.reshape(12), f0, atol=1e-9)
    assert_allclose(result.wrenches[:, :3].sum(axis=0), [0.0, 0.0, 8.0 * 9.81], atol=1e-10)
    for i, arm in enumerate(arms):
        expected = rnea_with_the_load(arm, arm.sensor_frame, q[i], qd[i], qdd[i],
                                      result.wrenches[i])
        assert_allclose(result.torques[i], expected, atol=1e-8)
    # the optimum beats the paper's minimum-norm split
    minimum_norm = distribute_for_motion(arms, q, qd, qdd, worldMload.translation, f0,
                                         internal_wrench=np.zeros(6))
    assert result.cost < minimum_norm.cost


def test_puma_with_a_weak_elbow_is_held_at_its_limit(cell):
    arms = [cell.arms[role] for role in ROLES]
    q = [cell.state.arms[role].q for role in ROLES]
    zero = [np.zeros(6), np.zeros(6)]
    f0 = object_wrench(8.0, np.eye(3) * 0.1, np.zeros(3), np.zeros(3), np.zeros(3))
    com = cell.load_placement().translation
    free = distribute_for_motion(arms, q, zero, zero, com, f0)
    jacobians = [arm.jacobian(qi, arm.sensor_frame) for arm, qi in zip(arms, q, strict=True)]
    biases = [arm.inverse_dynamics(qi, z, z) for arm, qi, z in zip(arms, q, zero, strict=True)]
    limits = [arm.torque_limits.copy() for arm in arms]
    limits[0][2] = 0.5 * abs(free.torques[0][2])           # the leader's elbow
    w = grasp_matrix(*(arm.placement(qi, arm.sensor_frame).translation - com
                       for arm, qi in zip(arms, q, strict=True)))
    weights = [1.0 / arm.torque_limits for arm in arms]     # the free split's cost
    result = distribute(f0, w, jacobians, biases, limits, weights)
    assert result.solver == 'quadprog' and result.feasible
    check_split(result, f0, w)
    assert result.cost >= free.cost
    assert (0, 2, int(np.sign(free.torques[0][2]))) in result.active_bounds
    assert abs(result.torques[0][2]) == pytest.approx(limits[0][2], rel=1e-9)
    assert result.min_margin >= -1e-9
