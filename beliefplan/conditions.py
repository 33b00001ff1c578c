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
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from numbers import Real
from typing import Any

from .errors import InvalidProblem

__all__ = ["Condition", "Reading", "as_reading", "same_point"]

Interval = tuple[float, float]
_WHOLE: tuple[Interval, ...] = ((-math.inf, math.inf),)
#: Interval ends closer than this (relative) are the same point when conditions are compared.
_RTOL = 1e-12


def same_point(a: float, b: float) -> bool:
    """Whether two interval ends are the same point: equal, or finite and within a relative 1e-12."""
    if a == b:
        return True
    return math.isfinite(a) and math.isfinite(b) and abs(a - b) <= _RTOL * max(abs(a), abs(b))


def _normalize(intervals: Iterable[Interval]) -> tuple[Interval, ...]:
    """Sorted, disjoint ``[lo, hi)`` intervals; touching or overlapping ones are joined."""
    out: list[list[float]] = []
    for lo, hi in sorted((float(a), float(b)) for a, b in intervals):
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise InvalidProblem(f"an interval [lo, hi) needs lo < hi, got [{lo!r}, {hi!r})")
        if out and (lo <= out[-1][1] or same_point(lo, out[-1][1])):
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return tuple((a, b) for a, b in out)


def _num(x: float) -> str:
    return f"{x:.4g}"


def _inside(outer: tuple[Interval, ...], inner: tuple[Interval, ...]) -> bool:
    """Whether the union ``inner`` lies within the union ``outer`` (ends equal to round-off count)."""
    return all(any((lo <= a or same_point(lo, a)) and (b <= hi or same_point(b, hi)) for lo, hi in outer)
               for a, b in inner)


def _meet(p: tuple[Interval, ...], q: tuple[Interval, ...]) -> bool:
    """Whether the unions ``p`` and ``q`` share more than an end."""
    return any(max(a, lo) < min(b, hi) and not same_point(max(a, lo), min(b, hi))
               for a, b in q for lo, hi in p)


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
    also : tuple of Condition
        Ranges of further measured variables that must hold as well (a
        position measured in ``x`` and ``y``: ``variable="x"`` and
        ``also=(Condition.interval("y", lo, hi),)``), each with only
        ``variable``, ``intervals`` and ``unit`` set.  Merging siblings
        (:meth:`union`) and cutting outcomes act on ``variable``; the
        ``also`` ranges must then agree.
    """

    hypothesis: str | None = None
    observation: tuple[str, ...] = ()
    variable: str | None = None
    intervals: tuple[Interval, ...] = _WHOLE
    unit: str = ""
    also: tuple[Condition, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "observation", tuple(self.observation))
        object.__setattr__(self, "intervals", _normalize(self.intervals))
        if not self.intervals:
            raise InvalidProblem("a condition needs at least one interval")
        also = tuple(sorted(self.also, key=lambda c: str(c.variable)))
        names = [c.variable for c in also]
        for c in also:
            if not isinstance(c, Condition) or c.variable is None or c.also or c.hypothesis is not None \
                    or c.observation:
                raise InvalidProblem(f"'also' must hold ranges of named variables only, got {c!r}")
        if also and self.variable is None:
            raise InvalidProblem("a condition with 'also' ranges needs a main variable")
        if len(set(names)) != len(names) or self.variable in names:
            raise InvalidProblem(f"each variable may have one range in a condition, got {self.variable!r} "
                                 f"and also {names}")
        object.__setattr__(self, "also", also)

    # ------------------------------------------------------------ building
    @classmethod
    def from_label(cls, label: str) -> Condition:
        """The condition of an outcome that has only a label: its observation names (``"a|b"``)."""
        return cls(observation=tuple(label.split("|")))

    @classmethod
    def interval(cls, variable: str, lo: float = -math.inf, hi: float = math.inf, *,
                 hypothesis: str | None = None, unit: str = "") -> Condition:
        """``lo <= variable < hi`` (with ``hypothesis`` reported, if given)."""
        intervals = _normalize(((lo, hi),))  # its check and its words
        # no 'also' ranges to check: the fields are set as ``__post_init__`` would leave them,
        # without its other checks (the sensors' hot path)
        self = object.__new__(cls)
        for name, value in (("hypothesis", hypothesis), ("observation", ()), ("variable", variable),
                            ("intervals", intervals), ("unit", unit), ("also", ())):
            object.__setattr__(self, name, value)
        return self

    # ----------------------------------------------------------- questions
    @property
    def discrete(self) -> tuple[Any, ...]:
        """What sibling branches must share to be merged: hypothesis, observations, variable, ``also``."""
        return (self.hypothesis, self.observation, self.variable, tuple(c.key() for c in self.also))

    def range_of(self, variable: str) -> tuple[Interval, ...]:
        """The intervals ``variable`` is restricted to (the whole line when it is not restricted)."""
        if variable == self.variable:
            return self.intervals
        for c in self.also:
            if c.variable == variable:
                return c.intervals
        return _WHOLE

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
        return _inside(self.intervals, other.intervals) and all(
            _inside(c.intervals, other.range_of(c.variable)) for c in self.also)  # type: ignore[arg-type]

    def overlaps(self, other: Condition) -> bool:
        """Whether some measurement is in both (names agree and the intervals meet)."""
        if not (self._same_names(other) or other._same_names(self)):
            return False
        return _meet(self.intervals, other.intervals) and all(
            _meet(c.intervals, other.range_of(c.variable)) for c in self.also)  # type: ignore[arg-type]

    def matches(self, reading: Reading) -> bool:
        """Whether the real measurement ``reading`` falls in this condition."""
        name = reading.name
        if self.hypothesis is not None and name != self.hypothesis:
            return False
        if self.observation and name not in self.observation and name != "|".join(self.observation):
            return False
        for var, ivs in ((self.variable, self.intervals), *((c.variable, c.intervals) for c in self.also)):
            if var is not None and ivs != _WHOLE:
                v = reading.value_of(var, main=var == self.variable)
                if v is None or not any(lo <= v < hi for lo, hi in ivs):
                    return False
        return True

    def union(self, other: Condition) -> Condition:
        """The condition of a branch that merges this one and ``other`` (same :attr:`discrete` part)."""
        if self.discrete != other.discrete:
            raise InvalidProblem(f"cannot merge conditions {self.text()!r} and {other.text()!r}: "
                                 "they differ in hypothesis, observation or variable")
        return Condition(self.hypothesis, self.observation, self.variable,
                         self.intervals + other.intervals, self.unit or other.unit, self.also)

    def same_as(self, other: Condition) -> bool:
        """Equal up to round-off in the interval ends."""
        return (self.discrete == other.discrete and len(self.intervals) == len(other.intervals)
                and all(same_point(a, c) and same_point(b, d)
                        for (a, b), (c, d) in zip(self.intervals, other.intervals))
                and len(self.also) == len(other.also)
                and all(x.same_as(y) for x, y in zip(self.also, other.also)))

    def key(self, digits: int = 10) -> tuple[Any, ...]:
        """A hashable form with interval ends rounded to ``digits`` significant digits."""
        ends = tuple(float(f"{x:.{digits}g}") for iv in self.intervals for x in iv)
        return (*self.discrete, ends)

    # ------------------------------------------------------------- display
    def text(self, number: Callable[[float], str] = _num, *, compact: bool = False) -> str:
        """Readable form: ``"L1-R1, d >= 0.6169 m"``, ``"tiger-left"``, ``"0.2 <= w < 0.4"``.

        ``number`` writes an interval end (4 significant digits by default);
        ``compact`` drops the spaces and units and joins observation names
        with ``"|"`` (the form :mod:`beliefplan.sweeps.patterns` uses, with
        the ends written as ``t1``, ``t2``, ...).
        """
        sp = "" if compact else " "
        parts = []
        if self.hypothesis is not None:
            parts.append(self.hypothesis)
        if self.observation:
            parts.append(("|" if compact else " or ").join(self.observation))
        for c in (self, *self.also):
            if c.variable is not None and c.intervals != _WHOLE:
                unit = f" {c.unit}" if c.unit and not compact else ""
                v = c.variable
                pieces = []
                for lo, hi in c.intervals:
                    if math.isinf(lo):
                        pieces.append(f"{v}{sp}<{sp}{number(hi)}")
                    elif math.isinf(hi):
                        pieces.append(f"{v}{sp}>={sp}{number(lo)}")
                    else:
                        pieces.append(f"{number(lo)}{sp}<={sp}{v}{sp}<{sp}{number(hi)}")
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
        if self.also:
            out["also"] = [c.to_dict() for c in self.also]
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Condition:
        """Inverse of :meth:`to_dict` (``"inf"``/``"-inf"`` strings read as infinities)."""
        from .jsonsafe import number

        def num(x: Any) -> float:
            return number(x, "an interval end", null_ok=False)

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
        also = d.get("also", ())
        if not isinstance(also, (list, tuple)) or not all(isinstance(c, Mapping) for c in also):
            raise InvalidProblem(f"'also' must be a list of ranges, got {also!r}")
        return cls(hypothesis=d.get("hypothesis"), observation=tuple(obs), variable=d.get("variable"),
                   intervals=ivs, unit=d.get("unit", ""), also=tuple(cls.from_dict(c) for c in also))


@dataclass(frozen=True)
class Reading:
    """A real measurement, as a plan's executor takes it.

    Attributes
    ----------
    name : str or None
        The discrete part: the reported hypothesis (``"L1-R1"``) or the
        observation's name (``"tiger-left"``).
    value : float or None
        The continuous measured value (the fused gap ``d`` in metres); a
        finite number (NaN and both infinities are refused).
    label : str or None
        An outcome label (what :meth:`Simulator.step` reports when a domain
        gives no structured reading); matched against branch labels when the
        structured fields decide nothing.
    """

    name: str | None = None
    value: float | None = None
    label: str | None = field(default=None, compare=False)
    values: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if self.value is not None:
            object.__setattr__(self, "value", _real(self.value, "a reading's value"))
        vals = self.values.items() if isinstance(self.values, Mapping) else self.values
        try:
            pairs = tuple(sorted((str(k), _real(v, f"the reading's value of {k!r}")) for k, v in vals))
        except (TypeError, ValueError) as exc:
            if isinstance(exc, InvalidProblem):
                raise
            raise InvalidProblem(f"a reading's values must map variable names to numbers, got "
                                 f"{self.values!r}") from None
        object.__setattr__(self, "values", pairs)

    def value_of(self, variable: str, *, main: bool = True) -> float | None:
        """The measured value of ``variable``: from :attr:`values`, else :attr:`value` for the main one."""
        for k, v in self.values:
            if k == variable:
                return v
        return self.value if main else None

    def __str__(self) -> str:
        parts = [p for p in (self.name, None if self.value is None else f"{self.value:.6g}",
                             *(f"{k}={v:.6g}" for k, v in self.values)) if p]
        return ", ".join(parts) if parts else (self.label or "nothing")


def _real(x: Any, what: str) -> float:
    # an infinite measurement is refused whatever its sign: -inf would fall in a lowest interval
    # [-inf, t) and +inf in none, while no sensor measures either (NaN is no measurement at all)
    if isinstance(x, bool) or not isinstance(x, Real) or not math.isfinite(x):
        raise InvalidProblem(f"{what} must be a finite number, got {x!r}")
    return float(x)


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
        return Reading(name=name, value=m.get("value"), values=m.get("values", ()))
    if isinstance(m, tuple) and len(m) == 2 and isinstance(m[0], str):
        return Reading(name=m[0], value=m[1])
    raise InvalidProblem(
        f"cannot read the measurement {m!r}: expected a Reading, an observation name, a number, "
        "a (name, value) pair or a mapping with 'name' and 'value'")
