"""The load estimator of Strategy 1: both arms' joint states and wrenches in, L out.

What the paper assumes known (the follower's accelerations, the relative pose X) is made
here from what a cell measures, then fed to Section 2's least squares
(:mod:`dualarm_control.estimation`). Per synchronised sample k (one stamp: both arms'
q and qd, both sensors' readings):

1. **Differentiation** (Savitzky-Golay): over a window of 2h+1 samples, a quadratic in time
   is fitted to each joint velocity by least squares; its value and slope at the centre
   are the smoothed qd and the acceleration qdd. The fit is linear-phase: the result
   belongs to the centre sample, h samples (h dt) late, with no phase error. Exact for
   velocities that are quadratic in time; its error is O(h^2 dt^2 q''''). q is taken raw.
2. **Alignment**: the wrench that goes with the kinematics at t_c is the reading stamped
   t_c + ``wrench_delay_steps`` dt (a sensor chain's latency; the simulator's reading at t_k
   is the constraint force of the step that starts at t_{k-1}: 1 step).
3. **Kinematics** (Eqs. 3-6, 12-15): by pinocchio, from each arm's model, the follower's
   sensor frame: its angular velocity, angular acceleration and the classical acceleration
   of its origin, in its axes; gravity in its axes; and followerMleader (X of Eq. 5, r12 of
   Eq. 6) from both arms' placements.
4. **Regression** (Eqs. 7-8, 19): the arms' total wrench on the load [f; N] at the
   follower's sensor, and W_i. With ``estimate_bias``, six more unknowns: the constant
   offset of that combined wrench (both sensors zeroed with the load already held read
   b1, b2; in the follower's frame the sum -(b2 + X b1) is constant because X is), so
   y_i = [W_i E] [L; b].
5. **Weighting**: each sample's six rows are whitened by the combined wrench's noise
   covariance Sigma = S2 + A S1 A^T (S1, S2 the sensors' noise, A the map of the leader's
   wrench into the follower's frame), so that least squares is the maximum-likelihood
   estimate and moments and forces weigh by their noise, not their units.
6. **Least squares**, recursive in square-root form: each sample's rows are folded into
   one triangular factor R of the whitened [W y] by a Householder QR of
   [sqrt(lambda) R; rows] (Bierman's square-root information filter). With lambda = 1 the
   solution of R is, after every sample, exactly the batch least squares of Eqs. 20-21
   over all samples so far, in constant memory and never through the normal equations
   (whose condition is the square of W's); lambda < 1 forgets old samples. L, its
   covariance s^2 (R^T R)^-1 and the condition number of the column-scaled W follow from
   R. The residual RMS per axis (unweighted) is over every sample since the reset.
7. **Status**: collecting (too few samples), ill-conditioned (the condition number above
   ``max_condition``: the motion does not identify all 10 parameters; the message names
   the least excited ones), inconsistent (no rigid body has this L: pseudo-inertia not
   positive definite), converged (the mass's relative standard deviation below
   ``converged_mass_rel_std``), or frozen on request.

Samples must come at the period ``dt``; a gap or a stamp that does not advance restarts the
differentiation window (and is counted), without losing what was accumulated.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmModel
from dualarm_control.estimation import (
    combined_wrench,
    is_physically_consistent,
    regressor,
    skew,
    split_parameter_vector,
    standard_deviations,
)

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

PARAMETER_NAMES = ('m', 'm cx', 'm cy', 'm cz', 'Ixx', 'Ixy', 'Ixz', 'Iyy', 'Iyz', 'Izz')
BIAS_NAMES = ('bias fx', 'bias fy', 'bias fz', 'bias tx', 'bias ty', 'bias tz')

COLLECTING, CONVERGED, ILL_CONDITIONED, FROZEN, INCONSISTENT = 0, 1, 2, 3, 4
STATUS_NAMES = {COLLECTING: 'collecting', CONVERGED: 'converged',
                ILL_CONDITIONED: 'ill_conditioned', FROZEN: 'frozen',
                INCONSISTENT: 'inconsistent'}


@dataclass(frozen=True)
class EstimatorSettings:
    """How the estimator turns samples into an estimate (units in each comment)."""

    dt: float = 1e-3                       # sample period [s]
    filter_half_window: int = 2            # h of the Savitzky-Golay window (2h+1 samples)
    wrench_delay_steps: int = 0            # the reading at t_c + this * dt goes with t_c
    estimate_bias: bool = True             # also estimate the combined sensor offset
    leader_noise_sigma: tuple[float, ...] = (1.0,) * 6    # [N, N m] per axis
    follower_noise_sigma: tuple[float, ...] = (1.0,) * 6  # [N, N m] per axis
    forgetting: float = 1.0                # lambda: old samples weigh lambda^age [1]
    min_samples: int = 200                 # before any status but collecting
    max_condition: float = 1e4             # above: ill-conditioned [1]
    converged_mass_rel_std: float = 0.005  # std(m) / m below: converged [1]
    block: int = 256                       # samples per update of the residual sums

    def __post_init__(self) -> None:
        """Refuse settings the estimator cannot run with, naming the field."""
        checks = (
            ('dt', self.dt > 0 and np.isfinite(self.dt), '> 0 s'),
            ('filter_half_window', 1 <= self.filter_half_window <= 50, 'in [1, 50]'),
            ('wrench_delay_steps', 0 <= self.wrench_delay_steps <= 50, 'in [0, 50]'),
            ('forgetting', 0.0 < self.forgetting <= 1.0, 'in (0, 1]'),
            ('min_samples', self.min_samples >= 1, '>= 1'),
            ('max_condition', self.max_condition > 1.0, '> 1'),
            ('converged_mass_rel_std', self.converged_mass_rel_std > 0.0, '> 0'),
            ('block', 1 <= self.block <= 10000, 'in [1, 10000]'),
        )
        for name, ok, accepted in checks:
            if not ok:
                raise ValueError(f'{name} must be {accepted}, got {getattr(self, name)!r}')
        for name in ('leader_noise_sigma', 'follower_noise_sigma'):
            sigma = np.asarray(getattr(self, name), dtype=float)
            if sigma.shape != (6,) or not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
                raise ValueError(f'{name} needs 6 values > 0 [N, N m], got '
                                 f'{getattr(self, name)!r}')


@dataclass(frozen=True)
class Sample:
    """One synchronised measurement of the cell (arrays in the arms' joint order)."""

    stamp_ns: int
    leader_q: Vector          # (n1,) [rad]
    leader_qd: Vector         # (n1,) [rad/s]
    follower_q: Vector        # (n2,) [rad]
    follower_qd: Vector       # (n2,) [rad/s]
    leader_wrench: Vector     # (6,) leader sensor's reading, its frame [N, N m]
    follower_wrench: Vector   # (6,) follower sensor's reading, its frame [N, N m]


@dataclass(frozen=True)
class Estimate:
    """The estimate after some samples; L in the follower's sensor frame."""

    stamp_ns: int                  # of the newest sample used (its kinematics' time)
    status: int
    message: str
    parameters: Vector             # L (10,)
    covariance: Matrix             # (10, 10) of L
    bias: Vector                   # (6,) combined wrench offset [N, N m]; zeros if off
    condition_number: float        # of the column-scaled, whitened W [1]
    residual_rms: Vector           # (6,) unweighted [N, N m]
    samples: int
    consistent: bool
    mass: float = float('nan')     # [kg]
    com: Vector = field(default_factory=lambda: np.full(3, np.nan))       # [m]
    inertia: Matrix = field(default_factory=lambda: np.full((3, 3), np.nan))  # about CoM

    @property
    def std(self) -> Vector:
        """Return the standard deviation of each of the 10 parameters."""
        return standard_deviations(self.covariance)


def savitzky_golay_coefficients(half_window: int, dt: float) -> Matrix:
    """Return the (2, 2h+1) rows giving value and first derivative at the window centre.

    Least-squares quadratic through samples at tau_i = i dt, i = -h..h: with V the
    Vandermonde matrix [1, tau, tau^2], the coefficients are pinv(V); rows 0 and 1 are the
    value and the slope at tau = 0.
    """
    tau = np.arange(-half_window, half_window + 1) * dt
    vandermonde = np.stack([np.ones_like(tau), tau, tau * tau], axis=1)
    return np.linalg.pinv(vandermonde)[:2]


def wrench_noise_covariance(leader_sigma: Vector, follower_sigma: Vector,
                            followerMleader_translation: Vector,
                            followerMleader_rotation: Matrix) -> Matrix:
    """Return the (6, 6) covariance of :func:`combined_wrench`'s result.

    y = -(w2 + A w1), A = [[R, 0], [[r x] R, R]]: Sigma = S2 + A S1 A^T, S diagonal.
    """
    rotation = np.asarray(followerMleader_rotation, dtype=float)
    mapping = np.zeros((6, 6))
    mapping[:3, :3] = mapping[3:, 3:] = rotation
    mapping[3:, :3] = skew(np.asarray(followerMleader_translation, dtype=float)) @ rotation
    return (np.diag(np.square(follower_sigma))
            + mapping @ np.diag(np.square(leader_sigma)) @ mapping.T)


def estimate_errors(mass: float, com: Vector, inertia: Matrix, true_mass: float,
                    true_com: Vector, true_inertia: Matrix) -> dict[str, float]:
    """Return an estimate's errors against the truth, as the benchmarks and reports give them.

    Mass relative [1], centre of mass distance [mm], inertia about the centre of mass as
    the relative Frobenius norm of the difference [1].
    """
    true_inertia = np.asarray(true_inertia, dtype=float)
    return {
        'mass_rel': abs(mass - true_mass) / true_mass,
        'com_mm': 1e3 * float(np.linalg.norm(np.subtract(com, true_com))),
        'inertia_rel': float(np.linalg.norm(np.asarray(inertia, dtype=float) - true_inertia)
                             / np.linalg.norm(true_inertia)),
    }


class LoadEstimator:
    """Streaming estimator: :meth:`add` samples in stamp order, :meth:`estimate` any time."""

    def __init__(self, leader: ArmModel, follower: ArmModel,
                 settings: EstimatorSettings | None = None) -> None:
        """Use the arms' own models (bases placed in world, gravity set in the follower's)."""
        self.leader, self.follower = leader, follower
        self.settings = settings = settings or EstimatorSettings()
        self.unknowns = 16 if settings.estimate_bias else 10
        self._coefficients = savitzky_golay_coefficients(settings.filter_half_window,
                                                         settings.dt)
        self._gravity = follower.gravity
        self._leader_sigma = np.asarray(settings.leader_noise_sigma, dtype=float)
        self._follower_sigma = np.asarray(settings.follower_noise_sigma, dtype=float)
        self._dt_ns = int(round(settings.dt * 1e9))
        self.reset()

    # --- state ------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget every sample and unfreeze."""
        p = self.unknowns
        self._window: deque[Sample] = deque(
            maxlen=2 * self.settings.filter_half_window + 1 + self.settings.wrench_delay_steps)
        self._r = np.zeros((0, p + 1))
        self._pending: list[Matrix] = []
        self._gram = np.zeros((6, p + 1, p + 1))      # unweighted, per axis: residual RMS
        self._whitening_key: Vector | None = None
        self._whitening_factor = np.eye(6)
        self.samples = 0
        self.gaps = 0
        self.frozen = False
        self._last_stamp: int | None = None
        self._newest_used: int | None = None
        self._cached: Estimate | None = None

    def freeze(self, frozen: bool = True) -> None:
        """Stop (or resume) taking samples; the estimate is held."""
        self.frozen = frozen
        self._cached = None

    # --- samples ----------------------------------------------------------------------
    def add(self, sample: Sample) -> bool:
        """Take one sample; return whether it added a regression row.

        No row while the differentiation window fills (after a reset or a gap) or when
        frozen.
        """
        if self.frozen:
            return False
        if self._last_stamp is not None and sample.stamp_ns - self._last_stamp != self._dt_ns:
            self.gaps += 1
            self._window.clear()
        self._last_stamp = sample.stamp_ns
        self._window.append(sample)
        if len(self._window) < self._window.maxlen:
            return False
        row, wrench, followerMleader = self._row()
        self._accumulate(row, wrench, followerMleader)
        return True

    def _row(self):
        """Return [W_i (E)], y_i (unweighted) and X for the window's centre sample."""
        h = self.settings.filter_half_window
        window = list(self._window)
        centre = window[h]
        kinematic = window[:2 * h + 1]
        measured = window[h + self.settings.wrench_delay_steps]
        value, slope = self._coefficients
        fqd_window = np.stack([s.follower_qd for s in kinematic])
        fqd, fqdd = value @ fqd_window, slope @ fqd_window
        placement, twist, acceleration = self.follower.frame_motion(
            centre.follower_q, fqd, fqdd, self.follower.sensor_frame)
        leader_placement = self.leader.placement(centre.leader_q, self.leader.sensor_frame)
        followerMleader = placement.actInv(leader_placement)
        gravity = placement.rotation.T @ self._gravity
        rows = np.zeros((6, self.unknowns))
        rows[:, :10] = regressor(acceleration[:3], twist[3:], acceleration[3:], gravity)
        if self.settings.estimate_bias:
            rows[:, 10:] = np.eye(6)
        wrench = combined_wrench(measured.leader_wrench, measured.follower_wrench,
                                 followerMleader.translation, followerMleader.rotation)
        self._newest_used = centre.stamp_ns
        return rows, wrench, followerMleader

    def _accumulate(self, rows: Matrix, wrench: Vector, followerMleader) -> None:
        """Whiten one sample and fold it into R (one QR of [sqrt(lambda) R; new rows])."""
        whitening = self._whitening(followerMleader)
        augmented = np.empty((6, self.unknowns + 1))
        augmented[:, :-1], augmented[:, -1] = rows, wrench
        whitened = np.linalg.solve(whitening, augmented)
        lam = self.settings.forgetting
        previous = self._r if lam == 1.0 else np.sqrt(lam) * self._r
        self._r = np.linalg.qr(np.concatenate([previous, whitened]), mode='r')
        self._pending.append(augmented)
        self.samples += 1
        self._cached = None
        if len(self._pending) >= self.settings.block:
            self._fold()

    def _whitening(self, xform) -> Matrix:
        """Return the Cholesky factor of the combined wrench's noise (kept while X holds)."""
        key = np.concatenate([xform.translation, xform.rotation.ravel()])
        if self._whitening_key is None or np.max(np.abs(key - self._whitening_key)) > 1e-6:
            self._whitening_key = key
            self._whitening_factor = np.linalg.cholesky(wrench_noise_covariance(
                self._leader_sigma, self._follower_sigma, xform.translation, xform.rotation))
        return self._whitening_factor

    def _fold(self) -> None:
        """Add the pending samples to the per-axis Gram matrices (for the residual RMS)."""
        if self._pending:
            block = np.stack(self._pending)                          # (n, 6, p + 1)
            self._gram += np.einsum('nai,naj->aij', block, block)
            self._pending = []

    # --- the estimate -----------------------------------------------------------------
    def latest_parameters(self) -> Vector:
        """Return L (10,) solved from R now: the per-sample estimate, without statistics."""
        p = self.unknowns
        if self._r.shape[0] < p:
            return np.full(10, np.nan)
        try:
            return np.linalg.solve(self._r[:p, :p], self._r[:p, p])[:10]
        except np.linalg.LinAlgError:
            return np.full(10, np.nan)

    def estimate(self) -> Estimate:
        """Return the least-squares estimate over every sample taken (Eqs. 20-22)."""
        if self._cached is not None:
            return self._cached
        self._fold()
        p = self.unknowns
        stamp = self._newest_used if self._newest_used is not None else -1
        if self.samples * 6 < p + 1 or self._r.shape[0] < p:
            return self._store(Estimate(stamp, COLLECTING, f'{self.samples} samples',
                                        np.zeros(10), np.zeros((10, 10)), np.zeros(6),
                                        float('inf'), np.zeros(6), self.samples, False))
        r_ww, r_wy = self._r[:p, :p], self._r[:p, p]
        rss = float(np.sum(self._r[p:, p] ** 2))
        scale = np.linalg.norm(r_ww, axis=0)
        scale[scale == 0.0] = 1.0
        u, singular, vt = np.linalg.svd(r_ww / scale)
        condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else float('inf')
        keep = singular > singular[0] * 1e-12
        solution = (vt[keep].T @ ((u[:, keep].T @ r_wy) / singular[keep])) / scale
        dof = max(6 * self.samples - p, 1)
        variance = (rss + float(np.sum((r_wy - r_ww @ solution) ** 2))) / dof
        inverse = (vt[keep].T / singular[keep] ** 2) @ vt[keep] / np.outer(scale, scale)
        covariance = variance * inverse
        augmented = np.append(solution, -1.0)
        residual_rms = np.sqrt(np.maximum(
            np.einsum('i,aij,j->a', augmented, self._gram, augmented), 0.0) / self.samples)
        parameters = solution[:10]
        bias = solution[10:] if self.settings.estimate_bias else np.zeros(6)
        consistent = is_physically_consistent(parameters)
        status, message = self._status(parameters, covariance, condition, consistent, vt)
        mass, com, inertia = float('nan'), np.full(3, np.nan), np.full((3, 3), np.nan)
        if parameters[0] > 0:
            mass, com, inertia = split_parameter_vector(parameters)
        return self._store(Estimate(stamp, status, message, parameters,
                                    covariance[:10, :10], bias, condition, residual_rms,
                                    self.samples, consistent, mass, com, inertia))

    def _store(self, estimate: Estimate) -> Estimate:
        self._cached = estimate
        return estimate

    def _status(self, parameters: Vector, covariance: Matrix, condition: float,
                consistent: bool, vt: Matrix) -> tuple[int, str]:
        settings = self.settings
        names = PARAMETER_NAMES + (BIAS_NAMES if settings.estimate_bias else ())
        if self.frozen:
            return FROZEN, f'frozen at {self.samples} samples'
        if self.samples < settings.min_samples:
            return COLLECTING, f'{self.samples} of {settings.min_samples} samples'
        if not condition < settings.max_condition:
            weakest = np.argsort(-np.abs(vt[-1]))[:3]
            return ILL_CONDITIONED, (
                f'condition number {condition:.3g} > {settings.max_condition:g}: the motion '
                f'does not identify {", ".join(names[i] for i in weakest)} (least excited '
                'direction); rotate the load about more axes')
        if not consistent:
            return INCONSISTENT, 'no rigid body has these parameters (pseudo-inertia not ' \
                'positive definite)'
        mass_std = float(np.sqrt(max(covariance[0, 0], 0.0)))
        relative = mass_std / parameters[0]
        if relative > settings.converged_mass_rel_std:
            return COLLECTING, (f'std(m)/m = {relative:.3g} > '
                                f'{settings.converged_mass_rel_std:g}')
        return CONVERGED, (f'{self.samples} samples, condition {condition:.3g}, std(m)/m '
                           f'{relative:.2g}')


class EstimationStream:
    """Samples from four streams of inputs, and when to publish: the same live and offline.

    Inputs come one at a time as (stamp, name, value) with the names of :attr:`INPUTS`; once
    the four of a stamp are in they make one :class:`Sample`. A stamp not newer than the
    last sample taken is a duplicate (an unstarted plant resends state 0) and is skipped.
    An estimate is due at the first sample and at every multiple of ``period_ns`` of data
    time after it. The node and scripts/estimate_from_bag.py both run this, so a bag
    replayed offline gives the live node's estimates.
    """

    INPUTS = ('leader_state', 'follower_state', 'leader_wrench', 'follower_wrench')

    def __init__(self, estimator: LoadEstimator, period_ns: int) -> None:
        """Wrap ``estimator``; publish every ``period_ns`` of data time [ns]."""
        if period_ns <= 0:
            raise ValueError(f'the publish period must be > 0 ns, got {period_ns}')
        self.estimator = estimator
        self.period_ns = int(period_ns)
        self.duplicates = 0
        self.reset()

    def reset(self) -> None:
        """Forget the inputs, the samples and the publish schedule."""
        self.estimator.reset()
        self._inputs: dict[int, dict[str, object]] = {}
        self._taken: int | None = None
        self._next: int | None = None

    def offer(self, stamp_ns: int, name: str, value) -> Estimate | None:
        """Take one input; return the estimate when one is due, else None.

        ``value``: (q, qd) for a state, the (6,) reading for a wrench.
        """
        inputs = self._inputs.setdefault(stamp_ns, {})
        inputs[name] = value
        if len(inputs) < len(self.INPUTS):
            if len(self._inputs) > 100:              # stamps that never complete
                for old in sorted(self._inputs)[:-50]:
                    del self._inputs[old]
            return None
        for old in [s for s in self._inputs if s <= stamp_ns]:
            del self._inputs[old]
        if self._taken is not None and stamp_ns <= self._taken:
            self.duplicates += 1
            return None
        self._taken = stamp_ns
        (lq, lqd), (fq, fqd) = inputs['leader_state'], inputs['follower_state']
        self.estimator.add(Sample(stamp_ns, lq, lqd, fq, fqd, inputs['leader_wrench'],
                                  inputs['follower_wrench']))
        if self._next is None or stamp_ns >= self._next:
            self._next = (stamp_ns // self.period_ns + 1) * self.period_ns
            return self.estimator.estimate()
        return None


def estimator_parameters():
    """Return the load_estimator node's parameter specs (units in the descriptions)."""
    from dualarm_control.config import ParameterSpec, role_arm_parameters

    default = EstimatorSettings()
    return (role_arm_parameters('leader', exclude=('gravity', 'torque_limits'))
            + role_arm_parameters('follower', (0.8, 0.0, 0.3),
                                  exclude=('gravity', 'torque_limits')) + (
        ParameterSpec('gravity', [0.0, 0.0, -9.81], 'gravity in world [m/s^2]; zeros: off',
                      lengths=(3,)),
        ParameterSpec('dt', default.dt, 'sample period of the joint states [s]', 1e-5, 1.0),
        ParameterSpec('filter_half_window', default.filter_half_window,
                      'Savitzky-Golay half window h (2h+1 samples, h samples late) [1]', 1, 50),
        ParameterSpec('wrench_delay_steps', default.wrench_delay_steps,
                      'the wrench stamped t + this * dt goes with the joints of t [1]', 0, 50),
        ParameterSpec('estimate_bias', default.estimate_bias,
                      'also estimate the constant offset of the two sensors [bool]'),
        ParameterSpec('leader_noise_sigma', list(default.leader_noise_sigma),
                      'leader sensor noise per axis (weights the rows) [N, N m]', 1e-12, 1e6,
                      lengths=(6,)),
        ParameterSpec('follower_noise_sigma', list(default.follower_noise_sigma),
                      'follower sensor noise per axis [N, N m]', 1e-12, 1e6, lengths=(6,)),
        ParameterSpec('forgetting', default.forgetting,
                      'lambda: a sample weighs lambda^age; 1 keeps all [1]', 1e-6, 1.0),
        ParameterSpec('min_samples', default.min_samples,
                      'samples before the estimate can be more than collecting [1]', 1, 10**9),
        ParameterSpec('max_condition', default.max_condition,
                      'above this condition number the data are ill-conditioned [1]',
                      1.0 + 1e-9, 1e12),
        ParameterSpec('converged_mass_rel_std', default.converged_mass_rel_std,
                      'converged once std(m) / m is below this [1]', 1e-9, 1.0),
        ParameterSpec('publish_period', 0.1,
                      'publish /load_estimate every this much data time [s]', 1e-3, 1e3),
    ))


def settings_from_parameters(values) -> EstimatorSettings:
    """Return the core's settings from the node's parameter values (ConfigError if bad)."""
    from dualarm_control.config import ConfigError

    try:
        return _settings(values)
    except ValueError as error:
        raise ConfigError(f'load estimator parameter {error}') from error


def _settings(values) -> EstimatorSettings:
    return EstimatorSettings(
        dt=float(values['dt']), filter_half_window=int(values['filter_half_window']),
        wrench_delay_steps=int(values['wrench_delay_steps']),
        estimate_bias=bool(values['estimate_bias']),
        leader_noise_sigma=tuple(float(v) for v in values['leader_noise_sigma']),
        follower_noise_sigma=tuple(float(v) for v in values['follower_noise_sigma']),
        forgetting=float(values['forgetting']), min_samples=int(values['min_samples']),
        max_condition=float(values['max_condition']),
        converged_mass_rel_std=float(values['converged_mass_rel_std']))


def estimator_from_parameters(values) -> LoadEstimator:
    """Build the estimator (both arm models and its settings) from parameter values."""
    from dualarm_control.config import arm_from_parameters, role_arm_values

    defaults = {'gravity': values['gravity'], 'torque_limits': []}
    return LoadEstimator(
        arm_from_parameters(role_arm_values(values, 'leader', defaults), 'leader_'),
        arm_from_parameters(role_arm_values(values, 'follower', defaults), 'follower_'),
        settings_from_parameters(values))
