"""What an outcome says was observed, in fields a program can match.

An outcome of eq. 3 is one possible result of a look.  Its free-text label is
for people; its :class:`Condition` is for programs: the discrete part (the
correspondence hypothesis a look reported, or a discrete observation's name)
and, for a continuous measurement, the variable and the half-open intervals
``[lo, hi)`` of it that the outcome stands for.  A real measurement is a
:class:`Reading`; :meth:`Condition.matches` says whether a reading falls in
an outcome, :meth:`Condition.covers` whether one outcome lies inside another
(how :func:`beliefplan.evaluate` maps a problem's outcomes onto a plan's
branches), and :meth:`Condition.union` merges sibling branches
(:meth:`beliefplan.Plan.compress`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from numbers import Real
from typing import Any

from .errors import InvalidProblem

__all__ = ["Condition", "Reading", "as_reading"]

Interval = tuple[float, float]
_WHOLE: tuple[Interval, ...] = ((-math.inf, math.inf),)
#: Interval ends closer than this (relative) are the same point when conditions are compared.
_RTOL = 1e-12


def _close(a: float, b: float) -> bool:
    if a == b:
        return True
    return math.isfinite(a) and math.isfinite(b) and abs(a - b) <= _RTOL * max(abs(a), abs(b))


def _normalize(intervals: Iterable[Interval]) -> tuple[Interval, ...]:
    """Sorted, disjoint ``[lo, hi)`` intervals; touching or overlapping ones are joined."""
    out: list[list[float]] = []
    for lo, hi in sorted((float(a), float(b)) for a, b in intervals):
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise InvalidProblem(f"an interval [lo, hi) needs lo < hi, got [{lo!r}, {hi!r})")
        if out and (lo <= out[-1][1] or _close(lo, out[-1][1])):
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return tuple((a, b) for a, b in out)


def _num(x: float) -> str:
    return f"{x:.4g}"


@dataclass(frozen=True)
class Condition:
    """The structured part of an outcome or a plan branch.

    Attributes
    ----------
    hypothesis : str or None
        The discrete hypothesis a look reported (the two-box look's ``"L1-R1"``).
    observation : tuple of str
        Discrete observation names (a finite POMDP's); the condition holds
        for any of them (an outcome that stands for several observations with
        one posterior lists them all).
    variable : str or None
        Name of the continuous measured quantity (``"d"``, the fused gap).
    intervals : tuple of (lo, hi)
        Where ``variable`` lies: a union of half-open intervals ``[lo, hi)``
        (``((-inf, inf),)`` when there is no variable or it is unrestricted).
    unit : str
        Unit of ``variable``, for display.
    """

    hypothesis: str | None = None
    observation: tuple[str, ...] = ()
    variable: str | None = None
    intervals: tuple[Interval, ...] = _WHOLE
    unit: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "observation", tuple(self.observation))
        object.__setattr__(self, "intervals", _normalize(self.intervals))
        if not self.intervals:
            raise InvalidProblem("a condition needs at least one interval")

    # ------------------------------------------------------------ building
    @classmethod
    def from_label(cls, label: str) -> Condition:
        """The condition of an outcome that has only a label: its observation names (``"a|b"``)."""
        return cls(observation=tuple(label.split("|")))

    @classmethod
    def interval(cls, variable: str, lo: float = -math.inf, hi: float = math.inf, *,
                 hypothesis: str | None = None, unit: str = "") -> Condition:
        """``lo <= variable < hi`` (with ``hypothesis`` reported, if given)."""
        return cls(hypothesis=hypothesis, variable=variable, intervals=((lo, hi),), unit=unit)

    # ----------------------------------------------------------- questions
    @property
    def discrete(self) -> tuple[Any, ...]:
        """The part that sibling branches must share to be merged: hypothesis, observations, variable."""
        return (self.hypothesis, self.observation, self.variable)

    @property
    def cuts(self) -> tuple[float, ...]:
        """The finite interval ends: where the condition's value range starts or stops."""
        return tuple(x for iv in self.intervals for x in iv if math.isfinite(x))

    def contains_value(self, value: float) -> bool:
        """Whether ``value`` lies in one of the intervals."""
        return any(lo <= value < hi for lo, hi in self.intervals)

    def _same_names(self, other: Condition) -> bool:
        if self.hypothesis != other.hypothesis or self.variable != other.variable:
            return False
        if self.observation or other.observation:
            return bool(other.observation) and set(other.observation) <= set(self.observation)
        return True

    def covers(self, other: Condition) -> bool:
        """Whether every measurement in ``other`` is in this condition (names agree, intervals inside)."""
        if not self._same_names(other):
            return False
        return all(any((lo <= a or _close(lo, a)) and (b <= hi or _close(b, hi)) for lo, hi in self.intervals)
                   for a, b in other.intervals)

    def overlaps(self, other: Condition) -> bool:
        """Whether some measurement is in both (names agree and the intervals meet)."""
        if not (self._same_names(other) or other._same_names(self)):
            return False
        return any(max(a, lo) < min(b, hi) and not _close(max(a, lo), min(b, hi))
                   for a, b in other.intervals for lo, hi in self.intervals)

    def matches(self, reading: Reading) -> bool:
        """Whether the real measurement ``reading`` falls in this condition."""
        name = reading.name
        if self.hypothesis is not None and name != self.hypothesis:
            return False
        if self.observation and name not in self.observation and name != "|".join(self.observation):
            return False
        if self.variable is not None and self.intervals != _WHOLE:
            if reading.value is None:
                return False
            return self.contains_value(reading.value)
        return True

    def union(self, other: Condition) -> Condition:
        """The condition of a branch that merges this one and ``other`` (same :attr:`discrete` part)."""
        if self.discrete != other.discrete:
            raise InvalidProblem(f"cannot merge conditions {self.text()!r} and {other.text()!r}: "
                                 "they differ in hypothesis, observation or variable")
        return Condition(self.hypothesis, self.observation, self.variable,
                         self.intervals + other.intervals, self.unit or other.unit)

    def same_as(self, other: Condition) -> bool:
        """Equal up to round-off in the interval ends."""
        return (self.discrete == other.discrete and len(self.intervals) == len(other.intervals)
                and all(_close(a, c) and _close(b, d)
                        for (a, b), (c, d) in zip(self.intervals, other.intervals)))

    def key(self, digits: int = 10) -> tuple[Any, ...]:
        """A hashable form with interval ends rounded to ``digits`` significant digits."""
        ends = tuple(float(f"{x:.{digits}g}") for iv in self.intervals for x in iv)
        return (*self.discrete, ends)

    # ------------------------------------------------------------- display
    def text(self) -> str:
        """Readable form: ``"L1-R1, d >= 0.6169 m"``, ``"tiger-left"``, ``"0.2 <= w < 0.4"``."""
        parts = []
        if self.hypothesis is not None:
            parts.append(self.hypothesis)
        if self.observation:
            parts.append(" or ".join(self.observation))
        if self.variable is not None and self.intervals != _WHOLE:
            unit = f" {self.unit}" if self.unit else ""
            v = self.variable
            pieces = []
            for lo, hi in self.intervals:
                if math.isinf(lo):
                    pieces.append(f"{v} < {_num(hi)}")
                elif math.isinf(hi):
                    pieces.append(f"{v} >= {_num(lo)}")
                else:
                    pieces.append(f"{_num(lo)} <= {v} < {_num(hi)}")
            parts.append(" or ".join(pieces) + unit)
        return ", ".join(parts) if parts else "any"

    def __str__(self) -> str:
        return self.text()

    def to_dict(self) -> dict[str, Any]:
        """JSON fields: only those set; one ``interval`` or several ``intervals`` (ends may be ``"inf"``)."""
        from .jsonsafe import jsonable

        out: dict[str, Any] = {}
        if self.hypothesis is not None:
            out["hypothesis"] = self.hypothesis
        if self.observation:
            out["observation"] = list(self.observation)
        if self.variable is not None:
            out["variable"] = self.variable
            ivs = [jsonable(list(iv)) for iv in self.intervals]
            if len(ivs) == 1:
                out["interval"] = ivs[0]
            else:
                out["intervals"] = ivs
            if self.unit:
                out["unit"] = self.unit
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Condition:
        """Inverse of :meth:`to_dict` (``"inf"``/``"-inf"`` strings read as infinities)."""
        def num(x: Any) -> float:
            if isinstance(x, str) and x in ("inf", "-inf"):
                return float(x)
            if isinstance(x, bool) or not isinstance(x, Real):
                raise InvalidProblem(f"an interval end must be a number or 'inf'/'-inf', got {x!r}")
            return float(x)

        obs = d.get("observation", ())
        if isinstance(obs, str):
            obs = (obs,)
        if "intervals" in d:
            raw = d["intervals"]
        elif "interval" in d:
            raw = [d["interval"]]
        else:
            raw = [[-math.inf, math.inf]]
        if not isinstance(raw, (list, tuple)) or not all(
                isinstance(iv, (list, tuple)) and len(iv) == 2 for iv in raw):
            raise InvalidProblem(f"intervals must be pairs [lo, hi], got {raw!r}")
        ivs = tuple((num(a), num(b)) for a, b in raw)
        return cls(hypothesis=d.get("hypothesis"), observation=tuple(obs), variable=d.get("variable"),
                   intervals=ivs, unit=d.get("unit", ""))


@dataclass(frozen=True)
class Reading:
    """A real measurement, as a plan's executor takes it.

    Attributes
    ----------
    name : str or None
        The discrete part: the reported hypothesis (``"L1-R1"``) or the
        observation's name (``"tiger-left"``).
    value : float or None
        The continuous measured value (the fused gap ``d`` in metres).
    label : str or None
        An outcome label (what :meth:`Problem.step` reports when a domain
        gives no structured reading); matched against branch labels when the
        structured fields decide nothing.
    """

    name: str | None = None
    value: float | None = None
    label: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.value is not None:
            if isinstance(self.value, bool) or not isinstance(self.value, Real) or math.isnan(self.value):
                raise InvalidProblem(f"a reading's value must be a number, got {self.value!r}")
            object.__setattr__(self, "value", float(self.value))

    def __str__(self) -> str:
        parts = [p for p in (self.name, None if self.value is None else f"{self.value:.6g}") if p]
        return ", ".join(parts) if parts else (self.label or "nothing")


def as_reading(measurement: Any) -> Reading:
    """A :class:`Reading` from what a control loop has.

    ``Reading`` as is; a ``str`` is a name (an observation or a reported
    hypothesis); a real number is a value; a pair ``(name, value)``; a
    mapping with ``name`` (or ``hypothesis``/``observation``) and ``value``.
    Anything else raises :class:`~beliefplan.errors.InvalidProblem` naming it.
    """
    m = measurement
    if isinstance(m, Reading):
        return m
    if isinstance(m, str):
        return Reading(name=m)
    if isinstance(m, Real) and not isinstance(m, bool):
        return Reading(value=float(m))
    if isinstance(m, Mapping):
        name = m.get("name", m.get("hypothesis", m.get("observation")))
        return Reading(name=name, value=m.get("value"))
    if isinstance(m, tuple) and len(m) == 2 and isinstance(m[0], str):
        return Reading(name=m[0], value=m[1])
    raise InvalidProblem(
        f"cannot read the measurement {m!r}: expected a Reading, an observation name, a number, "
        "a (name, value) pair or a mapping with 'name' and 'value'")
