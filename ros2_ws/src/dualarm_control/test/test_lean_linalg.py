"""The lean linear algebra (lean_linalg.py) gives numpy.linalg's bits and raises its errors."""

import numpy as np
from numpy.testing import assert_array_equal
import pytest

from dualarm_control import lean_linalg


def _matrices(seed, count=20):
    rng = np.random.default_rng(seed)
    for k in range(count):
        rows, columns = rng.integers(1, 40), rng.integers(1, 18)
        yield rng.normal(size=(rows, columns)) * 10.0 ** rng.uniform(-6, 6, columns), k


def _symmetric(rng, size):
    a = rng.normal(size=(size, size))
    return a @ a.T + size * np.eye(size)


def test_qr_r_is_numpys_to_the_bit_and_leaves_its_argument():
    for a, k in _matrices(0):
        a = a if k % 3 else a[::2]                    # a strided view too
        before, expected = a.copy(), np.linalg.qr(a, mode='r')
        assert_array_equal(lean_linalg.qr_r(a), expected)
        assert_array_equal(a, before)
        assert_array_equal(lean_linalg.qr_r(a.copy(), overwrite=True), expected)


def test_svd_inv_cholesky_eigh_are_numpys_to_the_bit():
    rng = np.random.default_rng(1)
    for a, _ in _matrices(2):
        for mine, theirs in zip(lean_linalg.svd(a), np.linalg.svd(a), strict=True):
            assert_array_equal(mine, theirs)
    for size in (1, 3, 4, 10, 16):
        a = _symmetric(rng, size)
        view = np.pad(a, 1)[1:-1, 1:-1]               # not contiguous
        for matrix in (a, view):
            assert_array_equal(lean_linalg.inv(matrix), np.linalg.inv(matrix))
            assert_array_equal(lean_linalg.cholesky(matrix), np.linalg.cholesky(matrix))
            assert_array_equal(lean_linalg.eigvalsh(matrix), np.linalg.eigvalsh(matrix))
            for mine, theirs in zip(lean_linalg.eigh(matrix), np.linalg.eigh(matrix),
                                    strict=True):
                assert_array_equal(mine, theirs)
            b = rng.normal(size=size)
            assert_array_equal(lean_linalg.solve(matrix, b), np.linalg.solve(matrix, b))


def test_the_same_errors_as_numpy():
    singular = np.zeros((4, 4))
    with pytest.raises(np.linalg.LinAlgError):
        lean_linalg.inv(singular)
    with pytest.raises(np.linalg.LinAlgError):
        lean_linalg.solve(singular, np.ones(4))
    with pytest.raises(np.linalg.LinAlgError):
        lean_linalg.cholesky(-np.eye(3))
    with pytest.raises(np.linalg.LinAlgError):
        lean_linalg.eigvalsh(np.full((3, 3), np.nan))
    with pytest.raises(np.linalg.LinAlgError):
        lean_linalg.svd(np.full((3, 2), np.nan))
