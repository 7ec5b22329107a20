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


BATCH = 16      # samples whose products D_i^T [W_i y_i] are made by one batched product


class ModelSensitivity:
    """C = sum_i lambda^age D_i^T [W_i y_i], and the solution's move dL it implies.

    Samples are kept until BATCH are in (or C is read), then their products are made at
    once and added to C one by one in the order taken: the same sums as sample by sample.
    """

    def __init__(self, unknowns: int, forgetting: float) -> None:
        """For ``unknowns`` p and the estimator's forgetting lambda."""
        self.unknowns = unknowns
        self.forgetting = float(forgetting)
        self.reset()

    def reset(self) -> None:
        """Forget every sample."""
        self._c = np.zeros((self.unknowns, self.unknowns + 1))
        self._deltas = np.zeros((BATCH, 6, 0))       # the samples not in C yet
        self._rows = np.zeros((BATCH, 6, self.unknowns + 1))
        self._count = 0

    def add(self, delta: Matrix, whitened: Matrix) -> None:
        """Take one sample's whitened D (6, k): D's first k <= p columns, zero after them.

        ``whitened``: the sample's whitened [W y] (6, p + 1).
        """
        if self._deltas.shape[2] != delta.shape[1]:
            self._add_pending()
            self._deltas = np.zeros((BATCH, 6, delta.shape[1]))
        self._deltas[self._count] = delta
        self._rows[self._count] = whitened
        self._count += 1
        if self._count == BATCH:
            self._add_pending()

    def _add_pending(self) -> None:
        """Add the kept samples' products to C, oldest first, each after the forgetting."""
        count = self._count
        if not count:
            return
        self._count = 0
        products = np.matmul(self._deltas[:count].transpose(0, 2, 1), self._rows[:count])
        columns = products.shape[1]
        if self.forgetting == 1.0:               # one sum over the samples, in their order
            self._c[:columns] = np.add.reduce(
                np.concatenate([self._c[None, :columns], products]), axis=0)
            return
        for product in products:
            self._c *= self.forgetting
            self._c[:columns] += product

    def rebuild(self, deltas: Matrix, rows: Matrix, weights: Vector) -> None:
        """Make C of these samples only: D (n, 6, k), [W y] (n, 6, p + 1), weights (n,)."""
        self._count = 0
        self._c[:] = 0.0
        self._c[:deltas.shape[2]] = np.einsum('n,nai,naj->ij', weights * weights, deltas, rows)

    def move(self, solution: Vector, inverse: Matrix) -> Vector:
        """Return dL (p,): the solution's first-order move to the alternative choice."""
        self._add_pending()
        p = self.unknowns
        gram = self._c[:, :p]
        return inverse @ (self._c[:, p] - gram @ solution - gram.T @ solution)
