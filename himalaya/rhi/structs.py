"""numpy structured dtypes for GPU structs with explicit offsets (pure, loader-free)."""

from __future__ import annotations

import numpy as np


def struct_dtype(fields: list[tuple[str, object, int]], size: int) -> np.dtype:
    """A dtype from (name, format, byte offset) triples and the struct's size in bytes."""
    return np.dtype({
        "names": [f[0] for f in fields],
        "formats": [f[1] for f in fields],
        "offsets": [f[2] for f in fields],
        "itemsize": size,
    })
