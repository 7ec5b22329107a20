"""The solution's sensitivity to a modelling choice the data cannot settle: a model error's std.

Residuals cannot show a model error that the regressor's columns absorb: least squares puts
it into the parameters, and the residual is orthogonal to W whatever the error was. What
the estimator can say is how far the solution moves when a choice it made is made another
reasonable way. Here that is the differentiation: the Savitzky-Golay window of 2h+1
samples, against the window of h - 1 (the same centre and alignment). Where the motion is
smooth the two agree and nothing is added; across a jolt, or where the path's jerk is
large against the window, they differ, and the difference is about the larger window's
error (on the simulator's Euler steps the 3-sample fit at the middle of a period is exact).

For whitened rows [W_i y_i] and the alternative's W_i + D_i (D_i nonzero in the
acceleration columns only), the first-order change of L = (W^T W)^-1 W^T y is

    dL = P (sum D_i^T y_i - (sum D_i^T W_i) L - (sum D_i^T W_i)^T L),   P = (W^T W)^-1,

so C = sum D_i^T [W_i y_i] (p x (p + 1)), weighted by the forgetting as R is, is all that
is kept; dL dL^T is added to the covariance.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


class ModelSensitivity:
    """C = sum_i lambda^age D_i^T [W_i y_i], and the solution's move dL it implies."""

    def __init__(self, unknowns: int, forgetting: float) -> None:
        """For ``unknowns`` p and the estimator's forgetting lambda."""
        self.unknowns = unknowns
        self.forgetting = float(forgetting)
        self.reset()

    def reset(self) -> None:
        """Forget every sample."""
        self._c = np.zeros((self.unknowns, self.unknowns + 1))

    def add(self, delta: Matrix, whitened: Matrix) -> None:
        """Take one sample's whitened D (6, k): D's first k <= p columns, zero after them.

        ``whitened``: the sample's whitened [W y] (6, p + 1).
        """
        if self.forgetting != 1.0:
            self._c *= self.forgetting
        self._c[:delta.shape[1]] += delta.T @ whitened

    def rebuild(self, deltas: Matrix, rows: Matrix, weights: Vector) -> None:
        """Make C of these samples only: D (n, 6, k), [W y] (n, 6, p + 1), weights (n,)."""
        self._c[:] = 0.0
        self._c[:deltas.shape[2]] = np.einsum('n,nai,naj->ij', weights * weights, deltas, rows)

    def move(self, solution: Vector, inverse: Matrix) -> Vector:
        """Return dL (p,): the solution's first-order move to the alternative choice."""
        p = self.unknowns
        gram = self._c[:, :p]
        return inverse @ (self._c[:, p] - gram @ solution - gram.T @ solution)
