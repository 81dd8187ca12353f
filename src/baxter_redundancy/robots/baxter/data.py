"""Numbers that describe the Rethink Baxter, each with its source.

Sources:
    * "the thesis": the Baxter thesis this project reproduces, Tables 1.2-1.8.
    * "the URDF": Rethink Robotics' ``baxter_description/urdf/baxter.urdf`` (BSD),
      and ``rethink_ee_description`` for the grippers.

Everything is in metres, radians and seconds.
"""

from __future__ import annotations

import math

import numpy as np

# --- Link lengths, thesis Table 1.2 (mm there, m here) ----------------------------
L0 = 0.27035  # s0 -> s1 height; URDF left_s1 origin z = 0.27035
L1 = 0.069  # s1 offset; URDF left_s1 origin x = 0.069
# L2: the thesis gives 364.35 mm. The URDF has e0 origin x = 0.102 plus e1 origin
# z = 0.26242, i.e. 364.42 mm: 0.07 mm longer. We keep the thesis value; the FK test
# against the URDF allows 0.1 mm for this reason.
L2 = 0.36435
L3 = 0.069  # e1 offset; URDF left_e1 origin x = 0.069
L4 = 0.37429  # URDF w0 origin x 0.10359 + w1 origin z 0.2707
L5 = 0.010  # w1 offset; URDF left_w1 origin x = 0.01
L6 = 0.229525  # URDF w2 origin x 0.115975 + left_hand origin z 0.11355
L7 = 0.010  # thesis Table 1.2 (not used by the hand frame)

HALF_PI = math.pi / 2

# --- Modified-DH table, thesis Table 1.8 ------------------------------------------
# Columns: alpha_{i-1}, a_{i-1}, d_i, theta offset. The thesis's row 2 prints
# "theta_1 + 90 deg"; it means theta_2 + 90 deg.
# T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i + offset_i) TransZ(d_i).
DH_ALPHA = np.array([0.0, -HALF_PI, HALF_PI, -HALF_PI, HALF_PI, -HALF_PI, HALF_PI])
DH_A = np.array([0.0, L1, 0.0, L3, 0.0, L5, 0.0])
DH_D = np.array([L0, 0.0, L2, 0.0, L4, 0.0, L6])  # d7 = L6: frame {7} is the hand
DH_OFFSET = np.array([0.0, HALF_PI, 0.0, 0.0, 0.0, 0.0, 0.0])

JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")  # thesis Table 1.1

# --- Joint limits, thesis Table 1.3 (the radian columns) --------------------------
# The URDF agrees to the digits it prints (s0 +-1.70167993878, e0 +-3.05417993878).
LOWER = np.array([-1.7016, -2.147, -3.0541, -0.05, -3.059, -1.5707, -3.059])
UPPER = np.array([1.7016, 1.047, 3.0541, 2.618, 3.059, 2.094, 3.059])

# --- Maximum joint speeds, thesis Table 1.4 (rad/s) --------------------------------
# The URDF's <limit velocity> (baxter_description/urdf/baxter.urdf, joints <side>_s0 .. _w2)
# says [1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0]: 1.5 for s0, s1, e0, e1 where the thesis says 2.0.
# We keep the thesis value on purpose (w0, w1, w2 agree at 4.0).
VELOCITY_LIMITS = np.array([2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0])

# --- Velocity mode, thesis §1.3 ----------------------------------------------------
# A joint-velocity command not renewed within 0.2 s (5 Hz) times the arm out: it leaves
# velocity mode and holds its joint angles (Baxter's default joint_command_timeout).
COMMAND_TIMEOUT = 0.2  # s

# --- Peak torques, thesis Table 1.7 (N m) ------------------------------------------
# (The URDF's <limit effort> gives 100 N m for s1; the thesis gives 50.)
TORQUE_LIMITS = np.array([50.0, 50.0, 50.0, 50.0, 15.0, 15.0, 15.0])

# --- Mounts: body (torso) frame {B} -> arm base frame {0} at the s0 joint ----------
# URDF joint <side>_torso_arm_mount: torso -> <side>_arm_mount (rpy = 0 0 +-0.7854).
# URDF joint <side>_s0: <side>_arm_mount -> s0 joint origin (xyz only).
ARM_MOUNT_XYZ = {
    "left": (0.024645, 0.219645, 0.118588),
    "right": (0.024645, -0.219645, 0.118588),
}
ARM_MOUNT_YAW = {"left": 0.7854, "right": -0.7854}
S0_ORIGIN_XYZ = (0.055695, 0.0, 0.011038)

# --- Tool frames, as offsets along z of frame {7} (the URDF's <side>_hand) --------
# "hand": frame {7} itself (URDF <side>_hand).
# "gripper": baxter.urdf's <side>_gripper_base (0) + <side>_endpoint (z 0.025).
# "null_gripper": rethink_ee_description null_gripper.xacro (base 0, endpoint 0).
# "electric_gripper": rethink_electric_gripper.xacro, fingers of the URDF's
#   left/right_end_effector.urdf.xacro (extended_narrow, finger_length 0.1127):
#   gripper_base z 0.025 + endpoint z (0.1127 + 0.02).
TOOL_Z = {
    "hand": 0.0,
    "gripper": 0.025,
    "null_gripper": 0.0,
    "electric_gripper": 0.025 + 0.1127 + 0.02,
}

# --- Named poses -----------------------------------------------------------------
POSES = {
    # baxter_interface (Limb.move_to_neutral) neutral angles
    "neutral": (0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0),
    # the thesis's experiment start, chapter III
    "thesis_start": (-math.pi / 4, -math.pi / 4, 0.0, math.pi / 2, 0.0, -math.pi / 4, 0.0),
    "zeros": (0.0,) * 7,
}

# --- Link capsules, from the URDF collision cylinders (baxter.urdf) -------------
# Radii (m) of the capsules that model the arm's links in geometry/capsules.py, from
# the <collision><cylinder radius length> elements of the URDF's left_* links (the
# right arm's are the same). Segments run between the DH frame origins.
CAPSULE_NAMES = ("shoulder", "shoulder_offset", "upper_arm", "elbow", "forearm", "wrist", "hand")
CAPSULE_RADIUS = {
    "shoulder": 0.06,  # left_upper_shoulder cylinder r 0.06, length 0.2722 (s0 column, o0 -> o1)
    "shoulder_offset": 0.06,  # left_lower_shoulder cylinder r 0.06, length 0.12 (o1 -> o2, L1)
    "upper_arm": 0.06,  # left_upper_elbow (+ _visual) cylinders r 0.06, lengths 0.107 + 0.273 (o2 -> o3, L2)
    "elbow": 0.06,  # left_lower_elbow cylinder r 0.06, length 0.10 (o3 -> o4, L3)
    "forearm": 0.06,  # left_upper_forearm (+ _visual) cylinders r 0.06, lengths 0.088 + 0.272 (o4 -> o5, L4)
    "wrist": 0.06,  # left_lower_forearm r 0.06, length 0.10 and left_wrist r 0.06, length 0.165 (o5 -> w2)
    # left_wrist r 0.06 still covers 0.0825 of the 0.11355 from w2 to the hand; the
    # left_hand cylinder (r 0.04, length 0.0464) covers the rest: we keep the larger.
    "hand": 0.06,  # w2 -> tool point
}
# Distance from frame {6} (w1) to the w2 joint along the hand axis: URDF left_w2 origin x.
W1_TO_W2 = 0.115975

# --- Link inertials, the URDF (baxter.urdf, <link name="left_*"><inertial>) ---------
# Per moving link: mass (kg), centre of mass (m) and inertia about it (kg m^2: ixx, ixy, ixz,
# iyy, iyz, izz), all in the URDF link frame (every <inertial><origin rpy="0 0 0">). The
# right arm's links carry the same numbers. The links of mass 0.0001 kg (the *_visual
# cylinders, arm_itb, hand_camera, hand_range, hand_accelerometer, gripper_base, gripper)
# are left out: together 0.0008 kg. Used by the MuJoCo model (baxter_redundancy.mujoco).
LINK_INERTIALS = {
    "upper_shoulder": (
        5.70044,
        (0.01783, 0.00086, 0.19127),
        (0.04709102262, 0.00012787556, 0.00614870039, 0.03766976455, 0.00078086899, 0.03595988478),
    ),
    "lower_shoulder": (
        3.22698,
        (0.06845, 0.00269, -0.00529),
        (0.01175209419, -0.00030096398, 0.00207675762, 0.0278859752, -0.00018821993, 0.02078749298),
    ),
    "upper_elbow": (
        4.31272,
        (-0.00276, 0.00132, 0.18086),
        (0.02661733557, 0.00029270634, 0.00392189887, 0.02844355207, 0.0010838933, 0.01248008322),
    ),
    "lower_elbow": (
        2.07206,
        (0.02611, 0.00159, -0.01117),
        (0.00711582686, 0.00036036173, 0.0007459496, 0.01318227876, -0.00019663418, 0.00926852064),
    ),
    "upper_forearm": (
        2.24665,
        (-0.00168, 0.0046, 0.13952),
        (0.01667742825, 0.00018403705, 0.00018657629, 0.01675457264, -0.00064732352, 0.0037463115),
    ),
    "lower_forearm": (
        1.60979,
        (0.06041, 0.00697, 0.006),
        (0.00387607152, -0.00044384784, -0.00021115038, 0.00700537914, 0.00015348067, 0.0055275524),
    ),
    "wrist": (
        0.35093,
        (0.00198, 0.00125, 0.01855),
        (0.00025289155, 0.00000575311, -0.00000159345, 0.0002688601, -0.00000519818, 0.0003074118),
    ),
    "hand": (
        0.19125,
        (0.01093, 0.00042, -0.01532),
        (0.00017588, 0.00000147073, 0.0000243633, 0.00021166377, 0.00000172689, 0.00023745397),
    ),
}
# Where each URDF link frame sits in our modified-DH frames: (DH frame index i, gamma, z) with
# T_{i, link} = RotZ(gamma) TransZ(z). Derived from the URDF joint origins (both z axes are the
# joint axis; checked against yourdfpy's scene graph in tests/test_mujoco.py to 0.1 mm, the L2
# difference above): upper_shoulder sits at s0, L0 below o1; upper_elbow at e0, 0.102 m (URDF
# left_e0 origin x) past o2 along the upper arm; upper_forearm at w0, 0.10359 m (left_w0 origin x)
# past o4; wrist at w2, W1_TO_W2 past o6; the hand frame is {7} itself.
URDF_LINK_IN_DH = {
    "upper_shoulder": (1, 0.0, -L0),
    "lower_shoulder": (2, -HALF_PI, 0.0),
    "upper_elbow": (3, 0.0, -(L2 - 0.102)),
    "lower_elbow": (4, -HALF_PI, 0.0),
    "upper_forearm": (5, 0.0, -(L4 - 0.10359)),
    "lower_forearm": (6, -HALF_PI, 0.0),
    "wrist": (7, 0.0, -(L6 - W1_TO_W2)),
    "hand": (7, 0.0, 0.0),
}
# Joint damping (N m s/rad), the URDF's <dynamics damping="0.7"> of <side>_s0 .. <side>_w2.
JOINT_DAMPING = np.full(7, 0.7)
# --- Baxter's body as collision primitives, in {B} (the URDF `base` link = `torso`) -------------
# The URDF gives the head's collision as primitives; the torso's and the pedestal's collision are
# meshes (meshes/torso/base_link_collision.DAE, meshes/base/pedestal_link_collision.DAE) that are not
# shipped with the description here. Their boxes below are derived from what the URDF does give:
#   * the equivalent uniform box of a link's <inertial>: for a solid box of mass m and sides (a, b, c),
#     I_xx = m (b^2 + c^2) / 12, ..., so a = sqrt(6 (I_yy + I_zz - I_xx) / m), and so on;
#   * joint origins: the arm mounts (<side>_torso_arm_mount z 0.118588: the plane the arms stand on),
#     the navigators on the torso's side faces (<side>_torso_itb_fixed: x -0.08897, y +-0.15593,
#     z 0.389125; their z axes point out along +-y), the head pan (head_pan: x 0.06, z 0.686).
# They are coarse keep-out volumes, not the real surfaces.
TORSO_INERTIA = (35.336455, 1.849155, 1.662671, 0.802239)  # URDF torso <inertial>: mass, ixx, iyy, izz
PEDESTAL_INERTIA = (60.86397744, 5.0635929, 6.08689388, 4.96191932)  # URDF pedestal <inertial>


def inertia_box(mass: float, ixx: float, iyy: float, izz: float) -> tuple[float, float, float]:
    """Side lengths (m) of the solid uniform box with this mass (kg) and principal inertias (kg m^2)."""
    return (
        math.sqrt(6.0 * (iyy + izz - ixx) / mass),
        math.sqrt(6.0 * (ixx + izz - iyy) / mass),
        math.sqrt(6.0 * (ixx + iyy - izz) / mass),
    )


ARM_MOUNT_Z = 0.118588  # URDF <side>_torso_arm_mount origin z: the torso's top, where the arms stand
_TORSO_SIDES = inertia_box(*TORSO_INERTIA)  # (0.3233, 0.4097, 0.6783) m
_PEDESTAL_SIDES = inertia_box(*PEDESTAL_INERTIA)  # (0.7681, 0.6231, 0.7811) m
ITB_XYZ = (-0.08897, 0.15593, 0.389125)  # URDF left_torso_itb_fixed origin (right: y negative)
HEAD_PAN_XYZ = (0.06, 0.0, 0.686)  # URDF head_pan origin

# The body shapes in the order they are checked and reported (geometry.BODY_NAMES).
BODY_NAMES = ("torso", "upper_torso", "head_1", "head_2", "pedestal")
# Boxes: (centre (3,), half extents (3,)), axis-aligned in {B}.
BODY_BOXES = {
    # The torso's inertia box, centred on its inertial origin (x = y = 0), its top at the arm mounts.
    "torso": (
        (0.0, 0.0, ARM_MOUNT_Z - _TORSO_SIDES[2] / 2),
        (_TORSO_SIDES[0] / 2, _TORSO_SIDES[1] / 2, _TORSO_SIDES[2] / 2),
    ),
    # Between the shoulder columns, from the mount plane up to the navigators' height: sides at the
    # navigators' faces (y +-0.15593), back flush with the torso box, front at the head pan axis (x 0.06).
    "upper_torso": (
        ((HEAD_PAN_XYZ[0] - _TORSO_SIDES[0] / 2) / 2, 0.0, (ARM_MOUNT_Z + ITB_XYZ[2]) / 2),
        ((HEAD_PAN_XYZ[0] + _TORSO_SIDES[0] / 2) / 2, ITB_XYZ[1], (ITB_XYZ[2] - ARM_MOUNT_Z) / 2),
    ),
    # The pedestal's inertia box, centred under the torso (x = y = 0), its top at the torso box's bottom.
    "pedestal": (
        (0.0, 0.0, ARM_MOUNT_Z - _TORSO_SIDES[2] - _PEDESTAL_SIDES[2] / 2),
        (_PEDESTAL_SIDES[0] / 2, _PEDESTAL_SIDES[1] / 2, _PEDESTAL_SIDES[2] / 2),
    ),
}
# Spheres: (centre (3,), radius). URDF joints collision_head_1/2 (base -> xyz 0.11 0 0.75) with the
# links' <collision> origins (-0.07, -+0.04, 0) and <sphere radius="0.22">.
BODY_SPHERES = {
    "head_1": ((0.04, -0.04, 0.75), 0.22),  # x: 0.11 - 0.07
    "head_2": ((0.04, 0.04, 0.75), 0.22),
}
BODY_SOURCE = {
    "torso": "equivalent uniform box of the URDF torso <inertial>, top at <side>_torso_arm_mount z",
    "upper_torso": "URDF joint origins: arm mounts, <side>_torso_itb_fixed, head_pan",
    "head_1": "URDF collision_head_1 <sphere radius=0.22>",
    "head_2": "URDF collision_head_2 <sphere radius=0.22>",
    "pedestal": "equivalent uniform box of the URDF pedestal <inertial>, under the torso box",
}
