"""Least squares in square-root form: whitened rows folded into a triangular factor R."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dualarm_control.lean_linalg import qr_r, svd

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

QR_BATCH = 8    # samples folded into R by one QR


def column_scaled_svd(r_ww: Matrix) -> tuple[Matrix, Vector, Matrix, Vector, Vector, float]:
    """Return u, singular values, vt, the column scale, the kept values and the condition.

    Of R's W block with its columns scaled to unit norm, so that the condition number does
    not depend on the parameters' units; values below 1e-12 of the largest are not kept.
    """
    scale = np.sqrt(np.add.reduce(r_ww * r_ww, axis=0))     # numpy.linalg.norm's, bare
    scale[scale == 0.0] = 1.0
    u, singular, vt = svd(r_ww / scale)
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else float('inf')
    return u, singular, vt, scale, singular > singular[0] * 1e-12, condition


def factor_solution(r: Matrix, unknowns: int) -> Vector | None:
    """Return the least-squares solution of a factor R of [W y] (None: too few rows)."""
    if r.shape[0] < unknowns:
        return None
    r_ww, r_wy = r[:unknowns, :unknowns], r[:unknowns, unknowns]
    u, singular, vt, scale, keep, _ = column_scaled_svd(r_ww)
    return (vt[keep].T @ ((u[:, keep].T @ r_wy) / singular[keep])) / scale


def solution_and_condition(r_ww: Matrix, r_wy: Vector) -> tuple[Vector, float]:
    """Return the (minimum-norm) least-squares solution of R and the condition number."""
    u, singular, vt, scale, keep, condition = column_scaled_svd(r_ww)
    return (vt[keep].T @ ((u[:, keep].T @ r_wy) / singular[keep])) / scale, condition


class SquareRootInformation:
    """R of the whitened rows [W y] taken: Bierman's square-root information filter.

    Each sample's rows are folded into one triangular factor R of the whitened [W y] by a
    Householder QR of [sqrt(lambda) R; rows], QR_BATCH samples at a time
    ([lambda^(B/2) R; lambda^((B-1)/2) rows_1; ...; rows_B]: the same R). With lambda = 1
    the solution of R is, after every sample, exactly the batch least squares of all samples
    so far (Eqs. 20-21), in constant memory and never through the normal equations (whose
    condition is the square of W's); lambda < 1 forgets old samples.
    """

    def __init__(self, columns: int, forgetting: float) -> None:
        """Start with no rows of ``columns`` (the unknowns and y); lambda ``forgetting``."""
        self.forgetting = forgetting
        # the next QR's input, unweighted: R of the samples folded in (no rows yet), then the
        # whitened rows of the samples not folded in yet
        self._stack = np.zeros((columns + 6 * QR_BATCH, columns))
        self._factor_rows = 0
        self._unfolded = self._stack[columns:].reshape(QR_BATCH, 6, columns)
        self._unfolded_count = 0
        self._current: Matrix | None = None            # R of every sample, when read
        # the rows' weights lambda^(age / 2) in a full batch, and R's
        self._weights = np.repeat(forgetting ** (0.5 * np.arange(QR_BATCH - 1, -1, -1.0)), 6)
        self._factor_weight = forgetting ** (0.5 * QR_BATCH)

    @property
    def _factor(self) -> Matrix:
        """R of the samples folded in."""
        return self._stack[:self._factor_rows]

    @property
    def r(self) -> Matrix:
        """R of every sample taken (the unfolded ones folded into a copy, kept until the next).

        The copy is not stored as the factor, so that reading R changes neither where the
        folds fall nor R's last bits.
        """
        if self._current is None:
            self._current = self._folded() if self._unfolded_count else self._factor.copy()
        return self._current

    def _folded(self) -> Matrix:
        """Return the factor with the unfolded samples folded in (one QR)."""
        count, lam = self._unfolded_count, self.forgetting
        factor_rows, columns = self._factor_rows, self._stack.shape[1]
        if lam == 1.0:                           # every weight is 1
            if factor_rows == columns:           # R and the rows are in place
                return qr_r(self._stack[:columns + 6 * count])
            return qr_r(np.concatenate(
                [self._factor, self._unfolded[:count].reshape(6 * count, columns)]),
                overwrite=True)
        rows = self._unfolded[:count].reshape(count * 6, -1)
        if count == QR_BATCH:
            weights, factor_weight = self._weights, self._factor_weight
        else:
            weights = np.repeat(lam ** (0.5 * np.arange(count - 1, -1, -1.0)), 6)
            factor_weight = lam ** (0.5 * count)
        return qr_r(np.concatenate([factor_weight * self._factor, rows * weights[:, None]]),
                    overwrite=True)

    def add(self, whitened: Matrix) -> None:
        """Take one whitened sample (6, columns) (folded in with the next QR_BATCH - 1)."""
        self._unfolded[self._unfolded_count] = whitened
        self._unfolded_count += 1
        self._current = None
        if self._unfolded_count == QR_BATCH:
            self._set_factor(self._folded())
            self._unfolded_count = 0

    def _set_factor(self, factor: Matrix) -> None:
        """Keep ``factor`` as R of the samples folded in, at the top of the stack."""
        self._factor_rows = factor.shape[0]
        self._stack[:self._factor_rows] = factor
        self._current = None

    def rebuild(self, rows: Matrix, weights: Vector) -> None:
        """Make R of these whitened samples only (n, 6, columns), each times its weight (n,)."""
        self._set_factor(qr_r((rows * weights[:, None, None]).reshape(-1, rows.shape[2]),
                              overwrite=True))
        self._unfolded_count, self._current = 0, None
