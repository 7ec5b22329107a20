"""Check the distribution's arguments: finite numeric arrays of a shape, one entry per arm."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vector = NDArray[np.float64]


def _pair(values: Sequence, name: str) -> Sequence:
    if isinstance(values, (str, bytes)) or not hasattr(values, '__len__') \
            or len(values) != 2:
        raise ValueError(f'{name} must hold one entry per arm (two), got {values!r}')
    return values


def _array(value: ArrayLike, shape: tuple[int | None, ...], name: str) -> Vector:
    """Return ``value`` as a finite float64 array of ``shape`` (None: any length)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f'{name} must be numeric, got {value!r}') from error
    if array.shape != shape and (array.ndim != len(shape) or any(   # != : the common case
            want is not None and have != want for have, want in zip(array.shape, shape,
                                                                    strict=True))):
        want = tuple('n' if s is None else s for s in shape)
        raise ValueError(f'{name} must have shape {want}, got {array.shape}')
    if array.size == 0 and None in shape:
        raise ValueError(f'{name} must not be empty')
    if not np.isfinite(array).all():
        raise ValueError(f'{name} must be finite, got {array}')
    return array


def _positive(array: Vector, name: str) -> Vector:
    if not np.all(array > 0):
        raise ValueError(f'{name} must be > 0, got {array}')
    return array
