"""The :class:`Result` of a closed-loop run, and its run-folder format (CSV + JSON)."""

from __future__ import annotations

import json
import platform
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy._io import atomic_open, atomic_write_text, json_text, write_csv_rows
from baxter_redundancy._version import __version__
from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.so3 import so3_log
from baxter_redundancy.robots.robot import Event

# a step's status (the resolver's outcome; ``Result.status``): solved; an infeasible QP whose moving-obstacle
# rows were relaxed (fixed obstacles, the body and own links kept); a fallback command (a solver failure, or
# a closed form's task clamped at the joint boxes); a stop within the limits (no command kept the fixed rows)
STATUS_SOLVED, STATUS_RELAXED, STATUS_FALLBACK, STATUS_STOPPED = 0, 1, 2, 3
STATUS_NAMES = ("solved", "relaxed", "fallback", "stopped")

TIMESERIES = "timeseries.csv"
METADATA = "meta.json"


def versions() -> dict[str, str]:
    """Versions of the interpreter and the libraries a run depends on."""
    import numba

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "baxter_redundancy": __version__,
        "platform": platform.platform(),
    }


@dataclass(eq=False)
class Result:
    """A closed-loop run, sampled at N times (every ``record_every`` control steps).

    Attributes:
        name: the run's name.
        t: times (N,) (s).
        q: joint angles (N, n) (rad).
        qdot: joint velocities the robot executed from t (N, n) (rad/s), read from the robot's
            joint state after the step: 0 where the command was rejected or timed out; 0 in the
            last row. (Before the ``qdot_cmd`` field existed this held the commands.)
        qdot_cmd: joint-velocity commands sent at t (N, n) (rad/s); 0 in the last row. When not
            given, a copy of ``qdot``.
        T_des, T: desired and actual tool poses in {0} (N, 4, 4).
        position_error: |p* - p| (N,) (m). orientation_error: |log(R* R^T)| (N,) (rad).
        w: manipulability (N,). sigma_min: smallest singular value of J (N,).
        condition: condition number of J (N,). objective: p(q) (N,) (NaN without objective).
        obstacle_distance: minimum link-obstacle distance (N,) (m), or None.
        events: what the robot recorded during the run.
        joint_names, lower, upper, velocity_limits: facts of the arm (for figures).
        stats: whole-run figures over every control step (not only the samples), including
            the outcome ``ok`` (bool) and ``reason`` (None or a string, see
            :data:`baxter_redundancy.loop.runner.REASONS`).
        status: each sample's step status (N,) int, an index into :data:`STATUS_NAMES`, or None
            (a run written before it existed).
        clearance: the smallest signed distance (m) of the pairs the controller's proximity model
            watches at each sample (N,) (inf: none within its influence), or None.
        nearest_pair: that pair (N,) int, an index into ``pair_names`` (-1: none), or None.
        step_time: the controller's compute time of each sample's step (N,) (s): a record of this
            machine's speed, never a bound; in memory only (not written to the run folder, which
            stays a pure function of the config); or None.
        pair_names: the pair names ``nearest_pair`` indexes (e.g. ``"forearm / obstacle ball"``).
        timeseries: the ``timeseries.csv`` the samples were already streamed to (by a
            :class:`TimeseriesWriter`), or None; :meth:`save` into that folder keeps it.
        meta: configuration, versions and seed (JSON-able).
    """

    name: str
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qdot: NDArray[np.float64]
    T_des: NDArray[np.float64]
    T: NDArray[np.float64]
    position_error: NDArray[np.float64]
    orientation_error: NDArray[np.float64]
    w: NDArray[np.float64]
    sigma_min: NDArray[np.float64]
    condition: NDArray[np.float64]
    objective: NDArray[np.float64]
    joint_names: tuple[str, ...]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    velocity_limits: NDArray[np.float64]
    obstacle_distance: NDArray[np.float64] | None = None
    events: list[Event] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    qdot_cmd: NDArray[np.float64] | None = None
    timeseries: Path | None = None
    status: NDArray[np.int64] | None = None
    clearance: NDArray[np.float64] | None = None
    nearest_pair: NDArray[np.int64] | None = None
    step_time: NDArray[np.float64] | None = None
    pair_names: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.qdot_cmd is None:
            self.qdot_cmd = self.qdot.copy()

    _SAMPLED = (
        "t",
        "q",
        "qdot",
        "qdot_cmd",
        "T_des",
        "T",
        "position_error",
        "orientation_error",
        "w",
        "sigma_min",
        "condition",
        "objective",
        "obstacle_distance",
        "status",
        "clearance",
        "nearest_pair",
        "step_time",
    )

    def take(self, index: NDArray[np.intp]) -> Result:
        """A Result of the samples ``index`` (same facts, events, stats and meta)."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        for k in self._SAMPLED:
            if kw[k] is not None:
                kw[k] = kw[k][index]
        return Result(**kw)

    @classmethod
    def concatenate(cls, parts: list[Result]) -> Result:
        """The samples of ``parts`` one after the other (facts, events, stats, meta of the first)."""
        kw = {f.name: getattr(parts[0], f.name) for f in fields(parts[0])}
        for k in cls._SAMPLED:
            if kw[k] is not None:
                if any(getattr(p, k) is None for p in parts):
                    kw[k] = None
                else:
                    kw[k] = np.concatenate([getattr(p, k) for p in parts])
        return cls(**kw)

    @property
    def ok(self) -> bool:
        """Whether the run stayed within its tracking tolerances at every step, and its recorded
        samples within the joint limits and speed caps (no ``limit_exceeded``/``speed_exceeded``)."""
        return bool(self.stats.get("ok", True))

    @property
    def reason(self) -> str | None:
        """Why the run is not ok (``workspace``, ``singular``, ``limits``, ``obstacle``, ``exceeded``, ...;
        see :data:`~baxter_redundancy.loop.runner.REASONS`), None when ok."""
        return self.stats.get("reason")

    # ---- summary figures --------------------------------------------------------
    @property
    def min_w(self) -> float:
        """Minimum manipulability over the task (the braking after it is not scored)."""
        return float(self.stats.get("min_w", np.min(self.w)))

    @property
    def max_position_error(self) -> float:
        """Maximum tool position error over the run (m)."""
        return float(self.stats.get("max_position_error_m", np.max(self.position_error)))

    @property
    def max_orientation_error(self) -> float:
        """Maximum tool orientation error over the run (rad)."""
        return float(self.stats.get("max_orientation_error_rad", np.max(self.orientation_error)))

    @property
    def min_obstacle_distance(self) -> float | None:
        """Minimum link-obstacle distance over the samples (m), None without obstacle."""
        return None if self.obstacle_distance is None else float(np.min(self.obstacle_distance))

    def event_counts(self) -> dict[str, int]:
        """Number of events of each kind."""
        out: dict[str, int] = {}
        for e in self.events:
            out[e.kind] = out.get(e.kind, 0) + 1
        return out

    def summary(self) -> dict[str, Any]:
        """The run's headline figures (JSON-able)."""
        return {
            "name": self.name,
            "k1": self.meta.get("controller", {}).get("k1"),
            "min_w": self.min_w,
            "max_path_error_m": self.max_position_error,
            "max_orientation_error_rad": self.max_orientation_error,
            "min_obstacle_distance_m": self.min_obstacle_distance,
            "min_sigma": float(self.stats.get("min_sigma", np.min(self.sigma_min))),
            "max_condition_number": float(self.stats.get("max_condition_number", np.max(self.condition))),
            "events": self.event_counts(),
            "duration_s": float(self.t[-1] - self.t[0]),
            "steps": int(self.stats.get("steps", len(self.t) - 1)),
            "ok": self.ok,
            "reason": self.reason,
        }

    # ---- run folder -------------------------------------------------------------
    def columns(self) -> tuple[list[str], NDArray[np.float64]]:
        """Column names and the (N, k) table written to ``timeseries.csv``.

        ``qd1..qd7`` are the executed joint velocities, ``qd_cmd1..qd_cmd7`` the commands.
        """
        n = self.q.shape[1]
        rv = so3_log(self.T[:, :3, :3])
        rv_d = so3_log(self.T_des[:, :3, :3])
        names = (
            ["t"]
            + [f"q{i + 1}" for i in range(n)]
            + [f"qd{i + 1}" for i in range(n)]
            + [f"qd_cmd{i + 1}" for i in range(n)]
            + ["x", "y", "z", "rx", "ry", "rz", "x_des", "y_des", "z_des", "rx_des", "ry_des", "rz_des"]
            + ["position_error_m", "orientation_error_rad", "w", "sigma_min", "condition_number", "objective"]
        )
        cols = [
            self.t[:, None],
            self.q,
            self.qdot,
            self.qdot_cmd,
            self.T[:, :3, 3],
            rv,
            self.T_des[:, :3, 3],
            rv_d,
            np.column_stack(
                [
                    self.position_error,
                    self.orientation_error,
                    self.w,
                    self.sigma_min,
                    self.condition,
                    self.objective,
                ]
            ),
        ]
        if self.obstacle_distance is not None:
            names.append("obstacle_distance_m")
            cols.append(self.obstacle_distance[:, None])
        for name, v in (
            ("status", self.status),
            ("clearance_m", self.clearance),
            ("nearest_pair", self.nearest_pair),
            # (step_time is not written: a run folder is a pure function of its config, byte for byte)
        ):
            if v is not None:
                names.append(name)
                cols.append(np.asarray(v, dtype=np.float64)[:, None])
        return names, np.hstack(cols)

    def save(self, directory: str | Path) -> Path:
        """Write ``timeseries.csv`` and ``meta.json`` into ``directory`` (created), each atomically."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        streamed = self.timeseries is not None and self.timeseries.resolve() == (d / TIMESERIES).resolve()
        if not streamed:  # a streamed run's full series is already there (this Result may be thinned)
            names, table = self.columns()
            with atomic_open(d / TIMESERIES, "wb") as fh:
                write_csv_rows(fh, table, names)  # (what the CSV holds: see write_csv_rows)
        meta = {
            "name": self.name,
            "summary": self.summary(),
            "stats": self.stats,
            "joint_names": list(self.joint_names),
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "velocity_limits": self.velocity_limits.tolist(),
            "events": [e._asdict() for e in self.events],
            "pair_names": list(self.pair_names),
            "status_names": list(STATUS_NAMES),
            **self.meta,
        }
        atomic_write_text(d / METADATA, json_text(meta))  # valid JSON: non-finite values are null
        return d

    @classmethod
    def load(cls, directory: str | Path) -> Result:
        """Read a run folder written by :meth:`save` (poses rebuilt from the CSV)."""
        from baxter_redundancy.kinematics.so3 import so3_exp

        d = Path(directory)
        if not (d / TIMESERIES).exists():
            raise InputError(f"no {TIMESERIES} in {d}")
        meta = json.loads((d / METADATA).read_text())
        with open(d / TIMESERIES) as fh:
            names = fh.readline().strip().split(",")
        data = np.loadtxt(d / TIMESERIES, delimiter=",", skiprows=1, ndmin=2)
        col = {k: data[:, i] for i, k in enumerate(names)}
        n = len(meta["joint_names"])

        def pose(px: str, rx: str) -> NDArray[np.float64]:
            T = np.zeros((len(data), 4, 4))
            T[:, :3, :3] = so3_exp(np.column_stack([col[f"r{a}{rx}"] for a in "xyz"]))
            T[:, :3, 3] = np.column_stack([col[f"{a}{px}"] for a in "xyz"])
            T[:, 3, 3] = 1.0
            return T

        extra = {
            k: v
            for k, v in meta.items()
            if k
            not in {
                "name", "summary", "stats", "joint_names", "lower", "upper", "velocity_limits", "events",
                "pair_names", "status_names",
            }
        }  # fmt: skip

        def ints(name: str) -> NDArray[np.int64] | None:
            return col[name].astype(np.int64) if name in col else None

        return cls(
            name=meta["name"],
            t=col["t"],
            q=np.column_stack([col[f"q{i + 1}"] for i in range(n)]),
            qdot=np.column_stack([col[f"qd{i + 1}"] for i in range(n)]),
            qdot_cmd=np.column_stack([col[f"qd_cmd{i + 1}"] for i in range(n)]) if "qd_cmd1" in col else None,
            T_des=pose("_des", "_des"),
            T=pose("", ""),
            position_error=col["position_error_m"],
            orientation_error=col["orientation_error_rad"],
            w=col["w"],
            sigma_min=col["sigma_min"],
            condition=col["condition_number"],
            objective=col["objective"],
            joint_names=tuple(meta["joint_names"]),
            lower=np.array(meta["lower"]),
            upper=np.array(meta["upper"]),
            velocity_limits=np.array(meta["velocity_limits"]),
            obstacle_distance=col.get("obstacle_distance_m"),
            status=ints("status"),
            clearance=col.get("clearance_m"),
            nearest_pair=ints("nearest_pair"),
            step_time=col.get("step_time_s"),
            pair_names=list(meta.get("pair_names", [])),
            events=[Event(**e) for e in meta["events"]],
            stats=meta["stats"],
            meta=extra,
        )


class TimeseriesWriter:
    """Append a run's recorded samples to a ``timeseries.csv`` block by block (a run ``sink``).

    Pass it as ``sink=`` to :func:`baxter_redundancy.loop.run`: memory stays flat however many
    samples are recorded. The file has the columns of :meth:`Result.columns`.

    Args:
        path: the CSV file to write (its folder is created).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.rows = 0
        self._fh: IO[str] | None = None

    def __call__(self, block: Result) -> None:
        names, table = block.columns()
        header = None
        if self._fh is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "w")
            header = names
        write_csv_rows(self._fh, table, header)  # (what the CSV holds: see write_csv_rows)
        self.rows += len(table)

    def close(self) -> None:
        """Flush and close the file."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> TimeseriesWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
