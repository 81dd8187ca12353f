"""A small URDF reader: the serial chain between two links, as a :class:`SerialChain`.

Why a reader of our own (about 200 lines of ElementTree) rather than yourdfpy or pinocchio:
the chain needs only ``<joint>`` elements (type, origin, axis, limit, mimic) and link names;
yourdfpy would pull trimesh and networkx into the core install and parses every link's
geometry, pinocchio is a compiled dependency of ~100 MB. Both stay what no one here wrote:
the test oracles (``tests/test_arms.py`` compares FK and Jacobians with each on the same file).

Conventions (the URDF specification, wiki.ros.org/urdf/XML/joint): a joint's ``<origin xyz rpy>``
places its frame in the parent link's frame, ``R = Rz(yaw) Ry(pitch) Rx(roll)``; the child link
turns about ``<axis xyz>`` (in the joint frame, default x). A chain joint i becomes one
placement ``P_i = (fixed joints before it) origin_i R_i`` with ``R_i`` the rotation that takes
z onto the joint axis (the minimal one; exact for the principal axes), so that frame {i} turns
about its own z. The URDF child link frame is then ``frame_i R_i^T``; the next placement and the
tool start with ``R_i^T``.

Example:
    >>> from baxter_redundancy.robots import urdf
    >>> text = '''<robot name="two"><link name="a"/><link name="b"/><link name="c"/>
    ...   <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    ...     <axis xyz="0 1 0"/><limit lower="-1" upper="1" velocity="2" effort="3"/></joint>
    ...   <joint name="j2" type="continuous"><parent link="b"/><child link="c"/>
    ...     <origin xyz="0 0 0.5"/></joint></robot>'''
    >>> model = urdf.parse(text)
    >>> [j.name for j in model.path("a", "c")]
    ['j1', 'j2']
    >>> spec = urdf.chain_spec(model, "a", "c")
    >>> spec.lower.tolist(), spec.velocity.tolist()
    ([-1.0, -6.283185307179586], [2.0, inf])
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.chain import SerialChain

__all__ = [
    "CONTINUOUS_LIMIT",
    "ChainDynamics",
    "ChainSpec",
    "Inertial",
    "Joint",
    "Model",
    "arm_from_urdf",
    "chain_dynamics",
    "chain_spec",
    "expand_xacro",
    "parse",
    "read",
]

CONTINUOUS_LIMIT = 2.0 * math.pi
"""Position limit (rad) given to a continuous joint: +-2 pi, one turn either way, so every angle is
reachable and a controller can unwind. (The chain needs finite limits: the search grid, IK restarts
and the joint-limit objectives all read them.)"""

_MOVABLE = ("revolute", "continuous")
_KNOWN = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


@dataclass(frozen=True)
class Joint:
    """One ``<joint>`` of a URDF, as read (SI units: m, rad, rad/s, N m).

    Attributes:
        name, type, parent, child: as in the file.
        origin: the joint frame in the parent link's frame (4, 4).
        axis: the unit joint axis in the joint frame (3,).
        lower, upper, velocity, effort: the ``<limit>`` attributes (None where absent).
        mimic: the joint this one mimics, or None.
        damping: the ``<dynamics damping>`` (N m s/rad), 0 where absent.
    """

    name: str
    type: str
    parent: str
    child: str
    origin: NDArray[np.float64]
    axis: NDArray[np.float64]
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None
    mimic: str | None
    damping: float = 0.0


@dataclass(frozen=True)
class Inertial:
    """A rigid body's mass properties in some frame.

    Attributes:
        mass: (kg), >= 0.
        com: the centre of mass (m), (3,).
        inertia: the inertia tensor about the centre of mass, in the frame's axes (kg m^2), (3, 3).
    """

    mass: float
    com: NDArray[np.float64]
    inertia: NDArray[np.float64]

    def moved(self, T: NDArray[np.float64]) -> Inertial:
        """The same body seen from a frame in which this one sits at ``T`` (4, 4)."""
        R = T[:3, :3]
        return Inertial(self.mass, R @ self.com + T[:3, 3], R @ self.inertia @ R.T)


def combine(parts: list[Inertial]) -> Inertial:
    """The inertial of rigidly joined bodies, all in one frame (parallel axes); zero mass if none."""
    M = float(sum(p.mass for p in parts))
    if M <= 0.0:
        return Inertial(0.0, np.zeros(3), np.zeros((3, 3)))
    c = sum(p.mass * p.com for p in parts) / M
    I = np.zeros((3, 3))
    for p in parts:
        r = p.com - c
        I += p.inertia + p.mass * (r @ r * np.eye(3) - np.outer(r, r))
    return Inertial(M, np.asarray(c, dtype=np.float64), I)


@dataclass(frozen=True)
class Model:
    """The links and joints of a URDF (``<robot>``'s direct children only).

    Attributes:
        name: the robot's name.
        links: the link names.
        joints: the joints by name.
        inertials: each link's ``<inertial>`` in the link's own frame (links without one are absent).
    """

    name: str
    links: tuple[str, ...]
    joints: Mapping[str, Joint]
    inertials: Mapping[str, Inertial] = field(default_factory=dict)

    def path(self, base_link: str, tip_link: str) -> list[Joint]:
        """The joints from ``base_link`` down to ``tip_link``, in order.

        Raises:
            InputError: an unknown link, or ``tip_link`` not below ``base_link``.
        """
        for what, link in (("base_link", base_link), ("tip_link", tip_link)):
            if link not in self.links:
                near = ", ".join(sorted(self.links)[:12])
                raise InputError(
                    f"{what} {link!r} is not a link of URDF robot {self.name!r} (links: {near} ...)"
                )
        by_child = {j.child: j for j in self.joints.values()}
        out: list[Joint] = []
        link = tip_link
        while link != base_link:
            j = by_child.get(link)
            if j is None or len(out) > len(self.joints):  # the root, or a cycle (not a tree)
                raise InputError(
                    f"tip_link {tip_link!r} is not below base_link {base_link!r} in {self.name!r}"
                )
            out.append(j)
            link = j.parent
        return out[::-1]


# The largest joint offset read (m): no arm's link is a kilometre long, and an offset near 1e308
# would overflow the kinematics to inf far from the file that caused it.
MAX_OFFSET = 1000.0
# The largest URDF (or expanded xacro) read (bytes): a 7-joint arm's description is tens of kB
# (Baxter's whole robot 60 kB); beyond this, parsing would take memory by the gigabyte.
MAX_URDF_BYTES = 16 * 2**20


def _floats(text: str | None, n: int, default: tuple[float, ...], what: str) -> NDArray[np.float64]:
    if text is None:
        return np.array(default, dtype=np.float64)
    try:
        v = np.array([float(x) for x in text.split()], dtype=np.float64)
    except ValueError:
        raise InputError(f"{what}: expected {n} numbers, got {text!r}") from None
    if v.shape != (n,) or not np.isfinite(v).all():
        raise InputError(f"{what}: expected {n} finite numbers, got {text!r}")
    return v


def rpy_matrix(rpy: ArrayLike) -> NDArray[np.float64]:
    """The URDF rotation of fixed-axis roll, pitch, yaw (rad): ``Rz(yaw) Ry(pitch) Rx(roll)``, (3, 3)."""
    r, p, y = (float(v) for v in np.asarray(rpy, dtype=np.float64))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def z_onto(axis: NDArray[np.float64]) -> NDArray[np.float64]:
    """The minimal rotation (3, 3) that takes z onto the unit vector ``axis``; exact for +-x, +-y, +-z."""
    a = np.asarray(axis, dtype=np.float64)
    c = float(a[2])
    if c > 1.0 - 1e-15:
        return np.eye(3)
    if c < -1.0 + 1e-15:  # z -> -z: a half turn about x
        return np.diag([1.0, -1.0, -1.0])
    v = np.array([-a[1], a[0], 0.0])  # z x a, |v| = sin(angle)
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    # Rodrigues: I + K + (1 - c) / |v|^2 K^2. Near z, 1 / (1 + c) is the same factor (|v|^2 = 1 - c^2)
    # and exact; near -z, 1 + c loses its digits (an axis 1e-6 off -z, as CAD exports write, gave a
    # placement 7e-4 from orthogonal), while (1 - c) / |v|^2 keeps every one of them.
    f = 1.0 / (1.0 + c) if c >= 0.0 else (1.0 - c) / float(v @ v)
    return np.eye(3) + K + f * (K @ K)


def _joint(el: ET.Element) -> Joint:
    name = el.get("name")
    if not name:
        raise InputError("URDF: a <joint> without a name")
    jtype = el.get("type", "")
    if jtype not in _KNOWN:
        raise InputError(f"URDF joint {name!r}: unknown type {jtype!r}")
    parent, child = el.find("parent"), el.find("child")
    if parent is None or child is None or not parent.get("link") or not child.get("link"):
        raise InputError(f"URDF joint {name!r}: needs <parent link=...> and <child link=...>")
    T = np.eye(4)
    origin = el.find("origin")
    if origin is not None:
        T[:3, :3] = rpy_matrix(_floats(origin.get("rpy"), 3, (0.0, 0.0, 0.0), f"joint {name!r} origin rpy"))
        T[:3, 3] = _floats(origin.get("xyz"), 3, (0.0, 0.0, 0.0), f"joint {name!r} origin xyz")
        if np.abs(T[:3, 3]).max() > MAX_OFFSET:
            raise InputError(
                f"URDF joint {name!r}: origin xyz {origin.get('xyz')!r} is more than {MAX_OFFSET:g} m "
                "from its parent link"
            )
    ax = el.find("axis")
    axis = _floats(None if ax is None else ax.get("xyz"), 3, (1.0, 0.0, 0.0), f"joint {name!r} axis")
    norm = float(np.linalg.norm(axis))
    if jtype in _MOVABLE:
        if norm == 0.0:
            raise InputError(f"URDF joint {name!r}: zero axis")
        axis = axis / norm
    lim = el.find("limit")

    def attr(key: str) -> float | None:
        if lim is None or lim.get(key) is None:
            return None
        try:
            v = float(lim.get(key))  # type: ignore[arg-type]
        except ValueError:
            raise InputError(f"URDF joint {name!r}: limit {key}={lim.get(key)!r} is not a number") from None
        if not math.isfinite(v):
            raise InputError(f"URDF joint {name!r}: limit {key}={v} is not finite")
        return v

    mimic = el.find("mimic")
    damping = 0.0
    dyn = el.find("dynamics")
    if dyn is not None and dyn.get("damping") is not None:
        try:
            damping = float(dyn.get("damping"))  # type: ignore[arg-type]
        except ValueError:
            raise InputError(
                f"URDF joint {name!r}: dynamics damping={dyn.get('damping')!r} is not a number"
            ) from None
        if not (math.isfinite(damping) and damping >= 0.0):
            raise InputError(f"URDF joint {name!r}: dynamics damping={damping} must be finite and >= 0")
    return Joint(
        name,
        jtype,
        str(parent.get("link")),
        str(child.get("link")),
        T,
        axis,
        attr("lower"),
        attr("upper"),
        attr("velocity"),
        attr("effort"),
        None if mimic is None else str(mimic.get("joint")),
        damping,
    )


def _inertial(el: ET.Element, link: str) -> Inertial | None:
    """A link's ``<inertial>`` (None without one), in the link's frame."""
    ine = el.find("inertial")
    if ine is None:
        return None
    what = f"link {link!r} inertial"
    T = np.eye(4)
    origin = ine.find("origin")
    if origin is not None:
        T[:3, :3] = rpy_matrix(_floats(origin.get("rpy"), 3, (0.0, 0.0, 0.0), f"{what} origin rpy"))
        T[:3, 3] = _floats(origin.get("xyz"), 3, (0.0, 0.0, 0.0), f"{what} origin xyz")
    mass_el = ine.find("mass")
    mass = float(_floats(None if mass_el is None else mass_el.get("value"), 1, (0.0,), f"{what} mass")[0])
    if mass < 0.0:
        raise InputError(f"URDF {what}: mass {mass:g} is negative")
    I = np.zeros((3, 3))
    iel = ine.find("inertia")
    if iel is not None:
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        v = {k: float(_floats(iel.get(k), 1, (0.0,), f"{what} {k}")[0]) for k in keys}
        I = np.array(
            [[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]]
        )
    return Inertial(mass, np.zeros(3), I).moved(T)


def parse(text: str, what: str = "URDF") -> Model:
    """Read URDF XML text.

    Raises:
        InputError: not XML, not a ``<robot>``, or a malformed joint (named).
    """
    if len(text) > MAX_URDF_BYTES:
        raise InputError(f"{what} has {len(text):,} characters, above the {MAX_URDF_BYTES:,} read")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(f"{what} is not valid XML: {exc}") from None
    if root.tag != "robot":
        raise InputError(f"{what}: the root element is <{root.tag}>, not <robot>")
    links = tuple(str(el.get("name")) for el in root.findall("link"))
    inertials = {}
    for el in root.findall("link"):
        ine = _inertial(el, str(el.get("name")))
        if ine is not None:
            inertials[str(el.get("name"))] = ine
    joints: dict[str, Joint] = {}
    for el in root.findall("joint"):  # direct children only (not ros2_control's or transmissions' <joint>)
        j = _joint(el)
        if j.name in joints:
            raise InputError(f"{what}: joint {j.name!r} appears twice")
        if any(k.child == j.child for k in joints.values()):
            raise InputError(f"{what}: link {j.child!r} is the child of two joints (not a tree)")
        joints[j.name] = j
    return Model(str(root.get("name", "")), links, joints, inertials)


def _check_regular(p: Path) -> None:
    """Refuse a path that exists but is not a regular file (a FIFO or device would block the read)."""
    if p.exists() and not p.is_file() and not p.is_dir():
        raise InputError(f"cannot read URDF {p}: not a regular file")


def read(path: str | Path) -> Model:
    """Read a URDF file (see :func:`parse`)."""
    p = Path(path)
    _check_regular(p)
    try:
        if p.is_file() and p.stat().st_size > MAX_URDF_BYTES:
            raise InputError(
                f"URDF {p.name} is {p.stat().st_size:,} bytes, above the {MAX_URDF_BYTES:,} read"
            )
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read URDF {p}: {exc}") from None
    return parse(text, f"URDF {p.name}")


def expand_xacro(path: str | Path, **args: str) -> str:
    """Expand a ``.xacro`` file to URDF text with the ``xacro`` package (PyPI), ``args`` as ``name:=value``.

    Raises:
        InputError: xacro not installed, or the expansion failed.
    """
    _check_regular(Path(path))
    try:
        import xacro  # type: ignore[import-untyped]
    except ImportError:
        raise InputError("expanding a .xacro needs the 'xacro' package: pip install xacro") from None
    try:
        doc = xacro.process_file(str(path), mappings={k: str(v) for k, v in args.items()})
    except Exception as exc:  # xacro raises its own and plain exceptions
        raise InputError(f"xacro could not expand {Path(path).name}: {exc}") from None
    return str(doc.toprettyxml(indent="  "))


@dataclass(frozen=True)
class ChainSpec:
    """A chain read from a URDF (what :class:`SerialChain` and :class:`Arm` need).

    Attributes:
        joint_names: the n movable joints, base to tip.
        placements: (n, 4, 4) as :class:`SerialChain` takes them.
        T_last_tip: the tip link's frame in frame {n} (4, 4).
        lower, upper: position limits (rad), (n,) (continuous: +-:data:`CONTINUOUS_LIMIT`).
        velocity: speed limits (rad/s), (n,) (inf where the URDF gives none or 0).
        effort: torque limits (N m), (n,) (inf where the URDF gives none or 0).
    """

    joint_names: tuple[str, ...]
    placements: NDArray[np.float64]
    T_last_tip: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]


def _positive_or_inf(v: float | None) -> float:
    return v if v is not None and v > 0.0 else math.inf


def chain_spec(model: Model, base_link: str, tip_link: str) -> ChainSpec:
    """The chain ``base_link`` -> ``tip_link`` of ``model``: fixed joints folded, axes rotated onto z.

    Raises:
        InputError: no path, no movable joint, a revolute joint with lower >= upper, or a prismatic,
            planar, floating or mimic joint on the path (named).
    """
    names: list[str] = []
    placements: list[NDArray[np.float64]] = []
    lower: list[float] = []
    upper: list[float] = []
    vel: list[float] = []
    eff: list[float] = []
    pending = np.eye(4)  # fixed transforms since the last movable joint's frame
    for j in model.path(base_link, tip_link):
        if j.mimic is not None:
            raise InputError(
                f"URDF joint {j.name!r} mimics {j.mimic!r}: mimic joints are not supported in a chain"
            )
        if j.type == "fixed":
            pending = pending @ j.origin
            continue
        if j.type not in _MOVABLE:
            raise InputError(
                f"URDF joint {j.name!r} is {j.type}: only revolute, continuous and fixed joints are supported"
            )
        Ra = np.eye(4)
        Ra[:3, :3] = z_onto(j.axis)
        placements.append(pending @ j.origin @ Ra)
        pending = Ra.T.copy()  # back from frame {i} to the URDF child link's frame
        names.append(j.name)
        if j.type == "continuous":
            lower.append(-CONTINUOUS_LIMIT)
            upper.append(CONTINUOUS_LIMIT)
        else:
            if j.lower is None or j.upper is None:
                raise InputError(f"URDF joint {j.name!r} is revolute but has no <limit lower upper>")
            if not j.lower < j.upper:  # a range of one angle (or none): the search grid, the limit
                # dampers and the joint-limit objectives divide by upper - lower
                why = ' (a joint that cannot move is type="fixed")' if j.lower == j.upper else ""
                raise InputError(
                    f"URDF joint {j.name!r}: limit lower={j.lower:g} is not below upper={j.upper:g}{why}"
                )
            lower.append(j.lower)
            upper.append(j.upper)
        for key, v in (("velocity", j.velocity), ("effort", j.effort)):
            if v is not None and v < 0.0:  # not "no limit" (0 or absent): an error in the file
                raise InputError(f"URDF joint {j.name!r}: limit {key}={v:g} is negative")
        vel.append(_positive_or_inf(j.velocity))
        eff.append(_positive_or_inf(j.effort))
    if not names:
        raise InputError(f"no revolute or continuous joint between {base_link!r} and {tip_link!r}")
    return ChainSpec(
        tuple(names),
        np.array(placements),
        pending,
        np.array(lower),
        np.array(upper),
        np.array(vel),
        np.array(eff),
    )


@dataclass(frozen=True)
class ChainDynamics:
    """The mass properties of a chain read from a URDF, per chain frame (what a physics model needs).

    Attributes:
        inertials: per frame {0}..{n}, the joined inertial of the links riding on it, in that frame
            (n + 1,); zero mass where none of them has an ``<inertial>``.
        links: per frame {0}..{n}, the links riding on it (n + 1,).
        damping: each chain joint's ``<dynamics damping>`` (N m s/rad), (n,) (0 where absent).
        locked: joints below the chain that are not on it (a gripper's fingers, Sawyer's head pan):
            their links are folded in at angle 0, as if locked there.
    """

    inertials: tuple[Inertial, ...]
    links: tuple[tuple[str, ...], ...]
    damping: NDArray[np.float64]
    locked: tuple[str, ...]


def chain_dynamics(model: Model, base_link: str, tip_link: str) -> ChainDynamics:
    """The inertials and joint damping of the chain ``base_link`` -> ``tip_link``, in its frames.

    Every link below ``base_link`` rides on one chain frame: the child link of chain joint i and
    everything hung from it by fixed joints (or by joints off the chain, taken locked at angle 0)
    ride on frame {i}; ``base_link`` and what hangs from it on frame {0}. A link's frame in frame
    {i} is ``R_i^T`` for the child of joint i (the axis rotation of :func:`chain_spec`), then the
    joint origins below it; its inertial is moved there and the links of one frame joined
    (parallel axes). Links above ``base_link`` are not part of the chain and are left out.

    Raises:
        InputError: as :func:`chain_spec` (no path, an unsupported joint on it).

    Example:
        >>> text = ('<robot name="r"><link name="a"/><link name="b"><inertial><mass value="2"/>'
        ...   '<origin xyz="0 0 0.1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>'
        ...   '</inertial></link><link name="c"><inertial><mass value="2"/><origin xyz="0 0 0.3"/>'
        ...   '</inertial></link><joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
        ...   '<axis xyz="0 0 1"/><limit lower="-1" upper="1"/><dynamics damping="0.5"/></joint>'
        ...   '<joint name="f" type="fixed"><parent link="b"/><child link="c"/></joint></robot>')
        >>> dyn = chain_dynamics(parse(text), "a", "b")
        >>> dyn.inertials[1].mass, dyn.inertials[1].com.round(12).tolist(), dyn.links[1], dyn.damping.tolist()
        (4.0, [0.0, 0.0, 0.2], ('b', 'c'), [0.5])
    """
    spec = chain_spec(model, base_link, tip_link)  # the same checks, the same joints
    index = {name: i + 1 for i, name in enumerate(spec.joint_names)}
    children: dict[str, list[Joint]] = {}
    for j in model.joints.values():
        children.setdefault(j.parent, []).append(j)
    n = len(spec.joint_names)
    placed: dict[str, tuple[int, NDArray[np.float64]]] = {base_link: (0, np.eye(4))}
    locked: list[str] = []
    damping = np.zeros(n)
    stack = [base_link]
    while stack:
        link = stack.pop()
        frame, T = placed[link]
        for j in children.get(link, ()):
            if j.child in placed:  # a cycle back to base_link (parse refuses two parents)
                continue
            if j.name in index:
                Ra = np.eye(4)
                Ra[:3, :3] = z_onto(j.axis)
                placed[j.child] = (index[j.name], Ra.T.copy())
                damping[index[j.name] - 1] = j.damping
            else:
                if j.type != "fixed":
                    locked.append(j.name)
                placed[j.child] = (frame, T @ j.origin)
            stack.append(j.child)
    parts: list[list[Inertial]] = [[] for _ in range(n + 1)]
    links: list[list[str]] = [[] for _ in range(n + 1)]
    for link in model.links:  # file order: a stable order of the links of each frame
        if link in placed:
            frame, T = placed[link]
            links[frame].append(link)
            if link in model.inertials:
                parts[frame].append(model.inertials[link].moved(T))
    return ChainDynamics(
        tuple(combine(p) for p in parts), tuple(tuple(x) for x in links), damping, tuple(sorted(locked))
    )


def chain_digest(chain: Any) -> str:
    """The sha256 of a chain's numbers (joint names, placements, limits; not the tool): what a rebuilt
    arm must match (:func:`baxter_redundancy.robots.from_description`)."""
    import hashlib

    h = hashlib.sha256("\0".join(chain.joint_names).encode())
    for a in (chain.placements, chain.lower, chain.upper, chain.T_body_base):
        h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    return h.hexdigest()


def arm_from_urdf(
    path: Path,
    base_link: str,
    tip_link: str,
    tool: ArrayLike | None = None,
    name: str = "arm",
    *,
    text: str | None = None,
    poses: Mapping[str, ArrayLike] | None = None,
    robot: str = "urdf",
    tool_name: str | None = None,
    source: Mapping[str, str] | None = None,
    velocity_limits: ArrayLike | None = None,
    torque_limits: ArrayLike | None = None,
) -> Any:
    """The :class:`~baxter_redundancy.robots.arm.Arm` of :meth:`Arm.from_urdf` (see there).

    ``text`` (URDF XML) is read instead of ``path`` when given (``path`` then only names it); a
    ``.xacro`` path is expanded first (:func:`expand_xacro`, default arguments);
    ``velocity_limits`` / ``torque_limits`` (n,) replace the URDF's (e.g. where it gives 0).
    """
    from baxter_redundancy.robots.arm import Arm

    from_file = text is None  # read from path (a .xacro expanded): the description names the file
    if from_file and path.suffix == ".xacro":
        text = expand_xacro(path)
    model = parse(text, f"URDF {path.name}") if text is not None else read(path)
    spec = chain_spec(model, base_link, tip_link)
    T_tool = spec.T_last_tip
    if tool is not None:
        from baxter_redundancy.kinematics.chain import _check_transform

        T_tool = T_tool @ _check_transform(tool, "tool")  # finite, 4x4, rigid
    chain = SerialChain(spec.joint_names, spec.placements, spec.lower, spec.upper, T_flange_tool=T_tool)
    info = {"file": path.name, "robot": model.name, "base_link": base_link, "tip_link": tip_link}
    if from_file:  # absolute: a later reader (the report, another folder) rebuilds the arm from it
        info["path"] = str(path.resolve())
        info["chain_sha256"] = chain_digest(chain)  # so a rebuild from a changed file is refused
    info.update(source or {})
    return Arm(
        name=name,
        chain=chain,
        velocity_limits=spec.velocity if velocity_limits is None else velocity_limits,
        torque_limits=spec.effort if torque_limits is None else torque_limits,
        tool=tool_name or (tip_link if tool is None else f"{tip_link}+tool"),
        poses=dict(poses or {}),
        robot=robot,
        capsules=None,
        source=info,
    )
