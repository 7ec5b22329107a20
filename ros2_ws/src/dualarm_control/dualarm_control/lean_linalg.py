"""numpy.linalg for the control step's small float64 systems, lean: the same bits.

The functions of :mod:`numpy.linalg` convert and check their arguments on every call, which
on a 6 x 6 system or the estimator's 16 x 16 factors costs about as much as LAPACK's work.
These call the same LAPACK drivers through the same numpy gufuncs with the same settings (so
the results are numpy.linalg's to the bit) and raise the same
:class:`numpy.linalg.LinAlgError`, for callers whose arguments are already float64 arrays of
matching shapes: ``solve`` (n, n) with (n,) or (n, k), ``lstsq`` (m, n) with (m,),
:func:`qr_r` and :func:`svd` (m, n), the others square. Where numpy has no
``numpy.linalg._umath_linalg`` (its private module), the public functions are used.
"""

from __future__ import annotations

import numpy as np
from numpy.linalg import LinAlgError
from numpy.typing import NDArray

try:    # numpy.linalg's own gufuncs (numpy >= 1.8); the public functions where absent
    from numpy.linalg import _umath_linalg
except ImportError:                                  # pragma: no cover
    _umath_linalg = None

__all__ = ['cholesky', 'eigh', 'eigvalsh', 'inv', 'lstsq', 'qr_r', 'solve', 'svd']

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

# the masks of the entries below the diagonal, by shape: triu's
_BELOW: dict[tuple[int, int], NDArray[np.bool_]] = {}
_EPS = float(np.finfo(np.float64).eps)


def _raiser(message: str):
    def raise_error(*_) -> None:
        raise LinAlgError(message)
    return raise_error


def _raising(raiser) -> np.errstate:
    """Return numpy.linalg's error state: a LAPACK failure calls ``raiser`` (LinAlgError)."""
    return np.errstate(call=raiser, invalid='call', over='ignore', divide='ignore',
                       under='ignore')


_QR_ERROR = _raiser('Incorrect argument found while performing QR factorization')
_SVD_ERROR = _raiser('SVD did not converge')
_EIGEN_ERROR = _raiser('Eigenvalues did not converge')
_SINGULAR = _raiser('Singular matrix')
_NOT_POSITIVE = _raiser('Matrix is not positive definite')
_LSTSQ_ERROR = _raiser('SVD did not converge in Linear Least Squares')


def qr_r(a: Matrix, overwrite: bool = False) -> Matrix:
    """Return R of a's QR, as ``numpy.linalg.qr(a, mode='r')``: (min(m, n), n).

    With ``overwrite``, ``a`` (C-contiguous, the caller's own) is the work space.
    """
    if _umath_linalg is None:                          # pragma: no cover
        return np.linalg.qr(a, mode='r')
    if not overwrite:
        a = a.astype(np.float64, copy=True)
    with _raising(_QR_ERROR):
        _umath_linalg.qr_r_raw(a, signature='d->d')
    m, n = a.shape
    top = a[:min(m, n)]
    below = _BELOW.get(top.shape)
    if below is None:
        below = _BELOW[top.shape] = np.tri(*top.shape, k=-1, dtype=bool)
    return np.where(below, np.zeros(1), top)


def svd(a: Matrix) -> tuple[Matrix, Vector, Matrix]:
    """Return u, s, vt of a's full SVD, as ``numpy.linalg.svd(a)``."""
    if _umath_linalg is None:                          # pragma: no cover
        return tuple(np.linalg.svd(a))
    with _raising(_SVD_ERROR):
        return _umath_linalg.svd_f(a, signature='d->ddd')


def inv(a: Matrix) -> Matrix:
    """Return a^-1, as ``numpy.linalg.inv(a)``."""
    if _umath_linalg is None:                          # pragma: no cover
        return np.linalg.inv(a)
    with _raising(_SINGULAR):
        return _umath_linalg.inv(a, signature='d->d')


def cholesky(a: Matrix) -> Matrix:
    """Return the lower Cholesky factor of a, as ``numpy.linalg.cholesky(a)``."""
    if _umath_linalg is None:                          # pragma: no cover
        return np.linalg.cholesky(a)
    with _raising(_NOT_POSITIVE):
        return _umath_linalg.cholesky_lo(a, signature='d->d')


def eigvalsh(a: Matrix) -> Vector:
    """Return a symmetric a's eigenvalues, ascending, as ``numpy.linalg.eigvalsh(a)``."""
    if _umath_linalg is None:                          # pragma: no cover
        return np.linalg.eigvalsh(a)
    with _raising(_EIGEN_ERROR):
        return _umath_linalg.eigvalsh_lo(a, signature='d->d')


def eigh(a: Matrix) -> tuple[Vector, Matrix]:
    """Return a symmetric a's eigenvalues, ascending, and eigenvectors, as numpy.linalg.eigh."""
    if _umath_linalg is None:                          # pragma: no cover
        return tuple(np.linalg.eigh(a))
    with _raising(_EIGEN_ERROR):
        return _umath_linalg.eigh_lo(a, signature='d->dd')


def solve(a: Matrix, b: Vector | Matrix) -> Vector | Matrix:
    """Return x with a x = b (LAPACK gesv), as :func:`numpy.linalg.solve`."""
    if _umath_linalg is None:                          # pragma: no cover
        return np.linalg.solve(a, b)
    gufunc = _umath_linalg.solve1 if b.ndim == 1 else _umath_linalg.solve
    with _raising(_SINGULAR):
        return gufunc(a, b, signature='dd->d')


def lstsq(a: Matrix, b: Vector) -> Vector:
    """Return the least-squares x of a x = b (LAPACK gelsd), ``np.linalg.lstsq(a, b)[0]``.

    With numpy's default cut-off ``rcond = eps max(m, n)``; ``b`` (m,).
    """
    if _umath_linalg is None:                          # pragma: no cover
        return np.linalg.lstsq(a, b, rcond=None)[0]
    m, n = a.shape
    rcond = _EPS * max(m, n)
    with _raising(_LSTSQ_ERROR):
        x = _umath_linalg.lstsq(a, b[:, None], rcond, signature='ddd->ddid')[0]
    return x[:, 0]

