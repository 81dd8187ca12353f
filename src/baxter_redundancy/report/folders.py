"""Read the folders the report is given: a demo (or track) run folder, a search, an IK self-motion.

Every file is checked as it is read, and anything wrong with it is an :class:`InputError`
naming the file and what is wrong (one line; the CLI's exit status 2), never a traceback:
``summary.json`` must be a list of run entries each with a ``name`` (and an optional ``dir``,
a folder *inside* the run folder: ``..``, an absolute path or a symlink leading out is
refused), a run's ``meta.json`` an object with the fields :meth:`Result.save` writes, its
``timeseries.csv`` the columns of :meth:`Result.columns` with at least one complete row,
``search.json`` the object :meth:`SearchResult.to_json` writes and ``manifold.csv`` the
columns ``ik --all-postures`` writes.

A run's ``timeseries.csv`` is streamed: its rows are counted (bytes, not parsed), then parsed
once, block by block, keeping only the frames the page shows (:data:`MAX_FRAMES`, evenly
thinned as :func:`~baxter_redundancy.report.data.run_data` thins) and the smallest clearance of
the whole run; memory stays flat however many rows the run has.
"""

from __future__ import annotations

import json
import math
import os
import stat
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.loop.result import METADATA, TIMESERIES, Result
from baxter_redundancy.report.data import MAX_FRAMES, _thin
from baxter_redundancy.robots import baxter
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.robot import Event

__all__ = [
    "RunFrames",
    "read_demo_folder",
    "read_ik_folder",
    "read_run_folder",
    "read_search_folder",
]

MAX_JSON_BYTES = 256 * 2**20  # larger than any summary, meta or search file this program writes
BLOCK_ROWS = 4096  # rows of a CSV parsed at once
_CHUNK = 2**20  # bytes read at once when counting rows
MAX_LINE_CHARS = 2**20  # longer than any line of a CSV this program writes (a row: about 1 kB)


class RunFrames(Result):
    """A run read from its folder for the page: only the frames shown, and the whole run's figures.

    Its samples are the rows kept (at most ``max_frames``); ``rows`` is the number of rows of
    its ``timeseries.csv``, and :attr:`min_obstacle_distance` the smallest clearance over all of
    them (not only the kept ones). ``source`` is the run's folder.
    """

    rows: int = 0
    clearance_min: float | None = None
    source: Path | None = None

    @property
    def min_obstacle_distance(self) -> float | None:  # type: ignore[override]
        """The smallest link-obstacle distance over every row of the run (m), None without obstacle."""
        return None if self.obstacle_distance is None else self.clearance_min


# --------------------------------------------------------------------------- small checks
def _bad(path: Path, what: str) -> InputError:
    return InputError(f"{path}: {what}")


def _read_json(path: Path) -> Any:
    """The JSON value of ``path`` (a regular file of at most :data:`MAX_JSON_BYTES`)."""
    try:
        size = path.stat().st_size
        if not path.is_file():
            raise _bad(path, "is not a file")
        if size > MAX_JSON_BYTES:
            raise _bad(path, f"is {size / 2**20:.0f} MB, more than any file this program writes")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise _bad(path, "is missing") from None
    except UnicodeDecodeError as exc:
        raise _bad(path, f"is not UTF-8 text (byte offset {exc.start})") from None
    except OSError as exc:
        raise _bad(path, f"cannot be read ({exc.strerror or exc})") from None
    try:
        return json.loads(text)
    except ValueError as exc:
        raise _bad(path, f"is not valid JSON ({exc})") from None
    except RecursionError:  # arrays or objects nested thousands deep: nothing this program writes
        raise _bad(path, "is not JSON this program writes (values nested too deep)") from None


def _is_num(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _need(
    d: dict[str, Any], key: str, path: Path, where: str, check: Callable[[Any], bool], what: str
) -> Any:
    if key not in d:
        raise _bad(path, f"{where}has no {key!r}")
    if not check(d[key]):
        raise _bad(path, f"{where}{key!r} must be {what}, got {_short(d[key])}")
    return d[key]


def _short(x: Any) -> str:
    s = json.dumps(x) if not isinstance(x, str) else repr(x)
    return s if len(s) <= 40 else s[:37] + "..."


def _numbers(n: int | None = None, finite: bool = False) -> Callable[[Any], bool]:
    def ok(x: Any) -> bool:
        return (
            isinstance(x, list)
            and (n is None or len(x) == n)
            and all(_is_num(v) and (not finite or math.isfinite(v)) for v in x)
        )

    return ok


def _inside(root: Path, rel: str, path: Path, where: str) -> Path:
    """``root / rel`` when it is a folder strictly inside ``root`` (symlinks resolved), else refused."""
    if not rel or rel.startswith("/") or os.path.isabs(rel) or "\x00" in rel:
        raise _bad(path, f"{where}'dir' {rel!r} must be a folder inside the run folder")
    target = (root / rel).resolve()
    if target == root or root not in target.parents:
        raise _bad(path, f"{where}'dir' {rel!r} leads outside the run folder {root}; refused")
    return target


def _inside_file(root: Path, p: Path) -> Path:
    """``p`` when its real path lies inside ``root`` (a symlink leading out is refused)."""
    if os.path.lexists(p):
        real = p.resolve()
        if root not in real.parents:
            raise _bad(p, f"leads outside the run folder {root} (to {real}); refused")
    return p


# --------------------------------------------------------------------------- demo folder
def read_demo_folder(
    path: str | Path, max_frames: int = MAX_FRAMES
) -> tuple[list[RunFrames], dict[str, Any]]:
    """The runs of a demo (or track) run folder, in ``summary.json`` order, and its ``experiment.json``.

    Each run keeps only the frames the page shows (see :func:`read_run_folder`).

    Raises:
        InputError: a file missing or malformed (named, with what is wrong), a run's ``dir``
            leading outside the folder.
    """
    d = Path(path).resolve()
    sp = _inside_file(d, d / "summary.json")
    summary = _read_json(sp)
    if not isinstance(summary, list):
        raise _bad(sp, f"must be a list of run entries, got {type(summary).__name__} {_short(summary)}")
    if not summary:
        raise _bad(sp, "lists no run")
    results = []
    for i, e in enumerate(summary):
        where = f"entry {i}: "
        if not isinstance(e, dict):
            raise _bad(sp, f"entry {i} must be an object, got {_short(e)}")
        name = _need(e, "name", sp, where, lambda x: isinstance(x, str) and x != "", "a non-empty string")
        rel = e.get("dir", name)
        if not isinstance(rel, str):
            raise _bad(sp, f"{where}'dir' must be a string, got {_short(rel)}")
        results.append(read_run_folder(_inside(d, rel, sp, where), max_frames=max_frames, root=d))
    exp = _inside_file(d, d / "experiment.json")
    extra = _read_json(exp) if os.path.lexists(exp) else {}
    if not isinstance(extra, dict):
        raise _bad(exp, f"must be an object, got {_short(extra)}")
    return results, extra


def _read_meta(path: Path) -> dict[str, Any]:
    meta = _read_json(path)
    if not isinstance(meta, dict):
        raise _bad(path, f"must be an object, got {type(meta).__name__} {_short(meta)}")
    _need(meta, "name", path, "", lambda x: isinstance(x, str), "a string")
    names = _need(
        meta,
        "joint_names",
        path,
        "",
        lambda x: isinstance(x, list) and 0 < len(x) <= 64 and all(isinstance(v, str) for v in x),
        "a list of joint names",
    )
    n = len(names)
    for key in ("lower", "upper", "velocity_limits"):
        _need(meta, key, path, "", _numbers(n), f"a list of {n} numbers")
    _need(meta, "stats", path, "", lambda x: isinstance(x, dict), "an object")
    events = _need(meta, "events", path, "", lambda x: isinstance(x, list), "a list")
    fields = Event._fields
    for i, ev in enumerate(events):
        if not isinstance(ev, dict) or set(ev) != set(fields):
            raise _bad(
                path, f"events[{i}] must be an object with the keys {', '.join(fields)}, got {_short(ev)}"
            )
        if not (_is_num(ev["t"]) and isinstance(ev["joint"], int) and isinstance(ev["kind"], str)):
            raise _bad(path, f"events[{i}] has a wrong type of t, joint or kind: {_short(ev)}")
    for key in ("config", "controller"):
        if key in meta and not isinstance(meta[key], dict):
            raise _bad(path, f"{key!r} must be an object, got {_short(meta[key])}")
    cfg = meta.get("config", {})
    for key in ("run", "controller"):
        if key in cfg and not isinstance(cfg[key], dict):
            raise _bad(path, f"'config'.{key!r} must be an object, got {_short(cfg[key])}")
    arm = meta.get("arm")
    if arm is not None and not isinstance(arm, dict | str):
        raise _bad(path, f"'arm' must be an object or a string, got {_short(arm)}")
    return meta


# --------------------------------------------------------------------------- timeseries.csv
def _count_rows(path: Path) -> tuple[int, bool]:
    """(number of lines, whether the file ends with a line end), counting bytes only."""
    lines, last = 0, b""
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            lines += chunk.count(b"\n")
            last = chunk[-1:]
    return lines, last == b"\n"


def _line(fh: Any, path: Path, row: int) -> str:
    """The next line of ``fh`` (row ``row``, 0: the header), read within :data:`MAX_LINE_CHARS`."""
    line = fh.readline(MAX_LINE_CHARS + 1)
    if len(line) > MAX_LINE_CHARS:
        what = "its header" if row == 0 else f"row {row}"
        raise _bad(path, f"{what} is longer than {MAX_LINE_CHARS} characters, more than any line it can hold")
    return str(line)


def _regular(path: Path) -> None:
    """Refuse a ``path`` that is not a regular file (a FIFO would block the reading for ever)."""
    if not stat.S_ISREG(path.stat().st_mode):
        raise _bad(path, "is not a file")


def _blocks(fh: Any, rows: int, path: Path) -> Iterator[list[str]]:
    block: list[str] = []
    for i in range(rows):
        block.append(_line(fh, path, i + 1))
        if len(block) == BLOCK_ROWS:
            yield block
            block = []
    if block:
        yield block


def _required_columns(n: int) -> list[str]:
    return (
        ["t"]
        + [f"q{i + 1}" for i in range(n)]
        + [f"qd{i + 1}" for i in range(n)]
        + ["x", "y", "z", "rx", "ry", "rz", "x_des", "y_des", "z_des", "rx_des", "ry_des", "rz_des"]
        + ["position_error_m", "orientation_error_rad", "w", "sigma_min", "condition_number", "objective"]
    )


def _stream_rows(
    path: Path, n_joints: int, max_frames: int, at_times: NDArray[np.float64] | None
) -> tuple[dict[str, int], NDArray[np.float64], int, float | None]:
    """Parse ``timeseries.csv`` once, block by block, keeping some rows.

    Kept: ``max_frames`` rows evenly thinned (:func:`~baxter_redundancy.report.data._thin`, the
    row count is known from counting line ends first), or, given ``at_times`` (sorted, s), for
    each time the first row at or after it (less 1 ns; the last row past the end), as
    ``searchsorted`` over the whole time column would give for a run's sorted times.

    Returns:
        (column index of each name, the kept rows (K, columns), number of rows, smallest
        ``obstacle_distance_m`` over all rows or None without that column).
    """
    try:
        _regular(path)
        lines, ends = _count_rows(path)
        with open(path, encoding="utf-8") as fh:
            header = _line(fh, path, 0)
            names = header.strip().split(",")
            if not header.strip():
                raise _bad(path, "is empty (no header line)")
            col = {k: i for i, k in enumerate(names)}
            if len(col) != len(names):
                dup = next(k for k in names if names.count(k) > 1)
                raise _bad(path, f"names the column {dup!r} twice")
            missing = [k for k in _required_columns(n_joints) if k not in col]
            if missing:
                raise _bad(
                    path,
                    f"has no column {missing[0]!r}"
                    + (f" (and {len(missing) - 1} more missing)" if len(missing) > 1 else "")
                    + f"; its header is {_short(header.strip())}",
                )
            rows = lines - 1 if ends else lines  # a last line without its end: a truncated file
            if not ends and lines >= 1:
                raise _bad(path, f"is truncated: its last line (row {lines}) has no line end")
            if rows < 1:
                raise _bad(path, "has a header but no rows")
            keep = _thin(rows, max_frames) if at_times is None else None
            targets = None if at_times is None else np.asarray(at_times, dtype=np.float64) - 1e-9
            ci = col.get("obstacle_distance_m")
            finite = [col["t"], *(col[f"q{j + 1}"] for j in range(n_joints))]  # the page poses the arm
            dmin: float | None = None
            kept = []
            start, done, a = 0, 0, np.empty((0, len(names)))
            for i, block in enumerate(_blocks(fh, rows, path)):
                a = _parse(path, block, len(names), i * BLOCK_ROWS)
                bad = np.flatnonzero(~np.isfinite(a[:, finite]).all(axis=1))
                if bad.size:
                    r = a[bad[0], finite]
                    k = finite[int(np.flatnonzero(~np.isfinite(r))[0])]
                    raise _bad(
                        path,
                        f"row {i * BLOCK_ROWS + bad[0] + 1}: {names[k]} is {a[bad[0], k]}, not a finite number",
                    )
                if keep is not None:
                    lo, hi = np.searchsorted(keep, [start, start + len(a)])
                    if hi > lo:
                        kept.append(a[keep[lo:hi] - start])
                elif targets is not None and done < len(targets):  # the times that fall in this block
                    upto = int(np.searchsorted(targets, a[-1, 0], side="right"))
                    if upto > done:
                        at = np.searchsorted(a[:, 0], targets[done:upto])
                        kept.append(
                            a[np.minimum(at, len(a) - 1)]
                        )  # (a time column out of order: no row past)
                        done = upto
                if ci is not None:
                    m = float(np.min(a[:, ci]))
                    dmin = m if dmin is None else float(np.minimum(dmin, m))  # NaN stays NaN, as np.min
                start += len(a)
            if targets is not None and done < len(targets):  # past the end: the last row
                kept.append(np.repeat(a[-1:], len(targets) - done, axis=0))
    except FileNotFoundError:
        raise _bad(path, "is missing") from None
    except UnicodeDecodeError as exc:
        raise _bad(path, f"is not UTF-8 text (byte offset {exc.start} of a line)") from None
    except OSError as exc:
        raise _bad(path, f"cannot be read ({exc.strerror or exc})") from None
    return col, np.concatenate(kept) if kept else np.empty((0, len(names))), rows, dmin


def _parse(path: Path, block: list[str], ncols: int, row0: int) -> NDArray[np.float64]:
    """The rows of ``block`` as floats (len(block), ncols); a short, long or non-numeric row is refused."""
    for j, line in enumerate(block):
        if line.count(",") != ncols - 1 or not line.strip():
            got = len(line.rstrip("\n").split(",")) if line.strip() else 0
            raise _bad(path, f"row {row0 + j + 1} has {got} values, the header names {ncols}")
    try:
        a = np.loadtxt(block, delimiter=",", ndmin=2, dtype=np.float64)
    except ValueError as exc:
        raise _bad(
            path, f"rows {row0 + 1}-{row0 + len(block)} hold a value that is not a number ({exc})"
        ) from None
    return a


def read_run_folder(
    path: str | Path,
    max_frames: int = MAX_FRAMES,
    at_times: NDArray[np.float64] | None = None,
    root: str | Path | None = None,
) -> RunFrames:
    """One run of a run folder (``meta.json`` and ``timeseries.csv``), keeping only some of its rows.

    Args:
        path: the run's folder.
        max_frames: most rows kept, evenly thinned, the first and the last included (the page's).
        at_times: instead, keep for each of these times (s, sorted) the first row at or after it
            (the last row past the end): the other arm of a two-arm run, at its partner's frames.
        root: the run folder holding it: its files must lie inside (a symlink leading out is refused).

    Raises:
        InputError: a file missing or malformed, naming it and what is wrong.
    """
    if max_frames < 2:
        raise InputError(f"max_frames must be >= 2, got {max_frames}")
    from baxter_redundancy.kinematics.so3 import so3_exp

    d = Path(path)
    top = Path(root).resolve() if root is not None else d.resolve()
    mp = _inside_file(top, d / METADATA) if root is not None else d / METADATA
    cp = _inside_file(top, d / TIMESERIES) if root is not None else d / TIMESERIES
    if not d.is_dir():
        raise _bad(d, "is not a folder (a run of summary.json)")
    meta = _read_meta(mp)
    n = len(meta["joint_names"])

    col, data, rows, dmin = _stream_rows(cp, n, max_frames, at_times)
    c = {k: data[:, i] for k, i in col.items()}

    def pose(sfx: str) -> NDArray[np.float64]:
        T = np.zeros((len(data), 4, 4))
        T[:, :3, :3] = so3_exp(np.column_stack([c[f"r{a}{sfx}"] for a in "xyz"]))
        T[:, :3, 3] = np.column_stack([c[f"{a}{sfx}"] for a in "xyz"])
        T[:, 3, 3] = 1.0
        return T

    extra = {
        k: v
        for k, v in meta.items()
        if k not in {"name", "summary", "stats", "joint_names", "lower", "upper", "velocity_limits", "events"}
    }
    res = RunFrames(
        name=meta["name"],
        t=c["t"],
        q=np.column_stack([c[f"q{i + 1}"] for i in range(n)]),
        qdot=np.column_stack([c[f"qd{i + 1}"] for i in range(n)]),
        qdot_cmd=np.column_stack([c[f"qd_cmd{i + 1}"] for i in range(n)]) if "qd_cmd1" in c else None,
        T_des=pose("_des"),
        T=pose(""),
        position_error=c["position_error_m"],
        orientation_error=c["orientation_error_rad"],
        w=c["w"],
        sigma_min=c["sigma_min"],
        condition=c["condition_number"],
        objective=c["objective"],
        joint_names=tuple(meta["joint_names"]),
        lower=np.array(meta["lower"], dtype=np.float64),
        upper=np.array(meta["upper"], dtype=np.float64),
        velocity_limits=np.array(meta["velocity_limits"], dtype=np.float64),
        obstacle_distance=c.get("obstacle_distance_m"),
        events=[Event(**e) for e in meta["events"]],
        stats=meta["stats"],
        meta=extra,
    )
    res.rows, res.clearance_min, res.source = rows, dmin, d
    return res


# --------------------------------------------------------------------------- search, ik
def _check_entry(e: Any, p: Path, where: str) -> None:
    if not isinstance(e, dict):
        raise _bad(p, f"{where} must be an object, got {_short(e)}")
    _need(e, "w", p, f"{where}: ", _is_num, "a number")
    _need(e, "q", p, f"{where}: ", _numbers(7, finite=True), "a list of 7 joint angles (rad)")
    if "volume" in e and e["volume"] is not None and not _is_num(e["volume"]):
        raise _bad(p, f"{where}: 'volume' must be a number, got {_short(e['volume'])}")


def read_search_folder(path: str | Path) -> dict[str, Any]:
    """The ``search.json`` of a search folder, checked for every field the page reads.

    Raises:
        InputError: the file missing or malformed (named, with the field and what is wrong).
    """
    p = Path(path) / "search.json"
    s = _read_json(p)
    if not isinstance(s, dict):
        raise _bad(p, f"must be an object (a search's result), got {type(s).__name__} {_short(s)}")
    if not s:
        raise _bad(p, "is an empty object, not a search's result")
    count = lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 0  # noqa: E731
    _need(s, "cases", p, "", count, "a count")
    _need(s, "evaluations", p, "", count, "a count")
    _need(s, "step_deg", p, "", lambda x: _is_num(x) and x > 0, "a positive number")
    _need(s, "mode", p, "", lambda x: isinstance(x, str), "a string")
    _need(s, "mean_w", p, "", lambda x: x is None or _is_num(x), "a number")
    _need(s, "offsets_deg", p, "", _numbers(), "a list of numbers")
    described = isinstance(s.get("arm_description"), dict)  # a non-Baxter search names its arm there
    if described:
        try:
            from baxter_redundancy.robots import from_description

            from_description(s["arm_description"])
        except InputError as exc:
            raise _bad(p, f"'arm_description': {exc}") from None
    if "arm" in s and not described and s["arm"] not in ("left", "right"):
        raise _bad(p, f"'arm' must be 'left' or 'right', got {_short(s['arm'])}")
    if "arm" in s and described and not isinstance(s["arm"], str):
        raise _bad(p, f"'arm' must be a string, got {_short(s['arm'])}")
    if "tool" in s and not isinstance(s["tool"], str):
        raise _bad(p, f"'tool' must be a string, got {_short(s['tool'])}")
    for key in ("max", "min"):
        if key not in s:
            raise _bad(p, f"has no {key!r}")
        _check_entry(s[key], p, repr(key))
    for key in ("refined_max", "refined_min"):
        if s.get(key) is not None:
            _check_entry(s[key], p, repr(key))
    h = _need(s, "histogram", p, "", lambda x: isinstance(x, dict), "an object")
    _need(h, "nbins", p, "'histogram': ", lambda x: count(x) and x > 0, "a positive count")
    _need(h, "w_bound", p, "'histogram': ", lambda x: _is_num(x) and x > 0, "a positive number")
    _need(
        h,
        "nonzero_bins",
        p,
        "'histogram': ",
        lambda x: isinstance(x, dict) and all(k.isdigit() and count(v) for k, v in x.items()),
        "an object of bin index -> count",
    )
    maps = _need(s, "joint_maps", p, "", lambda x: isinstance(x, list), "a list")
    for i, m in enumerate(maps):
        where = f"'joint_maps'[{i}]: "
        if not isinstance(m, dict):
            raise _bad(p, f"{where}must be an object, got {_short(m)}")
        _need(m, "joint", p, where, lambda x: isinstance(x, int | str), "a joint")
        v = _need(m, "values", p, where, _numbers(), "a list of numbers")
        for key in ("best_w", "worst_w"):
            _need(m, key, p, where, _numbers(len(v)), f"a list of {len(v)} numbers")
    sing = s.get("singularity")
    if sing is not None and not isinstance(sing, dict):
        raise _bad(p, f"'singularity' must be an object or null, got {_short(sing)}")
    return s


JOINT_SUFFIXES = ("_s0", "_s1", "_e0", "_e1", "_w0", "_w1", "_w2")


def _builtin_arm_of(names: Sequence[str]) -> Arm | None:
    """The built-in non-Baxter arm (its default tool) whose 7 joint names are all columns ``names``, or None."""
    from baxter_redundancy.robots import ROBOTS, load

    for robot in ROBOTS:
        if robot == "baxter":
            continue
        arm = load(robot)
        if set(arm.joint_names) <= set(names):
            return arm
    return None


def _ik_arm(p: Path) -> Arm | None:
    """The arm an ik folder's ``arm.json`` describes, or None when the folder has none."""
    if not p.exists() and not p.is_symlink():
        return None
    d = _read_json(p)
    if not isinstance(d, dict) or not isinstance(d.get("arm_description"), dict):
        raise _bad(p, f"must be an object with an 'arm_description' object, got {_short(d)}")
    from baxter_redundancy.robots import from_description

    try:
        return from_description(d["arm_description"])
    except InputError as exc:
        raise _bad(p, f"'arm_description': {exc}") from None


def read_ik_folder(path: str | Path, tool: str = "hand") -> tuple[list[dict[str, Any]], Arm]:
    """The self-motion components of an ``ik --all-postures`` folder (``manifold.csv``) and the arm.

    The arm is the one ``arm.json`` describes (:meth:`Arm.describe`, written by ``ik --all-postures``:
    a URDF arm, any tool), its joints the CSV's columns of that name. A folder without it (written
    before it was) names its arm by the CSV header's joint names: Baxter's side, with the tool
    ``tool`` (``hand`` by default, as the ``ik`` command's default), or another built-in arm
    (``panda_joint1``, ...) with its default tool.

    Raises:
        InputError: the file missing or malformed (named, with what is wrong), or an ``arm.json``
            that does not rebuild the arm (a URDF file gone or changed) or whose joints the CSV lacks.
    """
    described = _ik_arm(Path(path) / "arm.json")
    p = Path(path) / "manifold.csv"
    try:
        _regular(p)
        size = p.stat().st_size
        if size > MAX_JSON_BYTES:  # read whole below: bounded as the JSON files are
            raise _bad(p, f"is {size / 2**20:.0f} MB, more than any file this program writes")
        with open(p, encoding="utf-8") as fh:
            header = _line(fh, p, 0)
            lines = fh.readlines()
    except FileNotFoundError:
        raise _bad(p, "is missing") from None
    except UnicodeDecodeError as exc:
        raise _bad(p, f"is not UTF-8 text (byte offset {exc.start} of a line)") from None
    except OSError as exc:
        raise _bad(p, f"cannot be read ({exc.strerror or exc})") from None
    names = header.strip().split(",")
    joints = [n for n in names if n.endswith(JOINT_SUFFIXES)]
    sides = {j.split("_")[0] for j in joints}
    arm: Arm | None = described
    if arm is not None:
        joints = list(arm.joint_names)
        missing = [j for j in joints if j not in names]
        if missing:
            raise _bad(p, f"has no column for joint(s) {', '.join(missing)} of the arm arm.json describes")
    elif len(joints) != 7 or len(sides) != 1 or not sides <= {"left", "right"}:
        arm = _builtin_arm_of(names)  # a Panda's, iiwa14's, ... folder: its joints name the arm
        if arm is None:
            raise _bad(
                p,
                f"names {len(joints)} joints of Baxter's arms and not the joints of another built-in arm, "
                "expected the 7 of one arm (a URDF arm's folder names its arm in arm.json, which this one "
                "lacks: run ik --all-postures again)",
            )
        joints = list(arm.joint_names)
    for k in ("component", "s_rad", "w"):
        if k not in names:
            raise _bad(p, f"has no column {k!r}; its header is {_short(header.strip())}")
    if lines and not lines[-1].endswith("\n"):
        raise _bad(p, f"is truncated: its last line (row {len(lines)}) has no line end")
    if not lines:
        raise _bad(p, "has a header but no rows")
    data = _parse(p, lines, len(names), 0)
    if arm is None:
        arm = baxter.arm(joints[0].split("_")[0], tool=tool)
    col = {n: i for i, n in enumerate(names)}
    comps = []
    for c in np.unique(data[:, col["component"]]):
        rows = data[data[:, col["component"]] == c]
        comps.append(
            {"q": rows[:, [col[j] for j in joints]], "s": rows[:, col["s_rad"]], "w": rows[:, col["w"]]}
        )
    return comps, arm


def partner_at(res: Result, times: Sequence[float] | NDArray[np.float64]) -> Result:
    """The other arm's run ``res`` at ``times``: re-read from its folder when it was read thinned."""
    if isinstance(res, RunFrames) and res.source is not None and res.rows > len(res.t):
        return read_run_folder(res.source, at_times=np.asarray(times, dtype=np.float64))
    return res
