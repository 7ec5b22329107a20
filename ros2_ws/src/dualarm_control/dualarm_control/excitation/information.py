"""The information a path gives of the load's parameters, and the measures of it.

The information of a path over [0, T] (:meth:`DesignCell.information
<dualarm_control.excitation.design_cell.DesignCell.information>`): each sample's rows
[W_i E] whitened by the combined wrench's noise (as the estimator weights them), summed as
the estimator sums them at 1 kHz. Its Schur complement on L (the offsets b eliminated: they
are estimated too, :func:`parameter_information`) is the information of the 10 inertial
parameters; :func:`log_det`, :func:`condition_number` and :func:`predicted_errors` measure it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def parameter_information(information: Matrix) -> Matrix:
    """Return the (10, 10) information of L with the offsets b eliminated (Schur complement).

    F_LL - F_Lb F_bb^-1 F_bL: what the data say of L when b is unknown too. Computed on the
    column-scaled matrix (the parameters' units span orders of magnitude) and scaled back.
    """
    scale = _scale(information)
    scaled = information / np.outer(scale, scale)
    schur = scaled[:10, :10] - scaled[:10, 10:] @ np.linalg.solve(scaled[10:, 10:],
                                                                  scaled[10:, :10])
    return schur * np.outer(scale[:10], scale[:10])


def _scale(information: Matrix) -> Vector:
    scale = np.sqrt(np.abs(np.diag(information)))
    scale[scale == 0.0] = 1.0
    return scale


def log_det(information: Matrix) -> float:
    """Return log det of a symmetric positive semi-definite matrix (-inf: singular).

    By the Cholesky factor of the column-scaled matrix, plus the scale's log.
    """
    scale = _scale(information)
    try:
        factor = np.linalg.cholesky(information / np.outer(scale, scale))
    except np.linalg.LinAlgError:
        return -np.inf
    return float(2.0 * (np.sum(np.log(np.diag(factor))) + np.sum(np.log(scale))))


def condition_number(information: Matrix) -> float:
    """Return the condition number of the column-scaled regressor whose Gram is this.

    As the estimator reports it: columns scaled to unit norm, sqrt of the Gram's condition.
    """
    scale = _scale(information)
    eigenvalues = np.linalg.eigvalsh(information / np.outer(scale, scale))
    return float(np.sqrt(eigenvalues[-1] / eigenvalues[0])) if eigenvalues[0] > 0 else np.inf


def predicted_errors(information: Matrix, parameters: Vector) -> dict[str, float]:
    """Return the RMS errors that sensor noise alone leaves in an estimate of ``parameters``.

    The covariance of L is the inverse of the (16, 16) ``information`` (offsets included),
    mapped to the mass, the CoM and the inertia about the CoM by the Jacobian of
    split_parameter_vector (central differences): mass_rel [1], com_mm [mm] (RMS of the
    distance), inertia_rel [1] (RMS Frobenius norm over that of the true inertia).
    """
    from dualarm_control.estimation.regressor import split_parameter_vector

    covariance = np.linalg.inv(information)[:10, :10]
    parameters = np.asarray(parameters, dtype=float)

    def split(values: Vector) -> Vector:
        mass, com, inertia = split_parameter_vector(values)
        return np.concatenate([[mass], com, inertia.ravel()])

    steps = 1e-6 * np.maximum(np.abs(parameters), 1e-3)
    jacobian = np.stack([(split(parameters + np.eye(10)[i] * steps[i])
                          - split(parameters - np.eye(10)[i] * steps[i])) / (2 * steps[i])
                         for i in range(10)], axis=1)
    spread = jacobian @ covariance @ jacobian.T
    mass, _, inertia = split_parameter_vector(parameters)
    return {'mass_rel': float(np.sqrt(spread[0, 0]) / mass),
            'com_mm': 1e3 * float(np.sqrt(np.trace(spread[1:4, 1:4]))),
            'inertia_rel': float(np.sqrt(np.trace(spread[4:, 4:])) / np.linalg.norm(inertia))}
