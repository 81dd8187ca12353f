"""Typed checks of input values, and one walker over a dataclass's fields (a bottom-layer utility).

Every public input of the package (the Controller's keywords, :class:`IKOptions`, the search options,
the simulator's times, the tables of an experiment file) is checked by a *rule* of this module, so a
rule and its message are written once. A rule refuses a value with the package's error class (given
by the caller) and a one-line message naming the key or argument, the value and the rule::

    >>> from baxter_redundancy.validate import Real
    >>> Real(0.0, 1e6).check(-3.0, "[controller].k1")
    Traceback (most recent call last):
    ...
    baxter_redundancy.errors.InputError: [controller].k1 must be in [0.0, 1000000.0], got -3.0

A dataclass describes a table of parameters: each field carries its rule, unit and meaning in
``field(metadata=spec(rule, unit, doc))``, and :func:`from_mapping` builds an instance from a
mapping (refusing unknown keys, checking every field, then the class's cross-field rules, its
``check(name, error)`` method). This module imports only the errors and numpy.
"""

from __future__ import annotations

import dataclasses
import math
import unicodedata
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from baxter_redundancy.errors import BaxterRedundancyError, InputError

Error = type[BaxterRedundancyError]
T = TypeVar("T")

MAX_NAME = 128  # characters of a safe name (a run name, one path component)
# bytes of a safe name in UTF-8: a file name has at most 255 bytes (NAME_MAX), less room for the
# ``.<name>.tmp-<pid>-<random>`` temporaries (32 bytes); 128 characters of 4 bytes would not fit
MAX_NAME_BYTES = 223
# Unicode categories refused in a name: controls (Cc: C0, DEL, C1 such as U+0085), format
# characters (Cf: U+202E right-to-left override, zero-width spaces), surrogates (Cs), private use
# (Co), unassigned code points (Cn), line and paragraph separators (Zl U+2028, Zp U+2029)
REFUSED_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"})


def toml_problem(exc: BaseException) -> str:
    """What is wrong with a TOML text that ``tomllib`` parsed with an error other than its own
    ``TOMLDecodeError``: a ValueError (an integer of more than Python's 4300 digits) or a
    RecursionError (arrays or inline tables nested thousands deep), in one short line."""
    if isinstance(exc, RecursionError):
        return "arrays or tables nested too deep"
    return " ".join(str(exc).split("; use sys.")[0].split())[:200]


_OR_NONE = "\x00"  # marks where a type message says "or None" when None is accepted


def _is_real(v: object) -> bool:
    """A real number (int, float or a numpy one), not a bool, a string or a complex."""
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool | np.bool_)


def _fmt(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ("inf" if x > 0 else "-inf")


class Rule:
    """A check of one value: :meth:`problem` says what is wrong (or None), :meth:`check` raises.

    Subclasses set ``what`` (a short description, e.g. ``"a positive finite number"``): when it is
    given, every refusal reads ``<name> must be <what>, got <value>``.
    """

    what: str | None = None

    def problem(self, v: Any) -> str | None:  # pragma: no cover - every rule overrides it
        """What is wrong with ``v`` (a message without the name), or None."""
        raise NotImplementedError

    def convert(self, v: Any) -> Any:
        """The accepted value in its canonical type (a float, an int, a tuple...)."""
        return v

    def describe(self) -> str:
        """The rule in words, for the documentation table."""
        return self.what or ""

    def check(self, v: Any, name: str, error: Error = InputError, allow_none: bool = False) -> Any:
        """``v`` converted, or ``error`` naming ``name``, the value and the rule.

        Args:
            v: the value.
            name: the key or argument, as the message shows it (``"[run].dt"``, ``"dt"``).
            error: the error class (a subclass of the package's errors).
            allow_none: None is accepted (and returned); the message then says "or None".
        """
        if v is None and allow_none:
            return None
        msg = self.problem(v)
        if msg is None:
            return self.convert(v)
        msg = msg.replace(_OR_NONE, " or None" if allow_none else "")
        if self.what is not None:
            msg = f"must be {self.what}{' or None' if allow_none else ''}, got {v!r}"
        raise error(f"{name} {msg}")

    def samples(self) -> tuple[list[Any], list[Any]]:
        """Values just inside the rule and just outside it (for the tests)."""
        raise NotImplementedError  # pragma: no cover


@dataclass(frozen=True)
class Real(Rule):
    """A real number in a range; ``open_lo`` / ``open_hi`` exclude an end; ``allow_inf``: +-inf allowed.

    ``why_hi`` explains the upper end (appended to the message of a value above it), e.g. Baxter's
    command timeout.
    """

    lo: float = -math.inf
    hi: float = math.inf
    open_lo: bool = False
    open_hi: bool = False
    allow_inf: bool = False
    what: str | None = None
    why_hi: str = ""

    def problem(self, v: Any) -> str | None:
        if not _is_real(v):
            return f"must be a real number{_OR_NONE}, got {type(v).__name__} {v!r}"
        try:
            x = float(v)
        except OverflowError:  # an integer beyond a float's range (TOML integers have no bound)
            digits = len(str(abs(v))) if abs(v).bit_length() < 14000 else "thousands of"
            return f"must be in {self.interval()}, got an integer of {digits} digits"
        if math.isnan(x) or (math.isinf(x) and not self.allow_inf):
            return f"must be finite, got {v!r}"
        above = x >= self.hi if self.open_hi else x > self.hi
        if (x <= self.lo if self.open_lo else x < self.lo) or above:
            return f"must be in {self.interval()}, got {v!r}{self.why_hi if above else ''}"
        return None

    def convert(self, v: Any) -> float:
        return float(v)

    def interval(self) -> str:
        """The range in interval notation, e.g. ``(0.0, 0.2)``."""
        return f"{'(' if self.open_lo else '['}{_fmt(self.lo)}, {_fmt(self.hi)}{')' if self.open_hi else ']'}"

    def describe(self) -> str:
        return self.what or f"real in {self.interval()}"

    def samples(self) -> tuple[list[Any], list[Any]]:
        inside, outside = [], ["x", True, float("nan")]
        for end, is_open, sign in ((self.lo, self.open_lo, 1.0), (self.hi, self.open_hi, -1.0)):
            if math.isinf(end):
                (inside if self.allow_inf else outside).append(end)
                continue
            step = max(abs(end), 1.0) * 1e-9
            inside.append(end + sign * step if is_open else end)
            outside.append(end if is_open else end - sign * step)
        return inside, outside


@dataclass(frozen=True)
class Int(Rule):
    """An integer in ``[lo, hi]`` (``hi`` None: no upper bound); ``integral_float``: 3.0 counts as 3."""

    lo: int = 0
    hi: int | None = None
    integral_float: bool = False
    what: str | None = None

    def problem(self, v: Any) -> str | None:
        ok = isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_)
        if not ok and not (self.integral_float and isinstance(v, float) and v.is_integer()):
            return f"must be an integer{_OR_NONE}, got {type(v).__name__} {v!r}"
        if v < self.lo or (self.hi is not None and v > self.hi):
            rule = f">= {self.lo:,}" if self.hi is None else f"between {self.lo:,} and {self.hi:,}"
            return f"must be {rule}, got {v!r}"
        return None

    def convert(self, v: Any) -> int:
        return int(v)

    def describe(self) -> str:
        return self.what or (
            f"integer >= {self.lo:,}" if self.hi is None else f"integer in [{self.lo:,}, {self.hi:,}]"
        )

    def samples(self) -> tuple[list[Any], list[Any]]:
        inside, outside = [self.lo], [self.lo - 1, 1.5, "1"]
        if self.hi is not None:
            inside.append(self.hi)
            outside.append(self.hi + 1)
        return inside, outside


@dataclass(frozen=True)
class Choice(Rule):
    """One of some strings."""

    choices: tuple[str, ...]
    what: str | None = None

    def problem(self, v: Any) -> str | None:
        if not isinstance(v, str):
            return f"must be a string, got {type(v).__name__} {v!r}"
        if self.choices and v not in self.choices:
            return f"must be one of {', '.join(map(repr, self.choices))}, got {v!r}"
        return None

    def describe(self) -> str:
        return self.what or (" \\| ".join(f"`{c}`" for c in self.choices) if self.choices else "string")

    def samples(self) -> tuple[list[Any], list[Any]]:
        return (list(self.choices) or ["any"]), ([1, "not-a-choice"] if self.choices else [1])


@dataclass(frozen=True)
class Bool(Rule):
    """True or false (not 0 / 1, not a string)."""

    def problem(self, v: Any) -> str | None:
        return None if isinstance(v, bool | np.bool_) else f"must be true or false, got {v!r}"

    def convert(self, v: Any) -> bool:
        return bool(v)

    def describe(self) -> str:
        return "true \\| false"

    def samples(self) -> tuple[list[Any], list[Any]]:
        return [True, False], ["yes", 1]


@dataclass(frozen=True)
class Vector(Rule):
    """A list of ``n`` reals (``n`` None: any length >= 1), each within ``entry``; ``nonzero``: not all 0.

    ``entries`` names the entries (e.g. ``("k3", "qdot_h")``), each with its own rule when
    ``entry`` is a tuple of rules.
    """

    n: int | None
    entry: Real | tuple[Real, ...] = Real()
    nonzero: bool = False
    entries: tuple[str, ...] = ()
    what: str | None = None
    scalar_ok: bool = False  # one number is accepted too (broadcast by the caller)
    why: str = ""  # what the vector is, in the non-zero message: " (the circle's axis)"
    min_norm: float = 0.0  # with ``nonzero``: the length must exceed this (a direction normalised later)

    def _rule(self, i: int) -> Real:
        return self.entry[i] if isinstance(self.entry, tuple) else self.entry

    def _shape(self) -> str:
        if self.entries:
            return (
                f"a pair ({', '.join(self.entries)})"
                if len(self.entries) == 2
                else f"({', '.join(self.entries)})"
            )
        count = "some" if self.n is None else str(self.n)
        return f"{'one number or ' if self.scalar_ok else ''}a list of {count} numbers"

    def problem(self, v: Any) -> str | None:
        if isinstance(v, np.ndarray) and v.ndim == 0:
            v = v.item()
        if self.scalar_ok and _is_real(v):
            msg = self._rule(0).problem(v)
            return None if msg is None else msg
        if (
            isinstance(v, str | bytes | Mapping)
            or not isinstance(v, Sequence | np.ndarray)
            or (self.n is not None and len(v) != self.n)
            or len(v) == 0
        ):
            return f"must be {self._shape()}{_OR_NONE}, got {v!r}"
        for i, x in enumerate(v):
            msg = self._rule(i).problem(x)
            if msg:
                label = f" ({self.entries[i]})" if i < len(self.entries) else ""
                return f"entry {i}{label} {msg}"
        if self.nonzero and not math.hypot(*map(float, v)) > self.min_norm:
            if any(float(x) != 0.0 for x in v):  # not zero, but too short (min_norm)
                return (
                    f"must be a {len(v)}-vector of length above {self.min_norm:g}{self.why}, "
                    f"got {[float(x) for x in v]}"
                )
            return f"must be a non-zero {len(v)}-vector{self.why}, got {[float(x) for x in v]}"
        return None

    def convert(self, v: Any) -> Any:
        if isinstance(v, np.ndarray) and v.ndim == 0:
            v = v.item()
        if self.scalar_ok and _is_real(v):
            return float(v)
        out = [float(x) for x in v]
        return tuple(out) if self.entries else out

    def describe(self) -> str:
        if self.what:
            return self.what
        if isinstance(self.entry, tuple):
            parts = ", ".join(f"{n} {r.describe()}" for n, r in zip(self.entries, self.entry, strict=True))
            return f"{self._shape()}: {parts}"
        # (min_norm is left out: the README's table of the config keys is generated from this text)
        return f"{self._shape()}, each {self.entry.describe()}{', not all 0' if self.nonzero else ''}"

    def samples(self) -> tuple[list[Any], list[Any]]:
        n = self.n if self.n is not None else 2
        inside_e = [self._rule(i).samples()[0] for i in range(n)]
        outside_e = [self._rule(i).samples()[1] for i in range(n)]
        inside = [[inside_e[i][k % len(inside_e[i])] for i in range(n)] for k in range(2)]
        if self.nonzero:
            inside = [[x if i else (x or 1.0) for i, x in enumerate(vec)] for vec in inside]
        good = inside[0]
        outside: list[Any] = ["x", [], good[:-1] if self.n is not None else "x"]
        for i in range(n):
            for bad in outside_e[i]:
                outside.append([bad if j == i else good[j] for j in range(n)])
        if self.nonzero:
            outside.append([0.0] * n)
            if self.min_norm > 0:
                outside.append([self.min_norm] + [0.0] * (n - 1))
        return inside, outside


@dataclass(frozen=True)
class Vectors(Rule):
    """A non-empty list of vectors, each within ``vector``."""

    vector: Vector

    def problem(self, v: Any) -> str | None:
        if not isinstance(v, list | tuple) or not v:
            return f"must be a non-empty list of {self.vector.n}-vectors, got {v!r}"
        for i, x in enumerate(v):
            msg = self.vector.problem(x)
            if msg:
                return f"entry {i} {msg}"
        return None

    def convert(self, v: Any) -> list[list[float]]:
        return [self.vector.convert(x) for x in v]

    def describe(self) -> str:
        if isinstance(self.vector.entry, tuple):  # per-entry rules (waypoints: t, x, y, z)
            return f"non-empty list of {self.vector.describe()}"
        return f"non-empty list of {self.vector.n}-vectors, each entry {self.vector._rule(0).describe()}"

    def samples(self) -> tuple[list[Any], list[Any]]:
        vi, vo = self.vector.samples()
        return [[vi[0]], vi], ["x", []] + [[vi[0], bad] for bad in vo]


@dataclass(frozen=True)
class SafeName(Rule):
    """One safe path component (a file or folder name): 1 to :data:`MAX_NAME` characters (at most
    :data:`MAX_NAME_BYTES` bytes in UTF-8), no ``/``, ``\\``, control, format or separator
    character (the Unicode categories :data:`REFUSED_CATEGORIES`: U+0085, U+2028, U+202E...),
    not ``.``-led, no leading or trailing space."""

    def problem(self, v: Any) -> str | None:
        if not isinstance(v, str):
            return f"must be a string, got {type(v).__name__} {v!r}"
        bad = (
            not v
            or len(v) > MAX_NAME
            or v.startswith(".")
            or any(c in v for c in "/\\")
            or any(unicodedata.category(c) in REFUSED_CATEGORIES for c in v)
            or v.strip() != v
        )
        if not bad:
            try:
                size = len(v.encode("utf-8"))
            except UnicodeEncodeError:  # a lone surrogate (refused above: category Cs)
                size = MAX_NAME_BYTES + 1
            if size <= MAX_NAME_BYTES:
                return None
            return (
                f"must be one folder name of at most {MAX_NAME_BYTES} bytes in UTF-8, got "
                f"{len(v)} characters of {size} bytes ({_shown(v)!r})"
            )
        odd = next((c for c in v if unicodedata.category(c) in REFUSED_CATEGORIES), None)
        which = "" if odd is None else f" (U+{ord(odd):04X} is a {_CATEGORY[unicodedata.category(odd)]})"
        length = f" ({len(v)} characters)" if len(v) > MAX_NAME else ""
        return (
            f"must be one folder name: 1 to {MAX_NAME} characters, no '/', '\\', control, format or "
            f"line-separator characters, not starting with '.' nor starting or ending with a space, "
            f"got {_shown(v)!r}{length}{which}"
        )

    def describe(self) -> str:
        return "folder name"

    def samples(self) -> tuple[list[Any], list[Any]]:
        return ["a", "x" * MAX_NAME, "caf\u00e9 run"], [
            "",
            ".hidden",
            "a/b",
            "x" * (MAX_NAME + 1),
            3,
            "a\u0085b",
            "a\u2028b",
            "\u202ecod.exe",
            "\u00e9" * (MAX_NAME_BYTES // 2 + 1),
        ]


_CATEGORY = {
    "Cc": "control character",
    "Cf": "format character",
    "Cs": "surrogate (a byte that is not UTF-8)",
    "Co": "private-use character",
    "Cn": "unassigned code point",
    "Zl": "line separator",
    "Zp": "paragraph separator",
}


def _shown(v: str) -> str:
    return v if len(v) <= 60 else f"{v[:40]}..."


# ---------------------------------------------------------------------------- dataclass tables
def spec(rule: Rule, unit: str = "", doc: str = "") -> dict[str, Any]:
    """The metadata of a dataclass field: its rule, unit and meaning (``field(metadata=spec(...))``)."""
    return {"rule": rule, "unit": unit, "doc": doc}


def rule_of(cls: type, key: str) -> Rule:
    """The rule of field ``key`` of dataclass ``cls``."""
    return {f.name: f for f in dataclasses.fields(cls)}[key].metadata["rule"]


def check_value(cls: type, key: str, value: Any, name: str | None = None, error: Error = InputError) -> Any:
    """``value`` checked by the rule of field ``key`` of ``cls`` (None accepted when the default is None)."""
    f = {f.name: f for f in dataclasses.fields(cls)}[key]
    return f.metadata["rule"].check(value, name or key, error, allow_none=f.default is None)


def from_mapping(
    cls: type[T],
    given: Mapping[str, Any],
    key: Callable[[str], str] = str,
    error: Error = InputError,
    prefix: str = "",
    allow_none: bool = True,
) -> T:
    """An instance of dataclass ``cls`` from ``given``: unknown keys refused, every field checked by
    its rule, absent fields at their defaults, then the cross-field rules (``cls.check``, if any,
    called as ``check(name, error, given_keys)``).

    Args:
        cls: a dataclass whose fields carry :func:`spec` metadata.
        given: key -> value.
        key: how a message names a key (``lambda k: f"[run].{k}"``).
        error: the error class.
        prefix: put before every message (``"exp.toml: "``).
        allow_none: None is accepted for a field whose default is None (False for a TOML file,
            which has no None: the messages then do not offer it).

    Raises:
        error: naming the key, the value and the rule.
    """
    fields = [f for f in dataclasses.fields(cls) if f.init]  # type: ignore[arg-type]
    keys = [f.name for f in fields]
    bad = sorted(set(given) - set(keys))
    if bad:
        raise error(f"{prefix}unknown key {key(bad[0])}; expected one of {', '.join(keys)}")

    def name(k: str) -> str:
        return prefix + key(k)

    vals = {
        f.name: f.metadata["rule"].check(
            given[f.name], name(f.name), error, allow_none=allow_none and f.default is None
        )
        for f in fields
        if f.name in given
    }
    obj = cls(**vals)
    check = getattr(obj, "check", None)
    if check is not None:
        check(name, error, set(given))
    return obj


def fields_table(cls: type, prefix: str = "") -> list[tuple[str, str, str, str, str]]:
    """(key, default, unit, rule, meaning) of each field of ``cls``: the README's table rows."""
    rows = []
    for f in dataclasses.fields(cls):
        if not f.init or "rule" not in f.metadata:
            continue
        d = f.default
        shown = "-" if d is None else ("`true`" if d is True else "`false`" if d is False else f"`{d!r}`")
        if isinstance(d, str):
            shown = f'`"{d}"`'
        m = f.metadata
        rows.append((f"{prefix}{f.name}", shown, m["unit"] or "-", m["rule"].describe(), m["doc"]))
    return rows
