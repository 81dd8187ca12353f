"""MuJoCo's passive viewer on a live run (needs a display)."""

from __future__ import annotations

import os
from typing import Any

from baxter_redundancy.errors import InputError

__all__ = ["open_viewer"]


def open_viewer(model: Any, data: Any) -> Any:
    """Open ``mujoco.viewer.launch_passive`` on ``model``/``data``; the caller syncs it after each step.

    Raises:
        InputError: no display (``DISPLAY`` / ``WAYLAND_DISPLAY`` unset): use ``--video`` instead.
    """
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InputError(
            "--viewer needs a display (DISPLAY or WAYLAND_DISPLAY is unset); use --video instead"
        )
    import mujoco.viewer

    return mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)
