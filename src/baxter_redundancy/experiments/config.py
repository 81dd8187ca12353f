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
from pathlib import Path
from typing import Any

from baxter_redundancy.errors import ConfigError
from baxter_redundancy.loop.runner import MAX_STEPS, MIN_DT
from baxter_redundancy.robots.baxter_data import COMMAND_TIMEOUT

Check = Callable[[Any], str | None]  # returns an error message or None

# Range of positions (m) in a config: Baxter's arm reaches about 1.1 m from its shoulder and
# the shoulders sit 0.3 m from the body origin, so 10 m is generous and 1e300 is refused.
REACH_M = 10.0
# Range of angles (deg) in a config: one full turn either way. Every joint angle of Baxter
# lies within +-176 deg and every orientation has roll-pitch-yaw angles within +-180 deg, so a
# value beyond a turn is a mistake (the joint limits themselves are checked against the arm).
ANGLE_DEG = 360.0
MAX_SAMPLES = 100_000  # recorded samples of a run when [run].record_every is not given


def _num(lo: float = -math.inf, hi: float = math.inf, open_lo: bool = False) -> Check:
    def check(v: Any) -> str | None:
        if isinstance(v, bool) or not isinstance(v, int | float):
            return f"must be a number, got {type(v).__name__} {v!r}"
        if not math.isfinite(v):
            return f"must be finite, got {v!r}"
        if (v <= lo if open_lo else v < lo) or v > hi:
            return f"must be in {'(' if open_lo else '['}{lo}, {hi}], got {v!r}"
        return None

    return check


def _int(lo: int = 0, hi: int | None = None) -> Check:
    def check(v: Any) -> str | None:
        if isinstance(v, bool) or not isinstance(v, int):
            return f"must be an integer, got {type(v).__name__} {v!r}"
        if hi is not None and v > hi:
            return f"must be <= {hi}, got {v!r}"
        return None if v >= lo else f"must be >= {lo}, got {v!r}"

    return check


def _str(*choices: str) -> Check:
    def check(v: Any) -> str | None:
        if not isinstance(v, str):
            return f"must be a string, got {type(v).__name__} {v!r}"
        if choices and v not in choices:
            return f"must be one of {', '.join(map(repr, choices))}, got {v!r}"
        return None

    return check


def _vec(n: int | None, lo: float = -math.inf, hi: float = math.inf) -> Check:
    def check(v: Any) -> str | None:
        if not isinstance(v, list | tuple) or (n is not None and len(v) != n):
            return f"must be a list of {n if n is not None else 'some'} numbers, got {v!r}"
        for i, x in enumerate(v):
            msg = _num(lo, hi)(x)
            if msg:
                return f"entry {i} {msg}"
        return None

    return check


def _vecs(n: int, lo: float = -math.inf, hi: float = math.inf) -> Check:
    def check(v: Any) -> str | None:
        if not isinstance(v, list | tuple) or not v:
            return f"must be a non-empty list of {n}-vectors, got {v!r}"
        for i, x in enumerate(v):
            msg = _vec(n, lo, hi)(x)
            if msg:
                return f"entry {i} {msg}"
        return None

    return check


def _q0(v: Any) -> str | None:
    return _str()(v)


def _name(v: Any) -> str | None:
    """A run name: one safe folder name (it names the run's folder)."""
    from baxter_redundancy._io import check_component

    try:
        check_component(v, "")
    except ConfigError as exc:
        return str(exc).strip()
    return None


def _bool(v: Any) -> str | None:
    return None if isinstance(v, bool) else f"must be true or false, got {v!r}"


SCHEMA: dict[str, dict[str, tuple[Check, Any]]] = {
    # key: (check, default); default None = optional, absent
    "run": {
        "name": (_name, "run"),
        "arm": (_str("left", "right"), "left"),
        "tool": (_str("hand", "gripper", "null_gripper", "electric_gripper"), "hand"),
        "q0": (_q0, "thesis_start"),
        "q0_deg": (_vec(7, -ANGLE_DEG, ANGLE_DEG), None),
        "dt": (_num(0.0, 0.5, open_lo=True), 0.01),
        "duration": (_num(0.0, 3600.0, open_lo=True), None),
        "seed": (_int(0), 0),
        # default: chosen by the runner so that at most MAX_SAMPLES samples are recorded
        "record_every": (_int(1, MAX_STEPS), None),
        "position_tolerance_m": (_num(0.0, 10.0, open_lo=True), 0.01),
        "orientation_tolerance_rad": (_num(0.0, math.pi, open_lo=True), 0.05),
    },
    "trajectory": {
        "kind": (_str("line", "point_to_point", "circle", "waypoints"), "line"),
        "axis": (_str("x", "y", "z", "-x", "-y", "-z", "+x", "+y", "+z"), "y"),
        "frame": (_str("base", "body"), "body"),
        "speed": (_num(0.0, 2.0, open_lo=True), 0.1),
        "duration": (_num(0.0, 3600.0, open_lo=True), 4.4),
        "goal": (_vec(3, -REACH_M, REACH_M), None),  # point_to_point: goal position (m) in `frame`
        "goal_rpy_deg": (_vec(3, -ANGLE_DEG, ANGLE_DEG), None),  # point_to_point: orientation offset (deg)
        "orientation": (_str("hold", "slerp"), "slerp"),
        "timing": (_str("quintic", "cubic", "linear"), "quintic"),
        "radius": (_num(0.0, 2.0, open_lo=True), 0.1),  # circle
        "normal": (_vec(3, -REACH_M, REACH_M), None),  # circle axis in `frame` (default z)
        "points": (_vecs(3, -REACH_M, REACH_M), None),  # waypoints: positions (m) in `frame`
    },
    "controller": {
        "k1": (_num(0.0, 1e6), 0.0),
        "kp": (_num(0.0, 1e3), 10.0),
        "ko": (_num(0.0, 1e3), 10.0),
        "task": (_str("pose", "position"), "pose"),
        "method": (_str("pinv", "dls"), "pinv"),
        "lam_max": (_num(0.0, 10.0), 0.05),
        "eps": (_num(0.0, 10.0, open_lo=True), 0.05),
        "objective": (_str("manipulability", "posture", "joint_limits", "none"), "manipulability"),
        "theta_r_deg": (_vec(7, -ANGLE_DEG, ANGLE_DEG), None),
        "h2": (_vec(7, 0.0, 1e6), None),
        "limits_weight": (_num(0.0, 1e6), 0.0),  # adds joint-limit avoidance to the objective
        "gain_bound": (_vec(2, 0.0, 1e6), None),  # [k3, qdot_H (rad/s)] of (3.4)
        "teach": (_bool, False),  # obstacle runs: teach theta_r by null-space motion
        "teach_clearance": (_num(0.0, 1.0), 0.12),  # clearance (m) asked of the taught posture
    },
    "obstacle": {
        "center": (_vec(3, -REACH_M, REACH_M), None),
        "frame": (_str("base", "body"), "body"),
        "radius": (_num(0.0, 2.0, open_lo=True), 0.1),
    },
}
REQUIRED = {"obstacle": ("center",)}


def validate(data: Mapping[str, Any], source: str = "config") -> dict[str, dict[str, Any]]:
    """Check ``data`` against :data:`SCHEMA`; return it with the defaults filled in.

    Raises:
        ConfigError: an unknown table or key, a wrong type or a value out of range;
            the message names the key as ``[table].key``.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: expected tables {', '.join(SCHEMA)}, got {type(data).__name__}")
    unknown = set(data) - set(SCHEMA)
    if unknown:
        raise ConfigError(
            f"{source}: unknown table [{sorted(unknown)[0]}]; expected one of {', '.join(SCHEMA)}"
        )
    out: dict[str, dict[str, Any]] = {}
    for table, keys in SCHEMA.items():
        given = data.get(table)
        if given is None:
            if table == "obstacle":
                continue
            given = {}
        if not isinstance(given, Mapping):
            raise ConfigError(f"{source}: [{table}] must be a table, got {given!r}")
        bad = set(given) - set(keys)
        if bad:
            raise ConfigError(
                f"{source}: unknown key [{table}].{sorted(bad)[0]}; expected one of {', '.join(keys)}"
            )
        vals: dict[str, Any] = {}
        for key, (check, default) in keys.items():
            if key in given:
                msg = check(given[key])
                if msg:
                    raise ConfigError(f"{source}: [{table}].{key} {msg}")
                vals[key] = copy.deepcopy(given[key])
            elif default is not None and not (table == "run" and key == "q0" and "q0_deg" in given):
                vals[key] = default  # (q0's default stays out when q0_deg is given: one start)
        for key in REQUIRED.get(table, ()):
            if key not in vals:
                raise ConfigError(f"{source}: [{table}].{key} is required")
        out[table] = vals
    if "q0" in data.get("run", {}) and "q0_deg" in data.get("run", {}):
        raise ConfigError(
            f"{source}: [run].q0 = {data['run']['q0']!r} and [run].q0_deg are both given; give one of them"
        )
    c = out["controller"]
    if c["objective"] == "posture" and "theta_r_deg" not in c and not c["teach"]:
        raise ConfigError(
            f"{source}: [controller].theta_r_deg is required for objective 'posture' (or teach = true)"
        )
    if c["teach"] and "obstacle" not in out:
        raise ConfigError(f"{source}: [controller].teach needs an [obstacle] table")
    dt = out["run"]["dt"]
    _run_rules(out, source)
    if c["kp"] * dt >= 1 or c["ko"] * dt >= 1:
        raise ConfigError(f"{source}: [controller].kp and .ko times [run].dt must be < 1 (dt = {dt})")
    t = out["trajectory"]
    if t["kind"] == "point_to_point" and "goal" not in t:
        raise ConfigError(f"{source}: [trajectory].goal is required for kind 'point_to_point'")
    if t["kind"] == "waypoints" and "points" not in t:
        raise ConfigError(f"{source}: [trajectory].points is required for kind 'waypoints'")
    if "normal" in t and not math.hypot(*t["normal"]) > 0:
        raise ConfigError(
            f"{source}: [trajectory].normal must be a non-zero 3-vector (the circle's axis), "
            f"got {[float(x) for x in t['normal']]}"
        )
    return out


def _run_rules(cfg: dict[str, dict[str, Any]], source: str) -> None:
    """The rules tying [run].dt to the duration: a sane control period, at least one step, at most
    :data:`MAX_STEPS` steps."""
    r = cfg["run"]
    dt = r["dt"]
    if dt < MIN_DT:
        raise ConfigError(f"{source}: [run].dt must be >= {MIN_DT:g} s, got {dt!r}")
    if dt >= COMMAND_TIMEOUT:
        raise ConfigError(
            f"{source}: [run].dt = {dt!r} s must be below Baxter's {COMMAND_TIMEOUT} s command timeout "
            "(a command not renewed within it stops the arm)"
        )
    key = "[run].duration" if "duration" in r else "[trajectory].duration"
    duration = r.get("duration", cfg["trajectory"]["duration"])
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


def record_every(cfg: Mapping[str, Any]) -> int:
    """[run].record_every of a validated config, or the default: ceil(steps / MAX_SAMPLES), at least 1."""
    r = cfg["run"]
    if "record_every" in r:
        return int(r["record_every"])
    steps = round(r.get("duration", cfg["trajectory"]["duration"]) / r["dt"])
    return max(1, -(-steps // MAX_SAMPLES))


def load_toml(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read and validate an experiment file."""
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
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
    return validate(raw, str(p))


def merged(base: Mapping[str, Any], **tables: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of ``base`` with some keys of some tables replaced."""
    out = copy.deepcopy(dict(base))
    for table, keys in tables.items():
        out.setdefault(table, {}).update(keys)
    return out
