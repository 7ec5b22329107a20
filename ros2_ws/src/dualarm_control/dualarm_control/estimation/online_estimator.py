"""The load estimator of Strategy 1: both arms' joint states and wrenches in, L out.

What the paper assumes known (the follower's accelerations, the relative pose X) is made
from what a cell measures (:mod:`~dualarm_control.estimation.regression_rows`), then fed to
Section 2's least squares, recursive in square-root form
(:mod:`~dualarm_control.estimation.square_root_information`). Each sample's rows are
whitened by the combined wrench's noise covariance, so that least squares is the
maximum-likelihood estimate. Samples must come at the period ``dt``; a gap or a stamp that
does not advance restarts the differentiation window (and is counted), without losing what
was accumulated.
"""

from __future__ import annotations

from collections import deque
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmModel
from dualarm_control.estimation.consistency import (
    is_physically_consistent,
    project_to_consistent,
)
from dualarm_control.estimation.estimate import Estimate, Sample
from dualarm_control.estimation.estimate_status import (
    COLLECTING,
    rejections_note,
    status_and_message,
)
from dualarm_control.estimation.estimator_settings import (
    EstimatorSettings,
    settings_from_parameters,
)
from dualarm_control.estimation.model_sensitivity import ModelSensitivity
from dualarm_control.estimation.outlier_gate import OutlierGate, screen
from dualarm_control.estimation.regression_rows import RegressionRows
from dualarm_control.estimation.regressor import split_parameter_vector, wrench_noise_covariance
from dualarm_control.estimation.square_root_information import (
    SquareRootInformation,
    column_scaled_svd,
    factor_solution,
    solution_and_condition,
)
from dualarm_control.estimation.uncertainty import (
    DRIFT_SNAPSHOTS,
    DriftCheck,
    serial_correlation_factor,
)
from dualarm_control.exchange import to_nanoseconds
from dualarm_control.lean_linalg import cholesky, inv, solve

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def _gram(rows: Matrix) -> Matrix:
    """Return sum_n rows[n, a]^T rows[n, a] for each axis a: (n, 6, k) -> (6, k, k).

    As batched matrix products (an einsum over n is an order of magnitude slower).
    """
    by_axis = rows.transpose(1, 2, 0)                                  # (6, k, n)
    return by_axis @ by_axis.transpose(0, 2, 1)


class LoadEstimator:
    """Streaming estimator: :meth:`add` samples in stamp order, :meth:`estimate` any time.

    An estimate (:meth:`estimate`) is the least squares of every sample taken: L, its
    covariance s^2 (R^T R)^-1 (s^2 the whitened residual's variance, over the weighted
    number of rows less the unknowns) and the condition number of the column-scaled W, from
    R; the residual RMS per axis (unweighted) over every sample since the reset. The
    covariance is inflated for the serial correlation of the last ``correlation_window``
    samples' whitened residuals (kept in a ring) and for the solution's drift over the last
    ``drift_window`` (:mod:`~dualarm_control.estimation.uncertainty`). A sample whose
    reading reaches its sensor's range on any axis (or is not finite) is skipped as
    saturated; once ``min_samples`` well-conditioned rows are in, the outlier gate
    (:mod:`~dualarm_control.estimation.outlier_gate`) screens the samples so far (those the
    ring still holds) and then every new one. An L that is not consistent but whose nearest
    consistent L lies within ``consistency_gate`` is reported as that L, each projection
    starting from the previous one.
    """

    def __init__(self, leader: ArmModel, follower: ArmModel,
                 settings: EstimatorSettings | None = None) -> None:
        """Use the arms' own models (bases placed in world, gravity set in the follower's)."""
        self.leader, self.follower = leader, follower
        self.settings = settings = settings or EstimatorSettings()
        self._rows = RegressionRows(leader, follower, settings)
        self.unknowns = self._rows.unknowns
        self._leader_sigma = np.asarray(settings.leader_noise_sigma, dtype=float)
        self._follower_sigma = np.asarray(settings.follower_noise_sigma, dtype=float)
        self._ranges = tuple(float(v) for v in settings.leader_sensor_range
                             + settings.follower_sensor_range)
        self._gating = bool(np.isfinite(settings.outlier_gate))
        self._dt_ns = to_nanoseconds(settings.dt)
        self._start_ns = settings.start_time * 1e9
        self._measured_index = settings.filter_half_window + self._rows.delay_samples
        self._kinematic_length = 2 * settings.filter_half_window + 1
        self._smallest_range = min(self._ranges)
        self._snapshot_every = (max(1, int(round(settings.drift_window / DRIFT_SNAPSHOTS
                                                 / settings.dt)))
                                if settings.drift_window > 0 else 0)
        self.reset()

    # --- state ------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget every sample and unfreeze."""
        p = self.unknowns
        settings = self.settings
        self._window: deque[Sample] = deque(maxlen=self._rows.window_length)
        self._qd_ring = np.zeros((2 * self._rows.window_length, self.follower.model.nv))
        self._qd_count = 0                             # follower qd taken since the window's start
        self._information = SquareRootInformation(p + 1, settings.forgetting)
        self._pending = np.zeros((settings.block, 6, p + 1))   # unweighted [W y], unfolded
        self._pending_count = 0
        self._gram = np.zeros((6, p + 1, p + 1))      # unweighted, per axis: residual RMS
        self._whitening_key: Matrix | None = None     # X (4, 4) of the factor
        self._whitening_bytes = b''
        self._unwhitening = np.eye(6)
        # the last correlation_window samples taken: whitened and unweighted [W y]
        self._ring = np.zeros((settings.correlation_window, 6, p + 1))
        self._ring_raw = np.zeros_like(self._ring)
        # and their whitened D (model_sensitivity), for a rebuild
        self._sensitivity = (ModelSensitivity(p, settings.forgetting)
                             if self._rows.has_alternative else None)
        self._ring_delta = np.zeros((settings.correlation_window, 6, 10)
                                    if self._sensitivity is not None else (0, 6, 10))
        self._ring_count = 0                           # written since the reset
        self._gate = OutlierGate(settings.outlier_gate, settings.block, p)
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
        self._drift = DriftCheck(settings.drift_window, settings.drift_sigmas)

    def set_forgetting(self, forgetting: float) -> None:
        """Weigh old samples down by ``forgetting`` lambda in (0, 1] from the next sample on.

        What was taken stays, weighed as it was: R of every sample so far is kept (folded in
        now) and each later sample ages it, and the model sensitivity's sums, by the new
        lambda. A later rebuild (the outlier gate's set-up, :meth:`reset`) weighs by it too.
        ValueError (nothing changed) if it is outside (0, 1].
        """
        settings = replace(self.settings, forgetting=float(forgetting))   # checks it
        if settings.forgetting == self.settings.forgetting:
            return
        information = SquareRootInformation(self.unknowns + 1, settings.forgetting)
        r = self._information.r
        if r.shape[0]:
            information.rebuild(r[None], np.ones(1))
        self._information = information
        if self._sensitivity is not None:
            p = self.unknowns                # move() first adds the samples it kept, aged
            self._sensitivity.move(np.zeros(p), np.zeros((p, p)))     # by the old lambda
            self._sensitivity.forgetting = settings.forgetting
        self.settings = settings
        self._cached = None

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
        if self.frozen or sample.stamp_ns < self._start_ns:
            return False
        if self._last_stamp is not None and sample.stamp_ns - self._last_stamp != self._dt_ns:
            self.gaps += 1
            self._window.clear()
            self._qd_count = 0
        self._last_stamp = sample.stamp_ns
        self._window.append(sample)
        # the follower's qd, twice over (at k and k + L), so that the window is one slice
        length = self._window.maxlen
        slot = self._qd_count % length
        self._qd_ring[slot] = self._qd_ring[slot + length] = sample.follower_qd
        self._qd_count += 1
        if len(self._window) < length:
            return False
        window = self._window
        measured = window[self._measured_index]
        readings = measured.leader_wrench.tolist() + measured.follower_wrench.tolist()
        if not sum(map(abs, readings)) < self._smallest_range and self._saturated(readings):
            self.rejected_saturated += 1
            self._cached = None
            return False
        start = self._qd_count % length
        block, followerMleader = self._rows.block(
            window, self._qd_ring[start:start + self._kinematic_length])
        unwhitening = self._unwhitening_factor(followerMleader)
        whitened_block = unwhitening.dot(block)          # whitened [W y | D]
        p = self.unknowns
        augmented, whitened = block[:, :p + 1], whitened_block[:, :p + 1]
        if self._gate.solution is not None and self._gate.rejects(whitened):
            self.rejected_outliers += 1
            self._cached = None
            return False
        if self._sensitivity is not None:                   # model_sensitivity
            delta = whitened_block[:, p + 1:]               # L's columns only
            self._sensitivity.add(delta, whitened)
            self._ring_delta[self._ring_count % self._ring.shape[0]] = delta
        self._accumulate(augmented, whitened)
        self._newest_used = self._window[self.settings.filter_half_window].stamp_ns
        if self._gating and self.samples >= self._next_refresh:
            self._refresh_gate()
        if (self._snapshot_every and self.samples >= self.settings.min_samples
                and self.samples % self._snapshot_every == 0):
            self._snapshot()
        return True

    def _saturated(self, readings: list[float]) -> bool:
        """Whether a reading reaches its sensor's range on any axis (NaN: not < the range)."""
        return not all(abs(value) < limit
                       for value, limit in zip(readings, self._ranges, strict=True))

    # --- the drift check --------------------------------------------------------------
    def _snapshot(self) -> None:
        """Keep the least-squares solution now, and those of the last ``drift_window``."""
        solution = factor_solution(self._r, self.unknowns)
        if solution is None:
            return
        self._drift.keep(self._newest_used, solution)

    @property
    def _r(self) -> Matrix:
        """R of every sample taken."""
        return self._information.r

    def _accumulate(self, augmented: Matrix, whitened: Matrix) -> None:
        """Take one whitened sample into R (folded in with the next QR_BATCH - 1)."""
        lam = self.settings.forgetting
        self._information.add(whitened)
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

    def _unwhitening_factor(self, followerMleader: Matrix) -> Matrix:
        """Return the inverse Cholesky factor of the combined wrench's noise, kept while X is.

        Rows multiplied by it have white noise of unit variance. X: (4, 4) homogeneous.
        """
        exact = followerMleader.tobytes()
        if self._whitening_key is None or (exact != self._whitening_bytes and np.abs(
                followerMleader - self._whitening_key).max() > 1e-6):
            self._whitening_key, self._whitening_bytes = followerMleader, exact
            self._unwhitening = inv(cholesky(wrench_noise_covariance(
                self._leader_sigma, self._follower_sigma, followerMleader[:3, 3],
                followerMleader[:3, :3])))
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
        if self._ring_count > size:                 # np.roll's copy, without its overhead
            oldest = self._ring_count % size
            residuals = np.concatenate([residuals[oldest:], residuals[:oldest]])
        return residuals

    # --- the outlier gate -------------------------------------------------------------
    def _refresh_gate(self) -> None:
        """Renew the gate's reference solution and scale; set it up the first time."""
        p = self.unknowns
        self._next_refresh = self.samples + self.settings.block
        solution, condition = solution_and_condition(self._r[:p, :p], self._r[:p, p])
        if not condition < self.settings.max_condition:
            return                                   # not yet: keep what there is
        if self._gate.solution is None:
            self._set_up_gate(solution)
        else:
            self._gate.renew(solution, self._r[:p, :p])

    def _set_up_gate(self, solution: Vector) -> None:
        """Screen the samples so far for outliers, rebuild R without them, start the gate."""
        p = self.unknowns
        count = min(self._ring_count, self._ring.shape[0])
        rows, raw = self._ring[:count], self._ring_raw[:count]     # any order: the median
        accepted, weights, solution = screen(rows, solution, self.settings.outlier_gate)
        dropped = int(np.count_nonzero(~accepted))
        if dropped and self._ring_count <= self._ring.shape[0]:    # all samples are there
            self._rebuild(rows[accepted], raw[accepted],
                          self._ring_delta[:count][accepted] if self._sensitivity else None)
            self.rejected_outliers += dropped
            solution = solution_and_condition(self._r[:p, :p], self._r[:p, p])[0]
        self._gate.renew(solution, self._r[:p, :p], weights)

    def _rebuild(self, rows: Matrix, raw: Matrix, deltas: Matrix | None) -> None:
        """Make R, the residual sums and the ring from these samples only (oldest first)."""
        count = rows.shape[0]
        weights = self.settings.forgetting ** (0.5 * np.arange(count - 1, -1, -1.0))
        self._information.rebuild(rows, weights)
        if deltas is not None:
            self._sensitivity.rebuild(deltas, rows, weights)
            self._ring_delta[:count] = deltas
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
            r = self._r
            return solve(r[:p, :p], r[:p, p])[:10]
        except np.linalg.LinAlgError:
            return np.full(10, np.nan)

    def estimate(self) -> Estimate:
        """Return the least-squares estimate over every sample taken (Eqs. 20-22)."""
        if self._cached is not None:
            return self._cached
        return self._store(self._estimate())

    def _estimate(self) -> Estimate:
        """Make :meth:`estimate`'s estimate from every sample taken so far.

        In order: least squares (the solution, its covariance, the ring's residuals), their
        serial correlation, the projection onto consistent parameters (only when the
        solution is not consistent), the status and message.
        """
        self._fold()
        p = self.unknowns
        stamp = self._newest_used if self._newest_used is not None else -1
        counts = {'rejected_outliers': self.rejected_outliers,
                  'rejected_saturated': self.rejected_saturated}
        samples, frozen = self.samples, self.frozen
        rejections = rejections_note(self.rejected_outliers, self.rejected_saturated,
                                     self.settings.outlier_gate)
        if samples * 6 < p + 1 or self._r.shape[0] < p:
            return Estimate(stamp, COLLECTING, f'{samples} samples' + rejections,
                            np.zeros(10), np.zeros((10, 10)), np.zeros(6), float('inf'),
                            np.zeros(6), samples, False, raw_parameters=np.zeros(10),
                            **counts)
        r_ww, r_wy = self._r[:p, :p], self._r[:p, p]
        rss = float(np.sum(self._r[p:, p] ** 2))
        u, singular, vt, scale, keep, condition = column_scaled_svd(r_ww)
        solution = (vt[keep].T @ ((u[:, keep].T @ r_wy) / singular[keep])) / scale
        dof = max(6.0 * self._weight - p, 1.0)
        variance = (rss + float(np.sum((r_wy - r_ww @ solution) ** 2))) / dof
        inverse = (vt[keep].T / singular[keep] ** 2) @ vt[keep] / np.outer(scale, scale)
        residuals = self._ring_residuals(solution)
        augmented = np.append(solution, -1.0)
        residual_rms = np.sqrt(np.maximum(
            np.einsum('i,aij,j->a', augmented, self._gram, augmented), 0.0) / samples)
        inflation = serial_correlation_factor(residuals, self.settings.correlation_batch)
        covariance = inflation * variance * inverse
        if self._sensitivity is not None:
            move = self._sensitivity.move(solution, inverse)
            covariance = covariance + np.outer(move, move)
        drift = self._drift.factors(stamp, solution, covariance)
        if drift.max() > 1.0:
            scale = np.sqrt(drift)
            covariance = covariance * np.outer(scale, scale)
        raw = solution[:10]
        bias = solution[10:] if self.settings.estimate_bias else np.zeros(6)
        if is_physically_consistent(raw):
            parameters, distance, failure = raw, 0.0, ''
        else:
            parameters, distance, failure = self._projection(raw, covariance[:10, :10],
                                                             condition)
        consistent = parameters is not None
        projected = consistent and distance > 0.0
        parameters = raw if parameters is None else parameters
        status, message = status_and_message(self.settings, samples, frozen, covariance,
                                             condition, inflation, vt, parameters, raw,
                                             consistent, distance, failure,
                                             self._drift.watched(stamp))
        mass, com, inertia = float('nan'), np.full(3, np.nan), np.full((3, 3), np.nan)
        if parameters[0] > 0:
            mass, com, inertia = split_parameter_vector(parameters)
        return Estimate(stamp, status, message + rejections, parameters, covariance[:10, :10],
                        bias, condition, residual_rms, samples, consistent, mass, com,
                        inertia, raw, projected, distance, inflation, float(drift[0]),
                        **counts)

    def _projection(self, raw: Vector, covariance: Matrix, condition: float
                    ) -> tuple[Vector | None, float, str]:
        """Make the consistent L to report (None: none), the move's distance, and why not.

        For an inconsistent ``raw``: its projection (from the previous one,
        :func:`~dualarm_control.estimation.consistency.project_to_consistent`) when that
        moves it by at most ``consistency_gate`` (a Mahalanobis distance); else None with
        the distance (nan when no projection was found: the reason is given).
        """
        if not condition < self.settings.max_condition:
            return None, float('nan'), 'not identified'
        try:
            nearest, distance = project_to_consistent(raw, covariance,
                                                      guess=self._projection_guess)
        except ValueError as error:
            return None, float('nan'), str(error)
        self._projection_guess = nearest
        if distance <= self.settings.consistency_gate:
            return nearest, distance, ''
        return None, distance, ''

    def _store(self, estimate: Estimate) -> Estimate:
        self._cached = estimate
        return estimate


def estimator_from_parameters(values) -> LoadEstimator:
    """Build the estimator (both arm models and its settings) from parameter values."""
    from dualarm_control.config import role_arm

    return LoadEstimator(role_arm(values, 'leader'), role_arm(values, 'follower'),
                         settings_from_parameters(values))
