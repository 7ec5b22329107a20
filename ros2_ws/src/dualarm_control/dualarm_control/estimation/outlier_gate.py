"""The outlier gate: a sample's chi-square at a reference solution, on robust axis scales."""

from __future__ import annotations

import numpy as np
import numpy.ma  # noqa: F401 - np.median imports it on its first call: 17 ms mid-run
from numpy.typing import NDArray

from dualarm_control.estimation.square_root_information import solution_and_condition
from dualarm_control.lean_linalg import inv, qr_r

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

CHI2_1_MEDIAN = 0.454936423119572      # the median of chi-square with 1 degree of freedom


def robust_weights(squares: Matrix) -> Vector:
    """Return 1 / c_a, c_a = max(1, median_k e_ka^2 / 0.455): each whitened axis's scale.

    0.455 is the median of chi-square with one degree of freedom, so c_a estimates the
    variance of a Gaussian axis a robustly (half the samples may be outliers); never below
    the stated noise.
    """
    return 1.0 / np.maximum(1.0, np.median(squares, axis=0) / CHI2_1_MEDIAN)


def screen(rows: Matrix, solution: Vector,
           threshold: float) -> tuple[NDArray[np.bool_], Vector, Vector]:
    """Return which samples are not outliers, the axes' weights 1 / c_a, and their solution.

    Each sample's chi-square sum_a e_a^2 / c_a of its whitened residual e at ``solution``,
    with :func:`robust_weights`; the samples above ``threshold`` are dropped and the least
    squares of the others repeated, until none more drops (at most 20 rounds).

    :param rows: (n, 6, p + 1) whitened [W y] of each sample, in any order.
    :param solution: (p,) least-squares solution of all of them.
    """
    p, gate, count = rows.shape[2] - 1, threshold, rows.shape[0]
    squares = (rows[:, :, :p] @ solution - rows[:, :, p]) ** 2
    accepted = np.ones(count, dtype=bool)
    weights = np.ones(6)
    for _ in range(20):
        weights = robust_weights(squares[accepted])
        keep = squares @ weights <= gate
        if np.array_equal(keep, accepted) or not np.any(keep):
            break
        accepted = keep
        factor = qr_r(rows[accepted].reshape(-1, p + 1), overwrite=True)
        solution = solution_and_condition(factor[:p, :p], factor[:p, p])[0]
        squares = (rows[:, :, :p] @ solution - rows[:, :, p]) ** 2
    return accepted, weights, solution


class OutlierGate:
    """Whether a whitened sample is an outlier, against a reference solution renewed in blocks.

    A sample is one when its chi-square sum_a e_a^2 / c_a at the reference, divided by
    1 + |W R^-1|_F^2 (a bound on the reference's own prediction error: its leverage), exceeds
    ``threshold``. The reference (a solution of R, and R^-1) and the c_a (from the e_a^2 of
    up to ``block`` samples seen since the last reference, leverage included) are renewed by
    :meth:`renew`, so that a lasting change of the residuals (larger motion, a changed load)
    widens the gate rather than rejecting every sample.
    """

    def __init__(self, threshold: float, block: int, unknowns: int) -> None:
        """Start without a reference (no sample is an outlier until :meth:`renew`)."""
        self.threshold = threshold
        self.solution: Vector | None = None      # the reference: [L; -1]
        self._inverse = np.zeros((unknowns, unknowns))   # R^-1 then: for the leverage
        self._weights = np.ones(6)               # 1 / c_a, the axes' scales
        self._squares = np.zeros((block, 6))     # e_a^2 since the reference
        self._seen = 0

    def rejects(self, whitened: Matrix) -> bool:
        """Return whether a whitened sample's chi-square at the reference exceeds the gate.

        The leverage (a 6 x p product) is only needed, and computed, above the gate.
        """
        error = whitened.dot(self.solution)
        squares = error * error
        if self._seen < self._squares.shape[0]:
            self._squares[self._seen] = squares
            self._seen += 1
        chi2 = float(squares.dot(self._weights))
        if chi2 <= self.threshold:
            return False
        leverage = whitened[:, :-1] @ self._inverse
        return chi2 > self.threshold * (1.0 + float(np.vdot(leverage, leverage)))

    def renew(self, solution: Vector, r_ww: Matrix, weights: Vector | None = None) -> None:
        """Take a reference: ``solution`` (p,) of R, R's W block (p, p), and the axes' scales.

        The scales are ``weights`` (1 / c_a), or else those of the samples seen since the
        last reference (kept when none were).
        """
        self.solution = np.append(solution, -1.0)
        self._inverse = inv(r_ww)
        if weights is not None:
            self._weights = weights
        elif self._seen:
            self._weights = robust_weights(self._squares[:self._seen])
        self._seen = 0
