"""How the two-box plan changes with the robot's motion noise (issue 13, section III).

For each noise level :math:`k` (m per square-root metre: after driving ``L``
metres the position error is :math:`N(0, k^2 L I_2)`) the study builds the
problem (its calibration measured from perturbed poses, cached after the first
run), plans it, and runs the simulator, which renders every look from the true
perturbed pose and realizes the pass with the true pose error.  It prints one
table row per level: the plan's structure (where it first looks, how many
looks at most, how many paths, how much of the probability ends in a pass),
the planned expected cost and the simulated mean cost with its standard error
and z-score.  ``docs/motion.md`` shows and explains the table.

Run ``python -m benchmarks.studies.two_box.motion_study`` (``--help`` for the options).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import beliefplan
from beliefplan.cli import ScriptParser
from beliefplan.plans.plan import DecisionNode, LeafNode
from domains.two_box.plots import plan_paths
from domains.two_box.problem import TwoBoxProblem
from domains.two_box.scenario import load_scenario

__all__ = ["MotionRow", "motion_study", "plan_shape", "format_table", "main", "DEFAULT_LEVELS"]

#: Noise levels (m/sqrt(m)) of the study: the plan changes between 0.002 and 0.01.
DEFAULT_LEVELS = (0.0, 0.001, 0.002, 0.003, 0.005, 0.01, 0.02)


@dataclass(frozen=True)
class MotionRow:
    """One noise level: the plan's structure, its expected cost and the simulated cost."""

    noise: float
    first: str  # the root action ("look@(x,z)") or the decision taken at once
    looks: int  # most looks on any path
    paths: int  # distinct (hypothesis, decision, observation points) paths (the paper's Fig. 12: 5)
    p_pass: float  # probability that the plan ends in a pass decision
    expected_cost: float
    mean_cost: float
    stderr: float
    z: float


def plan_shape(plan: Any) -> tuple[str, int, int, float]:
    """``(first action, most looks on a path, paths, probability of ending in a pass)``."""
    def depth(n: Any) -> int:
        if isinstance(n, LeafNode):
            return 0
        return 1 + max(depth(b.node) for b in n.branches)

    def passing(n: Any, p: float) -> float:
        if isinstance(n, LeafNode):
            return p if n.decision is not None and n.decision.name == "pass" else 0.0
        return sum(passing(b.node, p * b.probability) for b in n.branches)

    root = plan.root
    first = root.action.name if isinstance(root, DecisionNode) else (
        root.decision.name if root.decision is not None else root.reason)
    return first, depth(root), len(plan_paths(plan)), passing(root, 1.0)


def motion_study(levels: Sequence[float] = DEFAULT_LEVELS, *, episodes: int = 300, seed: int = 0,
                 outcome_bins: int | None = None, nominal: bool = False,
                 progress: Any = None) -> list[MotionRow]:
    """Plan and simulate the two-box problem at every motion-noise level.

    Parameters
    ----------
    levels : sequence of float
        Values of the scenario's ``motion_noise`` (m/sqrt(m)).
    episodes : int
        Simulated episodes per level (each renders and matches its looks).
    seed : int
        Seed of the simulations (the same at every level).
    outcome_bins : int, optional
        The scenario's ``outcome_bins`` (default: the scenario's, 24).
    nominal : bool
        Plan every level with the calibration of k = 0 (looks from the nominal
        pose): isolates what P2 and the pass test do from what the pose error
        does to the matcher's reports.  The simulation then measures the
        mismatch.  ``episodes`` 0: no simulation (NaN).
    progress : callable, optional
        ``progress(text)`` before each level.

    Returns
    -------
    list of MotionRow
    """
    rows = []
    bins: dict[str, Any] = {} if outcome_bins is None else {"outcome_bins": outcome_bins}
    base = TwoBoxProblem.from_scenario(load_scenario(**bins)) if nominal else None
    for k in levels:
        if progress is not None:
            progress(f"motion_noise={k:g}: building, planning, simulating {episodes} episodes")
        s = load_scenario(motion_noise=k, **bins)
        problem = TwoBoxProblem(s, base.view, base.viewpoints, calibration=base.calibration) \
            if base is not None else TwoBoxProblem.from_scenario(s)
        plan = beliefplan.plan(problem, horizon=problem.scenario.horizon)
        first, looks, paths, p_pass = plan_shape(plan)
        if episodes > 0:
            sim = beliefplan.simulate(problem, plan, episodes=episodes, seed=seed)
            mean, se = sim.mean_cost, sim.stderr
            z = 0.0 if abs(mean - plan.expected_cost) < 1e-9 else sim.z_score
        else:
            mean = se = z = math.nan
        rows.append(MotionRow(k, first, looks, paths, p_pass, plan.expected_cost, mean, se, z))
    return rows


def format_table(rows: Sequence[MotionRow]) -> str:
    """The rows as a Markdown table."""
    out = ["| k (m/sqrt(m)) | first | looks | paths | P(ends in pass) | expected cost (s) "
           "| simulated (s) | z |",
           "|---:|:---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        sim = "-" if math.isnan(r.mean_cost) else f"{r.mean_cost:.3f} ± {r.stderr:.3f}"
        z = "-" if math.isnan(r.z) else f"{r.z:+.2f}"
        out.append(f"| {r.noise:g} | {r.first} | {r.looks} | {r.paths} | {r.p_pass:.3f} | "
                   f"{r.expected_cost:.5f} | {sim} | {z} |")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.studies.two_box.motion_study``: print the table."""
    ap = ScriptParser(prog="python -m benchmarks.studies.two_box.motion_study",
                      description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=float, nargs="+", default=list(DEFAULT_LEVELS),
                    help="motion_noise values (m/sqrt(m))")
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bins", type=int, default=None, help="outcome_bins (default: the scenario's, 24)")
    ap.add_argument("--nominal", action="store_true",
                    help="plan every level with the k = 0 calibration (looks from the nominal pose)")
    args = ap.parse_args(argv)
    try:
        rows = motion_study(args.levels, episodes=args.episodes, seed=args.seed,
                            outcome_bins=args.bins, nominal=args.nominal,
                            progress=lambda t: print(t, file=sys.stderr))
    except beliefplan.BeliefPlanError as exc:
        print(f"motion_study: error: {exc}", file=sys.stderr)
        return 2
    print(format_table(rows))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
