"""Does the observation direction matter?  The two-box plan with a choice of headings (issue 13 part 6).

The paper's operation is an observation ``o`` at a point ``x``; its
experiment fixes the rig's heading towards the gap.  With ``pan_count`` pans
``pan_step`` degrees apart (:class:`~domains.two_box.scenario.TwoBoxScenario`)
every grid point is tried at every heading, each pose tested for exclusion on
its own, and the planner chooses the point and the heading of every look.
For each configuration the study counts the allowed poses per pan, plans with
the ideal and (where a calibration is shipped, or with ``calibrate=True``)
the calibrated sensor, and reports the expected cost, the first look and the
probability that the plan makes a turned look.  ``docs/two-box.md``, "The
observation direction", shows the table.

Run ``python -m benchmarks.studies.two_box.pan_study`` (``--help`` for the options).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import beliefplan
from beliefplan.cli import ScriptParser
from beliefplan.plans.plan import DecisionNode
from domains.two_box.problem import TwoBoxProblem
from domains.two_box.scenario import load_scenario

__all__ = ["PanRow", "pan_study", "turned_probability", "format_table", "main", "CONFIGS",
           "SHIPPED"]

#: ``(pan_count, pan_step)`` of the study: the paper's one heading, three headings 5, 10 and
#: 20 degrees apart, and the two turned ones of 10 degrees alone.
CONFIGS = ((1, 10.0), (3, 5.0), (3, 10.0), (3, 20.0), (2, 20.0))
#: The configurations whose calibration ships (``data/pans-calibration.json``).
SHIPPED = ((1, 10.0), (3, 10.0), (2, 20.0))


@dataclass(frozen=True)
class PanRow:
    """One configuration and sensor: the allowed poses per pan and the plan."""

    pan_count: int
    pan_step: float
    sensor: str  # "ideal" or "calibrated"
    allowed: tuple[tuple[float, int], ...]  # (pan in degrees, allowed points), by pan
    expected_cost: float
    first: str
    turned: float  # probability that the plan makes a look at a pan other than 0
    seconds: float


def turned_probability(plan: Any) -> float:
    """The probability that executing ``plan`` makes at least one turned look (a pan other than 0)."""
    def walk(n: Any, p: float) -> float:
        if not isinstance(n, DecisionNode):
            return 0.0
        target = n.action.target
        if isinstance(target, tuple) and len(target) > 2:  # (x, z, pan): a turned look
            return p
        return sum(walk(b.node, p * b.probability) for b in n.branches)

    return walk(plan.root, 1.0)


def pan_study(configs: Sequence[tuple[int, float]] = CONFIGS, *, calibrate: bool = False,
              progress: Any = None) -> list[PanRow]:
    """Plan the default two-box problem with each ``(pan_count, pan_step)``, ideal and calibrated.

    Parameters
    ----------
    configs : sequence of (int, float)
        The headings to try.
    calibrate : bool
        Also plan with the calibrated sensor where no calibration is shipped
        (:data:`SHIPPED`): its turned looks are then measured on the real
        matcher first (about a minute per configuration, cached).
    progress : callable, optional
        ``progress(text)`` after each row.
    """
    rows: list[PanRow] = []
    for count, step in configs:
        for sensor in ("ideal", "calibrated"):
            if sensor == "calibrated" and not calibrate and (count, float(step)) not in SHIPPED \
                    and count != 1:
                continue
            t0 = time.perf_counter()
            s = load_scenario(pan_count=count, pan_step=step)
            prob = TwoBoxProblem.from_scenario(s, calibration=sensor == "calibrated")
            p = beliefplan.plan(prob, horizon=s.horizon)
            vp = prob.viewpoints
            allowed = tuple((float(pan), int((vp.pan_of == pan).sum())) for pan in vp.pans)
            root = p.root
            first = root.action.name if isinstance(root, DecisionNode) else str(
                root.decision.name if root.decision is not None else root.reason)
            rows.append(PanRow(count, float(step), sensor, allowed, p.expected_cost, first,
                               turned_probability(p), time.perf_counter() - t0))
            if progress is not None:
                progress(f"pan_count={count} pan_step={step:g} {sensor}: {p.expected_cost:.6f}")
    return rows


def format_table(rows: Sequence[PanRow], *, seconds: bool = True) -> str:
    """A Markdown table, one row per configuration and sensor (costs against the first row's sensor)."""
    base = {r.sensor: r.expected_cost for r in rows if r.pan_count == 1}
    head = ("| pans (degrees) | sensor | allowed poses per pan | E[time] (s) | against one heading "
            "| first look | P(a turned look) |" + (" s |" if seconds else ""))
    out = [head, "|---" * (7 + seconds) + "|"]
    for r in rows:
        pans = ", ".join(f"{p:+g}" if p else "0" for p, _ in r.allowed)
        allowed = ", ".join(str(n) for _, n in r.allowed)
        ref = base.get(r.sensor)
        delta = "" if ref is None else f"{r.expected_cost - ref:+.5f}"
        row = (f"| {pans} | {r.sensor} | {allowed} | {r.expected_cost:.5f} | {delta} | "
               f"`{r.first}` | {r.turned:.3f} |")
        out.append(row + (f" {r.seconds:.1f} |" if seconds else ""))
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    ap = ScriptParser(prog="python -m benchmarks.studies.two_box.pan_study",
                      description="Plan the two-box problem with a choice of headings.")
    ap.add_argument("--calibrate", action="store_true",
                    help="also the calibrated sensor where no calibration ships (minutes, cached)")
    args = ap.parse_args(argv)
    rows = pan_study(calibrate=args.calibrate,
                     progress=lambda t: print(t, file=sys.stderr, flush=True))
    print(format_table(rows))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
