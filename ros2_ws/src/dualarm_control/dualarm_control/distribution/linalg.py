"""numpy.linalg's ``solve`` and ``lstsq`` for the control step's small systems, lean.

:func:`numpy.linalg.solve` and :func:`numpy.linalg.lstsq` convert and check their
arguments on every call, which on a 6 x 6 system costs more than LAPACK's work. These call
the same LAPACK drivers through the same numpy gufuncs with the same settings (so the
results are those of numpy.linalg to the bit) and raise the same
:class:`numpy.linalg.LinAlgError`, for callers whose arguments are already float64 arrays
of matching shapes: ``a`` (n, n) or (m, n), ``b`` (n,) or (n, k).
"""

from __future__ import annotations

import numpy as np
from numpy.linalg import LinAlgError
from numpy.typing import NDArray

try:    # numpy.linalg's own gufuncs (numpy >= 1.8); the public functions where absent
    from numpy.linalg import _umath_linalg
except ImportError:                                  # pragma: no cover
    _umath_linalg = None

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def _singular(*_) -> None:
    raise LinAlgError('Singular matrix')


def _no_convergence(*_) -> None:
    raise LinAlgError('SVD did not converge in Linear Least Squares')


def solve(a: Matrix, b: Vector | Matrix) -> Vector | Matrix:
    """Return x with a x = b (LAPACK gesv), as :func:`numpy.linalg.solve`."""
    if _umath_linalg is None:                          # pragma: no cover
        return np.linalg.solve(a, b)
    gufunc = _umath_linalg.solve1 if b.ndim == 1 else _umath_linalg.solve
    with np.errstate(call=_singular, invalid='call', over='ignore', divide='ignore',
                     under='ignore'):
        return gufunc(a, b, signature='dd->d')


def lstsq(a: Matrix, b: Vector) -> Vector:
    """Return the least-squares x of a x = b (LAPACK gelsd), ``np.linalg.lstsq(a, b)[0]``.

    With numpy's default cut-off ``rcond = eps max(m, n)``; ``b`` (m,).
    """
    if _umath_linalg is None:                          # pragma: no cover
        return np.linalg.lstsq(a, b, rcond=None)[0]
    m, n = a.shape
    rcond = _EPS * max(m, n)
    with np.errstate(call=_no_convergence, invalid='call', over='ignore', divide='ignore',
                     under='ignore'):
        x = _umath_linalg.lstsq(a, b[:, None], rcond, signature='ddd->ddid')[0]
    return x[:, 0]


_EPS = float(np.finfo(np.float64).eps)
