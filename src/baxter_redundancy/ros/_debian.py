"""Debian's ROS 1 (``python3-rospy`` and friends) made importable from any Python 3.11, without shadowing.

Debian 12 packages ROS 1 Noetic's Python libraries as pure Python for its Python 3.11, in
``/usr/lib/python3/dist-packages``. A virtual environment does not see that folder. Putting it on
``sys.path`` would let every Debian package there (numpy, PIL, cryptography, ...) stand in for
a missing or optional one of the environment, so it is not put there: a finder appended at the
*end* of ``sys.meta_path`` serves only the named ROS packages (and the few pure-Python libraries
they import) from that folder, and only when the environment has none of its own. An environment
package of the same name always wins.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
from types import ModuleType
from typing import Any

from baxter_redundancy.errors import BaxterRedundancyError

#: Where Debian installs the Python packages of its ``python3-*`` debs ($BAXTER_ROS_DIST_PACKAGES overrides).
DIST_PACKAGES = "/usr/lib/python3/dist-packages"
#: The Debian packages that give a ROS 1 master and rospy (Debian 12 "bookworm").
DEBIAN_PACKAGES = ("ros-core", "python3-rospy", "python3-genpy", "python3-std-msgs", "python3-sensor-msgs")
#: Top-level modules served from Debian's folder when the environment lacks them: rospy and what it
#: imports (found by importing rospy, genpy.generator, std_msgs and sensor_msgs with Debian's python3).
SERVED = frozenset(
    {
        "rospy",
        "rosgraph",
        "rosgraph_msgs",
        "roslib",
        "roscpp",
        "rospkg",
        "catkin",
        "catkin_pkg",
        "genmsg",
        "genpy",
        "std_msgs",
        "sensor_msgs",
        "geometry_msgs",
        "trajectory_msgs",  # (the joint trajectory action: python3-trajectory-msgs)
        "actionlib_msgs",  # (python3-actionlib-msgs)
        "yaml",
        "_yaml",
        "pyparsing",
        "dateutil",
        "docutils",
        "distro",
        "netifaces",
    }
)


class RosUnavailableError(BaxterRedundancyError, ImportError):
    """ROS 1's Python libraries (rospy, genpy) cannot be imported: names the Debian packages to install."""


def dist_packages() -> str:
    """The folder of Debian's Python packages ($BAXTER_ROS_DIST_PACKAGES, else :data:`DIST_PACKAGES`)."""
    return os.environ.get("BAXTER_ROS_DIST_PACKAGES", DIST_PACKAGES)


class _DebianFinder(importlib.abc.MetaPathFinder):
    """Finds the :data:`SERVED` top-level modules in Debian's folder (consulted last)."""

    def __init__(self, folder: str) -> None:
        self.folder = folder

    def find_spec(self, fullname: str, path: Any = None, target: ModuleType | None = None) -> Any:
        if "." in fullname or fullname not in SERVED:
            return None  # submodules are found through their package's __path__
        return importlib.machinery.PathFinder.find_spec(fullname, [self.folder])


def install_finder() -> None:
    """Append the finder for Debian's ROS packages to ``sys.meta_path`` (once; idempotent)."""
    folder = dist_packages()
    for f in sys.meta_path:
        if isinstance(f, _DebianFinder):
            f.folder = folder
            return
    sys.meta_path.append(_DebianFinder(folder))


def _hint(missing: str) -> str:
    return (
        f"cannot import {missing} (ROS 1's Python libraries); on Debian 12 install them with "
        f"`sudo apt-get install {' '.join(DEBIAN_PACKAGES)}` (looked in the environment and in "
        f"{dist_packages()}; set BAXTER_ROS_DIST_PACKAGES to another folder), or use the rosbridge "
        "transport (`pip install baxter-redundancy[ros]`)"
    )


def missing() -> str | None:
    """None when rospy, genpy, std_msgs and sensor_msgs can be imported, else why not (one line)."""
    install_finder()
    for name in ("rospy", "genpy", "genmsg", "std_msgs", "sensor_msgs"):
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            return _hint(name)
    return None


def import_ros(name: str) -> ModuleType:
    """Import ``name`` (e.g. ``"rospy"``) from the environment or Debian's folder.

    Raises:
        RosUnavailableError: it cannot be imported; the message names the Debian packages to install.
    """
    install_finder()
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise RosUnavailableError(_hint(f"{name} ({exc})")) from None
