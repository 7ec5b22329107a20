"""Trajectories (Eqs. 47-51), the leader law (Eqs. 23-24, 31), the follower law (Eq. 27)."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from dualarm_control.arm_description import load_puma560
from dualarm_control.config import ConfigError
from dualarm_control.force_control import FollowerController, FollowerGains
from dualarm_control.position_control import LeaderController, LeaderGains, position_error_norm
from dualarm_control.trajectory import (
    JointSample,
    JointSpline,
    PaperTrajectory,
    check_duration,
    check_joint_limits,
    end_effector_motion,
)


def test_printed_paper_trajectory_reaches_its_bounds_together():
    trajectory = PaperTrajectory(profile='printed')
    # 90 deg at 0.2 rad/s^2: t = sqrt(2 * (pi / 2) / 0.2) = 3.963 s
    assert trajectory.stop_time == pytest.approx(np.sqrt(np.pi / 0.2), rel=1e-12)
    start = trajectory.sample(0.0)
    assert_allclose(start.q, np.deg2rad([-90, -90, 0, 0, 90, 90]))
    assert_allclose(start.qd, 0.0)
    assert_allclose(start.qdd, [0.2, 0, 0.2, 0, -0.2, -0.2])
    mid = trajectory.sample(2.0)
    assert_allclose(mid.q, start.q + 0.5 * start.qdd * 4.0)
    assert_allclose(mid.qd, start.qdd * 2.0)
    end = trajectory.sample(10.0)
    assert_allclose(end.q, np.deg2rad([0, -90, 90, 0, 0, 0]), atol=1e-12)
    assert_allclose(end.qd, 0.0)


def test_default_paper_trajectory_decelerates_into_its_bounds_and_holds():
    """The printed profile up to half way, then Eq. 48's deceleration: at rest at q_f."""
    trajectory, printed = PaperTrajectory(), PaperTrajectory(profile='printed')
    turn = np.sqrt(np.pi / 2 / 0.2)                        # half of 90 deg at 0.2 rad/s^2
    assert trajectory.stop_time == pytest.approx(2 * turn, rel=1e-12)    # 5.605 s
    for t in (0.0, 1.0, turn - 1e-9):
        assert_array_equal(trajectory.sample(t).q, printed.sample(t).q)
    times = np.arange(0.0, 8.0, 1e-3)
    samples = [trajectory.sample(t) for t in times]
    qd = np.array([s.qd for s in samples])
    qdd = np.array([s.qdd for s in samples])
    assert np.max(np.abs(np.diff(qd, axis=0))) <= 0.2 * 1e-3 + 1e-12     # no velocity step
    assert np.all(np.abs(qdd) <= np.abs(trajectory.qdd) + 1e-15)
    end = trajectory.sample(2 * turn)
    assert_allclose(end.q, np.deg2rad([0, -90, 90, 0, 0, 0]), atol=1e-12)
    assert_allclose(end.qd, 0.0, atol=1e-12)
    held = trajectory.sample(100.0)
    assert_array_equal(held.qd, 0.0)
    assert_array_equal(held.qdd, 0.0)
    assert_allclose(held.q, end.q, atol=1e-12)


def test_a_run_past_the_printed_profile_s_velocity_step_is_refused():
    printed = PaperTrajectory(profile='printed')
    check_duration(printed, 0.0, 3.9)
    with pytest.raises(ConfigError, match=r'3.963 s \(a velocity step.*decelerates'):
        check_duration(printed, 0.0, 4.0)
    with pytest.raises(ConfigError, match='4.463 s'):
        check_duration(printed, 0.5, 4.5)
    check_duration(PaperTrajectory(), 0.0, 1e6)            # the default path: any duration


def test_a_reference_outside_the_joint_limits_is_refused_naming_joint_and_time():
    """The paper's path takes joint 3 from 0 to 90 deg: a limit of 60 deg refuses it."""
    paper = PaperTrajectory()
    lower, upper = np.full(6, -np.pi), np.full(6, np.pi)
    check_joint_limits(paper, 0.0, 10.0, lower, upper)
    upper[2] = np.radians(60.0)
    with pytest.raises(ConfigError, match=r'joint 3 to 60\.\d\d deg at [1-4]\.\d{3} s, '
                                          r'outside its limits \[-180\.0, 60\.0\] deg'):
        check_joint_limits(paper, 0.0, 10.0, lower, upper)
    check_joint_limits(paper, 10.0, 10.0, lower, upper)     # it would start as the run ends
    check_joint_limits(paper, 0.0, 0.5, lower, upper)       # the run ends before it gets there


def test_paper_trajectory_integrates_eqs_49_50_with_the_previous_velocity():
    """Eqs. 49-50 with qd0 (the velocity before the update) reproduce the closed form."""
    trajectory = PaperTrajectory(profile='printed')
    delt = 1e-3
    q, qd = trajectory.q_i.copy(), np.zeros(6)
    for _ in range(2000):
        q = q + qd * delt + trajectory.qdd * delt ** 2 / 2     # Eq. 50 with qd0
        qd = qd + trajectory.qdd * delt                        # Eq. 49
    assert_allclose(q, trajectory.sample(2.0).q, atol=1e-12)
    with pytest.raises(ValueError, match='towards its bound'):
        PaperTrajectory(qdd=[-0.2, 0, 0.2, 0, -0.2, -0.2])


def test_spline_passes_its_knots_and_is_smooth():
    times = [0.0, 0.5, 1.2, 2.0]
    positions = np.array([[0.0, 1.0], [0.3, 0.8], [0.1, 0.5], [0.4, 0.4]])
    spline = JointSpline(times, positions)
    for t, q in zip(times, positions, strict=True):
        assert_allclose(spline.sample(t).q, q, atol=1e-12)
    assert_allclose(spline.sample(0.0).qd, 0.0, atol=1e-12)      # clamped ends
    assert_allclose(spline.sample(2.0).qd, 0.0, atol=1e-12)
    h = 1e-6
    for t in np.linspace(0.05, 1.95, 23):
        sample = spline.sample(t)
        assert_allclose(sample.qd, (spline.sample(t + h).q - spline.sample(t - h).q) / (2 * h),
                        atol=1e-6)
        assert_allclose(sample.qdd,
                        (spline.sample(t + h).qd - spline.sample(t - h).qd) / (2 * h),
                        atol=1e-4)
    # C2 across a knot
    assert_allclose(spline.sample(0.5 - 1e-9).qdd, spline.sample(0.5 + 1e-9).qdd, atol=1e-6)
    with pytest.raises(ValueError, match='increase'):
        JointSpline([0.0, 0.0], [[0.0], [1.0]])


def test_end_effector_motion_is_eq_51_by_finite_differences():
    arm = load_puma560()
    trajectory = PaperTrajectory()
    t, h = 1.3, 1e-6
    x, xd, xdd = end_effector_motion(arm, trajectory.sample(t))
    before = end_effector_motion(arm, trajectory.sample(t - h))
    after = end_effector_motion(arm, trajectory.sample(t + h))
    assert_allclose(xd[:3], (after[0][:3] - before[0][:3]) / (2 * h), atol=1e-6)
    assert_allclose(xdd[:3], (after[1][:3] - before[1][:3]) / (2 * h), atol=1e-5)
    assert_allclose(x[:3], arm.placement(trajectory.sample(t).q).translation)


def test_leader_on_its_reference_commands_its_own_inverse_dynamics():
    arm = load_puma560('leader_')
    controller = LeaderController(arm, LeaderGains(omega=60.0))
    desired = PaperTrajectory().sample(1.0)
    output = controller.update(desired.q, desired.qd, desired)
    assert_allclose(output.torque_required,
                    arm.inverse_dynamics(desired.q, desired.qd, desired.qdd), atol=1e-9)
    assert output.error_norm == 0.0
    assert not output.at_limit.any()


def test_leader_feedback_clamp_and_eqs_23_24():
    arm = load_puma560('leader_', torque_limits=[97.6, 186.4, 89.4, 24.2, 20.1, 3.0])
    controller = LeaderController(arm, LeaderGains(omega=60.0, zeta=1.0))
    desired = JointSample(np.zeros(6), np.zeros(6), np.zeros(6))
    q = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -0.01])   # joint 6 lags by 10 mrad
    output = controller.update(q, np.zeros(6), desired)
    # joint 6 wants M66 * 3600 * 0.01 plus gravity; M66 includes the 0.206 armature
    mass = arm.mass_matrix(q)
    assert_allclose(output.torque_required,
                    arm.gravity_torques(q) + mass @ (3600.0 * (desired.q - q)), atol=1e-9)
    assert output.torque_required[5] > 3.0
    assert output.torque[5] == 3.0
    assert_array_equal(output.at_limit, [False] * 5 + [True])
    error = arm.placement(q).translation - arm.placement(desired.q).translation
    assert_allclose(output.position_error, error)
    assert output.error_norm == pytest.approx(np.linalg.norm(error))
    assert position_error_norm(np.array([3e-4, 4e-4, 0.0])) == pytest.approx(5e-4)


def test_follower_law_signs():
    """At rest, with the sensor reading what the load exerts, the law pushes back by J^T."""
    arm = load_puma560('follower_')
    controller = FollowerController(arm, 1e-3, FollowerGains(kp=0.5, ki=0.0))
    q = np.deg2rad([90.0, -74.0, 210.0, 90.0, 90.0, 43.0])
    jacobian = arm.jacobian(q, arm.sensor_frame, 'local')
    sensor = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])   # the load pulls along -z_sensor
    output = controller.update(q, np.zeros(6), sensor, np.zeros(6), np.zeros(6))
    # Eq. 27 in our signs: error = F_d + dF1 + F_c; the command pushes against the reading
    assert_allclose(output.wrench_error, sensor)
    assert_allclose(output.torque_required,
                    arm.gravity_torques(q) + jacobian.T @ (0.5 * sensor), atol=1e-9)
    # a compensation wrench raises the target (Eq. 28), and the error with it
    compensation = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    output = controller.update(q, np.zeros(6), np.zeros(6), np.zeros(6), compensation)
    assert_allclose(output.wrench_target, compensation)
    assert_allclose(output.wrench_error, compensation)
    with pytest.raises(ValueError, match='kp < 1'):
        FollowerGains(kp=1.5)
    with pytest.raises(ValueError, match='ki \\* dt'):
        FollowerController(arm, 0.01, FollowerGains(ki=200.0))


def test_in_frame_is_the_pinocchio_force_to_the_bit_of_its_array_form():
    """spatial.in_frame: R^T f, R^T (n - o x f), the same bits as on slices; actInv's values."""
    import pinocchio as pin

    from dualarm_control.distribution.spatial import cross, in_frame
    rng = np.random.default_rng(7)
    for _ in range(500):
        placement = pin.SE3.Random()
        wrench = rng.normal(size=6) * 10.0 ** rng.uniform(-3, 3, size=6)
        rotation, origin = placement.rotation, placement.translation
        expected = np.concatenate([rotation.T @ wrench[:3],
                                   rotation.T @ (wrench[3:] - cross(origin, wrench[:3]))])
        result = in_frame(wrench, placement)
        assert result.tobytes() == expected.tobytes()
        assert_allclose(result, placement.actInv(pin.Force(wrench)).vector, atol=1e-9)


def test_position_error_norm_is_numpys_norm_to_the_bit():
    """Eq. 24's norm without np.linalg.norm's call: the same bits."""
    rng = np.random.default_rng(8)
    for error in rng.normal(size=(200, 3)) * 10.0 ** rng.uniform(-6, 1, size=(200, 1)):
        assert position_error_norm(error) == float(np.linalg.norm(error))
