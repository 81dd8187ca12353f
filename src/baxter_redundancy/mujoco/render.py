"""Off-screen rendering of the MuJoCo model (EGL or OSMesa, no display needed): stills and MP4 video.

MuJoCo picks its OpenGL platform from ``MUJOCO_GL`` when ``mujoco`` is first imported.
:func:`configure_gl` (called by this package before it imports ``mujoco``) sets it when it is not
set and there is no display: ``egl`` when libEGL and libOpenGL are found, else ``osmesa`` when
libOSMesa is. :func:`check_gl` names the Debian package that is missing (``libegl1`` and
``libgl1`` for EGL, ``libosmesa6`` for OSMesa).
"""

from __future__ import annotations

import ctypes.util
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.errors import BaxterRedundancyError, InputError

__all__ = [
    "LIBRARIES",
    "RenderingUnavailable",
    "VideoRecorder",
    "check_gl",
    "check_gl_variable",
    "configure_gl",
    "display_problem",
    "render_still",
]

# library -> the Debian 12 package that ships it
LIBRARIES = {
    "egl": (("EGL", "libegl1"), ("OpenGL", "libopengl0"), ("GL", "libgl1")),
    "osmesa": (("OSMesa", "libosmesa6"),),
}


class RenderingUnavailable(BaxterRedundancyError, RuntimeError):
    """Off-screen rendering cannot start: a system library is missing (the message names its package)."""


def _display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


# MUJOCO_GL values `import mujoco` accepts on Linux (any other value makes the import raise), by use
GL_DISPLAY = ("glfw", "glx", "enable", "enabled", "on", "true", "1")  # a window system: needs a display
GL_OFFSCREEN = ("egl", "osmesa")  # off-screen, no display needed
GL_OFF = ("disable", "disabled", "off", "false", "0")  # rendering switched off


def _gl_variable() -> str:
    return (os.environ.get("MUJOCO_GL") or "").lower().strip()


def check_gl_variable() -> None:
    """Refuse a ``MUJOCO_GL`` that ``import mujoco`` would refuse (a RuntimeError, a traceback).

    Call before ``mujoco`` is imported (any use of the MuJoCo backend).

    Raises:
        RenderingUnavailable: naming the value and the values MuJoCo accepts.
    """
    gl = _gl_variable()
    if gl and gl not in (*GL_DISPLAY, *GL_OFFSCREEN, *GL_OFF):
        raise RenderingUnavailable(
            f"MUJOCO_GL={os.environ.get('MUJOCO_GL')!r} is not an OpenGL platform of MuJoCo: set it to egl or "
            "osmesa (off-screen), glfw (a display) or disable, or unset it"
        )


def _x_display_answers(name: str) -> str | None:
    """None when the X display ``name`` accepts a connection (XOpenDisplay) and has OpenGL (the GLX
    extension, which GLFW needs for a window), else why not."""
    lib = ctypes.util.find_library("X11")
    if lib is None:
        return "libX11 is not found (Debian package libx11-6)"
    try:
        x11 = ctypes.CDLL(lib)
        x11.XOpenDisplay.restype = ctypes.c_void_p
        x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
        x11.XQueryExtension.argtypes = [ctypes.c_void_p, ctypes.c_char_p, *[ctypes.POINTER(ctypes.c_int)] * 3]
        handle = x11.XOpenDisplay(os.fsencode(name))
    except (OSError, AttributeError) as exc:
        return f"libX11 cannot be used ({exc})"
    if not handle:
        return f"the X display DISPLAY={name!r} does not answer (no X server there, or access refused)"
    try:
        codes = [ctypes.c_int() for _ in range(3)]
        glx = x11.XQueryExtension(handle, b"GLX", *map(ctypes.byref, codes))
    finally:
        x11.XCloseDisplay(handle)
    if not glx:
        return f"the X display DISPLAY={name!r} has no OpenGL (no GLX extension), so no window can render"
    return None


def _wayland_answers(name: str) -> str | None:
    """None when the Wayland socket ``name`` (absolute, or in $XDG_RUNTIME_DIR) accepts a connection."""
    import socket

    path = name if os.path.isabs(name) else os.path.join(os.environ.get("XDG_RUNTIME_DIR") or "", name)
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            s.settimeout(2.0)
            s.connect(path)
    except OSError as exc:
        return f"the Wayland display WAYLAND_DISPLAY={name!r} does not answer ({exc.strerror or exc})"
    return None


def display_problem() -> str | None:
    """Why no window can open here (None: ``DISPLAY`` or ``WAYLAND_DISPLAY`` answers).

    A display that is named but gone (a stale ``DISPLAY`` after an ``ssh -X`` session, a stopped
    Xvfb) is found here, by connecting to it, before MuJoCo's GLFW fails on it: GLFW's failure
    in MuJoCo's viewer ends the process from C (status 1, a ``MUJOCO_LOG.TXT`` in the current
    folder) and in off-screen rendering raises a FatalError.
    """
    x, wl = os.environ.get("DISPLAY"), os.environ.get("WAYLAND_DISPLAY")
    if not (x or wl):
        return "no display: DISPLAY and WAYLAND_DISPLAY are unset"
    why = []
    for name, probe in ((x, _x_display_answers), (wl, _wayland_answers)):
        if name:
            problem = probe(name)
            if problem is None:
                return None
            why.append(problem)
    return "; ".join(why)


def missing(platform: str) -> list[str]:
    """The Debian packages of ``platform``'s libraries that are not found (empty: all there)."""
    return [pkg for lib, pkg in LIBRARIES.get(platform, ()) if ctypes.util.find_library(lib) is None]


def configure_gl() -> str | None:
    """Set ``MUJOCO_GL`` for off-screen rendering if it is unset and there is no display.

    Returns the platform in force (``"egl"``, ``"osmesa"``, another value the user set, or None:
    a display's default, or nothing usable found). Call before ``mujoco`` is imported.

    Raises:
        RenderingUnavailable: ``MUJOCO_GL`` holds a value ``import mujoco`` would refuse with a
            RuntimeError (:func:`check_gl_variable`); raised by importing this package, before
            ``mujoco`` is.
    """
    check_gl_variable()
    gl = os.environ.get("MUJOCO_GL")
    if gl:
        return gl.lower()
    if _display():
        return None
    for platform in ("egl", "osmesa"):
        if not missing(platform):
            os.environ["MUJOCO_GL"] = platform
            return platform
    return None


def check_gl() -> str:
    """The OpenGL platform off-screen rendering will use (``"egl"``, ``"osmesa"`` or ``"glfw"``).

    ``MUJOCO_GL`` if set; else ``glfw`` with a display that answers; else EGL, or OSMesa if EGL
    is missing (a stale ``DISPLAY`` is passed over: off-screen rendering needs no display).

    Raises:
        RenderingUnavailable: the platform's system libraries are missing (the message names the
            Debian packages), no display and neither EGL nor OSMesa is found, ``MUJOCO_GL`` is not
            a platform of MuJoCo or switches rendering off, or it asks for a display (glfw) that
            does not answer.
    """
    check_gl_variable()
    gl = _gl_variable()
    if gl in GL_OFF:
        raise RenderingUnavailable(
            f"MUJOCO_GL={os.environ.get('MUJOCO_GL')!r} switches MuJoCo's rendering off; --video needs it: "
            "set MUJOCO_GL=egl (or osmesa), or unset it"
        )
    if gl in GL_DISPLAY:
        problem = display_problem()
        if problem is not None:
            raise RenderingUnavailable(
                f"MUJOCO_GL={os.environ.get('MUJOCO_GL')!r} renders through a display, and {problem}; "
                "set MUJOCO_GL=egl (or osmesa) for off-screen rendering"
            )
        return "glfw"
    if not gl:
        if _display() and display_problem() is None:
            return "glfw"
        gl = next((p for p in ("egl", "osmesa") if not missing(p)), "")
    if gl in LIBRARIES:
        need = missing(gl)
        if need:
            raise RenderingUnavailable(
                f"MUJOCO_GL={gl}: missing system libraries; install the Debian package(s) {' '.join(need)} "
                f"(apt-get install {' '.join(need)})"
            )
        return gl
    raise RenderingUnavailable(
        "no display and no off-screen OpenGL found: install libegl1 libgl1 (EGL) or libosmesa6 (OSMesa) "
        "(apt-get install libegl1 libgl1 libosmesa6), or set MUJOCO_GL"
    )


def _context_class(platform: str) -> Any:
    """MuJoCo's GLContext class of ``platform`` (independent of the one ``import mujoco`` chose)."""
    if platform == "egl":
        from mujoco.egl import GLContext
    elif platform == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        from mujoco.glfw import GLContext
    return GLContext


class _Renderer:
    """Off-screen rendering of a model from its ``front`` camera (no shadows or reflections: faster).

    Its own OpenGL context of the platform :func:`check_gl` picks, so it works whichever platform
    ``import mujoco`` chose.
    """

    def __init__(self, model: Any, width: int, height: int, camera: str = "front") -> None:
        import mujoco

        self._mj = mujoco
        self.model = model
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise RenderingUnavailable(
                f"frame {width}x{height} is larger than the model's off-screen buffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}"
            )
        self.ctx = _context_class(check_gl())(width, height)
        self.ctx.make_current()
        self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.mjr)
        self.scene = mujoco.MjvScene(model, maxgeom=2000)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = model.camera(camera).id
        self.option = mujoco.MjvOption()
        self.option.geomgroup[:] = 1  # every group: arms 1, obstacles 2, body 3
        self.pert = mujoco.MjvPerturb()
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.buf = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: Any) -> NDArray[np.uint8]:
        mj = self._mj
        self.ctx.make_current()
        mj.mjv_updateScene(
            self.model, data, self.option, self.pert, self.cam, mj.mjtCatBit.mjCAT_ALL, self.scene
        )
        mj.mjr_render(self.rect, self.scene, self.mjr)
        mj.mjr_readPixels(self.buf, None, self.rect, self.mjr)
        return np.flipud(self.buf).copy()

    def close(self) -> None:
        self.mjr.free()
        self.ctx.free()


def render_still(
    model: Any, data: Any, path: str | os.PathLike[str] | None = None, width: int = 640, height: int = 480
) -> NDArray[np.uint8]:
    """Render the state ``data`` from the ``front`` camera; write a PNG to ``path`` (atomically) if given.

    Returns the image (height, width, 3) uint8.

    Raises:
        RenderingUnavailable: see :func:`check_gl`.
    """
    r = _Renderer(model, width, height)
    try:
        img = r.render(data)
    finally:
        r.close()
    if path is not None:
        import imageio.v3 as iio

        from baxter_redundancy._io import atomic_write_bytes

        atomic_write_bytes(Path(path), iio.imwrite("<bytes>", img, extension=".png"))
    return img


class VideoRecorder:
    """Frames of a run into an MP4 (H.264 by the ffmpeg of the imageio-ffmpeg wheel).

    Written to a temporary beside ``path`` and renamed by :meth:`close`, so an interrupted run
    leaves no half-written video.

    Args:
        path: the MP4 file.
        fps: frames per second of robot time.
        width, height: the frame size (pixels).

    Raises:
        InputError: ``path`` is a folder, or its folder does not exist (checked here, before the run,
            not when the finished video is renamed into place).
    """

    def __init__(
        self, path: str | os.PathLike[str], fps: float = 30.0, width: int = 640, height: int = 480
    ) -> None:
        from baxter_redundancy._io import _tmp_name

        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"video {self.path}: is a folder; give the path of the MP4 file to write")
        if not self.path.parent.is_dir():
            raise InputError(f"video {self.path}: the folder {self.path.parent} does not exist")
        self.fps = float(fps)
        self.width, self.height = int(width), int(height)
        self._tmp = self.path.with_name(_tmp_name(self.path.name, "tmp"))
        self._renderer: _Renderer | None = None
        self._writer: Any = None
        self.frames = 0
        self.render_seconds = 0.0  # wall time spent rendering

    def frame(self, model: Any, data: Any) -> None:
        """Render and append one frame of ``data``."""
        import time

        if self._renderer is None:
            import imageio_ffmpeg

            self._renderer = _Renderer(model, self.width, self.height)
            self._writer = imageio_ffmpeg.write_frames(
                str(self._tmp),
                (self.width, self.height),
                fps=self.fps,
                codec="libx264",
                pix_fmt_out="yuv420p",
                macro_block_size=16,
                output_params=["-f", "mp4"],  # the temporary's name has no .mp4 suffix
            )
            self._writer.send(None)  # start ffmpeg
        t0 = time.perf_counter()
        img = self._renderer.render(data)
        self.render_seconds += time.perf_counter() - t0
        self._writer.send(np.ascontiguousarray(img))
        self.frames += 1

    def close(self) -> Path | None:
        """Finish the file (renamed into place); None when no frame was recorded."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._writer is None:
            return None
        self._writer.close()
        self._writer = None
        try:
            os.replace(self._tmp, self.path)
        except BaseException:  # (the place changed during the run): no temporary is left behind
            self._tmp.unlink(missing_ok=True)
            raise
        return self.path

    def abort(self) -> None:
        """Drop the partial video."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        self._tmp.unlink(missing_ok=True)
