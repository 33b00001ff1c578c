"""The situations of a sweep: grids, lists and random samples of domain parameters.

Each ``--param NAME=SPEC`` gives one parameter its values:

* ``lo:hi:step``, a grid: ``lo, lo + step, ...`` up to ``hi``, and ``hi``
  itself when it lands on the grid (to round-off).  The values are computed
  in decimal from the text, so ``0.55:0.65:0.01`` gives ``0.58``, not
  ``0.5800000000000001``; whole numbers give ints;
* ``a,b,c``, a list (one value is a list of one); each item is JSON
  (``0.5``, ``true``, ``"left"``) or else a string, as ``--param`` of ``plan`` reads it;
  a list of numbers some of which have a fraction is a list of floats
  (``0.5,1,2`` gives ``0.5, 1.0, 2.0``, as a grid would);
* ``lo:hi``, a range, only with ``samples``.

Without ``samples`` the situations are every combination (the first
parameter varies slowest).  With ``samples=N`` and ``seed=S`` they are ``N``
random points: a range is sampled uniformly in ``[lo, hi)`` (whole numbers
``lo:hi`` uniformly among ``lo..hi``), a grid and a list uniformly among their
values; repeated points are planned once.

>>> s = SweepSpec.parse("tiger", ["accuracy=0.6:0.9:0.15", "listen_cost=1,2"])
>>> s.situations()  # doctest: +NORMALIZE_WHITESPACE
[{'accuracy': 0.6, 'listen_cost': 1}, {'accuracy': 0.6, 'listen_cost': 2},
 {'accuracy': 0.75, 'listen_cost': 1}, {'accuracy': 0.75, 'listen_cost': 2},
 {'accuracy': 0.9, 'listen_cost': 1}, {'accuracy': 0.9, 'listen_cost': 2}]
>>> len(SweepSpec.parse("tiger", ["accuracy=0.5:1"], samples=5, seed=0).situations())
5
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation
from typing import Any

from ..errors import InvalidProblem

__all__ = ["MAX_SITUATIONS", "MAX_SAMPLES", "ParamSpec", "SweepSpec", "parse_param_spec"]

#: The most situations one sweep plans (docs/limits.md).
MAX_SITUATIONS = 100_000
#: The most random points ``samples`` may ask for.
MAX_SAMPLES = MAX_SITUATIONS

_TOL = 1e-9  # of a step: how close to the grid ``hi`` must be to be on it


def _decimal(name: str, text: str, what: str, spec: str) -> Decimal:
    try:
        d = Decimal(text.strip())
    except InvalidOperation:
        d = None
    if d is None or not d.is_finite() or not math.isfinite(float(d)):
        raise InvalidProblem(f"--param {name}={spec}: {what} must be a finite number, got {text.strip()!r}")
    return d


#: Whole-number ranges are drawn by numpy as 64-bit integers.
_INT64 = 2**63 - 1


def _check_width(name: str, spec: str, lo: Decimal, hi: Decimal, whole: bool) -> None:
    """Refuse a range whose ends or width a sample cannot be drawn over: ``hi - lo`` must be a
    finite float (``-1e308:1e308`` is not: uniform sampling overflows), whole ends 64-bit integers."""
    if whole and not (-_INT64 - 1 <= lo and hi <= _INT64):
        raise InvalidProblem(f"--param {name}={spec}: whole-number ends must lie in [-2**63, 2**63 - 1]")
    if not math.isfinite(float(hi) - float(lo)):
        raise InvalidProblem(f"--param {name}={spec}: the width hi - lo = {hi - lo:.4g} is more than the "
                             "largest float (about 1.8e308); expected a narrower range")


def _is_whole(text: str) -> bool:
    try:
        int(text.strip())
    except ValueError:
        return False
    return True


def _value(text: str, name: str, spec: str) -> Any:
    """A list item: JSON if it parses as JSON, else the string (refusing NaN and infinities)."""
    raw = text.strip()
    if not raw:
        raise InvalidProblem(f"--param {name}={spec}: empty value in the list; expected a,b,c")

    def refuse(constant: str) -> Any:
        raise InvalidProblem(f"--param {name}={spec}: values must be finite, got {constant!r}")

    try:
        value = json.loads(raw, parse_constant=refuse)
    except json.JSONDecodeError:
        low = raw.lower()
        if low in ("nan", "inf", "+inf", "-inf", "infinity", "-infinity"):
            refuse(raw)
        return {"true": True, "false": False, "none": None}.get(low, raw)
    if isinstance(value, float) and not math.isfinite(value):  # 1e999
        refuse(raw)
    return value


@dataclass(frozen=True)
class ParamSpec:
    """One parameter's values: a grid ``lo:hi:step``, a range ``lo:hi`` or a list.

    Build it with :func:`parse_param_spec`; ``text`` is the spec as given.
    """

    name: str
    text: str
    kind: str  # "grid", "range" or "list"
    lo: float | int | None = None
    hi: float | int | None = None
    step: float | int | None = None
    values: tuple[Any, ...] = ()
    whole: bool = False  # a grid or range of whole numbers

    @property
    def count(self) -> int | None:
        """Values of a grid or a list; ``None`` for a range (only sampled)."""
        return None if self.kind == "range" else len(self.values)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name, "spec": self.text, "kind": self.kind}
        if self.kind != "list":
            d.update(lo=self.lo, hi=self.hi)
        if self.kind == "grid":
            d["step"] = self.step
        if self.kind != "range":
            d["count"] = len(self.values)
        return d


def parse_param_spec(text: str) -> ParamSpec:
    """Parse ``NAME=lo:hi:step``, ``NAME=lo:hi`` or ``NAME=a,b,c`` (see the module docstring).

    Raises
    ------
    InvalidProblem
        Naming the spec and what was expected: no ``=``, a name that is not an
        identifier, a bound or step that is not a finite number, a step <= 0,
        ``hi < lo``, a width ``hi - lo`` beyond the largest float (or whole ends beyond
        64 bits), a grid of more than :data:`MAX_SITUATIONS` values.

    Examples
    --------
    >>> parse_param_spec("robot_width=0.50:0.52:0.005").values
    (0.5, 0.505, 0.51, 0.515, 0.52)
    >>> parse_param_spec("bins=3:9:3").values, parse_param_spec("name=left,right").values
    ((3, 6, 9), ('left', 'right'))
    >>> parse_param_spec("x=1:0:0.1")
    Traceback (most recent call last):
    ...
    beliefplan.errors.InvalidProblem: --param x=1:0:0.1: hi 0 is below lo 1; expected lo <= hi
    """
    name, sep, spec = text.partition("=")
    name = name.strip().replace("-", "_")
    spec = spec.strip()
    if not sep or not name.isidentifier():
        raise InvalidProblem(f"--param expects NAME=lo:hi:step, NAME=lo:hi or NAME=a,b,c with a Python "
                             f"identifier as NAME, got {text!r}")
    if name == "scenario":
        raise InvalidProblem("--param scenario=...: give the scenario file with --scenario FILE")
    if not spec:
        raise InvalidProblem(f"--param {name}=: no values; expected lo:hi:step, lo:hi or a,b,c")
    if ":" in spec and not spec.startswith(('"', "[", "{")):
        parts = spec.split(":")
        if len(parts) not in (2, 3):
            raise InvalidProblem(f"--param {name}={spec}: expected lo:hi:step or lo:hi, "
                                 f"got {len(parts)} fields")
        lo, hi = (_decimal(name, p, w, spec) for p, w in zip(parts, ("lo", "hi")))
        if hi < lo:
            raise InvalidProblem(f"--param {name}={spec}: hi {parts[1].strip()} is below lo "
                                 f"{parts[0].strip()}; expected lo <= hi")
        whole = all(_is_whole(p) for p in parts)
        _check_width(name, spec, lo, hi, whole)
        num = int if whole else float
        if len(parts) == 2:
            return ParamSpec(name, spec, "range", num(lo), num(hi), whole=whole)
        step = _decimal(name, parts[2], "step", spec)
        if step <= 0 or float(step) == 0.0:
            raise InvalidProblem(f"--param {name}={spec}: step must be a number > 0, got {parts[2].strip()}")
        ratio = (hi - lo) / step
        if ratio >= MAX_SITUATIONS:
            raise InvalidProblem(f"--param {name}={spec}: {ratio + 1:.4g} values; at most "
                                 f"{MAX_SITUATIONS:,} situations per sweep")
        n = int(math.floor(float(ratio) + _TOL)) + 1
        values = tuple(num(lo + i * step) for i in range(n))
        return ParamSpec(name, spec, "grid", num(lo), num(hi), num(step), values, whole)
    items = spec.split(",") if not spec.startswith(("[", "{")) else [spec]
    values = _numbers_alike(tuple(_value(item, name, spec) for item in items))
    if len(values) > MAX_SITUATIONS:
        raise InvalidProblem(f"--param {name}={spec[:40]}...: {len(values):,} values; at most "
                             f"{MAX_SITUATIONS:,} situations per sweep")
    return ParamSpec(name, spec, "list", values=values)


def _numbers_alike(values: tuple[Any, ...]) -> tuple[Any, ...]:
    """A list of numbers of which some have a fraction as floats, as a grid's values are
    (``0.5,1,2`` is ``0.5, 1.0, 2.0``), so that its column in ``rows.parquet`` is numeric."""
    def number(v: Any) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    if values and all(number(v) for v in values) and any(isinstance(v, float) for v in values):
        return tuple(float(v) for v in values)
    return values


def _as_spec(name: str, value: Any) -> ParamSpec:
    if isinstance(value, ParamSpec):
        return value
    if isinstance(value, str):
        return parse_param_spec(f"{name}={value}")
    if isinstance(value, Sequence):
        values = _numbers_alike(tuple(value))
        if not values:
            raise InvalidProblem(f"parameter {name!r}: no values")
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                raise InvalidProblem(f"parameter {name!r}: values must be finite, got {v!r}")
        return ParamSpec(name, ",".join(json.dumps(v) for v in values), "list", values=values)
    raise InvalidProblem(f"parameter {name!r}: expected a spec string (lo:hi:step, lo:hi, a,b,c) "
                         f"or a list of values, got {value!r}")


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep plans: a domain, its scenario and horizon, and the parameters' values.

    Attributes
    ----------
    samples, seed : int or None
        ``samples`` random points drawn with ``numpy.random.default_rng(seed)``,
        or (``None``) every combination.
    """

    domain: str
    params: tuple[ParamSpec, ...]
    scenario: str | None = None
    horizon: int | None = None
    samples: int | None = None
    seed: int | None = None
    _situations: list[dict[str, Any]] = field(default_factory=list, repr=False, compare=False)

    @classmethod
    def parse(cls, domain: str, params: Sequence[str] | Mapping[str, Any], *, scenario: str | None = None,
              horizon: int | None = None, samples: int | None = None,
              seed: int | None = None) -> SweepSpec:
        """Check the options and build the spec, before any work.

        ``params`` is a list of ``NAME=SPEC`` strings (as ``--param`` takes
        them) or a mapping of names to spec strings or lists of values.

        Raises
        ------
        InvalidProblem
            For a malformed spec, a repeated parameter, ``samples`` without a
            range or ``seed`` (or a ``seed`` without ``samples``), a range
            without ``samples``, more than :data:`MAX_SITUATIONS` situations.
        """
        if isinstance(params, Mapping):
            specs = [_as_spec(str(k), v) for k, v in params.items()]
        else:
            if isinstance(params, str):
                params = [params]
            specs = [parse_param_spec(t) for t in params]
        seen: set[str] = set()
        for s in specs:
            if s.name in seen:
                raise InvalidProblem(f"--param {s.name} is given twice; expected each parameter once")
            seen.add(s.name)
        if horizon is not None and (isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 0):
            raise InvalidProblem(f"horizon must be a whole number >= 0, got {horizon!r}")
        from ..planner import MAX_HORIZON

        if horizon is not None and horizon > MAX_HORIZON:  # the words of plan's own refusal
            raise InvalidProblem(f"horizon must be at most {MAX_HORIZON} (the deepest plan the search "
                                 f"can recurse into and write), got {horizon!r}")
        if samples is None:
            if seed is not None:
                raise InvalidProblem(f"--seed {seed} is for --samples N; a grid sweep is not random")
            for s in specs:
                if s.kind == "range":
                    raise InvalidProblem(f"--param {s.name}={s.text}: a range lo:hi without a step needs "
                                         "--samples N; expected lo:hi:step for a grid")
            total = math.prod(s.count or 1 for s in specs)
            if total > MAX_SITUATIONS:
                raise InvalidProblem(
                    f"{' x '.join(str(s.count) for s in specs)} = {total:,} situations; at most "
                    f"{MAX_SITUATIONS:,} per sweep (docs/limits.md)")
        else:
            if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_SAMPLES:
                raise InvalidProblem(f"--samples must be a whole number in [1, {MAX_SAMPLES:,}], "
                                     f"got {samples!r}")
            if seed is None:
                raise InvalidProblem(f"--samples {samples} needs --seed S (random points are drawn "
                                     "from an explicit seed)")
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise InvalidProblem(f"--seed must be a whole number >= 0, got {seed!r}")
            if not any(s.kind in ("range", "grid") for s in specs):
                raise InvalidProblem(f"--samples {samples}: no --param gives a range; expected at least "
                                     "one NAME=lo:hi (or lo:hi:step) to sample from")
        return cls(domain, tuple(specs), scenario, horizon, samples, seed)

    def situations(self) -> list[dict[str, Any]]:
        """The parameters of every situation, in order, each once (computed once, then cached)."""
        if not self._situations:
            self._situations.extend(self._make())
        return [dict(s) for s in self._situations]

    def _make(self) -> list[dict[str, Any]]:
        if self.samples is None:
            names = [s.name for s in self.params]
            return [dict(zip(names, combo)) for combo in itertools.product(*(s.values for s in self.params))]
        import numpy as np

        rng = np.random.default_rng(self.seed)
        out: dict[str, dict[str, Any]] = {}
        for _ in range(self.samples):
            point: dict[str, Any] = {}
            for s in self.params:
                if s.kind == "range" and s.whole:
                    point[s.name] = int(rng.integers(s.lo, s.hi, endpoint=True))  # type: ignore[arg-type]
                elif s.kind == "range":
                    point[s.name] = float(rng.uniform(s.lo, s.hi))  # type: ignore[arg-type]
                else:
                    point[s.name] = s.values[int(rng.integers(len(s.values)))]
            out.setdefault(json.dumps(point, sort_keys=True, default=str), point)
        return list(out.values())

    def to_dict(self) -> dict[str, Any]:
        """What ``sweep.json`` holds."""
        return {"domain": self.domain, "scenario": self.scenario, "horizon": self.horizon,
                "params": [s.to_dict() for s in self.params], "samples": self.samples, "seed": self.seed,
                "situations": len(self.situations())}
