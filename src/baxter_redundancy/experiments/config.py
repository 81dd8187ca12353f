"""Experiment configurations as data: a validated schema, TOML loading, defaults.

A run is described by four tables (``run``, ``trajectory``, ``controller`` and the
optional ``obstacle``); angles are in degrees here, at the config edge, and in
radians everywhere inside. Every error names the offending key.

Example TOML::

    [run]
    name = "singularity_k20"
    arm = "left"
    q0 = "thesis_start"        # a named pose, or q0_deg = [7 angles]
    dt = 0.01

    [trajectory]
    kind = "line"              # line | point_to_point | circle | waypoints
    axis = "y"
    frame = "body"             # body {B} (= the URDF's `base` link) or base {0}
    speed = 0.1
    duration = 4.4

    [controller]
    k1 = 20.0
    objective = "manipulability"
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from baxter_redundancy.control.params import (
    DAMPER_GAIN,
    DT,
    INFLUENCE,
    SCAN_DAMPER_GAIN,
    STOP_DISTANCE,
    ControllerParams,
)
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.loop.runner import MAX_STEPS
from baxter_redundancy.validate import (
    Bool,
    Choice,
    Error,
    Int,
    Real,
    SafeName,
    Vector,
    Vectors,
    fields_table,
    from_mapping,
    spec,
    toml_problem,
)

# Range of positions (m) in a config: Baxter's arm reaches about 1.1 m from its shoulder and
# the shoulders sit 0.3 m from the body origin, so 10 m is generous and 1e300 is refused.
REACH_M = 10.0
# Range of angles (deg) in a config: one full turn either way. Every joint angle of Baxter
# lies within +-176 deg and every orientation has roll-pitch-yaw angles within +-180 deg, so a
# value beyond a turn is a mistake (the joint limits themselves are checked against the arm).
ANGLE_DEG = 360.0
MAX_SAMPLES = 100_000  # recorded samples of a run when [run].record_every is not given
# Shortest circle axis [trajectory].normal: it is normalised after a change of frame, and a length
# like 1e-300 underflows there (squares below the smallest double); 1e-6 is far below any typed axis.
MIN_AXIS = 1e-6
# Largest experiment file read (bytes): a config is a few hundred bytes, a scene of ten thousand
# obstacles about a megabyte; a bigger file (or /dev/zero) is a mistake, refused before it is read.
MAX_CONFIG_BYTES = 8 << 20
RESERVED_NAMES = frozenset({"summary.json", "experiment.json", "figures"})  # the run folder's own entries

_POSITION = Vector(3, Real(-REACH_M, REACH_M))
_ANGLES7 = Vector(7, Real(-ANGLE_DEG, ANGLE_DEG))
_FRAME = Choice(("base", "body"))
_DURATION = Real(0.0, 3600.0, open_lo=True)


@dataclass
class RunTable:
    """``[run]``: which arm, where it starts, the control period and the run's tolerances."""

    name: str = field(default="run", metadata=spec(SafeName(), "", "names the run's folder"))
    arm: str = field(default="left", metadata=spec(Choice(("left", "right"))))
    tool: str = field(
        default="hand", metadata=spec(Choice(("hand", "gripper", "null_gripper", "electric_gripper")))
    )
    q0: str | None = field(
        default="thesis_start", metadata=spec(Choice(()), "", "named start pose (or give q0_deg)")
    )
    q0_deg: list[float] | None = field(default=None, metadata=spec(_ANGLES7, "deg", "start configuration"))
    dt: float = field(default=0.01, metadata=spec(DT, "s", "control period"))
    duration: float | None = field(
        default=None, metadata=spec(_DURATION, "s", "run length (default: the trajectory's)")
    )
    seed: int = field(default=0, metadata=spec(Int(0)))
    record_every: int | None = field(
        default=None, metadata=spec(Int(1, MAX_STEPS), "steps", f"default: at most {MAX_SAMPLES} samples")
    )
    position_tolerance_m: float = field(
        default=0.01, metadata=spec(Real(0.0, 10.0, open_lo=True), "m", "tracking tolerance")
    )
    orientation_tolerance_rad: float = field(
        default=0.05, metadata=spec(Real(0.0, math.pi, open_lo=True), "rad", "tracking tolerance (pose task)")
    )

    def check(self, name: Callable[[str], str], error: Error, given: set[str]) -> None:
        """One start: q0 or q0_deg (q0's default stays out when q0_deg is given)."""
        if "q0" in given and "q0_deg" in given:
            raise error(f"{name('q0')} = {self.q0!r} and [run].q0_deg are both given; give one of them")
        if "q0_deg" in given:
            self.q0 = None


@dataclass
class TrajectoryTable:
    """``[trajectory]``: the tool's path."""

    kind: str = field(
        default="line", metadata=spec(Choice(("line", "point_to_point", "circle", "waypoints")))
    )
    axis: str = field(
        default="y",
        metadata=spec(Choice(("x", "y", "z", "-x", "-y", "-z", "+x", "+y", "+z")), "", "line direction"),
    )
    frame: str = field(
        default="body", metadata=spec(_FRAME, "", "body {B} (= the URDF's `base` link) or base {0}")
    )
    speed: float = field(default=0.1, metadata=spec(Real(0.0, 2.0, open_lo=True), "m/s"))
    duration: float = field(default=4.4, metadata=spec(_DURATION, "s"))
    goal: list[float] | None = field(
        default=None, metadata=spec(_POSITION, "m", "point_to_point: goal position in `frame`")
    )
    goal_rpy_deg: list[float] | None = field(
        default=None,
        metadata=spec(Vector(3, Real(-ANGLE_DEG, ANGLE_DEG)), "deg", "point_to_point: orientation offset"),
    )
    orientation: str = field(default="slerp", metadata=spec(Choice(("hold", "slerp"))))
    timing: str = field(default="quintic", metadata=spec(Choice(("quintic", "cubic", "linear"))))
    radius: float = field(default=0.1, metadata=spec(Real(0.0, 2.0, open_lo=True), "m", "circle"))
    normal: list[float] | None = field(
        default=None,
        metadata=spec(
            Vector(3, Real(-REACH_M, REACH_M), nonzero=True, why=" (the circle's axis)", min_norm=MIN_AXIS),
            "1",
            "circle axis in `frame` (default z)",
        ),
    )
    points: list[list[float]] | None = field(
        default=None, metadata=spec(Vectors(_POSITION), "m", "waypoints: positions in `frame`")
    )

    def check(self, name: Callable[[str], str], error: Error, given: set[str]) -> None:
        """The keys a kind needs."""
        for kind, key in (("point_to_point", "goal"), ("waypoints", "points")):
            if self.kind == kind and getattr(self, key) is None:
                raise error(f"{name(key)} is required for kind {kind!r}")


@dataclass
class ControllerTable(ControllerParams):
    """``[controller]``: the Controller's parameters (same rules) and the objective."""

    objective: str = field(
        default="manipulability",
        metadata=spec(Choice(("manipulability", "posture", "joint_limits", "clearance", "none"))),
    )
    resolver: str = field(
        default="closed_form",
        metadata=spec(
            Choice(("closed_form", "qp", "mk")), "", "(3.3), NEO's QP or Maciejewski & Klein (1985)"
        ),
    )
    d_i: float = field(
        default=INFLUENCE,
        metadata=spec(Real(0.0, 2.0, open_lo=True), "m", "qp, mk, clearance: influence distance"),
    )
    d_s: float = field(
        default=STOP_DISTANCE, metadata=spec(Real(0.0, 1.0), "m", "qp, mk: stopping distance (< d_i)")
    )
    xi: float = field(
        default=DAMPER_GAIN,
        metadata=spec(
            Real(0.0, 10.0, open_lo=True),
            "m/s",
            f"qp, mk: approach speed at d_i ({SCAN_DAMPER_GAIN} with scan = true)",
        ),
    )
    avoid_body: bool = field(
        default=True, metadata=spec(Bool(), "", "qp, mk, clearance: avoid Baxter's torso, head, pedestal")
    )
    avoid_self: bool = field(
        default=True, metadata=spec(Bool(), "", "qp, mk: avoid the arm's own links and the other arm")
    )
    manipulability_weight: float = field(
        default=0.0, metadata=spec(Real(0.0, 1e3), "1", "qp: weight of NEO's manipulability term")
    )
    theta_r_deg: list[float] | None = field(
        default=None, metadata=spec(_ANGLES7, "deg", "posture objective: theta_r")
    )
    h2: list[float] | None = field(
        default=None, metadata=spec(Vector(7, Real(0.0, 1e6)), "1", "posture objective: weights")
    )
    limits_weight: float = field(
        default=0.0, metadata=spec(Real(0.0, 1e6), "1", "adds joint-limit avoidance to the objective")
    )
    teach: bool = field(
        default=False, metadata=spec(Bool(), "", "obstacle runs: teach theta_r by null-space motion")
    )
    teach_clearance: float = field(
        default=0.12, metadata=spec(Real(0.0, 1.0), "m", "clearance asked of the taught posture")
    )
    plan: bool = field(
        default=False,
        metadata=spec(
            Bool(),
            "",
            "plan the postures along the whole path first and track them (planning/); the plan replaces objective 'manipulability' (the planner already weighs w along the path), 'clearance' adds its gradient",
        ),
    )
    scan: bool = field(
        default=False,
        metadata=spec(
            Bool(),
            "",
            "objective 'clearance': also pull along the present self-motion towards its clearest reachable posture (planning.SelfMotionScan; reactive: the present pose and obstacles)",
        ),
    )
    plan_samples: int = field(
        default=64, metadata=spec(Int(4, 4096), "1", "plan: self-motion samples per instant")
    )
    plan_d_min: float = field(
        default=0.01, metadata=spec(Real(0.0, 1.0), "m", "plan: the clearance a planned posture needs")
    )

    def check(self, name: Callable[[str], str], error: Error, given: set[str] | None = None) -> None:
        """theta_r_deg is required for the posture objective (unless taught); teach only with it."""
        if self.teach and self.objective != "posture":
            raise error(
                f"{name('teach')} = true teaches theta_r, the posture objective's, but [controller].objective "
                f"is {self.objective!r}: set objective = 'posture' or remove teach"
            )
        if self.teach and self.theta_r_deg is not None:
            raise error(
                f"{name('teach')} = true and [controller].theta_r_deg are both given (the taught posture "
                "would replace theta_r_deg); give one of them"
            )
        if not self.d_s < self.d_i:
            raise error(f"{name('d_s')} = {self.d_s!r} m must be below [controller].d_i = {self.d_i!r} m")
        if self.resolver == "mk" and self.objective != "none":
            raise error(
                f"{name('objective')} = {self.objective!r}: resolver 'mk' takes only objective 'none' "
                "(it has no null-space objective)"
            )
        if self.resolver == "qp" and self.objective not in ("none", "manipulability", "clearance"):
            raise error(
                f"{name('objective')} = {self.objective!r} is a null-space objective of the closed form; "
                "resolver 'qp' takes objective 'none', 'clearance' (k1 xi in its cost) "
                "or 'manipulability' (NEO's term)"
            )
        if self.plan and (self.teach or self.objective in ("posture", "joint_limits")):
            raise error(
                f"{name('plan')} = true makes the planned posture the null-space objective; it does not "
                f"combine with {'teach' if self.teach else f'objective {self.objective!r}'} (use objective "
                "'none', 'manipulability' or 'clearance')"
            )
        if self.scan and (self.objective != "clearance" or self.plan):
            raise error(
                f"{name('scan')} = true scans the self-motion for the clearance objective of a reactive run: "
                + (
                    "it does not combine with plan = true (the plan already chose the postures along the path)"
                    if self.plan
                    else f"set objective = 'clearance' (it is {self.objective!r})"
                )
            )
        if self.scan and not self.k1 > 0:
            raise error(f"{name('k1')} = {self.k1!r}: scan = true pulls in the null space, k1 > 0")
        if self.scan and given is not None and "xi" not in given:
            self.xi = SCAN_DAMPER_GAIN  # the gain the scan was measured with
        if self.plan and not self.k1 > 0:
            raise error(f"{name('k1')} = {self.k1!r}: plan = true tracks the plan in the null space, k1 > 0")
        if self.plan and self.resolver == "mk":
            raise error(f"{name('plan')} = true needs a null-space objective: resolver 'qp' or 'closed_form'")
        if self.objective == "posture" and self.theta_r_deg is None and not self.teach:
            raise error(f"{name('theta_r_deg')} is required for objective 'posture' (or teach = true)")


@dataclass
class ObstacleTable:
    """``[obstacle]`` (optional): a sphere."""

    center: list[float] | None = field(default=None, metadata=spec(_POSITION, "m", "required"))
    frame: str = field(default="body", metadata=spec(_FRAME))
    radius: float = field(default=0.1, metadata=spec(Real(0.0, 2.0, open_lo=True), "m"))

    def check(self, name: Callable[[str], str], error: Error, given: set[str]) -> None:
        """The centre is required."""
        if self.center is None:
            raise error(f"{name('center')} is required")


@dataclass
class SecondArmTable:
    """``[second_arm]`` (optional): the other arm in the same run, with its own task.

    ``task = "relative"`` keeps its hand's pose relative to the first arm's hand (carrying a box);
    ``"trajectory"`` follows ``[second_arm.trajectory]`` (the keys of ``[trajectory]``, in its own
    frames); ``"hold"`` keeps its hand where it starts. It has the first arm's ``[controller]``.
    """

    q0: str | None = field(
        default="thesis_start", metadata=spec(Choice(()), "", "named start pose (or give q0_deg)")
    )
    q0_deg: list[float] | None = field(default=None, metadata=spec(_ANGLES7, "deg", "start configuration"))
    task: str = field(default="hold", metadata=spec(Choice(("hold", "relative", "trajectory"))))

    def check(self, name: Callable[[str], str], error: Error, given: set[str]) -> None:
        """One start: q0 or q0_deg."""
        if "q0" in given and "q0_deg" in given:
            raise error(
                f"{name('q0')} = {self.q0!r} and [second_arm].q0_deg are both given; give one of them"
            )
        if "q0_deg" in given:
            self.q0 = None


@dataclass
class RobotTable:
    """``[robot]`` (optional): which robot; Baxter when absent.

    ``name`` is a built-in robot (``[robot].tool`` one of its tool frames), or ``urdf``, ``base`` and
    ``tip`` load any other 7-joint arm from its URDF file. A relative ``urdf`` in an experiment file
    (:func:`load_toml`) is taken from that file's folder, so a TOML file and its URDF can move together;
    given to :func:`validate` as data, or as ``--urdf`` on the command line, from the current folder.
    A one-arm robot ignores ``[run].arm``; its start pose ``[run].q0`` is one of its
    own named poses (default: its first).
    """

    name: str = field(
        default="baxter",
        metadata=spec(Choice(("baxter", "panda", "iiwa14", "xarm7", "sawyer")), "", "a built-in robot"),
    )
    tool: str | None = field(default=None, metadata=spec(Choice(()), "", "a tool frame of that robot"))
    urdf: str | None = field(
        default=None,
        metadata=spec(Choice(()), "", "any other arm: its URDF file (relative: to the TOML file's folder)"),
    )
    base: str | None = field(default=None, metadata=spec(Choice(()), "", "urdf: the chain's base link"))
    tip: str | None = field(default=None, metadata=spec(Choice(()), "", "urdf: the chain's tip link"))

    def check(self, name: Callable[[str], str], error: Error, given: set[str]) -> None:
        """urdf with base and tip, and not with a built-in name or tool."""
        if self.urdf is None:
            if self.base is not None or self.tip is not None:
                raise error(f"{name('base')} and [robot].tip go with [robot].urdf")
            return
        if "name" in given and self.name != "baxter":
            raise error(f"{name('urdf')} and [robot].name exclude each other")
        if self.base is None or self.tip is None:
            raise error(f"{name('urdf')} needs [robot].base and [robot].tip (link names)")
        if self.tool is not None:
            raise error(
                f"{name('tool')} names a built-in tool frame; with [robot].urdf the tool is [robot].tip"
            )


TABLES: dict[str, type] = {
    "robot": RobotTable,
    "run": RunTable,
    "trajectory": TrajectoryTable,
    "controller": ControllerTable,
    "obstacle": ObstacleTable,
    "second_arm": SecondArmTable,
}
OPTIONAL_TABLES = ("robot", "obstacle", "second_arm")
# key -> field of each table (its rule: SCHEMA[table][key].metadata["rule"]), generated from TABLES
SCHEMA: dict[str, dict[str, Any]] = {t: {f.name: f for f in fields(c)} for t, c in TABLES.items()}


def validate(data: Mapping[str, Any], source: str = "config") -> dict[str, dict[str, Any]]:
    """Check ``data`` against the tables of :data:`TABLES`; return it with the defaults filled in.

    The result is plain tables (dicts) built from the checked dataclass instances; an optional
    key that is not given (default None) is absent.

    Raises:
        ConfigError: an unknown table or key, a wrong type or a value out of range;
            the message names the key as ``[table].key``, the value and the rule.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: expected tables {', '.join(TABLES)}, got {type(data).__name__}")
    unknown = set(data) - set(TABLES)
    if unknown:
        raise ConfigError(
            f"{source}: unknown table [{sorted(unknown)[0]}]; expected one of {', '.join(TABLES)}"
        )
    objs: dict[str, Any] = {}
    scene = None
    second_trajectory = None
    for table, cls in TABLES.items():
        given = data.get(table)
        if given is None:
            if table in OPTIONAL_TABLES:
                continue
            given = {}
        if table == "obstacle" and isinstance(given, list):  # [[obstacle]]: a scene (geometry.Scene)
            from baxter_redundancy.geometry import Scene

            scene = Scene.from_mappings(given, source)  # checked: ConfigError names obstacle and key
            continue
        if table == "second_arm" and isinstance(given, Mapping) and "trajectory" in given:
            tr = given["trajectory"]
            if not isinstance(tr, Mapping):
                raise ConfigError(f"{source}: [second_arm.trajectory] must be a table, got {tr!r}")
            second_trajectory = asdict(
                from_mapping(
                    TrajectoryTable, tr, lambda k: f"[second_arm.trajectory].{k}", ConfigError,
                    prefix=f"{source}: ", allow_none=False,
                )
            )  # fmt: skip
            given = {k: v for k, v in given.items() if k != "trajectory"}
        if not isinstance(given, Mapping):
            raise ConfigError(f"{source}: [{table}] must be a table, got {given!r}")
        objs[table] = from_mapping(
            cls, given, lambda k, t=table: f"[{t}].{k}", ConfigError, prefix=f"{source}: ", allow_none=False
        )
    out: dict[str, Any] = {t: {k: v for k, v in asdict(o).items() if v is not None} for t, o in objs.items()}
    if "urdf" in out.get("robot", {}):  # a URDF arm is not the built-in robot the name defaults to
        out["robot"].pop("name", None)
    if scene is not None:
        out["obstacle"] = [dict(t) for t in data["obstacle"]]  # [[obstacle]]: the checked tables, as given
    c = out["controller"]
    if c["teach"] and not isinstance(out.get("obstacle"), Mapping):
        raise ConfigError(f"{source}: [controller].teach needs an [obstacle] table (one sphere)")
    if "second_arm" in out:
        sa = out["second_arm"]
        if sa["task"] == "trajectory" and second_trajectory is None:
            raise ConfigError(
                f"{source}: [second_arm].task = 'trajectory' needs a [second_arm.trajectory] table"
            )
        if sa["task"] != "trajectory" and second_trajectory is not None:
            raise ConfigError(
                f"{source}: [second_arm.trajectory] is given but [second_arm].task = {sa['task']!r}; "
                "set task = 'trajectory'"
            )
        if second_trajectory is not None:
            sa["trajectory"] = {k: v for k, v in second_trajectory.items() if v is not None}
        if c["teach"]:
            raise ConfigError(f"{source}: [controller].teach is for one arm; remove it or [second_arm]")
    if "robot" in out:
        _robot_rules(out, source)
    _run_rules(out, source)
    _check_names(out, source)
    _check_starts(out, source)
    objs["controller"].check_stable(
        out["run"]["dt"], ConfigError, f"{source}: [controller].kp", ".ko", "[run].dt"
    )
    ma = out["controller"].get("max_acceleration")
    if isinstance(ma, list) and len(ma) not in (1, 7):  # every arm a config runs has 7 joints
        raise ConfigError(
            f"{source}: [controller].max_acceleration must be one number or 7 (one per joint, rad/s^2), "
            f"got {len(ma)}"
        )
    return out


def config_keys_markdown() -> str:
    """The README's table of the config keys, generated from :data:`TABLES`."""
    lines = ["| key | default | unit | rule | meaning |", "| --- | --- | --- | --- | --- |"]
    for table, cls in TABLES.items():
        for row in fields_table(cls, f"[{table}]."):
            lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def _run_rules(cfg: dict[str, dict[str, Any]], source: str) -> None:
    """The rules tying [run].dt to the duration: at least one step, at most :data:`MAX_STEPS` steps."""
    r = cfg["run"]
    dt = r["dt"]  # (its range, [MIN_DT, the command timeout), is the rule DT of [run].dt)
    for key, duration in _durations(cfg):  # each arm's: the second arm gets the same caps
        _steps_rule(dt, key, duration, source)


def _durations(cfg: Mapping[str, Any]) -> list[tuple[str, float]]:
    """The run length of each arm (key, s): [run].duration, else each arm's trajectory's."""
    r, second = cfg["run"], (cfg.get("second_arm") or {}).get("trajectory")
    if "duration" in r:
        return [("[run].duration", r["duration"])]
    own = [("[trajectory].duration", cfg["trajectory"]["duration"])]
    return own + ([("[second_arm.trajectory].duration", second["duration"])] if second else [])


def _steps_rule(dt: float, key: str, duration: float, source: str) -> None:
    if duration < dt:
        raise ConfigError(
            f"{source}: {key} = {duration!r} s is shorter than [run].dt = {dt!r} s: the run would have no step"
        )
    steps = round(duration / dt)
    if steps > MAX_STEPS:
        raise ConfigError(
            f"{source}: [run].dt = {dt!r} s makes {key} = {duration!r} s {steps} steps; "
            f"at most {MAX_STEPS} allowed"
        )


def run_names(cfg: Mapping[str, Any]) -> list[str]:
    """The names of the runs a validated config writes: ``[run].name``, or with ``[second_arm]`` one
    run per arm, ``<name>_<arm>`` (the first arm's, then the other's)."""
    r = cfg["run"]
    if "second_arm" not in cfg:
        return [r["name"]]
    other = "right" if r["arm"] == "left" else "left"
    return [f"{r['name']}_{r['arm']}", f"{r['name']}_{other}"]


def _check_names(cfg: dict[str, Any], source: str) -> None:
    """Every run folder's name, the derived ones included, before any computation."""
    name = cfg["run"]["name"]
    for run in run_names(cfg):
        if run in RESERVED_NAMES:
            raise ConfigError(
                f"{source}: [run].name {name!r} is reserved for the run folder's own entries "
                f"({', '.join(sorted(RESERVED_NAMES))}); choose another name"
            )
        if run != name:
            problem = SafeName().problem(run)
            if problem is not None:
                raise ConfigError(
                    f"{source}: [run].name {name!r} with [second_arm] names the run of each arm "
                    f"'<name>_<arm>', and {run[:40] + '...' if len(run) > 60 else run!r} "
                    f"({len(run)} characters) {problem.split(', got ')[0]}; shorten [run].name"
                )


def is_baxter(cfg: Mapping[str, Any]) -> bool:
    """Whether a validated config runs Baxter (no ``[robot]`` table, or ``name = "baxter"``)."""
    rb = cfg.get("robot")
    return rb is None or (rb.get("name", "baxter") == "baxter" and "urdf" not in rb)


def config_arm(cfg: Mapping[str, Any], side: str | None = None) -> Any:
    """The :class:`~baxter_redundancy.Arm` of a config: Baxter's ``side`` (default ``[run].arm``) arm
    with ``[run].tool``, or the ``[robot]`` table's arm.

    Raises:
        ConfigError: a robot, tool or URDF that cannot be loaded (naming the key).
    """
    import baxter_redundancy as br
    from baxter_redundancy.errors import BaxterRedundancyError

    r = cfg["run"]
    if is_baxter(cfg):
        return br.baxter.arm(side or r["arm"], tool=r["tool"])
    rb = cfg["robot"]
    try:
        if "urdf" in rb:
            return br.Arm.from_urdf(rb["urdf"], base_link=rb["base"], tip_link=rb["tip"], name="arm")
        return br.robots.load(rb["name"], tool=rb.get("tool"))
    except BaxterRedundancyError as exc:
        raise ConfigError(f"[robot]: {exc}") from None


def arm_key(cfg: Mapping[str, Any]) -> str:
    """The name of a config's arm on its robot: ``[run].arm`` for Baxter, else the arm's own name."""
    return cfg["run"]["arm"] if is_baxter(cfg) else config_arm(cfg).name


def _robot_rules(cfg: dict[str, Any], source: str) -> None:
    """A one-arm robot: no [second_arm], no Baxter tool or right arm, its own default start pose, and
    no obstacle or avoidance when it has no collision capsules (never another arm's shapes)."""
    import numpy as np

    if is_baxter(cfg):
        if "tool" in cfg["robot"]:
            raise ConfigError(f"{source}: [robot].tool: Baxter's tool is [run].tool")
        return
    r, c = cfg["run"], cfg["controller"]
    what = cfg["robot"].get("urdf") or cfg["robot"]["name"]
    if "second_arm" in cfg:
        raise ConfigError(f"{source}: [second_arm] needs a two-arm robot (baxter); {what} has one arm")
    if r["arm"] != "left":
        raise ConfigError(f"{source}: [run].arm = {r['arm']!r} is Baxter's; {what} has one arm")
    if r["tool"] != "hand":
        raise ConfigError(f"{source}: [run].tool = {r['tool']!r} is Baxter's; give [robot].tool")
    try:
        arm = config_arm(cfg)
    except ConfigError as exc:  # a URDF that cannot be read: say which experiment file names it
        raise ConfigError(f"{source}: {exc}") from None
    if arm.n != 7:  # the [run] start (q0_deg), controllers and objectives are 7-joint
        raise ConfigError(f"{source}: [robot]: a run needs a 7-joint arm; {what} has {arm.n} joints")
    if not np.isfinite(arm.velocity_limits).all():  # the commands are checked against these caps
        none = ", ".join(
            n for n, v in zip(arm.joint_names, arm.velocity_limits, strict=True) if not np.isfinite(v)
        )
        raise ConfigError(
            f"{source}: [robot]: a run needs a speed limit on every joint; {what} gives none "
            f"(no <limit velocity>, or 0) for {none}"
        )
    if r.get("q0") == "thesis_start" and "thesis_start" not in arm.poses:  # Baxter's default pose
        from baxter_redundancy.sim.robot import start_pose

        named = [p for p in arm.poses if np.array_equal(arm.pose(p), start_pose(arm))]
        if named:
            r["q0"] = named[0]
        else:
            r.pop("q0")
            r["q0_deg"] = np.degrees(start_pose(arm)).tolist()
    from baxter_redundancy.robots.capsules import model_of

    if model_of(arm) is None:
        uses = []
        if "obstacle" in cfg:
            uses.append("[obstacle]")
        if c["resolver"] != "closed_form" and c["avoid_self"]:  # its own links; without them and
            # without obstacles the resolver runs as it does in Python (proximity None: limits only)
            uses.append(f"[controller].resolver = {c['resolver']!r} with avoid_self = true")
        if c["objective"] == "clearance":
            uses.append("[controller].objective = 'clearance'")
        if c["teach"]:
            uses.append("[controller].teach")
        if c["plan"]:  # the planner weighs the clearance of the arm's own links along the path
            uses.append("[controller].plan")
        if uses:
            own = " (for the resolver: avoid_self = false)" if any("avoid_self" in u for u in uses) else ""
            raise ConfigError(
                f"{source}: {', '.join(uses)} need(s) the arm's collision capsules, and {what} has none "
                f"(avoidance never uses another arm's shapes): remove them{own} or run an arm with capsules"
            )


def _check_starts(cfg: dict[str, Any], source: str) -> None:
    """The start of each arm (a known pose, within the joint limits), before any computation."""
    from baxter_redundancy.experiments.runner import initial_configuration

    r = cfg["run"]
    starts = [(r["arm"], r, "[run]")]
    if "second_arm" in cfg:
        starts.append(("right" if r["arm"] == "left" else "left", cfg["second_arm"], "[second_arm]"))
    for side, table, key in starts:
        try:
            initial_configuration(config_arm(cfg, side), table, key)
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None


def record_every(cfg: Mapping[str, Any]) -> int:
    """[run].record_every of a validated config, or the default: ceil(steps / MAX_SAMPLES), at least 1
    (steps of the longest arm of a two-arm run)."""
    r = cfg["run"]
    if "record_every" in r:
        return int(r["record_every"])
    steps = max(round(d / r["dt"]) for _, d in _durations(cfg))  # the longest arm's
    return max(1, -(-steps // MAX_SAMPLES))


def _read_config(p: Path) -> str:
    """The text of experiment file ``p``: a regular file of at most :data:`MAX_CONFIG_BYTES` bytes.

    Not a regular file (a device such as /dev/zero, a FIFO, a socket): refused before it is
    opened, as nothing bounds what it yields (a FIFO would also block the open). The size is
    checked on the open file, and at most one byte more than the cap is ever read (a file that
    grows after the check).
    """
    import os
    import stat

    st = p.stat()  # follows symlinks: a link to a TOML file is fine
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(p)
    if not stat.S_ISREG(st.st_mode):
        kind = (
            "a character device" if stat.S_ISCHR(st.st_mode)
            else "a block device" if stat.S_ISBLK(st.st_mode)
            else "a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode)
            else "a socket" if stat.S_ISSOCK(st.st_mode)
            else "not a regular file"
        )  # fmt: skip
        raise ConfigError(f"experiment file {p} is {kind}, not a regular file; give a TOML file")
    with open(p, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        data = fh.read(MAX_CONFIG_BYTES + 1) if size <= MAX_CONFIG_BYTES else b""
    if size > MAX_CONFIG_BYTES or len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(
            f"experiment file {p} has {max(size, len(data)):,} bytes, more than the {MAX_CONFIG_BYTES:,} "
            "an experiment file may have; give a TOML file"
        )
    return data.decode("utf-8")


def load_toml(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read and validate an experiment file (a regular file of at most :data:`MAX_CONFIG_BYTES` bytes).

    A relative ``[robot].urdf`` is taken from the file's folder (it becomes that folder joined with it:
    ``configs/arm.toml`` with ``urdf = "arm.urdf"`` gives ``configs/arm.urdf``); an absolute one is kept.
    """
    p = Path(path)
    try:
        raw = tomllib.loads(_read_config(p))
    except FileNotFoundError:
        raise ConfigError(f"experiment file {p} not found") from None
    except IsADirectoryError:
        raise ConfigError(f"experiment file {p} is a folder; give a TOML file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"experiment file {p} is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
            f"{exc.start}); give a TOML file"
        ) from None
    except OSError as exc:
        raise ConfigError(f"cannot read experiment file {p}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from exc
    except (ValueError, RecursionError) as exc:  # an integer of > 4300 digits, arrays nested thousands deep
        raise ConfigError(f"{p}: not a usable TOML file: {toml_problem(exc)}") from None
    rb = raw.get("robot")
    if isinstance(rb, dict) and isinstance(rb.get("urdf"), str) and rb["urdf"]:
        urdf = Path(rb["urdf"])
        if not urdf.is_absolute():  # from the file's folder, not the current one
            raw["robot"] = {**rb, "urdf": str(p.parent / urdf)}
    return validate(raw, str(p))


def merged(base: Mapping[str, Any], **tables: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of ``base`` with some keys of some tables replaced."""
    out = copy.deepcopy(dict(base))
    for table, keys in tables.items():
        out.setdefault(table, {}).update(keys)
    return out
