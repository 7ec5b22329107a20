"""Plain least squares (Eqs. 20-21): a batch estimate over stacked samples, a recursive one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm_control.estimation.consistency import is_physically_consistent
from dualarm_control.estimation.uncertainty import standard_deviations

Vector = NDArray[np.float64]

_QR_BLOCK_ROWS = 60_000          # rows of W per Householder QR of batch_estimate


@dataclass(frozen=True)
class BatchEstimate:
    """Eqs. 20-22 and 16 over a batch of samples."""

    parameters: Vector            # L (10,)
    covariance: NDArray[np.float64]   # (10, 10) [squared units of L]
    condition_number: float       # of the column-scaled stacked regressor [1]
    residual_rms: Vector          # (6,) [N, N m]
    samples: int
    identifiable: bool            # condition_number below the threshold
    consistent: bool              # a rigid body can have these parameters

    @property
    def std(self) -> Vector:
        """Return the standard deviation of each parameter."""
        return standard_deviations(self.covariance)


def batch_estimate(regressors: NDArray[np.float64], wrenches: NDArray[np.float64],
                   max_condition: float = 1e4) -> BatchEstimate:
    """Eqs. 20-21: L from n >= 2 samples, by least squares on the stacked W and F_t.

    Solved on the column-scaled system by Householder QR, in blocks of rows (constant extra
    memory), then an SVD of the 10 x 10 factor: never the normal equations (W^T W)^-1 of
    Eq. 21, whose condition is the square of W's. The covariance is s^2 (W^T W)^-1 with s^2
    the residual variance (white, equal noise on every row assumed). Data that cannot
    identify all 10 parameters (one static pose, a pure translation) give a huge or infinite
    condition number and ``identifiable`` False.

    :param regressors: (n, 6, 10) W_i; :param wrenches: (n, 6) [f; N] of each sample.
    """
    w = np.asarray(regressors, dtype=float).reshape(-1, 10)
    y = np.asarray(wrenches, dtype=float).reshape(-1)
    n = w.shape[0] // 6
    # column norms by einsum: np.linalg.norm(w, axis=0) took 0.86 s of 6e6 x 10 (its
    # temporaries), as long as all the QR blocks; this 0.04 s
    scale = np.sqrt(np.einsum('ij,ij->j', w, w))
    scale[scale == 0.0] = 1.0
    factor = np.zeros((0, 11))
    # one buffer [factor; block] filled in place (a new block and its concatenation per QR
    # were a quarter of the time)
    buffer = np.empty((min(_QR_BLOCK_ROWS, w.shape[0]) + 11, 11))
    for start in range(0, w.shape[0], _QR_BLOCK_ROWS):
        rows, kept = min(_QR_BLOCK_ROWS, w.shape[0] - start), factor.shape[0]
        buffer[:kept] = factor
        np.divide(w[start:start + rows], scale, out=buffer[kept:kept + rows, :10])
        buffer[kept:kept + rows, 10] = y[start:start + rows]
        factor = np.linalg.qr(buffer[:kept + rows], mode='r')
    r_ww = np.zeros((10, 10))
    r_wy = np.zeros(10)
    rows = min(factor.shape[0], 10)
    r_ww[:rows], r_wy[:rows] = factor[:rows, :10], factor[:rows, 10]
    u, singular, vt = np.linalg.svd(r_ww)
    full_rank = singular[-1] > 0
    condition = float(singular[0] / singular[-1]) if full_rank else float('inf')
    keep = singular > singular[0] * 1e-12
    solution = vt[keep].T @ ((u[:, keep].T @ r_wy) / singular[keep])
    parameters = solution / scale
    residual = y - w @ parameters
    dof = max(w.shape[0] - 10, 1)
    variance = float(residual @ residual) / dof
    inverse = (vt[keep].T / singular[keep] ** 2) @ vt[keep]
    covariance = variance * inverse / np.outer(scale, scale)
    by_axis = residual.reshape(n, 6)
    rms = np.sqrt(np.einsum('ij,ij->j', by_axis, by_axis) / n)
    return BatchEstimate(parameters, covariance, condition, rms, n,
                         identifiable=condition < max_condition,
                         consistent=is_physically_consistent(parameters))


class RecursiveEstimator:
    """Recursive least squares with exponential forgetting, one 6-D sample at a time.

    Beyond the paper: an estimate per sample. P starts at ``initial_covariance`` E (large:
    no prior), and each sample (W_i, F_i) updates L and P with the gain
    K = P W^T (lambda E + W P W^T)^-1; ``forgetting`` lambda < 1 weights old samples down
    (time constant dt / (1 - lambda)), 1 keeps them all.
    """

    def __init__(self, forgetting: float = 1.0, initial_covariance: float = 1e6) -> None:
        """Start from L = 0 with a wide covariance."""
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f'forgetting must be in (0, 1], got {forgetting}')
        self.forgetting = forgetting
        self._initial = initial_covariance
        self.reset()

    def reset(self) -> None:
        """Forget everything."""
        self.parameters = np.zeros(10)
        self.covariance = self._initial * np.eye(10)
        self.samples = 0

    def update(self, regressor_i: NDArray[np.float64], wrench: Vector) -> Vector:
        """Take one sample (6 x 10 W_i, 6 wrench); return the new L."""
        w = np.asarray(regressor_i, dtype=float)
        p_wt = self.covariance @ w.T
        gain = np.linalg.solve(self.forgetting * np.eye(6) + w @ p_wt, p_wt.T).T
        self.parameters = self.parameters + gain @ (np.asarray(wrench, float)
                                                    - w @ self.parameters)
        self.covariance = (self.covariance - gain @ w @ self.covariance) / self.forgetting
        self.covariance = 0.5 * (self.covariance + self.covariance.T)
        self.samples += 1
        return self.parameters
