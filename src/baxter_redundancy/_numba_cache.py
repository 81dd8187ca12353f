"""Keep numba's on-disk cache honest across modules.

numba keys a cached kernel on its own source file only. A kernel that calls (and
so compiles in) kernels of another module keeps stale machine code when only that
other module changes. Kernel modules that call across modules run
:func:`drop_stale` at import: their cache files older than any dependency's source
are deleted, and numba recompiles them on first use. (Only a source checkout ever
sees this: an installed release has matching files.)
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType


def drop_stale(module_file: str, *dependencies: ModuleType) -> None:
    """Delete the numba cache files of ``module_file`` older than any dependency's source."""
    try:
        newest = max(Path(str(m.__file__)).stat().st_mtime for m in dependencies)
        here = Path(module_file)
        for f in (here.parent / "__pycache__").glob(f"{here.stem}.*.nb[ic]"):
            if f.stat().st_mtime < newest:
                f.unlink(missing_ok=True)
    except OSError:  # pragma: no cover - read-only install or a concurrent clean-up
        pass
