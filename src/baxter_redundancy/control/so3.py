"""Rotation log and exp maps (batched wrappers of the compiled kernels).

Example:
    >>> import numpy as np
    >>> from baxter_redundancy.control import so3_exp, so3_log
    >>> phi = np.array([0.1, -0.2, 0.3])
    >>> bool(np.allclose(so3_log(so3_exp(phi)), phi))
    True
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control import _kernels as K
from baxter_redundancy.errors import InputError


def so3_log(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation vectors (..., 3) (axis times angle in [0, pi]) of rotations (..., 3, 3)."""
    A = np.asarray(R, dtype=np.float64)
    if A.shape[-2:] != (3, 3) or not np.isfinite(A).all():
        raise InputError(f"rotations must be finite (..., 3, 3), got shape {A.shape}")
    flat = np.ascontiguousarray(A.reshape(-1, 3, 3))
    out = np.empty((flat.shape[0], 3))
    K.so3_log_many(flat, out)
    return out.reshape(A.shape[:-2] + (3,))


def so3_exp(phi: ArrayLike) -> NDArray[np.float64]:
    """Rotations (..., 3, 3) of rotation vectors (..., 3) (Rodrigues)."""
    v = np.asarray(phi, dtype=np.float64)
    if v.shape[-1:] != (3,) or not np.isfinite(v).all():
        raise InputError(f"rotation vectors must be finite (..., 3), got shape {v.shape}")
    flat = np.ascontiguousarray(v.reshape(-1, 3))
    out = np.empty((flat.shape[0], 3, 3))
    K.so3_exp_many(flat, out)
    return out.reshape(v.shape[:-1] + (3, 3))
