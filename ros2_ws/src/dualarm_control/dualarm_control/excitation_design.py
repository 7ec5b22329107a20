"""Excitation design: a Fourier path whose load regressor identifies L fast (Swevers 1997).

What the estimator (:mod:`dualarm_control.load_estimator`) will see of a leader path is
known before the path runs: the load moves with the leader's wrist, so the follower sensor
frame's twist, acceleration and orientation, hence every regressor W_i of Eq. 19 (and the
offsets' identity block), follow from the leader's kinematics alone. Here, without the
simulator:

- **The cell's kinematics** (:class:`DesignCell`): the leader's model with one more frame,
  the follower's sensor as it sits on the grasped load (constant in the leader's sensor
  frame); pinocchio gives its placement, twist and classical acceleration per sample, and
  the leader's torque by RNEA plus J^T of the load's wrench. The follower's joints follow
  by inverse kinematics of that frame (warm-started along the path), its velocities and
  accelerations from its Jacobian, its torque by RNEA.
- **The information** of a path over [0, T]: each sample's rows [W_i E] whitened by the
  combined wrench's noise (as the estimator weights them), summed as the estimator sums
  them at 1 kHz. Its Schur complement on L (the offsets b eliminated: they are estimated
  too) is the information of the 10 inertial parameters.
- **The design** (:func:`optimise`): coefficients of a
  :class:`~dualarm_control.trajectory.FourierTrajectory` (at rest at t = 0 by
  construction: a basis of the rest conditions' null space), maximising log det of that
  information over the first half second and the first second (D-optimality; unlike the
  condition number it does not depend on the parameters' units, and it needs no guess of
  the load), subject to both arms' joint position limits, velocity limits and torque
  limits with the design load, each with a margin, by penalties; scipy's L-BFGS-B.

The design is computed offline (``scripts/design_excitation.py``) and stored as data
(``config/fourier_excitation.yaml``, :func:`load_design`); nodes only read it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin
import yaml

from dualarm_control.arm_model import ArmModel, load_arm, share_dir
from dualarm_control.estimation import parameter_vector, regressor
from dualarm_control.load_estimator import wrench_noise_covariance
from dualarm_control.trajectory import FourierTrajectory

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

DESIGN_FILE = 'fourier_excitation.yaml'
VIRTUAL_FRAME = 'design_follower_sensor'


def design_path() -> Path:
    """Return the installed (or source) path of the stored design."""
    return share_dir() / 'config' / DESIGN_FILE


@dataclass(frozen=True)
class Design:
    """A stored Fourier excitation: the trajectory's parameters and what it was made for."""

    q0: tuple[float, ...]                     # [rad]
    base_frequency: float                     # f_f [Hz]
    sine: tuple[tuple[float, ...], ...]       # (n, K) a_jk [rad]
    cosine: tuple[tuple[float, ...], ...]     # (n, K) b_jk [rad]

    def trajectory(self, duration: float, q0: Sequence[float] | None = None
                   ) -> FourierTrajectory:
        """Return the path over ``duration`` [s] about ``q0`` (default: the design's)."""
        return FourierTrajectory(self.q0 if q0 is None else q0, self.sine, self.cosine,
                                 self.base_frequency, duration)


def load_design(path: str | Path | None = None) -> Design:
    """Read a design file (default: the package's)."""
    data = yaml.safe_load(Path(path or design_path()).read_text())
    return Design(tuple(map(float, data['q0'])), float(data['base_frequency']),
                  tuple(tuple(map(float, row)) for row in data['sine']),
                  tuple(tuple(map(float, row)) for row in data['cosine']))


def save_design(design: Design, path: str | Path, comment: str = '') -> None:
    """Write a design file; ``comment`` lines go first (what made it)."""
    header = ''.join(f'# {line}\n' for line in comment.splitlines())
    body = yaml.safe_dump({'q0': [float(v) for v in design.q0],
                           'base_frequency': float(design.base_frequency),
                           'sine': [[float(v) for v in row] for row in design.sine],
                           'cosine': [[float(v) for v in row] for row in design.cosine]},
                          default_flow_style=None, sort_keys=False, width=99)
    Path(path).write_text(header + body)


def rest_basis(harmonics: int) -> Matrix:
    """Return a (2K, 2K - 3) basis B: [a; b] = B z starts at rest for every z (one joint).

    B = D N with D = diag(1 / k^2) (each entry of z then moves the acceleration by about as
    much, which suits the optimiser's steps) and N an orthonormal basis of the null space
    of C D, C the rest conditions sum_k b_k = 0, sum_k k a_k = 0, sum_k k^2 b_k = 0: so
    C B z = 0.
    """
    k = np.arange(1, harmonics + 1, dtype=float)
    zero = np.zeros(harmonics)
    scale = np.concatenate([1.0 / k ** 2, 1.0 / k ** 2])
    conditions = np.array([np.concatenate([zero, np.ones(harmonics)]),
                           np.concatenate([k, zero]), np.concatenate([zero, k * k])])
    null = np.linalg.svd(conditions * scale)[2][3:].T
    return scale[:, None] * null


@dataclass(frozen=True)
class Limits:
    """The margins a design keeps: fractions of each limit it may use [1], a distance [rad]."""

    position_margin: float = 0.05      # from each joint's position limit [rad]
    velocity: float = 0.8              # of the velocity limit
    torque: float = 0.4                # of the torque limit, with the design load: the
                                       # laws' feedback and Strategy 2's compensation ask
                                       # more than the load (docs/identification.md)


@dataclass(frozen=True)
class PathFigures:
    """What a path asks of the cell over a time grid (ratios to the limits)."""

    leader_torque: float          # max_j |T_j| / limit_j, either arm carrying the load [1]
    follower_torque: float        # the same for the follower [1]
    leader_velocity: float        # max_j |qd_j| / limit_j [1]
    follower_velocity: float
    leader_position_margin: float   # min over joints of the distance to a limit [rad]
    follower_position_margin: float
    closure: float                # the follower's largest inverse-kinematics error [m, rad]


class DesignCell:
    """The cell as the design sees it: both arms, the grasp offset, noise, a design load."""

    def __init__(self, leader: ArmModel, follower: ArmModel,
                 leader_sensorMfollower_sensor: pin.SE3, follower_q_guess: Sequence[float],
                 gravity: Sequence[float], leader_sigma: Sequence[float],
                 follower_sigma: Sequence[float], load_parameters: Vector,
                 dt: float = 1e-3) -> None:
        """Take the arms (world placements), the grasp offset, sigmas [N, N m], L, dt [s].

        ``load_parameters``: the design load's L (10,) in the follower's sensor frame, for
        the torques only (the information does not depend on the load).
        """
        self.leader, self.follower = leader, follower
        self.model = pin.Model(leader.model)
        sensor = self.model.frames[self.model.getFrameId(leader.sensor_frame)]
        self._virtual = self.model.addFrame(pin.Frame(
            VIRTUAL_FRAME, sensor.parentJoint, sensor.parentFrame,
            sensor.placement * leader_sensorMfollower_sensor, pin.FrameType.OP_FRAME))
        self._sensor = self.model.getFrameId(leader.sensor_frame)
        self.data = self.model.createData()
        self.leaderMfollower = leader_sensorMfollower_sensor
        self.follower_q_guess = np.asarray(follower_q_guess, dtype=float)
        self.gravity = np.asarray(gravity, dtype=float)
        self.load_parameters = np.asarray(load_parameters, dtype=float)
        self.dt = float(dt)
        followerMleader = leader_sensorMfollower_sensor.inverse()
        sigma = wrench_noise_covariance(np.asarray(leader_sigma, float),
                                        np.asarray(follower_sigma, float),
                                        followerMleader.translation, followerMleader.rotation)
        self._whiten = np.linalg.inv(np.linalg.cholesky(sigma))
        self._follower_data = follower.model.createData()

    def rows(self, q: Matrix, qd: Matrix, qdd: Matrix) -> tuple[Matrix, Matrix, Matrix]:
        """Return the whitened [W E] (N, 6, 16), the load wrench (N, 6) and leader torques.

        Per leader sample (rows of q, qd, qdd [rad, rad/s, rad/s^2]): the regressor at the
        follower's sensor, the arms' total wrench on the design load there [N, N m], and the
        leader's torques (N, 2, n) [N m] carrying none of it and all of it.
        """
        model, data, frame = self.model, self.data, self._virtual
        local = pin.ReferenceFrame.LOCAL
        n = q.shape[0]
        rows = np.zeros((n, 6, 16))
        rows[:, :, 10:] = np.eye(6)
        wrenches = np.empty((n, 6))
        torques = np.empty((n, 2, model.nv))
        for i in range(n):
            # (RNEA's data.a is not the forward kinematics' acceleration: FK first)
            pin.forwardKinematics(model, data, q[i], qd[i], qdd[i])
            placement = pin.updateFramePlacement(model, data, frame)
            twist = pin.getFrameVelocity(model, data, frame, local).vector
            acceleration = pin.getFrameClassicalAcceleration(model, data, frame, local).vector
            w = regressor(acceleration[:3], twist[3:], acceleration[3:],
                          placement.rotation.T @ self.gravity)
            rows[i, :, :10] = w
            wrench = w @ self.load_parameters
            wrenches[i] = wrench
            at_leader = self.leaderMfollower.act(pin.Force(wrench[:3], wrench[3:])).vector
            pin.computeJointJacobians(model, data, q[i])
            jacobian = pin.getFrameJacobian(model, data, self._sensor, local)
            torques[i, 0] = pin.rnea(model, data, q[i], qd[i], qdd[i])
            torques[i, 1] = torques[i, 0] + jacobian.T @ at_leader
        return np.einsum('ab,nbc->nac', self._whiten, rows), wrenches, torques

    def follower_motion(self, q: Matrix, qd: Matrix, qdd: Matrix
                        ) -> tuple[Matrix, Matrix, Matrix, float]:
        """Return the follower's q, qd, qdd (N, n2) for leader samples, and the IK error.

        By inverse kinematics of the follower's sensor on the load, from
        ``follower_q_guess`` and then from the previous sample.
        """
        model, data, frame = self.model, self.data, self._virtual
        follower = self.follower
        fmodel, fdata = follower.model, self._follower_data
        fframe = fmodel.getFrameId(follower.sensor_frame)
        local = pin.ReferenceFrame.LOCAL
        n = q.shape[0]
        out_q, out_qd, out_qdd = (np.empty((n, fmodel.nv)) for _ in range(3))
        guess, worst = self.follower_q_guess, 0.0
        for i in range(n):
            pin.forwardKinematics(model, data, q[i], qd[i], qdd[i])
            target = pin.updateFramePlacement(model, data, frame)
            twist = pin.getFrameVelocity(model, data, frame, local).vector
            spatial = pin.getFrameAcceleration(model, data, frame, local).vector
            fq, error = follower.inverse_kinematics(target, guess, follower.sensor_frame,
                                                    tolerance=1e-10, max_iterations=20)
            worst = max(worst, error)
            jacobian = pin.computeFrameJacobian(fmodel, fdata, fq, fframe, local)
            fqd = np.linalg.solve(jacobian, twist)
            pin.forwardKinematics(fmodel, fdata, fq, fqd, np.zeros(fmodel.nv))
            drift = pin.getFrameAcceleration(fmodel, fdata, fframe, local).vector
            out_q[i], out_qd[i] = fq, fqd
            out_qdd[i] = np.linalg.solve(jacobian, spatial - drift)
            guess = fq
        return out_q, out_qd, out_qdd, worst

    def follower_torques(self, q: Matrix, qd: Matrix, qdd: Matrix, wrenches: Matrix
                         ) -> Matrix:
        """Return the follower's torques (N, 2, n2) [N m] carrying none and all of the load."""
        follower = self.follower
        fmodel, fdata = follower.model, self._follower_data
        fframe = fmodel.getFrameId(follower.sensor_frame)
        torques = np.empty((q.shape[0], 2, fmodel.nv))
        for i in range(q.shape[0]):
            tau = pin.rnea(fmodel, fdata, q[i], qd[i], qdd[i])
            jacobian = pin.computeFrameJacobian(fmodel, fdata, q[i], fframe,
                                                pin.ReferenceFrame.LOCAL)
            torques[i, 0] = tau
            torques[i, 1] = torques[i, 0] + jacobian.T @ wrenches[i]
        return torques

    def figures(self, trajectory, times: Vector) -> PathFigures:
        """Return what ``trajectory`` asks of both arms at ``times`` [s]."""
        q, qd, qdd = sample_path(trajectory, times)
        _, wrenches, torques = self.rows(q, qd, qdd)
        fq, fqd, fqdd, closure = self.follower_motion(q, qd, qdd)
        ftorques = self.follower_torques(fq, fqd, fqdd, wrenches)
        return PathFigures(
            _torque_ratio(torques, self.leader), _torque_ratio(ftorques, self.follower),
            float(np.max(np.abs(qd) / self.leader.model.velocityLimit)),
            float(np.max(np.abs(fqd) / self.follower.model.velocityLimit)),
            _position_margin(q, self.leader), _position_margin(fq, self.follower), closure)

    def information(self, trajectory, duration: float, step: int = 1) -> Matrix:
        """Return the (16, 16) information of [L; b] over [0, duration] at 1/dt.

        Every ``step``-th sample, weighted by ``step``.
        """
        times = np.arange(0.0, duration + 1e-12, step * self.dt)
        rows, _, _ = self.rows(*sample_path(trajectory, times))
        flat = rows.reshape(-1, 16)
        return step * (flat.T @ flat)


def design_cell(config, leader_sigma: Sequence[float], follower_sigma: Sequence[float],
                load_mass: float, load_inertia: Sequence[Sequence[float]]) -> DesignCell:
    """Return the DesignCell of a plant configuration and a design load.

    ``config``: dualarm_sim's PlantConfig, read by its fields (arms, bases, grasps, torque
    limits, follower_q_guess, gravity, dt).
    :param load_mass: [kg]; :param load_inertia: (3, 3) about its CoM, load axes [kg m^2].
    """
    leader = load_arm(config.leader_arm, 'leader_', base_placement=config.leader_base,
                      gravity=config.gravity)
    follower = load_arm(config.follower_arm, 'follower_', base_placement=config.follower_base,
                        gravity=config.gravity)
    for arm, limits in ((leader, config.leader_torque_limits),
                        (follower, config.follower_torque_limits)):
        if limits is not None:
            arm.model.effortLimit = np.asarray(limits, dtype=float)
    leaderMfollower = config.loadMleader_grasp.inverse() * config.loadMfollower_grasp
    load = config.loadMfollower_grasp.inverse().act(
        pin.Inertia(float(load_mass), np.zeros(3), np.asarray(load_inertia, dtype=float)))
    parameters = parameter_vector(float(load.mass), np.array(load.lever),
                                  np.array(load.inertia))
    return DesignCell(leader, follower, leaderMfollower, config.follower_q_guess,
                      config.gravity, leader_sigma, follower_sigma, parameters, config.dt)


def sample_path(trajectory, times: Vector) -> tuple[Matrix, Matrix, Matrix]:
    """Return q, qd, qdd (N, n) of ``trajectory`` at ``times`` [s]."""
    samples = [trajectory.sample(t) for t in times]
    return (np.array([s.q for s in samples]), np.array([s.qd for s in samples]),
            np.array([s.qdd for s in samples]))


def _torque_ratio(torques: Matrix, arm: ArmModel) -> float:
    return float(np.max(np.abs(torques) / arm.torque_limits))


def _position_margin(q: Matrix, arm: ArmModel) -> float:
    low, high = arm.position_limits
    return float(np.min(np.minimum(q - low, high - q)))


def parameter_information(information: Matrix) -> Matrix:
    """Return the (10, 10) information of L with the offsets b eliminated (Schur complement).

    F_LL - F_Lb F_bb^-1 F_bL: what the data say of L when b is unknown too. Computed on the
    column-scaled matrix (the parameters' units span orders of magnitude) and scaled back.
    """
    scale = _scale(information)
    scaled = information / np.outer(scale, scale)
    schur = scaled[:10, :10] - scaled[:10, 10:] @ np.linalg.solve(scaled[10:, 10:],
                                                                  scaled[10:, :10])
    return schur * np.outer(scale[:10], scale[:10])


def _scale(information: Matrix) -> Vector:
    scale = np.sqrt(np.abs(np.diag(information)))
    scale[scale == 0.0] = 1.0
    return scale


def log_det(information: Matrix) -> float:
    """Return log det of a symmetric positive semi-definite matrix (-inf: singular).

    By the Cholesky factor of the column-scaled matrix, plus the scale's log.
    """
    scale = _scale(information)
    try:
        factor = np.linalg.cholesky(information / np.outer(scale, scale))
    except np.linalg.LinAlgError:
        return -np.inf
    return float(2.0 * (np.sum(np.log(np.diag(factor))) + np.sum(np.log(scale))))


def condition_number(information: Matrix) -> float:
    """Return the condition number of the column-scaled regressor whose Gram is this.

    As the estimator reports it: columns scaled to unit norm, sqrt of the Gram's condition.
    """
    scale = _scale(information)
    eigenvalues = np.linalg.eigvalsh(information / np.outer(scale, scale))
    return float(np.sqrt(eigenvalues[-1] / eigenvalues[0])) if eigenvalues[0] > 0 else np.inf


@dataclass(frozen=True)
class DesignSettings:
    """What :func:`optimise` searches over and for."""

    harmonics: int = 5                  # K
    base_frequency: float = 1.0         # f_f [Hz]: one period per second
    windows: tuple[float, ...] = (0.5, 1.0)   # log det summed over [0, T] for each T [s]
    grid_step: int = 10                 # samples of dt between two points of the grid
    follower_step: int = 5              # grid points between two follower checks
    limits: Limits = Limits()
    penalty: float = 1000.0             # weight of the limits' squared excess [1]
    starts: int = 1                     # random starts
    iterations: int = 100               # of L-BFGS-B per start
    start_scale: float = 0.05           # of the random z [1]
    step_scale: float = 0.02            # the optimiser's unit of z (its first step) [1]
    bound: float = 0.4                  # |z| at most [1]
    seed: int = 0


class DesignProblem:
    """The objective of :func:`optimise` on one cell: z (n, 2K - 3) -> a number."""

    def __init__(self, cell: DesignCell, q0: Sequence[float], settings: DesignSettings):
        """Fix the grid: one period, every ``grid_step`` samples."""
        self.cell, self.settings = cell, settings
        self.q0 = np.asarray(q0, dtype=float)
        self.basis = rest_basis(settings.harmonics)
        period = 1.0 / settings.base_frequency
        step = settings.grid_step * cell.dt
        self.times = np.arange(0.0, period + 1e-12, step)
        self._ends = [int(round(window / step)) for window in settings.windows]
        k = np.arange(1, settings.harmonics + 1)
        angle = 2.0 * np.pi * settings.base_frequency * np.outer(self.times, k)   # (N, K)
        omega = 2.0 * np.pi * settings.base_frequency * k
        self._sin, self._cos = np.sin(angle), np.cos(angle)
        self._omega = omega

    def coefficients(self, z: Vector) -> tuple[Matrix, Matrix]:
        """Return a, b (n, K) of the flat z."""
        n, harmonics = self.q0.shape[0], self.settings.harmonics
        ab = np.reshape(z, (n, -1)) @ self.basis.T
        return ab[:, :harmonics], ab[:, harmonics:]

    def design(self, z: Vector) -> Design:
        """Return the stored form of z."""
        a, b = self.coefficients(z)
        return Design(tuple(self.q0), self.settings.base_frequency,
                      tuple(map(tuple, a)), tuple(map(tuple, b)))

    def path(self, z: Vector) -> tuple[Matrix, Matrix, Matrix]:
        """Return q, qd, qdd on the grid."""
        a, b = self.coefficients(z)
        s, c, w = self._sin, self._cos, self._omega
        q = self.q0 + s @ a.T + c @ b.T
        qd = (c * w) @ a.T - (s * w) @ b.T
        qdd = -((s * w * w) @ a.T + (c * w * w) @ b.T)
        return q, qd, qdd

    def evaluate(self, z: Vector) -> tuple[float, dict[str, float]]:
        """Return the objective and its parts (log dets per window, penalties)."""
        cell, settings, limits = self.cell, self.settings, self.settings.limits
        q, qd, qdd = self.path(z)
        rows, wrenches, torques = cell.rows(q, qd, qdd)
        parts: dict[str, float] = {}
        value = 0.0
        for window, end in zip(settings.windows, self._ends, strict=True):
            block = rows[:end + 1].reshape(-1, 16)
            information = settings.grid_step * (block.T @ block)
            parts[f'log_det_{window:g}s'] = log_det(parameter_information(information))
            value -= parts[f'log_det_{window:g}s'] / 10.0
        every = slice(None, None, settings.follower_step)
        fq, fqd, fqdd, closure = cell.follower_motion(q[every], qd[every], qdd[every])
        ftorques = cell.follower_torques(fq, fqd, fqdd, wrenches[every])
        excess = [
            np.max(np.abs(torques) / cell.leader.torque_limits, axis=1) / limits.torque,
            np.max(np.abs(ftorques) / cell.follower.torque_limits, axis=1) / limits.torque,
            np.abs(qd) / cell.leader.model.velocityLimit / limits.velocity,
            np.abs(fqd) / cell.follower.model.velocityLimit / limits.velocity,
            1.0 + (limits.position_margin - _margins(q, cell.leader)) / 0.1,
            1.0 + (limits.position_margin - _margins(fq, cell.follower)) / 0.1,
        ]
        penalty = sum(float(np.mean(np.square(np.maximum(ratio - 1.0, 0.0)).sum(axis=-1)))
                      for ratio in excess)
        parts['penalty'] = penalty
        parts['closure'] = closure
        if not closure < 1e-6:            # the follower cannot reach the load
            penalty += 1e3 * (1.0 + closure)
        return value + settings.penalty * penalty, parts


def _margins(q: Matrix, arm: ArmModel) -> Matrix:
    low, high = arm.position_limits
    return np.minimum(q - low, high - q)


def optimise(cell: DesignCell, q0: Sequence[float], settings: DesignSettings | None = None,
             log=None) -> tuple[Design, dict[str, float]]:
    """Return the best design of ``settings.starts`` L-BFGS-B runs, and its parts.

    scipy is needed here only (offline); ``log`` is called with a line per start.
    """
    from scipy.optimize import minimize

    settings = settings or DesignSettings()
    problem = DesignProblem(cell, q0, settings)
    rng = np.random.default_rng(settings.seed)
    size = problem.q0.shape[0] * problem.basis.shape[1]
    best = None
    for start in range(settings.starts):
        unit = settings.step_scale
        y0 = settings.start_scale / unit * rng.standard_normal(size)
        result = minimize(lambda y, unit=unit: problem.evaluate(unit * y)[0], y0,
                          method='L-BFGS-B',
                          bounds=[(-settings.bound / unit, settings.bound / unit)] * size,
                          options={'maxiter': settings.iterations, 'eps': 1e-5},
                          callback=None if log is None else lambda y, start=start, unit=unit: log(
                              f'start {start}: {problem.evaluate(unit * y)[1]}'))
        z = unit * result.x
        value, parts = problem.evaluate(z)
        if log is not None:
            log(f'start {start}: objective {value:.4f} after {result.nit} iterations '
                f'({result.message}): {parts}')
        # a design a little past a margin is within the limits (the test checks them)
        if parts['penalty'] < 1e-3 and (best is None or value < best[0]):
            best = (value, z, parts)
    if best is None:
        raise RuntimeError('no start met the limits: lower start_scale or raise iterations')
    return problem.design(best[1]), best[2]


def predicted_errors(information: Matrix, parameters: Vector) -> dict[str, float]:
    """Return the RMS errors that sensor noise alone leaves in an estimate of ``parameters``.

    The covariance of L is the inverse of the (16, 16) ``information`` (offsets included),
    mapped to the mass, the CoM and the inertia about the CoM by the Jacobian of
    split_parameter_vector (central differences): mass_rel [1], com_mm [mm] (RMS of the
    distance), inertia_rel [1] (RMS Frobenius norm over that of the true inertia).
    """
    from dualarm_control.estimation import split_parameter_vector

    covariance = np.linalg.inv(information)[:10, :10]
    parameters = np.asarray(parameters, dtype=float)

    def split(values: Vector) -> Vector:
        mass, com, inertia = split_parameter_vector(values)
        return np.concatenate([[mass], com, inertia.ravel()])

    steps = 1e-6 * np.maximum(np.abs(parameters), 1e-3)
    jacobian = np.stack([(split(parameters + np.eye(10)[i] * steps[i])
                          - split(parameters - np.eye(10)[i] * steps[i])) / (2 * steps[i])
                         for i in range(10)], axis=1)
    spread = jacobian @ covariance @ jacobian.T
    mass, _, inertia = split_parameter_vector(parameters)
    return {'mass_rel': float(np.sqrt(spread[0, 0]) / mass),
            'com_mm': 1e3 * float(np.sqrt(np.trace(spread[1:4, 1:4]))),
            'inertia_rel': float(np.sqrt(np.trace(spread[4:, 4:])) / np.linalg.norm(inertia))}
