"""What the online estimator takes and gives: a synchronised Sample, an Estimate, its errors."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dualarm_control.estimation.uncertainty import standard_deviations

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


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
