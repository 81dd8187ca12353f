"""A robot backend: any arm in the MuJoCo physics engine (issues 11, 19), behind the Robot protocol.

* :mod:`.model`: the model built in code with ``mujoco.MjSpec`` from the package's Baxter data, or
  from any arm's description (its chain, its URDF's inertials and damping, its capsule model).
* :mod:`.robot`: :class:`MujocoRobot`, joint-velocity mode under physics, contacts as events;
  :mod:`.baxter`: :class:`MujocoBaxter`, the same with Baxter's arms, body and rules.
* :mod:`.render`: off-screen stills and MP4 video (EGL or OSMesa); :mod:`.viewer`: the live viewer.

It imports neither ``control`` nor ``loop`` (the closed loop sits above the backends). Off-screen
rendering needs ``MUJOCO_GL`` set before ``mujoco`` is imported: it is set here first.
"""

from baxter_redundancy.mujoco.render import configure_gl

configure_gl()  # before the first `import mujoco` below

from baxter_redundancy.mujoco.baxter import MujocoBaxter  # noqa: E402
from baxter_redundancy.mujoco.model import Servo, Sphere, build_model  # noqa: E402
from baxter_redundancy.mujoco.robot import SERVO_MARGIN, Contact, MujocoRobot, StartContactError  # noqa: E402

__all__ = [
    "SERVO_MARGIN",
    "Contact",
    "MujocoBaxter",
    "MujocoRobot",
    "Servo",
    "Sphere",
    "StartContactError",
    "build_model",
    "configure_gl",
]
