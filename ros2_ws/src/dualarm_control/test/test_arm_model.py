"""The arm model against oracles that do not come from the model itself.

Oracles: the MDH table of shared/puma560.md multiplied out in numpy, the poses and points
that puma560.md states, finite differences of forward kinematics, RNEA against
M(q) qdd + nonlinear effects, and a gravity case worked out by hand.
"""

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control import arm_description
from dualarm_control.arm_description import (
    load_arm,
    load_drive_data,
    load_example_robot,
    load_puma560,
)

# shared/puma560.md: a_{j-1} [m], alpha_{j-1} [rad], d_j [m]
MDH_TABLE = [
    (0.0, 0.0, 0.0),
    (0.0, -np.pi / 2, 0.2435),
    (0.4318, 0.0, -0.0934),
    (-0.0203, np.pi / 2, 0.4331),
    (0.0, -np.pi / 2, 0.0),
    (0.0, np.pi / 2, 0.0),
]
Q_I = np.deg2rad([-90.0, -90.0, 0.0, 0.0, 90.0, 90.0])   # Eq. 47
Q_F = np.deg2rad([0.0, -90.0, 90.0, 0.0, 0.0, 0.0])
RNG = np.random.default_rng(560)


def rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans(x, y, z):
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def mdh_forward_kinematics(q):
    """Craig's T_{j-1,j} = RotX(alpha) TransX(a) RotZ(q) TransZ(d), multiplied out."""
    t = np.eye(4)
    for (a, alpha, d), qj in zip(MDH_TABLE, q, strict=True):
        t = t @ rot_x(alpha) @ trans(a, 0, 0) @ rot_z(qj) @ trans(0, 0, d)
    return t


def random_configurations(arm, count):
    lower, upper = arm.position_limits
    lower = np.maximum(lower, -np.pi)
    upper = np.minimum(upper, np.pi)
    return [lower + (upper - lower) * RNG.random(arm.nq) for _ in range(count)]


@pytest.fixture(scope='module')
def puma():
    return load_puma560('leader_')


@pytest.fixture(scope='module', params=['puma560', 'ur5', 'panda'])
def any_arm(request):
    return load_arm(request.param, prefix='test_')


def test_puma_ready_pose_is_upright_at_the_documented_point(puma):
    placement = puma.placement(Q_F)
    assert_allclose(placement.translation, [-0.0203, 0.1501, 0.8649], atol=1e-4)
    assert_allclose(placement.rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-12)   # z6 up
    assert_allclose(puma.placement(list(Q_F)).translation, placement.translation)  # lists too


def test_puma_zero_pose_point(puma):
    assert_allclose(puma.placement(np.zeros(6)).translation, [0.4115, 0.1501, 0.4331],
                    atol=1e-4)


def test_puma_matches_the_mdh_table(puma):
    for q in random_configurations(puma, 20) + [Q_I, Q_F]:
        expected = mdh_forward_kinematics(q)
        placement = puma.placement(q, 'leader_link6')
        assert_allclose(placement.homogeneous, expected, atol=1e-12)
        # the wrist sensor and the end effector sit at MDH frame 6
        assert_allclose(puma.placement(q, 'leader_ft_sensor').homogeneous, expected,
                        atol=1e-12)


def test_paper_poses_inside_joint_limits(puma):
    lower, upper = puma.position_limits
    for q in (Q_I, Q_F):
        assert np.all(q >= lower) and np.all(q <= upper)
    drive = load_drive_data()
    assert_allclose(drive.poses['q_i'], Q_I)
    assert_allclose(drive.poses['q_f'], Q_F)


def test_puma_names_limits_and_armature(puma):
    assert puma.joint_names == [f'leader_joint_{j}' for j in range(1, 7)]
    assert_allclose(puma.torque_limits, [97.6, 186.4, 89.4, 24.2, 20.1, 21.3])
    # G^2 Jm by hand, e.g. joint 2: 107.815^2 * 409e-6 = 4.7542 kg m^2
    assert_allclose(puma.armature,
                    [1.14076, 4.75425, 0.862426, 0.202354, 0.181052, 0.205826], rtol=1e-5)
    q = random_configurations(puma, 1)[0]
    without = load_puma560(armature=np.zeros(6))
    assert_allclose(puma.mass_matrix(q) - without.mass_matrix(q), np.diag(puma.armature),
                    atol=1e-12)


def test_puma_gravity_torques_by_hand(puma):
    """At q = 0 the arm is an L in the x-z plane; joints 2 and 3 turn about world +y.

    Centres of mass in world x (from the MDH table and the link CoMs): link 2 at 0.068,
    link 3 at 0.4318, links 4-6 at 0.4115. With g = -9.81 z, the torque that holds joint j
    about +y at x_j is -9.81 * sum_i m_i (x_i - x_j).
    """
    g = 9.81
    tau2 = -g * (17.4 * 0.068 + 4.8 * 0.4318 + (0.82 + 0.34 + 0.09) * 0.4115)
    tau3 = -g * (0.82 + 0.34 + 0.09) * (0.4115 - 0.4318)
    assert_allclose(puma.gravity_torques(np.zeros(6)), [0, tau2, tau3, 0, 0, 0], atol=1e-9)
    assert tau2 == pytest.approx(-37.0, abs=0.1)   # puma560.md's pitfall check


def test_gravity_off(puma):
    arm = load_puma560(gravity=np.zeros(3))
    assert_allclose(arm.gravity_torques(Q_I), np.zeros(6), atol=1e-12)
    assert_allclose(puma.gravity, [0, 0, -9.81])


def fk_difference(arm, q, dq, frame):
    """Twist [v; w] in world axes that moves frame from q to q + dq, to first order."""
    a = arm.placement(q, frame)
    b = arm.placement(q + dq, frame)
    v = b.translation - a.translation
    w = pin.log3(b.rotation @ a.rotation.T)
    return np.concatenate([v, w])


def test_jacobian_matches_finite_differences(any_arm):
    eps = 1e-6
    for q in random_configurations(any_arm, 5):
        for frame in (None, any_arm.sensor_frame):
            jacobian = any_arm.jacobian(q, frame, 'world')
            numeric = np.column_stack([
                (fk_difference(any_arm, q, eps * e, frame)
                 - fk_difference(any_arm, q, -eps * e, frame)) / (2 * eps)
                for e in np.eye(any_arm.nv)])
            assert_allclose(jacobian, numeric, atol=1e-7)
            # the local Jacobian is the world one in the frame's axes
            rotation = any_arm.placement(q, frame).rotation
            local = any_arm.jacobian(q, frame, 'local')
            assert_allclose(np.vstack([rotation @ local[:3], rotation @ local[3:]]), jacobian,
                            atol=1e-12)


def test_classical_acceleration_is_the_derivative_of_the_velocity(any_arm):
    """Eq. 51: d/dt (J qd) = Jdot qd + J qdd along q(t) = q + qd t + qdd t^2 / 2."""
    q = random_configurations(any_arm, 1)[0]
    qd = RNG.normal(size=any_arm.nv)
    qdd = RNG.normal(size=any_arm.nv)
    h = 1e-6

    def velocity(t):
        return any_arm.frame_velocity(q + qd * t + qdd * t * t / 2, qd + qdd * t)

    numeric = (velocity(h) - velocity(-h)) / (2 * h)
    assert_allclose(any_arm.frame_acceleration(q, qd, qdd), numeric, atol=1e-6)
    assert_allclose(any_arm.frame_velocity(q, qd), any_arm.jacobian(q) @ qd, atol=1e-12)


def test_rnea_equals_mass_matrix_times_acceleration_plus_nonlinear_effects(any_arm):
    for q in random_configurations(any_arm, 5):
        qd = RNG.normal(size=any_arm.nv)
        qdd = RNG.normal(size=any_arm.nv)
        mass = any_arm.mass_matrix(q)
        assert_allclose(mass, mass.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(mass) > 0)
        assert_allclose(any_arm.inverse_dynamics(q, qd, qdd),
                        mass @ qdd + any_arm.nonlinear_effects(q, qd), atol=1e-9)
        assert_allclose(any_arm.inverse_dynamics(q, np.zeros(any_arm.nv),
                                                 np.zeros(any_arm.nv)),
                        any_arm.gravity_torques(q), atol=1e-9)


def test_kinematics_of_a_step_are_the_models_own_numbers_computed_once(any_arm):
    """ArmKinematics: the same bits as ArmModel's methods, whatever the order of asking."""
    for q in random_configurations(any_arm, 3):
        at_q = any_arm.kinematics(q)
        any_arm.inverse_dynamics(q + 1.0, q, q)        # other work on the same Data between
        for frame in (any_arm.sensor_frame, None, any_arm.ee_frame):
            for reference in ('local', 'world'):
                jacobian = at_q.jacobian(frame, reference)
                assert np.array_equal(jacobian, any_arm.jacobian(q, frame, reference))
                assert at_q.jacobian(frame, reference) is jacobian      # kept
                with pytest.raises(ValueError):
                    jacobian[0, 0] = 1.0                                 # shared: read-only
            assert np.array_equal(at_q.placement(frame).homogeneous,
                                  any_arm.placement(q, frame).homogeneous)
            translation = at_q.translation(frame)
            assert translation.tobytes() == any_arm.placement(q, frame).translation.tobytes()
            assert at_q.translation(frame) is translation                # kept
        other = any_arm.model.frames[2].name                 # neither the tool nor the sensor
        assert np.array_equal(at_q.placement(other).homogeneous,
                              any_arm.placement(q, other).homogeneous)
        kept = q.copy()
        q += 1.0                                             # the caller's array moves on
        assert np.array_equal(at_q.q, kept)


def test_frame_drift_is_frame_motions_acceleration_at_rest_to_the_bit(any_arm):
    """frame_drift: the classical acceleration of frame_motion at qdd = 0, without placement."""
    rng = np.random.default_rng(3)
    for q in random_configurations(any_arm, 5):
        qd = rng.normal(size=any_arm.nv)
        for frame in (any_arm.sensor_frame, None):
            _, _, expected = any_arm.frame_motion(q, qd, np.zeros(any_arm.nv), frame)
            any_arm.inverse_dynamics(q + 1.0, q, q)    # other work on the same Data between
            assert any_arm.frame_drift(q, qd, frame).tobytes() == expected.tobytes()


def test_translation_is_the_placements_to_the_bit(any_arm):
    """ArmModel.translation: placement(q, frame).translation, a new array each call."""
    for q in random_configurations(any_arm, 5):
        for frame in (any_arm.sensor_frame, None, any_arm.model.frames[2].name):
            expected = any_arm.placement(q, frame).translation
            translation = any_arm.translation(q, frame)
            assert translation.tobytes() == expected.tobytes()
            any_arm.translation(q + 1.0, frame)            # the same Data moves on
            assert translation.tobytes() == expected.tobytes()


def test_example_robots_load_with_sane_shapes():
    ur5 = load_example_robot('ur5', 'follower_')
    assert (ur5.nq, ur5.nv) == (6, 6)
    assert ur5.joint_names[0] == 'follower_shoulder_pan_joint'
    assert ur5.ee_frame == 'follower_tool0'
    panda = load_example_robot('panda')
    assert panda.nq == 7                       # fingers locked
    assert panda.jacobian(np.zeros(7)).shape == (6, 7)
    for arm in (ur5, panda):
        assert np.all(arm.torque_limits > 0)
        lower, upper = arm.position_limits
        assert np.all(lower < upper)


def test_base_placement_moves_the_arm_rigidly():
    worldMbase = pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3), np.array([1.0, -0.5, 0.2]))
    placed = load_puma560('follower_', base_placement=worldMbase)
    plain = load_puma560()
    for q in random_configurations(plain, 3):
        assert_allclose(placed.placement(q).homogeneous,
                        (worldMbase * plain.placement(q)).homogeneous, atol=1e-12)
    # a pure translation of the base leaves the gravity torques unchanged
    shifted = load_puma560(base_placement=pin.SE3(np.eye(3), np.array([2.0, 1.0, 0.5])))
    assert_allclose(shifted.gravity_torques(Q_I), plain.gravity_torques(Q_I), atol=1e-12)


def test_two_prefixed_arms_append_into_one_model():
    leader = load_puma560('leader_')
    follower = load_puma560('follower_')
    both = pin.appendModel(leader.model, follower.model, 0, pin.SE3.Identity())
    assert both.nq == 12
    assert both.existFrame('leader_ft_sensor') and both.existFrame('follower_ft_sensor')


def test_bad_requests_say_what_is_wrong(tmp_path):
    with pytest.raises(ValueError, match='unknown arm'):
        load_arm('puma600')
    with pytest.raises(FileNotFoundError, match='URDF not found'):
        arm_description.load_urdf(tmp_path / 'missing.urdf', 'tool0')
    with pytest.raises(KeyError, match='not in model'):
        load_puma560(ee_frame='gripper')
    with pytest.raises(ValueError, match='needs 6 values'):
        load_puma560(armature=[1.0, 2.0])
