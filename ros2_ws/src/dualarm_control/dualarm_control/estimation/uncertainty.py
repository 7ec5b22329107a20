"""An estimate's uncertainty: standard deviations, and the factors that inflate a covariance."""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

DRIFT_SNAPSHOTS = 5                    # solutions kept per drift_window


def standard_deviations(covariance: NDArray[np.float64]) -> Vector:
    """Return the square roots of a covariance's diagonal (round-off negatives as 0)."""
    return np.sqrt(np.maximum(np.diag(np.asarray(covariance, dtype=float)), 0.0))


def serial_correlation_factor(residuals: NDArray[np.float64], batch: int = 0,
                              min_batches: int = 10) -> float:
    """Return max(1, max_a tau_a), tau_a the integrated autocorrelation time of column a.

    By batch means: over nb = n // B batches of B consecutive samples (the newest nb B),
    tau_a = B mean_b(ebar_ba^2) / mean(e_a^2), ebar_ba the mean of batch b. For white
    residuals tau_a is 1 (it scatters by about sqrt(2 / nb)); for serially correlated ones
    it tends to 1 + 2 sum_k rho_a(k), the factor by which their sum's variance exceeds the
    white one's, less about 2 sum_k k rho_a(k) / B: correlation longer than B is under-
    counted, and tau_a cannot exceed about B. No mean is removed (a mean over the series is
    an error that does not average out). Fewer than ``min_batches`` batches, or a column
    of zeros: 1 for it.

    ``batch`` 0 chooses B from the data: B = floor(sqrt(n)), doubled while the factor
    exceeds B / 3 (the correlation is not short against the batch, so it is under-counted)
    and ``min_batches`` batches of twice the length still fit; the largest factor found.
    White residuals keep sqrt(n); the smooth model error of noise-free data (a
    differentiation's, a discretisation's) goes to the longest batches the series allows.

    :param residuals: (n, k) time series, one column per axis, oldest first.
    :param batch: B [samples]; 0: chosen as above.
    """
    residuals = np.asarray(residuals, dtype=float)
    n = residuals.shape[0]
    if batch > 0:
        return _batch_means_factor(residuals, int(batch), min_batches)
    size = int(np.sqrt(n))
    factor = _batch_means_factor(residuals, size, min_batches)
    while factor > size / 3.0 and n // (2 * size) >= min_batches:
        size *= 2
        factor = max(factor, _batch_means_factor(residuals, size, min_batches))
    return factor


def _batch_means_factor(residuals: NDArray[np.float64], size: int, min_batches: int) -> float:
    """Return max(1, max_a tau_a) by batch means of ``size`` samples (see above)."""
    n = residuals.shape[0]
    count = n // size if size > 0 else 0
    if count < min_batches:
        return 1.0
    series = residuals[n - count * size:]
    # sums by einsum and reduceat (np.mean over axes: 90 against 35 us for 2000 x 6)
    power = np.einsum('ij,ij->j', series, series)                  # n mean(e^2)
    sums = np.add.reduceat(series, np.arange(0, count * size, size), axis=0)  # size ebar_b
    seen = power > 0
    if not np.any(seen):
        return 1.0
    # size mean_b(ebar_b^2) / mean(e^2) = sum_b sums_b^2 / power (the series has count size)
    tau = np.einsum('ij,ij->j', sums, sums)[seen] / power[seen]
    return max(1.0, float(np.max(tau)))


class DriftCheck:
    """The least-squares solution's recent moves: each unknown's variance grows to cover them.

    A transient (a lift-off, a handover's jerk) puts a model error into a few hundred
    samples, which the residuals' batch means dilute. So the solution is kept every
    ``window`` / DRIFT_SNAPSHOTS of data (:meth:`keep`), and :meth:`factors` says how much
    each unknown's variance is to grow so that the solution moved by at most ``sigmas`` of
    its standard deviations from each one kept over the last ``window``. Until it has kept
    solutions over a whole ``window`` (:meth:`watched`), it has not seen how the solution
    moves, and an estimate cannot say its error yet.
    """

    def __init__(self, window: float, sigmas: float) -> None:
        """Look ``window`` [s] of data time back; allow moves of ``sigmas`` std [1]."""
        self.window, self.sigmas = window, sigmas
        # (stamp, least-squares solution) every window / DRIFT_SNAPSHOTS of data
        self._snapshots: deque[tuple[int, Vector]] = deque()
        self._first: int | None = None      # the stamp of the first solution kept [ns]

    def keep(self, newest: int, solution: Vector) -> None:
        """Keep the solution at stamp ``newest`` [ns], and those of the last ``window``."""
        self._snapshots.append((newest, solution))
        if self._first is None:
            self._first = newest
        oldest = newest - self.window * 1e9
        while self._snapshots and self._snapshots[0][0] < oldest:
            self._snapshots.popleft()

    def watched(self, stamp: int) -> bool:
        """Whether solutions were kept over a whole ``window`` before ``stamp`` [ns] (or off)."""
        if self.window <= 0:
            return True
        return self._first is not None and stamp - self._first >= self.window * 1e9 - 1

    def factors(self, stamp: int, solution: Vector, covariance: Matrix) -> Vector:
        """Return per unknown max(1, max_s (x_j - x_sj)^2 / (k^2 C_jj)) over the snapshots.

        x the solution, x_s those of the last ``window`` before ``stamp``, C the
        covariance, k ``sigmas``: the factor by which C_jj is to grow so that the
        solution moved by at most k of its standard deviations.
        """
        factors = np.ones(solution.shape[0])
        variance = np.diag(covariance)
        seen = variance > 0
        oldest = stamp - self.window * 1e9
        limit = self.sigmas ** 2 * variance[seen]
        for snapped, earlier in self._snapshots:
            if oldest <= snapped < stamp:
                move = (solution - earlier)[seen]
                factors[seen] = np.maximum(factors[seen], move * move / limit)
        return factors
