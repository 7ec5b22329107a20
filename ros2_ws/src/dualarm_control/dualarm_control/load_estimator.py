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
2. **Alignment**: a reading stamped t belongs to the motion at t - ``wrench_delay`` (a
   sensor chain's latency, and the node's ``wrench_delay_periods`` of its control period:
   a command is held over a period, so the arms' acceleration is about constant over it
   and the samples' velocity bends at each; the fitted slope is right at a period's middle,
   where the reading, of about the same force all period, goes: half a period. The
   simulator's reading is the constraint force of its last physics step; taken as of the
   step's start the paper's mass was 7.4x further off at 1 kHz, and at 250 Hz as of its
   last physics step 3.8x). The reading used with the
   window centred on t_c is the one stamped t_c + m dt, m = ceil(wrench_delay / dt); it
   goes with the motion at t_c + tau, tau = m dt - wrench_delay in [0, dt): the fitted
   quadratics give both arms' qd (and the follower's qdd) there, and
   q = q_c + tau (qd(0) + qd(tau)) / 2. With tau = 0 (a delay of whole samples) that is
   the centre itself.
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
   [sqrt(lambda) R; rows] (Bierman's square-root information filter), QR_BATCH samples at
   a time ([lambda^(B/2) R; lambda^((B-1)/2) rows_1; ...; rows_B]: the same R; a QR costs
   about as much for 8 samples as for one, ~35 us). R is read with the samples not yet
   folded in, without storing that, so that reads do not change where the folds fall nor
   R's last bits (an estimate of a replayed bag is the live one to the bit whenever
   estimates were asked for). With lambda = 1 the
   solution of R is, after every sample, exactly the batch least squares of Eqs. 20-21
   over all samples so far, in constant memory and never through the normal equations
   (whose condition is the square of W's); lambda < 1 forgets old samples. L, its
   covariance s^2 (R^T R)^-1 (s^2 the whitened residual's variance, over the weighted
   number of rows less the unknowns) and the condition number of the column-scaled W
   follow from R. The residual RMS per axis (unweighted) is over every sample since the
   reset.
7. **Serial correlation**: s^2 (R^T R)^-1 holds for white residuals. Model error (the
   differentiation's, a delay or a model slightly wrong) is smooth in time, so neighbouring
   residuals are correlated, the data hold fewer independent samples than rows, and that
   covariance is too small. The whitened rows of the last ``correlation_window`` samples
   taken are kept in a ring; at :meth:`LoadEstimator.estimate` their residuals at the
   solution give, per whitened axis a, the integrated autocorrelation time tau_a by batch
   means (:func:`~dualarm_control.estimation.serial_correlation_factor`; batches of
   ``correlation_batch`` samples, sqrt of the ring's samples when 0), and the covariance is
   multiplied by max(1, max_a tau_a). The largest, because when the regressors vary slowly
   against the correlation the parameters' covariance is
   (W^T W)^-1 (sum_a tau_a W_a^T W_a) (W^T W)^-1 <= tau_max (W^T W)^-1. Limits: each tau_a
   scatters by about sqrt(2 / batches), so white residuals give about 1.2 to 1.5 with 2000
   samples (the largest of six), not 1; correlation longer than a batch is under-counted
   (the factor cannot exceed about the batch length) and longer than the ring is not seen;
   an error that does not average out over the run (a wrong model, a wrong delay) is a bias,
   which no covariance covers; with lambda < 1 the ring is not weighted. Fewer than 10
   batches: 1. Cost per sample: two copies of 6 rows into the ring.
   **Drift**: a transient (a lift-off, a handover's jerk) puts a model error into a few
   hundred samples; the ring's batch means see it diluted. So every ``drift_window`` / 5
   of data the least-squares solution is kept (from R: ~0.1 ms), and at an estimate each
   unknown's variance grows until the solution moved by at most ``drift_sigmas`` of its
   standard deviations from each one kept over the last ``drift_window``: an estimate that
   just moved by d does not claim to be right to much better than d (the mass's factor is
   the estimate's ``drift_inflation``).
8. **Saturation and outliers**: a sample whose leader or follower reading reaches
   ``leader_sensor_range`` / ``follower_sensor_range`` on any axis, or is not finite, is a
   saturated reading: its row is skipped and counted. Once ``min_samples`` rows are in and
   they are well conditioned (condition number below ``max_condition``), an outlier gate is
   set up: on the rows so far (from the ring, when it still holds all of them) least
   squares, each sample's chi-square sum_a e_a^2 / c_a of its whitened residual e, with a
   robust scale per whitened axis c_a = max(1, median e_a^2 / 0.455) (0.455: the median of
   chi-square with 1 degree of freedom; never tighter than the stated sensor noise, and a
   stated noise of the wrong shape is not taken for outliers), the samples above
   ``outlier_gate`` dropped and the fit repeated until none more drops; R is rebuilt
   without them. From then on a sample is skipped and counted when its chi-square at the
   reference solution, divided by 1 + |W R^-1|_F^2 (a bound on the reference's own
   prediction error: its leverage), exceeds ``outlier_gate``. The reference (the solution
   of R, and R^-1) and the c_a (from the last ``block`` samples' e_a^2, leverage included)
   are renewed every ``block`` samples taken, so a lasting change of the residuals (larger
   motion, a changed load) widens the gate rather than rejecting every sample. The default
   50 is exceeded with probability 4.7e-9 by a Gaussian sample of the model (chi-square, 6
   degrees of freedom). Cost per sample: one product by [L; -1] (and the leverage's 6 x p
   product for the few samples above the gate). Samples that the ring no longer holds
   when the gate is set up (``min_samples`` > ``correlation_window``, or conditioning
   reached late) are not screened.
9. **Status**: collecting (too few samples), ill-conditioned (the condition number above
   ``max_condition``: the motion does not identify all 10 parameters; the message names
   the least excited ones), inconsistent (no rigid body has this L: pseudo-inertia not
   positive definite, and the nearest L that is lies more than ``consistency_gate``
   standard deviations away), converged (the mass's relative standard deviation below
   ``converged_mass_rel_std``), or frozen on request. An L that is not consistent but
   whose nearest consistent L (in the metric of its covariance,
   :func:`~dualarm_control.estimation.project_to_consistent`) lies within
   ``consistency_gate`` (a Mahalanobis distance) is reported as that L, the least squares
   one kept as ``raw_parameters``: a load whose true inertia lies on the boundary (a flat
   panel: Izz = Ixx + Iyy) is then not inconsistent half of the time. Each projection
   starts from the previous one (the optimality conditions solved by Newton's method,
   ~0.25 ms; the barrier method, ~2 ms, when that fails): 7x faster on a default run's
   projections, the same point to 3e-8 standard deviations. The covariance is
   the least-squares one (of ``raw_parameters``).

Samples must come at the period ``dt``; a gap or a stamp that does not advance restarts the
differentiation window (and is counted), without losing what was accumulated.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Generator
from dataclasses import dataclass, field

import numpy as np
import numpy.ma  # noqa: F401 - np.median imports it on its first call: 17 ms mid-run
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmModel
from dualarm_control.estimation import (
    combined_wrench,
    is_physically_consistent,
    projection_pieces,
    regressor,
    run_pieces,
    serial_correlation_factor,
    skew,
    split_parameter_vector,
    standard_deviations,
)

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

PARAMETER_NAMES = ('m', 'm cx', 'm cy', 'm cz', 'Ixx', 'Ixy', 'Ixz', 'Iyy', 'Iyz', 'Izz')
BIAS_NAMES = ('bias fx', 'bias fy', 'bias fz', 'bias tx', 'bias ty', 'bias tz')

COLLECTING, CONVERGED, ILL_CONDITIONED, FROZEN, INCONSISTENT = 0, 1, 2, 3, 4
CHI2_1_MEDIAN = 0.454936423119572      # the median of chi-square with 1 degree of freedom
DRIFT_SNAPSHOTS = 5                    # solutions kept per drift_window
STATUS_NAMES = {COLLECTING: 'collecting', CONVERGED: 'converged',
                ILL_CONDITIONED: 'ill_conditioned', FROZEN: 'frozen',
                INCONSISTENT: 'inconsistent'}


@dataclass(frozen=True)
class EstimatorSettings:
    """How the estimator turns samples into an estimate (units in each comment)."""

    dt: float = 1e-3                       # sample period [s]
    filter_half_window: int = 2            # h of the Savitzky-Golay window (2h+1 samples)
    wrench_delay: float = 0.0              # a reading stamped t is of the motion at t - this [s]
    estimate_bias: bool = True             # also estimate the combined sensor offset
    leader_noise_sigma: tuple[float, ...] = (1.0,) * 6    # [N, N m] per axis
    follower_noise_sigma: tuple[float, ...] = (1.0,) * 6  # [N, N m] per axis
    forgetting: float = 1.0                # lambda: old samples weigh lambda^age [1]
    min_samples: int = 200                 # before any status but collecting
    start_time: float = 0.0                # samples stamped before this are not used [s]
    max_condition: float = 1e4             # above: ill-conditioned [1]
    converged_mass_rel_std: float = 0.005  # std(m) / m below: converged [1]
    block: int = 256                       # samples per update of the residual sums and
                                           # of the outlier gate's reference
    consistency_gate: float = 3.0          # largest Mahalanobis distance of the move onto
                                           # the consistent set still reported [1]
    correlation_window: int = 2000         # samples whose residuals give the inflation
    correlation_batch: int = 0             # batch means' length; 0: sqrt(n); 1: white
    leader_sensor_range: tuple[float, ...] = (1e9,) * 6    # saturated at |w| >= [N, N m]
    follower_sensor_range: tuple[float, ...] = (1e9,) * 6  # saturated at |w| >= [N, N m]
    outlier_gate: float = 50.0             # chi-square (6 dof) above: an outlier [1]
    drift_window: float = 0.5              # the solution's moves over this back [s]; 0: off
    drift_sigmas: float = 2.0              # ... are at most this many std [1]

    def __post_init__(self) -> None:
        """Refuse settings the estimator cannot run with, naming the field."""
        checks = (
            ('dt', self.dt > 0 and np.isfinite(self.dt), '> 0 s'),
            ('filter_half_window', 1 <= self.filter_half_window <= 50, 'in [1, 50]'),
            ('wrench_delay', 0.0 <= self.wrench_delay <= 50 * self.dt, 'in [0, 50 dt] s'),
            ('forgetting', 0.0 < self.forgetting <= 1.0, 'in (0, 1]'),
            ('min_samples', self.min_samples >= 1, '>= 1'),
            ('max_condition', self.max_condition > 1.0, '> 1'),
            ('converged_mass_rel_std', self.converged_mass_rel_std > 0.0, '> 0'),
            ('block', 1 <= self.block <= 10000, 'in [1, 10000]'),
            ('consistency_gate', self.consistency_gate >= 0.0, '>= 0'),
            ('correlation_window', 1 <= self.correlation_window <= 10**5, 'in [1, 1e5]'),
            ('correlation_batch', 0 <= self.correlation_batch <= self.correlation_window,
             'in [0, correlation_window]'),
            ('outlier_gate', self.outlier_gate >= 10.0, '>= 10 (inf: off)'),
            ('drift_window', 0.0 <= self.drift_window <= 1e3, 'in [0, 1000] s'),
            ('drift_sigmas', self.drift_sigmas > 0.0, '> 0'),
        )
        for name, ok, accepted in checks:
            if not ok:
                raise ValueError(f'{name} must be {accepted}, got {getattr(self, name)!r}')
        for name in ('leader_noise_sigma', 'follower_noise_sigma'):
            sigma = np.asarray(getattr(self, name), dtype=float)
            if sigma.shape != (6,) or not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
                raise ValueError(f'{name} needs 6 values > 0 [N, N m], got '
                                 f'{getattr(self, name)!r}')
        for name in ('leader_sensor_range', 'follower_sensor_range'):
            limit = np.asarray(getattr(self, name), dtype=float)
            if limit.shape != (6,) or np.any(np.isnan(limit)) or np.any(limit <= 0):
                raise ValueError(f'{name} needs 6 values > 0 [N, N m] (inf: off), got '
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
    covariance: Matrix             # (10, 10) of the least-squares L, inflated
    bias: Vector                   # (6,) combined wrench offset [N, N m]; zeros if off
    condition_number: float        # of the column-scaled, whitened W [1]
    residual_rms: Vector           # (6,) unweighted [N, N m]
    samples: int
    consistent: bool
    mass: float = float('nan')     # [kg]
    com: Vector = field(default_factory=lambda: np.full(3, np.nan))       # [m]
    inertia: Matrix = field(default_factory=lambda: np.full((3, 3), np.nan))  # about CoM
    # the least-squares L (10,); ``parameters`` is it moved onto the consistent set when
    # ``projected``, by the Mahalanobis distance ``projection_distance`` [1] (nan: none found)
    raw_parameters: Vector = field(default_factory=lambda: np.full(10, np.nan))
    projected: bool = False
    projection_distance: float = 0.0
    covariance_inflation: float = 1.0  # for serial correlation, already in ``covariance`` [1]
    drift_inflation: float = 1.0   # the mass's for the drift check, already in it [1]
    rejected_outliers: int = 0     # samples skipped by the outlier gate
    rejected_saturated: int = 0    # samples skipped for a saturated reading

    @property
    def std(self) -> Vector:
        """Return the standard deviation of each of the 10 parameters."""
        return standard_deviations(self.covariance)


def savitzky_golay_coefficients(half_window: int, dt: float, at: float = 0.0) -> Matrix:
    """Return the (2, 2h+1) rows giving value and first derivative ``at`` [s] from the centre.

    Least-squares quadratic through samples at tau_i = i dt, i = -h..h: with V the
    Vandermonde matrix [1, tau, tau^2], the coefficients c are pinv(V) times the samples;
    the value at ``at`` is c0 + c1 at + c2 at^2, the slope c1 + 2 c2 at (at = 0: rows 0, 1).
    """
    tau = np.arange(-half_window, half_window + 1) * dt
    vandermonde = np.stack([np.ones_like(tau), tau, tau * tau], axis=1)
    rows = np.linalg.pinv(vandermonde)
    if at == 0.0:
        return rows[:2]
    return np.stack([rows[0] + at * rows[1] + at * at * rows[2], rows[1] + 2.0 * at * rows[2]])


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


def _column_scaled_svd(r_ww: Matrix) -> tuple[Matrix, Vector, Matrix, Vector, Vector, float]:
    """Return u, singular values, vt, the column scale, the kept values and the condition.

    Of R's W block with its columns scaled to unit norm, so that the condition number does
    not depend on the parameters' units; values below 1e-12 of the largest are not kept.
    """
    scale = np.linalg.norm(r_ww, axis=0)
    scale[scale == 0.0] = 1.0
    u, singular, vt = np.linalg.svd(r_ww / scale)
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else float('inf')
    return u, singular, vt, scale, singular > singular[0] * 1e-12, condition


def _solve(r: Matrix, unknowns: int) -> Vector | None:
    """Return the least-squares solution of a factor R of [W y] (None: too few rows)."""
    if r.shape[0] < unknowns:
        return None
    r_ww, r_wy = r[:unknowns, :unknowns], r[:unknowns, unknowns]
    u, singular, vt, scale, keep, _ = _column_scaled_svd(r_ww)
    return (vt[keep].T @ ((u[:, keep].T @ r_wy) / singular[keep])) / scale


def _robust_weights(squares: Matrix) -> Vector:
    """Return 1 / c_a, c_a = max(1, median_k e_ka^2 / 0.455): each whitened axis's scale.

    0.455 is the median of chi-square with one degree of freedom, so c_a estimates the
    variance of a Gaussian axis a robustly (half the samples may be outliers); never below
    the stated noise.
    """
    return 1.0 / np.maximum(1.0, np.median(squares, axis=0) / CHI2_1_MEDIAN)


def _solution(r_ww: Matrix, r_wy: Vector) -> tuple[Vector, float]:
    """Return the (minimum-norm) least-squares solution of R and the condition number."""
    u, singular, vt, scale, keep, condition = _column_scaled_svd(r_ww)
    return (vt[keep].T @ ((u[:, keep].T @ r_wy) / singular[keep])) / scale, condition


def _gram(rows: Matrix) -> Matrix:
    """Return sum_n rows[n, a]^T rows[n, a] for each axis a: (n, 6, k) -> (6, k, k).

    As batched matrix products (an einsum over n was 11x slower: 250 us for 100 samples).
    """
    by_axis = rows.transpose(1, 2, 0)                                  # (6, k, n)
    return by_axis @ by_axis.transpose(0, 2, 1)


QR_BATCH = 8    # samples folded into R by one QR
_EYE6 = np.eye(6)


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
        # the reading m samples after the centre goes with the motion tau after it
        self._delay_samples = int(np.ceil(settings.wrench_delay / settings.dt - 1e-9))
        self._tau = self._delay_samples * settings.dt - settings.wrench_delay
        if self._tau > 1e-12:
            self._coefficients_at_tau = savitzky_golay_coefficients(
                settings.filter_half_window, settings.dt, self._tau)
        self._gravity = follower.gravity
        self._leader_sigma = np.asarray(settings.leader_noise_sigma, dtype=float)
        self._follower_sigma = np.asarray(settings.follower_noise_sigma, dtype=float)
        self._ranges = tuple(float(v) for v in settings.leader_sensor_range
                             + settings.follower_sensor_range)
        self._gating = bool(np.isfinite(settings.outlier_gate))
        self._dt_ns = int(round(settings.dt * 1e9))
        self._snapshot_every = (max(1, int(round(settings.drift_window / DRIFT_SNAPSHOTS
                                                 / settings.dt)))
                                if settings.drift_window > 0 else 0)
        self.reset()

    # --- state ------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget every sample and unfreeze."""
        p = self.unknowns
        settings = self.settings
        self._window: deque[Sample] = deque(
            maxlen=2 * settings.filter_half_window + 1 + self._delay_samples)
        self._factor = np.zeros((0, p + 1))            # R of the samples folded in
        self._unfolded = np.zeros((QR_BATCH, 6, p + 1))  # whitened rows not folded in yet
        self._unfolded_count = 0
        self._current: Matrix | None = None            # R of every sample, when read
        self._pending = np.zeros((settings.block, 6, p + 1))   # unweighted [W y], unfolded
        self._pending_count = 0
        self._gram = np.zeros((6, p + 1, p + 1))      # unweighted, per axis: residual RMS
        self._whitening_key: Vector | None = None
        self._unwhitening = np.eye(6)
        # the last correlation_window samples taken: whitened and unweighted [W y]
        self._ring = np.zeros((settings.correlation_window, 6, p + 1))
        self._ring_raw = np.zeros_like(self._ring)
        self._ring_count = 0                           # written since the reset
        self._gate_solution: Vector | None = None      # the outlier gate's reference: [L; -1]
        self._gate_inverse = np.zeros((p, p))          # R^-1 then: for the leverage
        self._gate_weights = np.ones(6)                # 1 / c_a, the axes' scales
        self._gate_squares = np.zeros((settings.block, 6))   # e_a^2 since the reference
        self._gate_seen = 0
        self._next_refresh = settings.min_samples
        self._weight = 0.0                             # sum of lambda^age over samples
        self.samples = 0
        self.gaps = 0
        self.rejected_outliers = 0
        self.rejected_saturated = 0
        self.frozen = False
        self._last_stamp: int | None = None
        self._newest_used: int | None = None
        self._cached: Estimate | None = None
        # the last projection onto the consistent set: the next one starts from it
        self._projection_guess: Vector | None = None
        # (stamp, least-squares solution) every drift_window / DRIFT_SNAPSHOTS of data
        self._snapshots: deque[tuple[int, Vector]] = deque()

    def freeze(self, frozen: bool = True) -> None:
        """Stop (or resume) taking samples; the estimate is held."""
        self.frozen = frozen
        self._cached = None

    # --- samples ----------------------------------------------------------------------
    def add(self, sample: Sample) -> bool:
        """Take one sample; return whether it added a regression row.

        No row while the differentiation window fills (after a reset or a gap), when
        frozen, before ``start_time`` (e.g. while a fixture still carries the load), or for a
        row whose reading is saturated or an outlier (both counted).
        """
        if self.frozen or sample.stamp_ns < self.settings.start_time * 1e9:
            return False
        if self._last_stamp is not None and sample.stamp_ns - self._last_stamp != self._dt_ns:
            self.gaps += 1
            self._window.clear()
        self._last_stamp = sample.stamp_ns
        self._window.append(sample)
        if len(self._window) < self._window.maxlen:
            return False
        measured = self._window[self.settings.filter_half_window + self._delay_samples]
        readings = measured.leader_wrench.tolist() + measured.follower_wrench.tolist()
        if not all(abs(value) < limit
                   for value, limit in zip(readings, self._ranges, strict=True)):
            self.rejected_saturated += 1               # NaN is not < the range either
            self._cached = None
            return False
        augmented, followerMleader = self._row()
        whitened = self._unwhitening_factor(followerMleader) @ augmented
        if self._gate_solution is not None and self._outlier(whitened):
            self.rejected_outliers += 1
            self._cached = None
            return False
        self._accumulate(augmented, whitened)
        self._newest_used = self._window[self.settings.filter_half_window].stamp_ns
        if self._gating and self.samples >= self._next_refresh:
            self._refresh_gate()
        if (self._snapshot_every and self.samples >= self.settings.min_samples
                and self.samples % self._snapshot_every == 0):
            self._snapshot()
        return True

    # --- the drift check --------------------------------------------------------------
    def _snapshot(self) -> None:
        """Keep the least-squares solution now, and those of the last ``drift_window``."""
        solution = _solve(self._r, self.unknowns)
        if solution is None:
            return
        newest = self._newest_used
        self._snapshots.append((newest, solution))
        oldest = newest - self.settings.drift_window * 1e9
        while self._snapshots and self._snapshots[0][0] < oldest:
            self._snapshots.popleft()

    def _drift_factors(self, stamp: int, solution: Vector, covariance: Matrix) -> Vector:
        """Return per unknown max(1, max_s (x_j - x_sj)^2 / (k^2 C_jj)) over the snapshots.

        x the solution, x_s those of the last ``drift_window`` before ``stamp``, C the
        covariance, k ``drift_sigmas``: the factor by which C_jj is to grow so that the
        solution moved by at most k of its standard deviations.
        """
        factors = np.ones(solution.shape[0])
        variance = np.diag(covariance)
        seen = variance > 0
        oldest = stamp - self.settings.drift_window * 1e9
        limit = self.settings.drift_sigmas ** 2 * variance[seen]
        for snapped, earlier in self._snapshots:
            if oldest <= snapped < stamp:
                move = (solution - earlier)[seen]
                factors[seen] = np.maximum(factors[seen], move * move / limit)
        return factors

    def _row(self):
        """Return [W_i (E) y_i] (6, p + 1, unweighted) and X for the window's centre sample."""
        h = self.settings.filter_half_window
        window = list(self._window)
        centre = window[h]
        kinematic = window[:2 * h + 1]
        measured = window[h + self._delay_samples]
        value, slope = self._coefficients
        fqd_window = np.array([s.follower_qd for s in kinematic])
        fqd, fqdd = value @ fqd_window, slope @ fqd_window
        fq, lq = centre.follower_q, centre.leader_q
        if self._tau > 1e-12:                   # the motion tau after the centre
            tau, (value_tau, _) = self._tau, self._coefficients_at_tau
            lqd_window = np.array([s.leader_qd for s in kinematic])
            lq = lq + 0.5 * tau * (value @ lqd_window + value_tau @ lqd_window)
            value, slope = self._coefficients_at_tau
            centre_fqd, fqd, fqdd = fqd, value @ fqd_window, slope @ fqd_window
            fq = fq + 0.5 * tau * (centre_fqd + fqd)
        placement, twist, acceleration = self.follower.frame_motion(
            fq, fqd, fqdd, self.follower.sensor_frame)
        leader_placement = self.leader.placement(lq, self.leader.sensor_frame)
        followerMleader = placement.actInv(leader_placement)
        gravity = placement.rotation.T @ self._gravity
        augmented = np.empty((6, self.unknowns + 1))
        augmented[:, :10] = regressor(acceleration[:3], twist[3:], acceleration[3:], gravity)
        if self.settings.estimate_bias:
            augmented[:, 10:16] = _EYE6
        augmented[:, -1] = combined_wrench(measured.leader_wrench, measured.follower_wrench,
                                           followerMleader.translation,
                                           followerMleader.rotation)
        return augmented, followerMleader

    @property
    def _r(self) -> Matrix:
        """R of every sample taken (the unfolded ones folded into a copy, kept until the next)."""
        if not self._unfolded_count:
            return self._factor
        if self._current is None:
            self._current = self._folded()
        return self._current

    def _folded(self) -> Matrix:
        """Return the factor with the unfolded samples folded in (one QR)."""
        count, lam = self._unfolded_count, self.settings.forgetting
        rows = self._unfolded[:count].reshape(count * 6, -1)
        weights = np.repeat(lam ** (0.5 * np.arange(count - 1, -1, -1.0)), 6)
        return np.linalg.qr(np.concatenate([lam ** (0.5 * count) * self._factor,
                                            rows * weights[:, None]]), mode='r')

    def _accumulate(self, augmented: Matrix, whitened: Matrix) -> None:
        """Take one whitened sample into R (folded in with the next QR_BATCH - 1)."""
        lam = self.settings.forgetting
        self._unfolded[self._unfolded_count] = whitened
        self._unfolded_count += 1
        self._current = None
        if self._unfolded_count == QR_BATCH:
            self._factor = self._folded()
            self._unfolded_count = 0
        slot = self._ring_count % self._ring.shape[0]
        self._ring[slot] = whitened
        self._ring_raw[slot] = augmented
        self._ring_count += 1
        self._pending[self._pending_count] = augmented
        self._pending_count += 1
        self.samples += 1
        self._weight = lam * self._weight + 1.0
        self._cached = None
        if self._pending_count >= self.settings.block:
            self._fold()

    def _unwhitening_factor(self, xform) -> Matrix:
        """Return the inverse Cholesky factor of the combined wrench's noise, kept while X is.

        Rows multiplied by it have white noise of unit variance.
        """
        key = np.concatenate([xform.translation, xform.rotation.ravel()])
        if self._whitening_key is None or np.max(np.abs(key - self._whitening_key)) > 1e-6:
            self._whitening_key = key
            self._unwhitening = np.linalg.inv(np.linalg.cholesky(wrench_noise_covariance(
                self._leader_sigma, self._follower_sigma, xform.translation, xform.rotation)))
        return self._unwhitening

    def _fold(self) -> None:
        """Add the pending samples to the per-axis Gram matrices (for the residual RMS)."""
        if self._pending_count:
            self._gram += _gram(self._pending[:self._pending_count])
            self._pending_count = 0

    def _ring_residuals(self, solution: Vector) -> Matrix:
        """Return the ring's whitened residuals (n, 6) at ``solution``, oldest first."""
        p, size = self.unknowns, self._ring.shape[0]
        count = min(self._ring_count, size)
        # one product of the contiguous rows by [L; -1] (the sliced W and y: 4x slower)
        residuals = (self._ring[:count].reshape(count * 6, p + 1)
                     @ np.append(solution, -1.0)).reshape(count, 6)
        if self._ring_count > size:
            residuals = np.roll(residuals, -(self._ring_count % size), axis=0)
        return residuals

    # --- the outlier gate -------------------------------------------------------------
    def _outlier(self, whitened: Matrix) -> bool:
        """Return whether a whitened sample's chi-square at the reference exceeds the gate.

        The leverage (a 6 x p product) is only needed, and computed, above the gate.
        """
        error = whitened.dot(self._gate_solution)
        squares = error * error
        if self._gate_seen < self._gate_squares.shape[0]:
            self._gate_squares[self._gate_seen] = squares
            self._gate_seen += 1
        chi2 = float(squares.dot(self._gate_weights))
        if chi2 <= self.settings.outlier_gate:
            return False
        leverage = whitened[:, :-1] @ self._gate_inverse
        return chi2 > self.settings.outlier_gate * (1.0 + float(np.vdot(leverage, leverage)))

    def _refresh_gate(self) -> None:
        """Renew the gate's reference solution and scale; set it up the first time."""
        p = self.unknowns
        self._next_refresh = self.samples + self.settings.block
        solution, condition = _solution(self._r[:p, :p], self._r[:p, p])
        if not condition < self.settings.max_condition:
            return                                   # not yet: keep what there is
        if self._gate_solution is None:
            self._set_up_gate(solution)
        else:
            self._gate_solution = np.append(solution, -1.0)
            self._gate_inverse = np.linalg.inv(self._r[:p, :p])
            if self._gate_seen:
                self._gate_weights = _robust_weights(self._gate_squares[:self._gate_seen])
        self._gate_seen = 0

    def _set_up_gate(self, solution: Vector) -> None:
        """Screen the samples so far for outliers, rebuild R without them, start the gate."""
        p, gate = self.unknowns, self.settings.outlier_gate
        count = min(self._ring_count, self._ring.shape[0])
        rows, raw = self._ring[:count], self._ring_raw[:count]     # any order: the median
        squares = (rows[:, :, :p] @ solution - rows[:, :, p]) ** 2
        accepted = np.ones(count, dtype=bool)
        weights = np.ones(6)
        for _ in range(20):
            weights = _robust_weights(squares[accepted])
            keep = squares @ weights <= gate
            if np.array_equal(keep, accepted) or not np.any(keep):
                break
            accepted = keep
            factor = np.linalg.qr(rows[accepted].reshape(-1, p + 1), mode='r')
            solution = _solution(factor[:p, :p], factor[:p, p])[0]
            squares = (rows[:, :, :p] @ solution - rows[:, :, p]) ** 2
        dropped = int(np.count_nonzero(~accepted))
        if dropped and self._ring_count <= self._ring.shape[0]:    # all samples are there
            self._rebuild(rows[accepted], raw[accepted])
            self.rejected_outliers += dropped
            solution = _solution(self._r[:p, :p], self._r[:p, p])[0]
        self._gate_solution, self._gate_weights = np.append(solution, -1.0), weights
        self._gate_inverse = np.linalg.inv(self._r[:p, :p])

    def _rebuild(self, rows: Matrix, raw: Matrix) -> None:
        """Make R, the residual sums and the ring from these samples only (oldest first)."""
        count = rows.shape[0]
        weights = self.settings.forgetting ** (0.5 * np.arange(count - 1, -1, -1.0))
        self._factor = np.linalg.qr((rows * weights[:, None, None]).reshape(-1, rows.shape[2]),
                                    mode='r')
        self._unfolded_count, self._current = 0, None
        self._gram = _gram(raw)
        self._pending_count = 0
        self._ring[:count], self._ring_raw[:count] = rows, raw
        self._ring_count = self.samples = count
        self._weight = float(np.sum(weights ** 2))
        self._cached = None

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
        return self._store(run_pieces(self.estimate_pieces()))

    def estimate_pieces(self) -> Generator[None, None, Estimate]:
        """Make :meth:`estimate` piece by piece: a generator that yields between the pieces.

        Its first piece (up to the first yield) reads every sample taken so far; what is
        taken after it changes nothing. The pieces: least squares (the solution, its
        covariance, the ring's residuals), their serial correlation, each Newton step of
        the projection onto consistent parameters (only when the solution is not
        consistent), the status and message; it returns the estimate (StopIteration.value,
        :func:`~dualarm_control.estimation.run_pieces`). EstimationStream(spread=True) runs
        the pieces across the samples of a 1 kHz loop.
        """
        self._fold()
        p = self.unknowns
        stamp = self._newest_used if self._newest_used is not None else -1
        counts = {'rejected_outliers': self.rejected_outliers,
                  'rejected_saturated': self.rejected_saturated}
        samples, frozen, rejections = self.samples, self.frozen, self._rejections()
        if samples * 6 < p + 1 or self._r.shape[0] < p:
            return Estimate(stamp, COLLECTING, f'{samples} samples' + rejections,
                            np.zeros(10), np.zeros((10, 10)), np.zeros(6), float('inf'),
                            np.zeros(6), samples, False, raw_parameters=np.zeros(10),
                            **counts)
        r_ww, r_wy = self._r[:p, :p], self._r[:p, p]
        rss = float(np.sum(self._r[p:, p] ** 2))
        u, singular, vt, scale, keep, condition = _column_scaled_svd(r_ww)
        solution = (vt[keep].T @ ((u[:, keep].T @ r_wy) / singular[keep])) / scale
        dof = max(6.0 * self._weight - p, 1.0)
        variance = (rss + float(np.sum((r_wy - r_ww @ solution) ** 2))) / dof
        inverse = (vt[keep].T / singular[keep] ** 2) @ vt[keep] / np.outer(scale, scale)
        residuals = self._ring_residuals(solution)
        augmented = np.append(solution, -1.0)
        residual_rms = np.sqrt(np.maximum(
            np.einsum('i,aij,j->a', augmented, self._gram, augmented), 0.0) / samples)
        yield
        inflation = serial_correlation_factor(residuals, self.settings.correlation_batch)
        covariance = inflation * variance * inverse
        drift = self._drift_factors(stamp, solution, covariance)
        if drift.max() > 1.0:
            scale = np.sqrt(drift)
            covariance = covariance * np.outer(scale, scale)
        raw = solution[:10]
        bias = solution[10:] if self.settings.estimate_bias else np.zeros(6)
        if is_physically_consistent(raw):
            parameters, distance, failure = raw, 0.0, ''
        else:
            yield
            parameters, distance, failure = yield from self._projection_pieces(
                raw, covariance[:10, :10], condition)
        yield
        consistent = parameters is not None
        projected = consistent and distance > 0.0
        parameters = raw if parameters is None else parameters
        status, message = self._status(samples, frozen, covariance, condition, inflation, vt,
                                       parameters, raw, consistent, distance, failure)
        mass, com, inertia = float('nan'), np.full(3, np.nan), np.full((3, 3), np.nan)
        if parameters[0] > 0:
            mass, com, inertia = split_parameter_vector(parameters)
        return Estimate(stamp, status, message + rejections, parameters, covariance[:10, :10],
                        bias, condition, residual_rms, samples, consistent, mass, com,
                        inertia, raw, projected, distance, inflation, float(drift[0]),
                        **counts)

    def _projection_pieces(self, raw: Vector, covariance: Matrix, condition: float
                           ) -> Generator[None, None, tuple[Vector | None, float, str]]:
        """Make the consistent L to report (None: none), the move's distance, and why not.

        For an inconsistent ``raw``: its projection (from the previous one, piece by piece:
        :func:`~dualarm_control.estimation.projection_pieces`) when that moves it by at most
        ``consistency_gate`` (a Mahalanobis distance); else None with the distance (nan
        when no projection was found: the reason is given).
        """
        if not condition < self.settings.max_condition:
            return None, float('nan'), 'not identified'
        try:
            nearest, distance = yield from projection_pieces(
                raw, covariance, guess=self._projection_guess)
        except ValueError as error:
            return None, float('nan'), str(error)
        self._projection_guess = nearest
        if distance <= self.settings.consistency_gate:
            return nearest, distance, ''
        return None, distance, ''

    def _store(self, estimate: Estimate) -> Estimate:
        self._cached = estimate
        return estimate

    def _rejections(self) -> str:
        """Return the message's note of the samples skipped, if any."""
        notes = []
        if self.rejected_outliers:
            notes.append(f'{self.rejected_outliers} outliers (chi-square > '
                         f'{self.settings.outlier_gate:g})')
        if self.rejected_saturated:
            notes.append(f'{self.rejected_saturated} saturated readings')
        return f'; skipped {" and ".join(notes)}' if notes else ''

    def _status(self, samples: int, frozen: bool, covariance: Matrix, condition: float,
                inflation: float, vt: Matrix, parameters: Vector, raw: Vector,
                consistent: bool, distance: float, failure: str) -> tuple[int, str]:
        """Return the status and message; ``vt``: the column-scaled W's right singular vectors."""
        settings = self.settings
        names = PARAMETER_NAMES + (BIAS_NAMES if settings.estimate_bias else ())
        if frozen:
            return FROZEN, f'frozen at {samples} samples'
        if samples < settings.min_samples:
            return COLLECTING, f'{samples} of {settings.min_samples} samples'
        if not condition < settings.max_condition:
            weakest = np.argsort(-np.abs(vt[-1]))[:3]
            return ILL_CONDITIONED, (
                f'condition number {condition:.3g} > {settings.max_condition:g}: the motion '
                f'does not identify {", ".join(names[i] for i in weakest)} (least excited '
                'direction); rotate the load about more axes')
        if not consistent:
            nearest = (f'none near ({failure})' if np.isnan(distance) else
                       f'the nearest that is lies {distance:.3g} standard deviations away '
                       f'(Mahalanobis) > consistency_gate {settings.consistency_gate:g}')
            return INCONSISTENT, ('no rigid body has these parameters (pseudo-inertia not '
                                  f'positive definite): {nearest}')
        std = standard_deviations(covariance[:10, :10])
        mass_std = float(std[0])
        relative = mass_std / parameters[0]
        notes = f', covariance inflation {inflation:.3g}'
        if distance > 0.0:                             # consistent here: projected
            moves = np.abs(parameters - raw) / np.where(std > 0, std, np.inf)
            worst = int(np.argmax(moves))
            notes += (f'; projected onto the physically consistent set: Mahalanobis distance '
                      f'{distance:.3g} <= {settings.consistency_gate:g}, largest move '
                      f'{moves[worst]:.2g} std ({PARAMETER_NAMES[worst]})')
        if relative > settings.converged_mass_rel_std:
            return COLLECTING, (f'std(m)/m = {relative:.3g} > '
                                f'{settings.converged_mass_rel_std:g}{notes}')
        return CONVERGED, (f'{samples} samples, condition {condition:.3g}, std(m)/m '
                           f'{relative:.2g}{notes}')


class EstimationStream:
    """Samples from four streams of inputs, and when to publish: the same live and offline.

    Inputs come one at a time as (stamp, name, value) with the names of :attr:`INPUTS`; once
    the four of a stamp are in they make one :class:`Sample`. A stamp not newer than the
    last sample taken is a duplicate (an unstarted plant resends state 0) and is skipped.
    An estimate is due at the first sample and at every multiple of ``period_ns`` of data
    time after it. The node and scripts/estimate_from_bag.py both run this, so a bag
    replayed offline gives the live node's estimates.

    With ``spread``, an estimate's work is spread over the sample it is due at and the ones
    after it, a piece a sample (:meth:`LoadEstimator.estimate_pieces`: least squares, their
    serial correlation, each Newton step of the projection if one is needed, the status),
    so that no one sample of a 1 kHz loop carries all of it, and it is returned at the
    sample after its last piece (the node's message and publication): three samples late
    without a projection, 7-9 with one from the previous projection, about 70
    with the first (the barrier method). Its first piece runs at the sample it is due at
    (it reads the samples); then each sample runs as many pieces as estimates are in
    flight, the oldest's first. It is the estimate of the samples up to the one it was due
    at, whatever came after, the same to the bit; one that needs no more work (too few
    samples) is returned at once; estimates come out in the order they fell due;
    :meth:`flush` finishes those in flight (the inputs stopped). Measured in a composed
    --realtime run: the due sample's callback took 1.0-1.3 ms with everything at once, and
    that step's period about 2 ms (1 % of the periods: the p99 of their deviation); in two
    halves (least squares; projection and status) 0.24-0.42 and 0.28-0.53 ms a piece
    offline, 0.65-1.2 ms in the loop; a piece a sample, the estimator's longest callback
    there is the due sample's (least squares and the ring's residuals: 0.6-1.2 ms in a slow
    hour), where the projection's 3-6 Newton steps had taken 0.4-0.5 ms in one sample and
    the first one's barrier 2.5-4.8 ms.
    """

    INPUTS = ('leader_state', 'follower_state', 'leader_wrench', 'follower_wrench')

    def __init__(self, estimator: LoadEstimator, period_ns: int, spread: bool = False) -> None:
        """Wrap ``estimator``; publish every ``period_ns`` of data time [ns]."""
        if period_ns <= 0:
            raise ValueError(f'the publish period must be > 0 ns, got {period_ns}')
        self.estimator = estimator
        self.period_ns = int(period_ns)
        self.spread = bool(spread)
        self.duplicates = 0
        self.reset()

    def reset(self) -> None:
        """Forget the inputs, the samples and the publish schedule."""
        self.estimator.reset()
        self._inputs: dict[int, dict[str, object]] = {}
        self._taken: int | None = None
        self._next: int | None = None
        # due, not finished: [its pieces, its estimate once they ran], oldest first
        self._pieces: deque[list] = deque()
        self._finished: deque[Estimate] = deque()      # finished, not returned yet
        self._returned: int | None = None               # samples of the last one returned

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
        due = self._next is None or stamp_ns >= self._next
        if due:
            self._next = (stamp_ns // self.period_ns + 1) * self.period_ns
        if not self.spread:
            if not due:
                return None
            ready = self.estimator.estimate()
            self._returned = ready.samples
            return ready
        ready = self._finished.popleft() if self._finished else None
        # as many pieces as estimates in flight, the oldest first: projections run in the
        # order the estimates fell due (each starts from the one before), and estimates
        # due every sample cannot pile up
        budget = len(self._pieces)
        for entry in self._pieces:
            while budget and entry[1] is None:
                self._advance(entry)
                budget -= 1
        if due:
            entry = [self.estimator.estimate_pieces(), None]
            self._pieces.append(entry)
            self._advance(entry)                     # its first piece: the samples so far
        self._retire()
        if ready is None and self._finished and not self._pieces and due:
            ready = self._finished.popleft()         # nothing more to it (too few samples)
        if ready is not None:
            self._returned = ready.samples
        return ready

    @staticmethod
    def _advance(entry: list) -> None:
        """Run the next piece of an estimate in flight; keep its estimate when done."""
        if entry[1] is None:
            try:
                next(entry[0])
            except StopIteration as done:
                entry[1] = done.value

    def _retire(self) -> None:
        """Move the finished estimates at the head of the ones in flight to the finished."""
        while self._pieces and self._pieces[0][1] is not None:
            self._finished.append(self._pieces.popleft()[1])

    @property
    def in_flight(self) -> bool:
        """Whether an estimate is due but not returned yet (``spread``)."""
        return bool(self._pieces) or bool(self._finished)

    def flush(self) -> list[Estimate]:
        """Return the estimates in flight, finished, oldest first (none in flight after)."""
        for entry in self._pieces:
            if entry[1] is None:
                entry[1] = run_pieces(entry[0])
        self._retire()
        ready = list(self._finished)
        self._finished.clear()
        if ready:
            self._returned = ready[-1].samples
        return ready

    def close(self) -> list[Estimate]:
        """Return :meth:`flush`, then the estimate of every sample if new: the inputs ended.

        New: samples came after the last estimate returned (or none was), else that one
        stands; estimating again would project again from a different guess, the same
        point but not the same bits. The node publishes these at its shutdown and
        scripts/estimate_from_bag.py appends them at the bag's end.
        """
        ready = self.flush()
        if self._returned != self.estimator.samples:
            ready.append(self.estimator.estimate())
            self._returned = ready[-1].samples
        return ready


def estimator_parameters():
    """Return the load_estimator node's parameter specs (units in the descriptions)."""
    from dualarm_control.config import ParameterSpec, role_arm_parameters
    from dualarm_control.exchange import control_period_parameter

    default = EstimatorSettings()
    return (role_arm_parameters('leader', exclude=('gravity', 'torque_limits'))
            + role_arm_parameters('follower', (0.8, 0.0, 0.3),
                                  exclude=('gravity', 'torque_limits')) + (
        ParameterSpec('gravity', [0.0, 0.0, -9.81], 'gravity in world [m/s^2]; zeros: off',
                      lengths=(3,)),
        control_period_parameter(),
        ParameterSpec('filter_half_window', default.filter_half_window,
                      'Savitzky-Golay half window h (2h+1 samples, h samples late) [1]', 1, 50),
        ParameterSpec('wrench_delay', default.wrench_delay,
                      'a reading stamped t is of the motion at t - this - wrench_delay_periods '
                      "control periods (a sensor chain's latency) [s]", 0.0, 1.0),
        ParameterSpec('wrench_delay_periods', 0.0,
                      'more delay, in control periods: 0.5 pairs a reading with the middle of '
                      'the period over which a held command kept the acceleration about '
                      "constant (the simulator's) [1]", 0.0, 50.0),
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
        ParameterSpec('start_time', default.start_time,
                      'samples stamped before this are not used (the load still on its '
                      'fixture) [s]', 0.0, 1e6),
        ParameterSpec('max_condition', default.max_condition,
                      'above this condition number the data are ill-conditioned [1]',
                      1.0 + 1e-9, 1e12),
        ParameterSpec('converged_mass_rel_std', default.converged_mass_rel_std,
                      'converged once std(m) / m is below this [1]', 1e-9, 1.0),
        ParameterSpec('consistency_gate', default.consistency_gate,
                      'an estimate no rigid body has is moved onto the nearest one that is if '
                      'the move is at most this Mahalanobis distance, else inconsistent; '
                      '0: never moved [1]', 0.0, 1e6),
        ParameterSpec('correlation_window', default.correlation_window,
                      'samples whose residuals estimate the serial correlation that inflates '
                      'the covariance (1.6 kB each) [1]', 1, 10**5),
        ParameterSpec('correlation_batch', default.correlation_batch,
                      'batch length of those batch means; 0: sqrt of the samples in the window, '
                      '1: residuals taken as white (no inflation) [1]', 0, 10**5),
        ParameterSpec('leader_sensor_range', list(default.leader_sensor_range),
                      'a leader reading at or beyond this on any axis is saturated, its '
                      'sample skipped [N, N m]', 1e-9, 1e12, lengths=(6,)),
        ParameterSpec('follower_sensor_range', list(default.follower_sensor_range),
                      'a follower reading at or beyond this on any axis is saturated, its '
                      'sample skipped [N, N m]', 1e-9, 1e12, lengths=(6,)),
        ParameterSpec('outlier_gate', default.outlier_gate,
                      'a sample whose whitened residual has a chi-square (6 dof) above this '
                      'is an outlier and skipped (50: p = 4.7e-9 for a good one) [1]',
                      10.0, 1e12),
        ParameterSpec('drift_window', default.drift_window,
                      'the covariance grows until the least-squares solution moved by at most '
                      'drift_sigmas of its standard deviations over this much data time back '
                      '(a transient the residuals do not show as correlated); 0: off [s]',
                      0.0, 1e3),
        ParameterSpec('drift_sigmas', default.drift_sigmas,
                      'the largest move over drift_window, in standard deviations [1]',
                      1e-6, 1e6),
        ParameterSpec('publish_period', 0.1,
                      'publish /load_estimate every this much data time [s]', 1e-3, 1e3),
        ParameterSpec('spread_estimate', False,
                      "spread each estimate's work over the sample it is due at and the "
                      'next ones, a piece a sample, published 3 (no projection) to about '
                      '70 (the first projection) samples late (for a 1 kHz loop in the same '
                      'process: run_cell.py --realtime sets it) [bool]'),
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
        dt=float(values['control_period']), filter_half_window=int(values['filter_half_window']),
        wrench_delay=(float(values['wrench_delay'])
                      + float(values['wrench_delay_periods']) * float(values['control_period'])),
        estimate_bias=bool(values['estimate_bias']),
        leader_noise_sigma=tuple(float(v) for v in values['leader_noise_sigma']),
        follower_noise_sigma=tuple(float(v) for v in values['follower_noise_sigma']),
        forgetting=float(values['forgetting']), min_samples=int(values['min_samples']),
        start_time=float(values['start_time']),
        max_condition=float(values['max_condition']),
        converged_mass_rel_std=float(values['converged_mass_rel_std']),
        consistency_gate=float(values['consistency_gate']),
        correlation_window=int(values['correlation_window']),
        correlation_batch=int(values['correlation_batch']),
        leader_sensor_range=tuple(float(v) for v in values['leader_sensor_range']),
        follower_sensor_range=tuple(float(v) for v in values['follower_sensor_range']),
        outlier_gate=float(values['outlier_gate']),
        drift_window=float(values['drift_window']), drift_sigmas=float(values['drift_sigmas']))


def estimator_from_parameters(values) -> LoadEstimator:
    """Build the estimator (both arm models and its settings) from parameter values."""
    from dualarm_control.config import arm_from_parameters, role_arm_values

    defaults = {'gravity': values['gravity'], 'torque_limits': []}
    return LoadEstimator(
        arm_from_parameters(role_arm_values(values, 'leader', defaults), 'leader_'),
        arm_from_parameters(role_arm_values(values, 'follower', defaults), 'follower_'),
        settings_from_parameters(values))
