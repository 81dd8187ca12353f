"""The installed version of baxter-redundancy (bottom layer: imports nothing of the package)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("baxter-redundancy")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"
