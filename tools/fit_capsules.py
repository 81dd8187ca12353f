"""Fit the built-in arms' collision capsules to their links' collision geometry and write the shipped numbers.

For each arm (Panda, iiwa14, xArm7 from their collision meshes; Sawyer from its URDF's collision
primitives) every listed link's collision geometry is placed in the chain frame that carries it (the
frame of the last chain joint above the link, {0} for the base), as vertices; Panda's fingers are
taken at both ends of their travel. :func:`baxter_redundancy.robots.capsules.fit_capsule` then fits
one capsule per link. Self-collision exclusions: pairs of capsules whose frames are at most one joint
apart that overlap in some of ``SAMPLES`` random postures within the limits (they touch at their
joint), pairs at most two joints apart closer than ``START_MARGIN`` at a named pose (Panda's link5
and link7 are 6 mm apart at "ready": a damper would hold the arm there), and any pair that overlaps
at a named pose.

The meshes come from installed packages, located at run time: example-robot-data (Panda, xArm7; PyPI,
its ``cmeel.prefix/share/example-robot-data``) and rtb-data (iiwa14). They are not shipped; the
numbers go to ``src/baxter_redundancy/robots/data/<arm>/capsules.json`` with the package, version and
mesh file of every capsule.

Usage::

    python tools/fit_capsules.py [--arms panda,iiwa14,xarm7,sawyer] [--check]

``--check`` compares the fitted numbers with the shipped files instead of writing them (exit 1 when
they differ by more than 1e-9 m).
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from baxter_redundancy import robots
from baxter_redundancy._io import atomic_write_text
from baxter_redundancy.robots import builtin as _builtin
from baxter_redundancy.robots.capsules import CapsuleModel, fit_capsule

SAMPLES = 4000  # random postures of the exclusion test
SEED = 0
# m: a pair at most two joints apart this close at a named pose (a start posture) is excluded: the
# collision dampers' default stopping distance d_s is 5 cm, so such a pair would hold the arm at the start
START_MARGIN = 0.05

# arm -> (capsule name, [links]) in chain order; the links' geometry is merged into one capsule
LINKS: dict[str, list[tuple[str, list[str]]]] = {
    "panda": [(f"link{i}", [f"panda_link{i}"]) for i in range(8)]
    + [("hand", ["panda_hand", "panda_leftfinger", "panda_rightfinger"])],
    "iiwa14": [("base", ["base_link"])] + [(f"link_{i}", [f"link_{i}"]) for i in range(1, 8)],
    "xarm7": [("base", ["link_base"])] + [(f"link{i}", [f"link{i}"]) for i in range(1, 8)],
    "sawyer": [
        ("arm_base", ["right_arm_base_link"]),
        ("l0", ["right_l0"]),
        ("l1", ["right_l1"]),
        ("l1_2", ["right_l1_2"]),
        ("l2", ["right_l2"]),
        ("l2_2", ["right_l2_2"]),
        ("l3", ["right_l3"]),
        ("l4", ["right_l4"]),
        ("l4_2", ["right_l4_2"]),
        ("l5", ["right_l5"]),
        ("l6", ["right_l6"]),
        ("hand", ["right_hand"]),
    ],
}
# the meshes' package per arm: (PyPI distribution, package:// prefix -> folder inside it)
PACKAGES: dict[str, tuple[str, str, str]] = {
    "panda": (
        "example-robot-data",
        "package://example-robot-data/",
        "cmeel.prefix/share/example-robot-data/",
    ),
    "xarm7": (
        "example-robot-data",
        "package://example-robot-data/",
        "cmeel.prefix/share/example-robot-data/",
    ),
    "iiwa14": (
        "rtb-data",
        "package://kuka_lbr_iiwa_support/",
        "rtbdata/xacro/kuka_description/kuka_lbr_iiwa/",
    ),
}


def package_root(arm: str) -> tuple[Path, str, str] | None:
    """(folder the package:// paths resolve into, distribution, version), or None when not installed."""
    if arm not in PACKAGES:
        return None
    dist, _, folder = PACKAGES[arm]
    try:
        d = md.distribution(dist)
    except md.PackageNotFoundError:
        return None
    root = Path(str(d.locate_file(folder)))
    return (root, dist, d.version) if root.is_dir() else None


def _origin(el: ET.Element | None) -> np.ndarray:
    T = np.eye(4)
    if el is None:
        return T
    xyz = np.array([float(v) for v in el.get("xyz", "0 0 0").split()])
    r, p, y = (float(v) for v in el.get("rpy", "0 0 0").split())
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T


def _geometry_points(geom: ET.Element, arm: str) -> tuple[np.ndarray, str]:
    """Vertices (M, 3) of one <geometry> in its own frame, and what it was."""
    import trimesh

    mesh = geom.find("mesh")
    if mesh is not None:
        found = package_root(arm)
        if found is None:
            raise FileNotFoundError(f"{arm}: the mesh package {PACKAGES[arm][0]} is not installed")
        root, _, _ = found
        rel = mesh.get("filename", "").replace(PACKAGES[arm][1], "")
        m = trimesh.load(root / rel, force="mesh")
        scale = np.array([float(v) for v in mesh.get("scale", "1 1 1").split()])
        hull = m.convex_hull  # a capsule holds the hull iff it holds the vertices
        return np.asarray(hull.vertices) * scale, rel
    if (c := geom.find("cylinder")) is not None:
        r, h = float(c.get("radius")), float(c.get("length"))
        ang = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
        # circumscribe the circle: the 64-gon's vertices at r / cos(pi / 64) contain it
        R = r / np.cos(np.pi / 64)
        ring = np.column_stack([R * np.cos(ang), R * np.sin(ang)])
        pts = np.vstack([np.column_stack([ring, np.full(64, z)]) for z in (-h / 2, h / 2)])
        return pts, f"cylinder r {r} length {h}"
    if (s := geom.find("sphere")) is not None:
        r = float(s.get("radius"))
        ico = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
        inner = float(np.min(np.einsum("ij,ij->i", ico.face_normals, ico.vertices[ico.faces[:, 0]])))
        return np.asarray(ico.vertices) * (r / inner), f"sphere r {r}"  # a polyhedron around the ball
    if (b := geom.find("box")) is not None:
        size = np.array([float(v) for v in b.get("size").split()])
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * size / 2
        return corners, f"box {size.tolist()}"
    raise ValueError(f"{arm}: unsupported collision geometry {ET.tostring(geom)[:80]!r}")


def link_points(arm_name: str) -> list[tuple[str, int, np.ndarray, list[str]]]:
    """Per capsule: name, chain frame index, vertices (M, 3) in that frame and the geometry's sources
    (a cylinder or sphere primitive as the vertices of a polyhedron that contains it)."""
    arm = robots.load(arm_name, tool="flange")
    d = _builtin.ROBOTS[arm_name]
    assert d is not None
    root = ET.fromstring(_builtin.urdf_text(arm_name))
    links = {el.get("name"): el for el in root.findall("link")}
    joints = {el.find("child").get("link"): el for el in root.findall("joint")}
    chain_joints = list(arm.joint_names)
    F0 = arm.frames(np.zeros(arm.n), check_limits=False)  # (n+1, 4, 4) in {0} = base_link

    def pose(link: str, finger: float) -> tuple[np.ndarray, int]:
        """T_base_link at q = 0 (fingers at ``finger``) and the chain frame that carries the link."""
        T = np.eye(4)
        frame = None
        while link != d.base_link:
            j = joints[link]
            Tj = _origin(j.find("origin"))
            if j.get("type") == "prismatic":
                axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
                Tj = Tj.copy()
                Tj[:3, 3] += Tj[:3, :3] @ (axis * finger)
            T = Tj @ T
            if frame is None and j.get("name") in chain_joints:
                frame = chain_joints.index(j.get("name")) + 1
            link = j.find("parent").get("link")
        return T, 0 if frame is None else frame

    out = []
    for cname, lnames in LINKS[arm_name]:
        pts, what = [], []
        frame = None
        for ln in lnames:
            fingers = (0.0, 0.04) if "finger" in ln else (0.0,)  # panda_finger_joint1 limit 0.04 m
            for fv in fingers:
                T, f = pose(ln, fv)
                frame = f if frame is None else frame
                if f != frame:
                    raise ValueError(f"{arm_name}: links of capsule {cname} are in frames {frame} and {f}")
                T_frame_link = np.linalg.inv(F0[f]) @ T
                for col in links[ln].findall("collision"):
                    P, src = _geometry_points(col.find("geometry"), arm_name)
                    Tc = T_frame_link @ _origin(col.find("origin"))
                    pts.append(P @ Tc[:3, :3].T + Tc[:3, 3])
                    if fv == fingers[0]:
                        what.append(f"{ln}: {src}")
        assert frame is not None
        out.append((cname, frame, np.vstack(pts), what))
    return out


def _segment_distance(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Distance between segments A->B and C->D, batched (N, 3) (sampled to 1e-4 of the segments)."""
    s = np.linspace(0.0, 1.0, 41)
    P = A[:, None, :] + s[None, :, None] * (B - A)[:, None, :]  # (N, 41, 3)
    CD = D - C
    den = np.maximum(np.einsum("ij,ij->i", CD, CD), 1e-30)
    u = np.clip(np.einsum("nsi,ni->ns", P - C[:, None, :], CD) / den[:, None], 0.0, 1.0)
    Q = C[:, None, :] + u[..., None] * CD[:, None, :]
    return np.linalg.norm(P - Q, axis=-1).min(axis=1)


def fit(arm_name: str) -> tuple[CapsuleModel, dict[str, Any]]:
    """The fitted model of one arm and its provenance (package, version, geometry per capsule)."""
    from baxter_redundancy.geometry.capsules import link_capsules

    arm = robots.load(arm_name)
    names, frames, A, B, R, sources = [], [], [], [], [], {}
    for cname, frame, P, what in link_points(arm_name):
        axis = [0.0, 0.0, 1.0]  # the joint axis of the carrying frame
        a, b, r = fit_capsule(P, axis_hint=axis)
        names.append(cname)
        frames.append(frame)
        A.append(a)
        B.append(b)
        R.append(r)
        sources[cname] = what
    found = package_root(arm_name)
    if found is None and arm_name in PACKAGES:
        raise FileNotFoundError(f"{arm_name}: the mesh package {PACKAGES[arm_name][0]} is not installed")
    if found is not None:
        src = f"fitted by tools/fit_capsules.py to the collision meshes of {found[1]} {found[2]} (PyPI)"
    else:
        src = "fitted by tools/fit_capsules.py to the collision primitives of the shipped URDF"
    model = CapsuleModel(tuple(names), frames, A, frames, B, R, n=arm.n, source=src)
    # exclusions: near-adjacent pairs that overlap somewhere, and any pair overlapping at a named pose
    rng = np.random.default_rng(SEED)
    Q = rng.uniform(arm.lower, arm.upper, (SAMPLES, arm.n))
    armc = arm.with_capsules(model)
    caps = link_capsules(armc, Q, check_limits=False)
    poses = np.array([arm.pose(p) for p in arm.poses]) if arm.poses else np.zeros((0, arm.n))
    capsp = link_capsules(armc, poses, check_limits=False) if len(poses) else None
    exclude = []
    for i in range(model.K):
        for j in range(i + 1, model.K):
            d = _segment_distance(caps.a[:, i], caps.b[:, i], caps.a[:, j], caps.b[:, j]) - R[i] - R[j]
            near = abs(frames[i] - frames[j]) <= 1
            at_pose = False
            if capsp is not None:
                dp = (
                    _segment_distance(capsp.a[:, i], capsp.b[:, i], capsp.a[:, j], capsp.b[:, j])
                    - R[i]
                    - R[j]
                )
                at_pose = bool(np.any(dp < 0.0)) or (
                    abs(frames[i] - frames[j]) <= 2 and bool(np.any(dp < START_MARGIN))
                )
            if (near and np.any(d < 0.0)) or at_pose:
                exclude.append((i, j))
    model = CapsuleModel(tuple(names), frames, A, frames, B, R, n=arm.n, exclude=tuple(exclude), source=src)
    info = {"package": None if found is None else {"name": found[1], "version": found[2]}, "meshes": sources}
    return model, info


def data_file(arm_name: str) -> Path:
    return (
        Path(__file__).resolve().parents[1] / "src/baxter_redundancy/robots/data" / arm_name / "capsules.json"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--arms", default="panda,iiwa14,xarm7,sawyer")
    ap.add_argument("--check", action="store_true", help="compare with the shipped files, write nothing")
    args = ap.parse_args()
    status = 0
    for name in [a.strip() for a in args.arms.split(",") if a.strip()]:
        model, info = fit(name)
        d = model.describe()
        d.update(info)
        path = data_file(name)
        if args.check:
            old = CapsuleModel.from_dict(json.loads(path.read_text()))
            same = old.names == model.names and old.exclude == model.exclude
            for attr in ("a", "b", "radius"):
                same = same and np.allclose(getattr(old, attr), getattr(model, attr), atol=1e-9, rtol=0)
            print(f"{name}: {'same as' if same else 'DIFFERS from'} {path.name}")
            status |= 0 if same else 1
            continue
        atomic_write_text(path, json.dumps(d, indent=1) + "\n")
        print(
            f"{name}: {model.K} capsules, radii {np.round(model.radius, 3).tolist()}, "
            f"{len(model.exclude)} excluded pairs -> {path}"
        )
    return status


if __name__ == "__main__":
    sys.exit(main())
