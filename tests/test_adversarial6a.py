"""Adversarial pass 6a: a researcher brings their own 7-DOF URDF (not a built-in arm) and runs every
feature with it; each test failed before its fix.

The arm is written here (:func:`odd_urdf`): a fixed joint before the first joint and one mid-chain,
joint origins with non-identity rpy, axes along x, y, -z and oblique, two continuous joints, two
joints without ``<limit effort>``, a tool offset, and a gripper's prismatic + mimic fingers beside the
chain. The independent FK below reads the same text with ElementTree and composes the URDF's
transforms directly (axis-angle rotations about each joint's own axis), sharing no code with
``robots/urdf.py``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from tests._cli import cli, one_error_line

import baxter_redundancy as br


def odd_urdf(j3_axis: str = "0 0 -1", names: tuple[str, ...] = tuple(f"j{i}" for i in range(1, 8))) -> str:
    """A legal but odd 7-DOF URDF; ``names`` are its chain joints' names."""
    n = names
    inertial = '<inertial><origin xyz="0 0 0.05"/><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
    links = "".join(
        f'<link name="{k}">{inertial}</link>'
        for k in ("base_link", "l1", "l2", "l3", "l4", "l5", "l6", "l7", "finger_l", "finger_r")
    )
    return f"""<?xml version="1.0"?>
<robot name="odd7">
  <link name="world"/><link name="l2b"/><link name="tool0"/>{links}
  <joint name="world_fix" type="fixed"><parent link="world"/><child link="base_link"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0 0 0.5"/></joint>
  <joint name="{n[0]}" type="revolute"><parent link="base_link"/><child link="l1"/>
    <origin xyz="0 0 0.15" rpy="0.1 -0.2 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" velocity="2.0" effort="80"/></joint>
  <joint name="{n[1]}" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2" rpy="1.5707963267948966 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.8" upper="1.8" velocity="2.0" effort="80"/></joint>
  <joint name="mid_fix" type="fixed"><parent link="l2"/><child link="l2b"/>
    <origin xyz="0.02 0.1 0.05" rpy="0 0.3 -0.4"/></joint>
  <joint name="{n[2]}" type="revolute"><parent link="l2b"/><child link="l3"/>
    <origin xyz="0 0 0.1"/><axis xyz="{j3_axis}"/>
    <limit lower="-2.9" upper="2.9" velocity="2.2" effort="40"/></joint>
  <joint name="{n[3]}" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.03 0 0.25" rpy="0 0 0.2"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-2.5" upper="0.5" velocity="2.2"/></joint>
  <joint name="{n[4]}" type="continuous"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 0.02 0.2"/><axis xyz="1 0 0"/><limit velocity="2.6" effort="12"/></joint>
  <joint name="{n[5]}" type="revolute"><parent link="l5"/><child link="l6"/>
    <origin xyz="0 0 0.1" rpy="-0.5 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-1.7" upper="3.7" velocity="2.6"/><dynamics damping="0.2"/></joint>
  <joint name="{n[6]}" type="continuous"><parent link="l6"/><child link="l7"/>
    <origin xyz="0 0 0.09"/><axis xyz="0 0 1"/><limit velocity="3.0" effort="12"/></joint>
  <joint name="tool_fix" type="fixed"><parent link="l7"/><child link="tool0"/>
    <origin xyz="0 0 0.1" rpy="0 0 -0.785"/></joint>
  <joint name="finger_l_joint" type="prismatic"><parent link="tool0"/><child link="finger_l"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" velocity="0.2" effort="20"/></joint>
  <joint name="finger_r_joint" type="prismatic"><parent link="tool0"/><child link="finger_r"/>
    <axis xyz="0 -1 0"/><limit lower="0" upper="0.04" velocity="0.2" effort="20"/>
    <mimic joint="finger_l_joint"/></joint>
</robot>
"""


def reference_fk(text: str, base: str, tip: str, q: np.ndarray) -> np.ndarray:
    """The tip link's pose in ``base`` (4, 4): the URDF's own transforms, origin then a turn about the axis."""
    root = ET.fromstring(text)
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}  # type: ignore[union-attr]
    path, link = [], tip
    while link != base:
        j = by_child[link]
        path.append(j)
        link = j.find("parent").get("link")  # type: ignore[union-attr]
    T, i = np.eye(4), 0
    for j in reversed(path):
        o = j.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        A = np.eye(4)
        A[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic: Rz(y) Ry(p) Rx(r)
        A[:3, 3] = xyz
        T = T @ A
        if j.get("type") in ("revolute", "continuous"):
            axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])  # type: ignore[union-attr]
            M = np.eye(4)
            M[:3, :3] = Rotation.from_rotvec(q[i] * axis / np.linalg.norm(axis)).as_matrix()
            T = T @ M
            i += 1
    return T


# ----------------------------------------------------------------------------- the URDF reader
def test_a_joint_axis_a_hair_off_minus_z_is_read_as_a_rigid_placement(tmp_path: Path) -> None:
    # was: InputError "placement of joint j3 is not a rigid transform" for axis "2e-6 0 -1" (CAD
    # exporters write such axes): z_onto's (K K) / (1 + c) lost its digits near -z (7.5e-4 from
    # orthogonal at 1e-6 off, 0.09 at 1e-7); from about 3e-4 off, placements 1e-8 from orthogonal
    rng = np.random.default_rng(0)
    for axis in ("2e-6 0 -1", "0 -3e-5 -1", "1e-7 2e-7 -1", "4e-4 0 -1", "0 0 -1"):
        text = odd_urdf(j3_axis=axis)
        (tmp_path / "a.urdf").write_text(text)
        arm = br.Arm.from_urdf(tmp_path / "a.urdf", base_link="world", tip_link="tool0")
        P = arm.chain.placements[:, :3, :3]
        assert np.abs(np.swapaxes(P, -1, -2) @ P - np.eye(3)).max() < 1e-14, axis
        Q = rng.uniform(arm.lower, arm.upper, size=(50, 7))
        err = max(np.abs(arm.fk(q) - reference_fk(text, "world", "tool0", q)).max() for q in Q)
        assert err < 1e-12, (axis, err)


# ----------------------------------------------------------------------------- ik -> report
def test_report_draws_the_self_motion_of_the_urdf_arm_that_was_traced(tmp_path: Path) -> None:
    # was: `report --ik` guessed the arm from the CSV's joint names: a URDF arm with joints
    # joint1..joint7 was read as the built-in xArm7 (its postures drawn on another arm, silently),
    # one with j1..j7 refused ("names 0 joints of Baxter's arms"); a tool other than the default lost
    from baxter_redundancy.report.folders import read_ik_folder

    names = tuple(f"joint{i}" for i in range(1, 8))  # the xArm7's joint names
    (tmp_path / "mine.urdf").write_text(odd_urdf(names=names))
    mine = br.Arm.from_urdf(tmp_path / "mine.urdf", base_link="world", tip_link="tool0")
    q = np.array([0.3, 0.5, -0.4, -1.0, 0.7, 1.2, 0.2])
    T = mine.fk(q)
    pose = [*T[:3, 3], *Rotation.from_matrix(T[:3, :3]).as_quat()]
    r = cli("ik", "--urdf", str(tmp_path / "mine.urdf"), "--base", "world", "--tip", "tool0",
            "--all-postures", "--pose", *(f"{v:.12f}" for v in pose), "--out", str(tmp_path / "ik"))  # fmt: skip
    assert r.exit_code == 0, r.output
    comps, arm = read_ik_folder(tmp_path / "ik")
    assert arm.robot == "urdf" and arm.joint_names == names
    assert np.array_equal(arm.chain.placements, mine.chain.placements)
    Q = np.vstack([c["q"] for c in comps])
    assert Q.shape[0] > 100
    err = np.abs(arm.fk(Q)[:, :3, 3] - T[:3, 3]).max()  # every posture read holds the traced pose
    assert err < 1e-6, err
    # Panda's flange (not its default tcp): the tool comes back too
    r = cli("ik", "--robot", "panda", "--tool", "flange", "--all-postures",
            "--pose", *"0.4 0.1 0.6 1 0 0 0".split(), "--out", str(tmp_path / "ikp"))  # fmt: skip
    assert r.exit_code == 0, r.output
    comps, arm = read_ik_folder(tmp_path / "ikp")
    assert arm.robot == "panda" and arm.tool == "flange"
    assert np.allclose(arm.fk(comps[0]["q"][0])[:3, 3], [0.4, 0.1, 0.6], atol=1e-6)


def test_an_ik_folder_whose_arm_json_is_broken_is_named(tmp_path: Path) -> None:
    from baxter_redundancy.report.folders import read_ik_folder

    (tmp_path / "manifold.csv").write_text("component,s_rad,j1,w\n1,0,0,0.1\n")
    (tmp_path / "arm.json").write_text('{"arm": 1}')
    with pytest.raises(br.InputError, match=r"arm\.json: must be an object with an 'arm_description'"):
        read_ik_folder(tmp_path)
    (tmp_path / "arm.json").unlink()  # a folder written before arm.json: the guess, and what is missing
    with pytest.raises(br.InputError, match=r"names its arm in arm\.json, which this one lacks"):
        read_ik_folder(tmp_path)


# ----------------------------------------------------------------------------- track from a TOML file
def test_plan_on_a_urdf_arm_without_capsules_names_the_file_and_the_key(tmp_path: Path) -> None:
    # was: "error: arm 'arm' (urdf) has no collision capsules: collision avoidance needs ...": the
    # upfront check listed [obstacle], the resolver, 'clearance' and teach, not plan, so the refusal
    # came later, naming neither the experiment file nor the key (and no avoidance was asked for)
    (tmp_path / "odd.urdf").write_text(odd_urdf())
    (tmp_path / "plan.toml").write_text(
        '[robot]\nurdf = "odd.urdf"\nbase = "world"\ntip = "tool0"\n[trajectory]\naxis = "y"\n'
        "duration = 0.5\n[controller]\nk1 = 5.0\nplan = true\n"
    )
    line = one_error_line(cli("track", "-c", str(tmp_path / "plan.toml"), "--out", str(tmp_path / "out")))
    assert "plan.toml: [controller].plan need(s) the arm's collision capsules" in line, line
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- a tool offset
def test_a_tool_transform_that_is_not_rigid_is_refused(tmp_path: Path) -> None:
    # was: accepted; the kernels read the top 3 rows only, so a transposed tool (its offset in the
    # bottom row, a common slip) lost its 12 cm silently, and a scaled one gave FK "rotations" of
    # column norm 2; placements were checked rigid, the tool and the base mount were not
    (tmp_path / "odd.urdf").write_text(odd_urdf())
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.12]
    arm = br.Arm.from_urdf(tmp_path / "odd.urdf", base_link="world", tip_link="tool0", tool=T)
    bare = br.Arm.from_urdf(tmp_path / "odd.urdf", base_link="world", tip_link="tool0")
    q = np.array([0.3, 0.5, -0.4, -1.0, 0.7, 1.2, 0.2])
    assert np.allclose(arm.fk(q), bare.fk(q) @ T, atol=1e-14)  # the rigid offset, as given
    for bad in (T.T, np.diag([2.0, 2.0, 2.0, 1.0]), np.diag([1.0, 1.0, -1.0, 1.0])):
        with pytest.raises(br.InputError, match="tool must be a rigid transform"):
            br.Arm.from_urdf(tmp_path / "odd.urdf", base_link="world", tip_link="tool0", tool=bad)
        with pytest.raises(br.InputError, match="T_flange_tool must be a rigid transform"):
            bare.with_tool(bad)


def test_the_qp_resolver_runs_a_urdf_arm_without_capsules_when_nothing_needs_them(tmp_path: Path) -> None:
    # was: "[controller].resolver = 'qp' need(s) the arm's collision capsules" whatever the rest: the
    # QP (hard joint limits and speed caps) ran such an arm from Python (proximity None) but never
    # from a file, even with no obstacle and avoid_self = false
    import json

    (tmp_path / "odd.urdf").write_text(odd_urdf())
    head = '[robot]\nurdf = "odd.urdf"\nbase = "world"\ntip = "tool0"\n[trajectory]\naxis = "y"\nduration = 1.0\n'
    (tmp_path / "qp.toml").write_text(head + '[controller]\nk1 = 5.0\nresolver = "qp"\navoid_self = false\n')
    r = cli("track", "-c", str(tmp_path / "qp.toml"), "--out", str(tmp_path / "out"), "--no-figures")
    assert r.exit_code == 0, r.output
    meta = json.loads((tmp_path / "out" / "run" / "meta.json").read_text())
    assert meta["controller"]["resolver"] == "qp" and meta["arm"]["robot"] == "urdf"
    s = meta["stats"]
    assert s["ok"] and s["max_position_error_m"] < 0.01 and s["max_speed_ratio"] <= 1.0
    assert s["limits_exceeded"] == 0 and s["min_clearance_m"] is None
    # its own links are what the default avoid_self = true needs: refused, saying what to change
    (tmp_path / "own.toml").write_text(head + '[controller]\nk1 = 5.0\nresolver = "qp"\n')
    line = one_error_line(cli("track", "-c", str(tmp_path / "own.toml"), "--out", str(tmp_path / "no")))
    assert "[controller].resolver = 'qp' with avoid_self = true need(s)" in line
    assert "avoid_self = false" in line and not (tmp_path / "no").exists()
