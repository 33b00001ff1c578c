"""What capping the correspondence hypotheses costs (Fig. 7): plans with and without a cap, same worlds.

The LDH of the right corner's window has three accepted clusters (Fig. 7 of
the paper shows two), and the scenario's ``max_hypotheses`` may keep only the
heaviest few per corner.  A capped model renormalizes the kept weights, so it
plans as if the dropped correspondences could not be true.  This study plans
the default scenario with each cap and without one, then executes every plan
(:func:`beliefplan.simulate`) in worlds drawn from the **uncapped** belief,
where a dropped hypothesis is true as often as the matcher's votes say: the
capped plan's realized cost there, against the uncapped plan's in the same
kind of worlds, is the cost of the cap.

The capped problem runs as it would on a robot: its second look is matched
with the same cap, and its executor reads the reported combination and gap;
only the worlds come from the uncapped belief (a world of a dropped
hypothesis is a real scene the capped model calls impossible).

Run ``python -m benchmarks.studies.two_box.cap_study [--episodes N] [--seed S]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import beliefplan
from beliefplan import InvalidProblem
from beliefplan.cli import ScriptParser

__all__ = ["CapRow", "cap_study", "cap_table", "main"]


@dataclass(frozen=True)
class CapRow:
    """One cap of :func:`cap_study`.

    Attributes
    ----------
    cap : int
        ``max_hypotheses`` (0: every accepted cluster).
    combinations : int
        Combinations in the capped belief.
    dropped : str
        What the cap dropped (the plan's note), ``""`` for none.
    dropped_mass : float
        Prior probability, under the uncapped belief, of the combinations
        the capped model leaves out.
    planned_cost : float
        The capped plan's expected time in its own model (s).
    mean_cost, stderr : float
        Its realized time (s) over worlds from the uncapped belief, and the
        standard error.
    episodes : int
    pattern : str
        :func:`beliefplan.sweeps.patterns.pattern` of the capped plan.
    """

    cap: int
    combinations: int
    dropped: str
    dropped_mass: float
    planned_cost: float
    mean_cost: float
    stderr: float
    episodes: int
    pattern: str

    @property
    def z_own(self) -> float:
        """``(mean_cost - planned_cost) / stderr``: how far the capped model misjudges its own plan."""
        return (self.mean_cost - self.planned_cost) / self.stderr if self.stderr > 0 else math.nan


def cap_study(caps: Sequence[int] = (0, 2, 1), *, episodes: int = 1000, seed: int = 0,
              **overrides: Any) -> list[CapRow]:
    """Plan with every cap and execute each plan in worlds of the uncapped belief.

    Parameters
    ----------
    caps : sequence of int
        ``max_hypotheses`` values (0: none).
    episodes, seed
        Of every simulation; each cap's episodes use ``seed`` (the same worlds
        for every cap where the draws line up, the same distribution always).
    **overrides
        Other scenario fields, the same for every row (not ``max_hypotheses``).

    Raises
    ------
    InvalidProblem
        For a negative cap, ``max_hypotheses`` among the overrides, or bad
        ``episodes``.
    """
    from beliefplan.sweeps.patterns import pattern
    from domains.two_box import make_two_box

    if "max_hypotheses" in overrides:
        raise InvalidProblem("the study sets max_hypotheses itself")
    for c in caps:
        if isinstance(c, bool) or not isinstance(c, int) or c < 0:
            raise InvalidProblem(f"a cap must be a whole number >= 0 (0: none), got {c!r}")
    full = make_two_box(max_hypotheses=0, **overrides)
    prior = {h.label: h.weight for h in full.initial_belief.hypotheses}
    rows = []
    for cap in caps:
        problem = full if cap == 0 else make_two_box(max_hypotheses=cap, **overrides)
        plan = beliefplan.plan(problem, horizon=problem.default_horizon)
        kept = {h.label for h in problem.initial_belief.hypotheses}
        # the capped problem's own looks and costs, in the worlds of the uncapped belief
        problem.capability(beliefplan.Simulator).sample_world = (  # type: ignore[method-assign,union-attr]
            full.capability(beliefplan.Simulator).sample_world)  # type: ignore[union-attr]
        sim = beliefplan.simulate(problem, plan, episodes=episodes, seed=seed)
        note = problem.view.dropped_text() or ""
        rows.append(CapRow(cap, len(kept), note, sum(w for k, w in prior.items() if k not in kept),
                           plan.expected_cost, sim.mean_cost, sim.stderr, episodes,
                           pattern(plan.compress())))
    return rows


def cap_table(rows: Sequence[CapRow]) -> str:
    """The rows as a Markdown table (the uncapped row first is the reference of the last column)."""
    ref = next((r for r in rows if r.cap == 0), None)
    out = ["| max_hypotheses | combinations | prior mass dropped | planned (s) | realized in uncapped "
           "worlds (s) | z against its own plan | against the uncapped plan (s) |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        diff = "" if ref is None or r is ref else \
            f"{r.mean_cost - ref.mean_cost:+.3f} ± {math.hypot(r.stderr, ref.stderr):.3f}"
        out.append(f"| {r.cap or 'all (0)'} | {r.combinations} | {r.dropped_mass:.3f} "
                   f"| {r.planned_cost:.5f} | {r.mean_cost:.3f} ± {r.stderr:.3f} | {r.z_own:+.1f} "
                   f"| {diff or '-'} |")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.studies.two_box.cap_study [--episodes N] [--seed S] [--caps 0,2,1]``."""
    ap = ScriptParser(prog="python -m benchmarks.studies.two_box.cap_study",
                      description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=1000, help="episodes per cap (default 1000)")
    ap.add_argument("--seed", type=int, default=0, help="seed of every simulation (default 0)")
    ap.add_argument("--caps", default="0,2,1", help="comma-separated caps, 0 for none (default 0,2,1)")
    args = ap.parse_args(argv)
    try:
        caps = [int(c) for c in args.caps.split(",")]
    except ValueError:
        ap.error(f"--caps must be comma-separated whole numbers, got {args.caps!r}")
    try:
        rows = cap_study(caps, episodes=args.episodes, seed=args.seed)
    except InvalidProblem as exc:
        ap.exit(2, f"{ap.prog}: error: {exc}\n")
    print(cap_table(rows))
    print()
    for r in rows:
        print(f"* {r.cap or 'all'}: `{r.pattern}`" + (f" ({r.dropped})" if r.dropped else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
