"""The numbers the docs state about the two-box domain, computed from the code.

``docs/two-box.md`` quotes what the default scenario gives: the matcher's
hypotheses for the two corners (disparity, weight, position), the joint
belief over their combinations, how many grid points the exclusion tests
remove, the calibration's error rates, the default plan (also in the README
and ``docs/plans.md``) and the bin-count study.  Typed by hand, they drifted
from the code; here they are rendered from :func:`domains.two_box.make_two_box`
into blocks between markers in the docs::

    <!-- generated: NAME (python -m benchmarks.studies.two_box.doc_numbers) -->
    ...
    <!-- end generated: NAME -->

``python -m benchmarks.studies.two_box.doc_numbers`` rewrites the blocks in place
(atomically); ``--check`` changes nothing and exits 1, naming each stale
block, when the docs differ from what the code gives.  Prose outside the
markers is never touched.  The bin-count study takes about a minute
(``slow`` blocks); ``--fast`` leaves it out.
"""

from __future__ import annotations

import functools
import math
import os
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from beliefplan.cli import ScriptParser
from beliefplan.plotting import write_atomically

__all__ = [
    "BLOCKS",
    "DOCS",
    "Block",
    "StaleBlock",
    "first_view_hypotheses",
    "first_view_combinations",
    "viewpoint_exclusions",
    "default_plan",
    "calibration_summary",
    "robustness_block",
    "bins_study_block",
    "bins_uncut_block",
    "render_blocks",
    "stale_blocks",
    "rewrite",
    "main",
]

#: The docs folder of this checkout.
DOCS = Path(__file__).resolve().parents[3] / "docs"

COMMAND = "python -m benchmarks.studies.two_box.doc_numbers"


def first_view_hypotheses(problem: Any) -> str:
    """The LDH hypotheses of both corners from the start: disparity, weight, triangulated position."""
    v = problem.view
    rows = ["| feature | hypothesis | disparity (px) | weight | position (x, z) m |", "|---|---|---|---|---|"]
    for name, feature, mix in (("left corner", v.left, v.left_mixture),
                               ("right corner", v.right, v.right_mixture)):
        # the mixture holds the hypotheses by weight, as the feature does when sorted so
        hyps = sorted(feature.hypotheses, key=lambda h: -h[1])
        for (disp, _), label, w, comp in zip(hyps, mix.labels, mix.weights, mix.components):
            x, z = comp.mean
            rows.append(f"| {name} | {label} | {disp:.2f} | {w:.3f} | ({x:.3f}, {z:.3f}) |")
    s = problem.scenario
    head = (f"Matched on row {v.left.row} of the {s.match_rows}-row band (columns {v.left.col} "
            f"and {v.right.col} of the left image); render seed {s.render_seed}.")
    return head + "\n\n" + "\n".join(rows)


def first_view_combinations(problem: Any) -> str:
    """The joint belief after the first look: each combination's weight, gap normal and P(gap >= W)."""
    b = problem.initial_belief
    w = problem.scenario.robot_width
    rows = [f"| combination | weight | gap (m), mean ± sd | P(gap >= {w:g} m) |", "|---|---|---|---|"]
    for h in b.hypotheses:
        rows.append(f"| {h.label} | {h.weight:.3f} | {h.gap_mean:.4f} ± {math.sqrt(h.gap_var):.4f} "
                    f"| {h.p_pass(w):.3f} |")
    rows.append(f"| all | 1 | | **{b.p_pass(w):.3f}** |")
    return "\n".join(rows)


def _grid_map(vp: Any) -> str:
    shape = (len(vp.zs), len(vp.xs))
    amb, occ, inv = (vp.at_every_pan(m).reshape(shape) for m in (vp.ambiguous, vp.occluded,
                                                                   vp.invisible))
    lines = []
    for r in range(shape[0] - 1, -1, -1):  # far rows (towards the boxes) on top
        cells = ("A" if amb[r, c] else "O" if occ[r, c] else "I" if inv[r, c] else "."
                 for c in range(shape[1]))
        lines.append(f"z = {vp.zs[r]:5.2f}  " + " ".join(cells))
    lines.append(f"x = {vp.xs[0]:g} .. {vp.xs[-1]:g} (left to right)")
    return "\n".join(lines)


def viewpoint_exclusions(problem: Any) -> str:
    """How many grid points each exclusion test removes, and where (a map of the grid)."""
    s, vp = problem.scenario, problem.viewpoints
    amb, occ, inv = (vp.at_every_pan(m) for m in (vp.ambiguous, vp.occluded, vp.invisible))
    first_occ = occ & ~amb
    first_inv = inv & ~amb & ~occ
    n, nz, nx = len(vp.grid_points), len(vp.zs), len(vp.xs)
    depth = s.rig_baseline * s.rig_focal_px / s.disparity_max
    rows = [
        "| excluded because a look | points | of them, not already counted above |",
        "|---|---|---|",
        f"| may not resolve the correspondences (worst case, {s.confidence * 100:g} %) "
        f"| {int(amb.sum())} | {int(amb.sum())} |",
        f"| may have a feature hidden by the other box | {int(occ.sum())} | {int(first_occ.sum())} |",
        f"| may see a feature out of view or out of the disparity range "
        f"({s.disparity_min:g}-{s.disparity_max:g} px) | {int(inv.sum())} | {int(first_inv.sum())} |",
        f"| **allowed** | **{int(vp.allowed.sum())} of {n}** | |",
    ]
    text = (f"Default grid: {nx} x {nz} = {n} points, spacing {s.search_spacing:g} m. "
            f"A hypothesis nearer than f b / disparity_max = {depth:.2f} m (depth in the rig "
            f"frame) has a disparity above {s.disparity_max:g} px.\n\n")
    legend = ("\n\nWhere (A: may not resolve; O: occluded; I: out of view or range; "
              ". allowed; the start is at "
              f"({s.start_x:g}, {s.start_z:g})):\n\n```\n{_grid_map(vp)}\n```")
    return text + "\n".join(rows) + legend


@functools.lru_cache(maxsize=2)
def _plan(problem: Any) -> Any:
    """The problem's plan at its horizon, made once for every block that needs it."""
    import beliefplan

    return beliefplan.plan(problem, horizon=problem.default_horizon)


def default_plan(problem: Any) -> str:
    """What ``beliefplan plan two-box`` prints: the default plan, compressed, and its notes."""
    return f"```\n{_plan(problem).render()}\n```"


def calibration_summary(problem: Any) -> str:
    """The calibrated second look's error rates over the allowed viewpoints and at the planned one."""
    cal = problem.calibration
    if cal is None:
        return "The default scenario has no calibration (the ideal sensor)."
    rates = cal.error_rates()
    first = _plan(problem).first_action
    at = ""
    if first is not None and first.target is not None and first.target in problem.viewpoints.index:
        at = f", and {100 * rates[cal.nearest(first.target)]:.1f} % at the planned point {first.name}"
    return (f"Over the {len(rates)} calibrated viewpoints the calibrated probability that a look "
            f"reports a wrong combination ranges from {100 * rates.min():.1f} % to "
            f"{100 * rates.max():.1f} % (median {100 * float(np.median(rates)):.1f} %){at}; "
            f"{cal.worlds_per_combination} worlds per combination and viewpoint, seed {cal.seed}.")


def robustness_block(problem: Any) -> str:
    """The plan for 0.61 m evaluated on 0.55-0.65 m (:mod:`benchmarks.studies.two_box.robustness`)."""
    from benchmarks.studies.two_box.robustness import robustness, robustness_table

    return robustness_table(robustness())


def bins_study_block(problem: Any) -> str:
    """The bin-count study (:mod:`benchmarks.studies.two_box.bins_study`) without its planning times."""
    from benchmarks.studies.two_box.bins_study import (
        bins_study,
        bins_table,
        nested_check,
        nesting_table,
        verdict,
    )

    rows = bins_study()
    return (bins_table(rows, seconds=False) + "\n\nThe verdict (the smallest bin count from which "
            "every cost stays within the tolerance of the finest; then the default's error):\n\n"
            f"```\n{verdict(rows)}\n```\n\nNested bin counts (the coarse plan evaluated exactly on "
            f"the finer bins):\n\n{nesting_table(nested_check())}")


def bins_uncut_block(problem: Any) -> str:
    """The bin-count study beside the same study without the decision cuts (``decision_cuts=0``)."""
    from benchmarks.studies.two_box.bins_study import bins_study, comparison_table, verdict

    uncut = bins_study(decision_cuts=0)
    return (comparison_table(bins_study(), uncut) + "\n\nWithout the cuts, the verdict:\n\n"
            f"```\n{verdict(uncut)}\n```")


def pan_study_block(problem: Any) -> str:
    """The headings study (:mod:`benchmarks.studies.two_box.pan_study`) without its planning times."""
    from benchmarks.studies.two_box.pan_study import format_table, pan_study

    return format_table(pan_study(), seconds=False)


@dataclass(frozen=True)
class Block:
    """A generated block: its marker name, the doc it lives in, and what renders it."""

    name: str
    doc: str  # relative to the docs folder (``../README.md``: the README)
    render: Callable[[Any], str]
    slow: bool = False  # takes about a minute (left out by ``--fast``)


#: Every generated block, in the order they appear.  A name may appear in
#: several docs (the default plan); it is rendered once.
BLOCKS: tuple[Block, ...] = (
    Block("default-plan", "../README.md", default_plan),
    Block("default-plan", "plans.md", default_plan),
    Block("default-plan", "two-box.md", default_plan),
    Block("calibration-summary", "two-box.md", calibration_summary),
    Block("first-view-hypotheses", "two-box.md", first_view_hypotheses),
    Block("first-view-combinations", "two-box.md", first_view_combinations),
    Block("viewpoint-exclusions", "two-box.md", viewpoint_exclusions),
    Block("pan-study", "two-box.md", pan_study_block, slow=True),
    Block("robustness", "two-box.md", robustness_block, slow=True),
    Block("bins-study", "two-box.md", bins_study_block, slow=True),
    Block("bins-study-uncut", "two-box.md", bins_uncut_block, slow=True),
)


@dataclass(frozen=True)
class StaleBlock:
    """A block whose text in the docs differs from what the code gives (``found`` None: no markers)."""

    doc: str
    name: str
    expected: str
    found: str | None


def _pattern(name: str) -> re.Pattern[str]:
    n = re.escape(name)
    return re.compile(rf"(<!-- generated: {n} \([^)]*\) -->\n)(.*?)(<!-- end generated: {n} -->)", re.S)


def _replace_body(m: re.Match[str], body: str) -> str:
    """A block's markers around its new ``body``."""
    return m.group(1) + body + m.group(3)


def _body(text: str) -> str:
    return f"\n{text.strip()}\n\n"


def _blocks(slow: bool) -> list[Block]:
    return [b for b in BLOCKS if slow or not b.slow]


def render_blocks(problem: Any = None, *, slow: bool = True) -> dict[str, str]:
    """Block name -> its text from ``problem`` (default: ``make_two_box()``); ``slow=False``: fast ones."""
    if problem is None:
        from domains.two_box import make_two_box

        problem = make_two_box()
    out: dict[str, str] = {}
    for b in _blocks(slow):
        if b.name not in out:
            out[b.name] = b.render(problem).strip()
    return out


def _found(doc_text: str, name: str) -> str | None:
    m = _pattern(name).search(doc_text)
    return None if m is None else m.group(2).strip()


def stale_blocks(docs: str | os.PathLike[str] = DOCS,
                 rendered: dict[str, str] | None = None) -> list[StaleBlock]:
    """The blocks of ``docs`` that differ from the code (or whose markers are missing)."""
    rendered = render_blocks() if rendered is None else rendered
    out = []
    for b in BLOCKS:
        if b.name not in rendered:
            continue
        text = Path(docs, b.doc).read_text(encoding="utf-8")
        found = _found(text, b.name)
        if found != rendered[b.name]:
            out.append(StaleBlock(b.doc, b.name, rendered[b.name], found))
    return out


def rewrite(docs: str | os.PathLike[str] = DOCS,
            rendered: dict[str, str] | None = None) -> list[StaleBlock]:
    """Rewrite every stale block in place (each file atomically); return the ones rewritten.

    Raises
    ------
    KeyError
        If a block's markers are missing from its doc (nothing is written then).
    """
    rendered = render_blocks() if rendered is None else rendered
    stale = stale_blocks(docs, rendered)
    missing = [f"{s.doc}: {s.name}" for s in stale if s.found is None]
    if missing:
        raise KeyError(f"no markers for the generated block(s) {', '.join(missing)}")
    for doc in sorted({s.doc for s in stale}):
        path = Path(docs, doc)
        text = path.read_text(encoding="utf-8")
        for s in stale:
            if s.doc == doc:
                body = _body(s.expected)
                text = _pattern(s.name).sub(functools.partial(_replace_body, body=body), text, count=1)

        def write(tmp: str, text: str = text) -> None:
            Path(tmp).write_text(text, encoding="utf-8")

        write_atomically(path, write)
    return stale


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.studies.two_box.doc_numbers [--check] [--docs DIR]``."""
    ap = ScriptParser(prog=COMMAND, description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true",
                    help="change nothing; exit 1 and name the stale blocks if the docs differ from the code")
    ap.add_argument("--docs", default=str(DOCS), help="the docs folder (default: this checkout's)")
    ap.add_argument("--fast", action="store_true",
                    help="leave out the slow blocks (the bin-count study, about a minute)")
    args = ap.parse_args(argv)
    rendered = render_blocks(slow=not args.fast)
    if args.check:
        stale = stale_blocks(args.docs, rendered)
        for s in stale:
            what = "has no markers" if s.found is None else "is stale"
            print(f"{s.doc}: generated block {s.name!r} {what}; the code gives:\n{s.expected}\n",
                  file=sys.stderr)
        if stale:
            print(f"run `{COMMAND}` to rewrite them", file=sys.stderr)
        return 1 if stale else 0
    try:
        done = rewrite(args.docs, rendered)
    except KeyError as e:
        print(f"{COMMAND}: error: {e.args[0]}", file=sys.stderr)
        return 2
    for s in done:
        print(f"rewrote {s.doc}: {s.name}")
    if not done:
        print("every generated block is current")
    return 0


if __name__ == "__main__":
    sys.exit(main())
