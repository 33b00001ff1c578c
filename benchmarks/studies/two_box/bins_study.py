"""How the two-box plan depends on the number of measurement bins, and whether it converges.

A look's fused gap ``d`` is a continuous measurement; the planner sees it
through ``outcome_bins`` equal-probability bins per reported combination
(:func:`beliefplan.beliefs.discretize_fused_mean`), and, by default
(``decision_cuts=1``), also cut where the posterior :math:`P(gap \\ge W)`
crosses Fig. 2's thresholds :math:`\\delta` and :math:`1 - \\delta`
(:func:`domains.two_box.sensor.decision_cuts`).  :func:`bins_study` plans the
default scenario at its horizon for every bin count, with the ideal sensor of
the paper (``calibration_worlds=0``) and the calibrated one, and evaluates
every plan exactly on the finest bins (its regret there, and how often it
makes a decision the finer bins do not offer); :func:`convergence` finds the
bin count from which the cost stays within a tolerance of the finest;
:func:`comparison_table` sets the study beside the same study without the
cuts (``decision_cuts=0``).  The scenario's defaults (24 bins, with the
cuts) come from this study.

Without the cuts, finer bins are not a monotone improvement.  The bins for
``n`` and ``2n`` are nested (the edges for ``n`` are every other edge for
``2n``), so without constraints the finer model, a finer information
structure, could only do as well or better (Blackwell).  But Fig. 2 allows
"pass" only where :math:`P(gap \\ge W) \\ge 1 - \\delta` *in the bin*: a
coarse bin averaging 0.95 may split into a finer one below 0.95 where the
coarse plan's pass is forbidden.  :func:`nested_check` shows it: where the
finer cost is higher, the coarse plan evaluated on the finer problem
(:func:`beliefplan.evaluate`) makes a decision the finer problem does not
offer (``unoffered_mass > 0``), and the cost moves by up to 0.01 s as the
bins change.  The cuts remove that for the look they are made for: no bin of
its readings straddles a threshold.  A later look's cuts depend on the
reading before it, so the nesting is still not exact (up to 0.0006 of
unoffered mass), but the cost stays within 0.001 s of the finest from 12
bins on.

Run ``python -m benchmarks.studies.two_box.bins_study`` for the tables and the verdict
(``--compare`` adds the study without the cuts).

>>> rows = bins_study([6, 24], sensors=("calibrated",))
>>> [(r.bins, round(r.expected_cost, 5), r.looks_worst) for r in rows]
[(6, 7.89361, 2), (24, 7.89162, 2)]
>>> round(rows[0].unoffered_on_finest, 4), round(rows[1].unoffered_on_finest, 4)
(0.0008, 0.0)
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import beliefplan
from beliefplan import InvalidProblem
from beliefplan.plans.plan import DecisionNode, Plan, PlanNode
from beliefplan.sweeps.patterns import pattern

__all__ = ["BinsRow", "NestingRow", "bins_study", "bins_table", "comparison_table", "convergence",
           "nested_check", "nesting_table", "verdict", "DEFAULT_BINS", "SENSORS", "TOLERANCES"]

#: The bin counts of the study in docs/two-box.md (64 is the scenario's limit).
DEFAULT_BINS: tuple[int, ...] = (4, 5, 6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64)
#: The sensors, and the scenario overrides that select them.
SENSORS: dict[str, dict[str, Any]] = {"ideal": {"calibration_worlds": 0}, "calibrated": {}}
#: Tolerances (s) of the convergence verdict.
TOLERANCES: tuple[float, ...] = (0.01, 0.005, 0.001)


@dataclass(frozen=True)
class BinsRow:
    """One sensor and bin count of :func:`bins_study`.

    Attributes
    ----------
    sensor : str
        ``"ideal"`` (the paper's: a look reports the truth) or ``"calibrated"``.
    bins : int
        ``outcome_bins``.
    expected_cost : float
        Expected time (s) of the plan.
    exact : bool
        Whether the plan is exact (no pruning, budget or hill-climbing).
    looks_likeliest : int
        Looks on the likeliest root-to-leaf path of the compressed plan.
    looks_worst : int
        Most looks on any path.
    expected_looks : float
        Expected number of looks.
    p_look_again : float
        Probability that the plan looks more than once.
    first_action : str
        What the plan does first (``"look@(x,z)"``, ``"pass"``, ``"detour"``).
    pattern : str
        :func:`beliefplan.sweeps.patterns.pattern` of the plan.
    seconds : float
        Time of the search alone (s), not of building the problem.
    on_finest : float
        The plan's exact expected time on the problem with the study's finest
        bins (:func:`beliefplan.evaluate`; NaN until :func:`bins_study` fills it).
    unoffered_on_finest : float
        Probability that the plan, on the finest bins, makes a decision that
        problem does not offer: a pass where :math:`P(gap \\ge W)` of the finer
        bin is below :math:`1 - \\delta` (Fig. 2's risk rule broken).
    """

    sensor: str
    bins: int
    expected_cost: float
    exact: bool
    looks_likeliest: int
    looks_worst: int
    expected_looks: float
    p_look_again: float
    first_action: str
    pattern: str
    seconds: float
    on_finest: float = math.nan
    unoffered_on_finest: float = math.nan


@dataclass(frozen=True)
class NestingRow:
    """A coarse and a nested finer bin count of :func:`nested_check`.

    Attributes
    ----------
    sensor : str
    coarse, fine : int
        Bin counts, ``fine`` a multiple of ``coarse`` (nested bins).
    coarse_cost, fine_cost : float
        The two optima.
    coarse_on_fine : float
        The coarse plan's exact expected time on the finer problem.
    unoffered_mass : float
        Probability that the coarse plan, on the finer problem, makes a
        decision that problem does not offer (a pass below ``1 - delta``).
    """

    sensor: str
    coarse: int
    fine: int
    coarse_cost: float
    fine_cost: float
    coarse_on_fine: float
    unoffered_mass: float

    @property
    def change(self) -> float:
        """``fine_cost - coarse_cost``: negative when the finer bins help."""
        return self.fine_cost - self.coarse_cost


def _looks(root: PlanNode) -> tuple[int, int, float]:
    """Looks on the likeliest path, on the longest path, and in expectation."""
    memo: dict[int, tuple[float, int, int, float]] = {}

    def walk(n: PlanNode) -> tuple[float, int, int, float]:
        # (probability of the likeliest path below, its looks, most looks, expected looks)
        hit = memo.get(id(n))
        if hit is not None:
            return hit
        if not isinstance(n, DecisionNode):
            out = (1.0, 0, 0, 0.0)
        else:
            kids = [(b.probability, walk(b.node)) for b in n.branches]
            p, looks = max(((q * k[0], k[1]) for q, k in kids), key=lambda t: t[0])
            out = (p, 1 + looks, 1 + max(k[2] for _, k in kids),
                   1.0 + sum(q * k[3] for q, k in kids))
        memo[id(n)] = out
        return out

    _, likeliest, worst, expected = walk(root)
    return likeliest, worst, expected


def _bins(b: Any) -> int:
    if isinstance(b, bool) or not isinstance(b, int) or b < 1:
        raise InvalidProblem(f"a bin count must be a positive whole number, got {b!r}")
    return b


def _sensor(name: str) -> dict[str, Any]:
    if name not in SENSORS:
        raise InvalidProblem(f"unknown sensor {name!r}: expected one of {sorted(SENSORS)}")
    return SENSORS[name]


def _plan(sensor: str, bins: int, scenario: str | None, overrides: dict[str, Any]) -> tuple[Any, Plan]:
    return _plan_once(sensor, bins, scenario, tuple(sorted(overrides.items())))


@functools.lru_cache(maxsize=64)
def _plan_once(sensor: str, bins: int, scenario: str | None,
               overrides: tuple[tuple[str, Any], ...]) -> tuple[Any, Plan]:
    """The problem and its plan, made once per situation (the nesting check meets the study's)."""
    from domains.two_box import make_two_box

    problem = make_two_box(scenario=scenario, outcome_bins=bins, **_sensor(sensor), **dict(overrides))
    return problem, beliefplan.plan(problem, horizon=problem.default_horizon)


def bins_study(bins: Iterable[int] = DEFAULT_BINS, *, sensors: Sequence[str] = tuple(SENSORS),
               scenario: str | None = None, **overrides: Any) -> list[BinsRow]:
    """Plan the scenario at its horizon for every sensor and bin count.

    Parameters
    ----------
    bins : iterable of int
        The ``outcome_bins`` to plan with.
    sensors : sequence of str
        Names in :data:`SENSORS`.
    scenario : str, optional
        Scenario TOML file (default: the packaged one).
    **overrides
        Other :class:`~domains.two_box.scenario.TwoBoxScenario` fields, the
        same for every row (not ``outcome_bins`` or ``calibration_worlds``).

    Returns
    -------
    list of BinsRow
        Sensor by sensor, in the order of ``bins``.

    Raises
    ------
    InvalidProblem
        For a bin count that is not a positive whole number, an unknown
        sensor, or an override of a field the study varies.
    """
    for name in ("outcome_bins", "calibration_worlds"):
        if name in overrides:
            raise InvalidProblem(f"the study sets {name} itself, got {name}={overrides[name]!r}")
    ns = [_bins(b) for b in bins]
    rows = []
    for sensor in sensors:
        _sensor(sensor)
        plans = {n: _plan(sensor, n, scenario, overrides) for n in ns}
        finest_problem: Any = plans[max(ns)][0] if ns else None  # (no rows without bins)
        for n in ns:
            plan = plans[n][1]
            compressed = plan.compress()
            likeliest, worst, expected = _looks(compressed.root)
            root = compressed.root
            again = (sum(b.probability for b in root.branches if isinstance(b.node, DecisionNode))
                     if isinstance(root, DecisionNode) else 0.0)
            first = "stop" if plan.first_action is None else plan.first_action.name
            ev = beliefplan.evaluate(finest_problem, compressed)
            rows.append(BinsRow(sensor, n, plan.expected_cost, plan.exact, likeliest, worst,
                                expected, again, first, pattern(compressed), plan.stats.seconds,
                                ev.expected_cost, ev.unoffered_mass))
    return rows


def nested_check(pairs: Iterable[tuple[int, int]] = ((4, 8), (8, 16), (16, 32), (32, 64)), *,
                 sensors: Sequence[str] = tuple(SENSORS), scenario: str | None = None,
                 **overrides: Any) -> list[NestingRow]:
    """For nested bin counts, both optima and the coarse plan evaluated on the finer problem.

    Raises
    ------
    InvalidProblem
        For a pair whose finer count is not a multiple of the coarser one
        (its bins would not be nested), or as :func:`bins_study`.
    """
    out = []
    for sensor in sensors:
        for c, f in pairs:
            c, f = _bins(c), _bins(f)
            if f % c or f <= c:
                raise InvalidProblem(f"{f} bins are not nested in {c} bins: give a multiple of {c}")
            _, coarse = _plan(sensor, c, scenario, overrides)
            fine_problem, fine = _plan(sensor, f, scenario, overrides)
            ev = beliefplan.evaluate(fine_problem, coarse.compress())
            out.append(NestingRow(sensor, c, f, coarse.expected_cost, fine.expected_cost,
                                  ev.expected_cost, ev.unoffered_mass))
    return out


def convergence(rows: Sequence[BinsRow], tolerance: float) -> dict[str, int | None]:
    """Per sensor, the smallest bin count from which every cost is within ``tolerance`` of the finest.

    ``None`` when only the finest is (a single row per sensor converges at once).
    """
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance >= 0):
        raise InvalidProblem(f"the tolerance must be a non-negative number, got {tolerance!r}")
    out: dict[str, int | None] = {}
    for sensor in dict.fromkeys(r.sensor for r in rows):
        mine = sorted((r for r in rows if r.sensor == sensor), key=lambda r: r.bins)
        finest = mine[-1].expected_cost
        start: int | None = mine[-1].bins
        for r in reversed(mine):
            if abs(r.expected_cost - finest) > tolerance:
                break
            start = r.bins
        out[sensor] = None if len(mine) > 1 and start == mine[-1].bins else start
    return out


def _letters(rows: Sequence[BinsRow]) -> dict[str, str]:
    names: dict[str, str] = {}
    for r in rows:
        if r.pattern not in names:
            k = len(names)
            names[r.pattern] = chr(ord("A") + k) if k < 26 else f"P{k + 1}"
    return names


def _finest_costs(rows: Sequence[BinsRow]) -> dict[str, float]:
    """Per sensor, the expected cost of its finest bin count."""
    return {s: max((r for r in rows if r.sensor == s), key=lambda r: r.bins).expected_cost
            for s in dict.fromkeys(r.sensor for r in rows)}


def bins_table(rows: Sequence[BinsRow], *, seconds: bool = True) -> str:
    """The rows as a Markdown table, the patterns named by letters and listed under it.

    "On the finest" is the plan's exact cost on the study's finest bins and
    its regret there (against the finest bins' own optimum); "unoffered" is
    the probability that it passes where the finer bins forbid it (Fig. 2).
    ``seconds=False`` leaves out the planning times (they vary from run to
    run; the docs' generated block has none).
    """
    names = _letters(rows)
    finest = _finest_costs(rows)
    head = ("| sensor | bins | expected cost (s) | exact | looks (likeliest) | looks (worst) "
            "| E[looks] | P(look again) | first | pattern | on the finest (s) | regret there (s) "
            "| unoffered there |")
    out = [head + (" plan (s) |" if seconds else ""), "|---" * (13 + seconds) + "|"]
    for r in rows:
        out.append(f"| {r.sensor} | {r.bins} | {r.expected_cost:.5f} | {'yes' if r.exact else 'no'} "
                   f"| {r.looks_likeliest} | {r.looks_worst} | {r.expected_looks:.3f} "
                   f"| {r.p_look_again:.3f} | {r.first_action} | {names[r.pattern]} "
                   f"| {r.on_finest:.5f} | {r.on_finest - finest[r.sensor]:+.5f} "
                   f"| {r.unoffered_on_finest:.4f} |" + (f" {r.seconds:.2f} |" if seconds else ""))
    out.append("")
    out += [f"* {name}: `{p}`" for p, name in names.items()]
    return "\n".join(out)


def comparison_table(rows: Sequence[BinsRow], other: Sequence[BinsRow], *,
                     names: tuple[str, str] = ("with the cuts", "without")) -> str:
    """Two studies of the same sensors and bins side by side: cost, regret and unoffered mass.

    Each study's regret is against its own finest bins.  ``names`` head the
    two groups of columns.

    Raises
    ------
    InvalidProblem
        When the two studies do not have the same sensors and bin counts.
    """
    keys = [(r.sensor, r.bins) for r in rows]
    if keys != [(r.sensor, r.bins) for r in other]:
        raise InvalidProblem("the two studies must have the same sensors and bin counts, in order")
    fa, fb = _finest_costs(rows), _finest_costs(other)
    a, b = names
    out = [f"| sensor | bins | cost, {a} (s) | regret on the finest | unoffered "
           f"| cost, {b} (s) | regret on the finest | unoffered |",
           "|---" * 8 + "|"]
    for r, q in zip(rows, other):
        out.append(f"| {r.sensor} | {r.bins} | {r.expected_cost:.5f} | {r.on_finest - fa[r.sensor]:+.5f} "
                   f"| {r.unoffered_on_finest:.4f} | {q.expected_cost:.5f} "
                   f"| {q.on_finest - fb[q.sensor]:+.5f} | {q.unoffered_on_finest:.4f} |")
    return "\n".join(out)


def nesting_table(rows: Sequence[NestingRow]) -> str:
    """The rows of :func:`nested_check` as a Markdown table."""
    out = ["| sensor | bins | cost | finer cost | change | coarse plan on finer bins "
           "| its unoffered mass |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r.sensor} | {r.coarse} -> {r.fine} | {r.coarse_cost:.5f} | {r.fine_cost:.5f} "
                   f"| {r.change:+.5f} | {r.coarse_on_fine:.5f} | {r.unoffered_mass:.4f} |")
    return "\n".join(out)


def verdict(rows: Sequence[BinsRow], tolerances: Sequence[float] = TOLERANCES, *,
            default_bins: int | None = None) -> str:
    """The convergence verdict: per sensor and tolerance, and the default's error against the finest.

    ``default_bins``: the scenario's default ``outcome_bins`` unless given.
    """
    if default_bins is None:
        from domains.two_box.scenario import TwoBoxScenario

        default_bins = TwoBoxScenario.outcome_bins
    lines = []
    for sensor in dict.fromkeys(r.sensor for r in rows):
        mine = sorted((r for r in rows if r.sensor == sensor), key=lambda r: r.bins)
        finest = mine[-1]
        parts = []
        for tol in tolerances:
            start = convergence(mine, tol)[sensor]
            parts.append(f"within {tol:g} s from {start} bins" if start is not None
                         else f"not within {tol:g} s below {finest.bins} bins")
        default = next((r for r in mine if r.bins == default_bins), None)
        err = ("" if default is None else
               f"; the default {default_bins} bins: {default.expected_cost - finest.expected_cost:+.5f} s, "
               f"its plan on the finest bins {default.on_finest - finest.expected_cost:+.5f} s "
               f"with unoffered mass {default.unoffered_on_finest:.4f}")
        lines.append(f"{sensor}: finest {finest.bins} bins {finest.expected_cost:.5f} s; "
                     + ", ".join(parts) + err)
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    """Print the study's table, the verdict and the nesting check (``--compare``: and without the cuts)."""
    from beliefplan.cli import ScriptParser

    ap = ScriptParser(prog="python -m benchmarks.studies.two_box.bins_study",
                      description="How the two-box plan depends on the number of bins.")
    ap.add_argument("--compare", action="store_true",
                    help="also plan without the decision cuts (decision_cuts=0) and print both side by side")
    args = ap.parse_args(argv)
    rows = bins_study()
    print(bins_table(rows))
    print()
    print(verdict(rows))
    print()
    print(nesting_table(nested_check()))
    if args.compare:
        uncut = bins_study(decision_cuts=0)
        print()
        print(comparison_table(rows, uncut))
        print()
        print("without the cuts: " + verdict(uncut).replace("\n", "\nwithout the cuts: "))


if __name__ == "__main__":
    main()
