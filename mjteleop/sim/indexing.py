"""Index arrays of consecutive entries as slices, so reading through them is a view and not a gathered copy."""

from __future__ import annotations

import numpy as np


def as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """Consecutive non-negative ``indices`` as a slice; any others as an index array."""
    indices = np.asarray(indices, dtype=np.intp)
    if indices.size and indices[0] >= 0 and np.array_equal(indices, np.arange(indices[0], indices[0] + indices.size)):
        return slice(int(indices[0]), int(indices[0]) + indices.size)
    return indices


def view(array: np.ndarray, indices: np.ndarray) -> np.ndarray | None:
    """``array[indices]`` as a view when ``indices`` are consecutive, else None."""
    where = as_slice(indices)
    return array[where] if isinstance(where, slice) else None
