"""Deprecated: Baxter's numbers moved to :mod:`baxter_redundancy.robots.baxter.data`.

This module re-exports every name of :mod:`baxter_redundancy.robots.baxter.data` and warns
(``DeprecationWarning``) when first imported. Read Baxter's robot-level facts (body shapes, command
timeout, poses) from :data:`baxter_redundancy.robots.baxter.ROBOT` (or
``robots.description.robot("baxter")``) and each arm's from its :class:`~baxter_redundancy.robots.Arm`.
"""

from __future__ import annotations

import types
import warnings
from typing import Any

from baxter_redundancy.robots.baxter import data as _data

# ``from baxter_redundancy.robots.baxter_data import *`` imports Baxter's numbers as before (a module
# with only __getattr__ would give nothing): every public name of the data module but its imports
__all__ = [
    n
    for n, v in vars(_data).items()
    if not n.startswith("_") and not isinstance(v, types.ModuleType) and n != "annotations"
]

warnings.warn(
    "baxter_redundancy.robots.baxter_data is deprecated: use baxter_redundancy.robots.baxter.data, "
    "or the descriptions (robots.baxter.ROBOT, the Arm)",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    try:
        return getattr(_data, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(n for n in vars(_data) if not n.startswith("_"))
