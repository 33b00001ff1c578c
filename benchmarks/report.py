"""Writing a benchmark report: ``results.json``, ``results.md`` and the plots.

The report is the dict :func:`benchmarks.runner.run_suites` builds:
``profile``, ``machine`` (:func:`benchmarks.machine.machine_info`), ``suites``
(each suite's result, see :mod:`benchmarks.suites`) and ``seconds``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from beliefplan.jsonsafe import jsonable

__all__ = ["markdown_table", "render_markdown", "draw_plot", "draw_plots", "jsonable", "write_report"]


def _cell(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if math.isnan(v):
            return "—"
        if math.isinf(v):
            return "∞" if v > 0 else "-∞"
        a = abs(v)
        if a != 0 and (a < 1e-3 or a >= 1e6):
            return f"{v:.3e}"
        return f"{v:.4g}" if a < 100 else f"{v:.1f}"
    return str(v).replace("|", "\\|")


def markdown_table(table: dict[str, Any]) -> str:
    """A suite table (``columns``, ``rows``) as a Markdown table."""
    cols = table["columns"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in table["rows"]:
        lines.append("| " + " | ".join(_cell(v) for v in row) + " |")
    return "\n".join(lines)


def render_markdown(report: dict[str, Any]) -> str:
    """The whole report as Markdown: machine, then each suite's notes and tables."""
    m = report["machine"]
    pk = ", ".join(f"{k} {v}" for k, v in m["packages"].items() if v)
    out = [
        f"# beliefplan benchmarks ({report['profile']} suite)",
        "",
        f"- Machine: {m['cpu']}, {m['cores_logical']} logical cores"
        + (f" ({m['cores_usable']} usable)" if m.get("cores_usable") else ""),
        f"- OS: {m['os']}; Python: {m['python']}",
        f"- Packages: {pk}",
        f"- Commit: {m.get('git_commit') or 'unknown'}; date: {m['date']}",
        f"- Total time: {report['seconds']:.1f} s",
        "",
        "Timings: median of interleaved repeats (A B A B ...) after a warm-up, "
        "`time.perf_counter`, in one process; spread is min-max; ratios are medians "
        "of per-repeat ratios.  Peak memory: tracemalloc, in a separate run.",
        "",
    ]
    for s in report["suites"]:
        out += [f"## {s['title']}", ""]
        if s.get("skipped"):
            out += [f"*Skipped: {s['skipped']}*", ""]
        for note in s.get("notes", []):
            out += [note, ""]
        for t in s.get("tables", []):
            out += [f"### {t['title']}", "", markdown_table(t), ""]
            if t.get("note"):
                out += [t["note"], ""]
        for p in s.get("plots", []):
            if p.get("file"):
                out += [f"![{p['title']}](plots/{Path(p['file']).name})", ""]
        out += [f"*Suite time: {s.get('seconds', 0.0):.1f} s*", ""]
    return "\n".join(out).rstrip() + "\n"


def draw_plot(spec: dict[str, Any], path: Path) -> None:
    """Render a line-plot spec: ``title``, ``xlabel``, ``ylabel``, ``series``, ``logx``, ``logy``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for s in spec["series"]:
        pts = [(x, y) for x, y in zip(s["x"], s["y"]) if y is not None and not
               (isinstance(y, float) and math.isnan(y))]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], s.get("style", "o-"), label=s["label"])
    if spec.get("logx"):
        ax.set_xscale("log")
    if spec.get("logy"):
        ax.set_yscale("log")
    for h in spec.get("hlines", []):
        ax.axhline(h["y"], ls="--", color="0.4", lw=1)
        ax.annotate(h["label"], (0.01, h["y"]), xycoords=("axes fraction", "data"), fontsize=8,
                    va="bottom")
    ax.set_xlabel(spec.get("xlabel", ""))
    ax.set_ylabel(spec.get("ylabel", ""))
    ax.set_title(spec["title"], fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def draw_plots(name: str, result: dict[str, Any], out: Path, *,
               log: Callable[[str], None]) -> None:
    """Draw a suite's plot specs into ``out/plots/<name>-<id>.png``; record each file in its spec.

    A plot that fails is logged and skipped: plotting must never lose the figures.
    """
    specs = result.get("plots", [])
    if specs:
        (out / "plots").mkdir(parents=True, exist_ok=True)
    for i, spec in enumerate(specs):
        path = out / "plots" / f"{name}-{spec.get('id', i)}.png"
        try:
            draw_plot(spec, path)
            spec["file"] = str(path.relative_to(out))
        except Exception as exc:  # plotting must never lose the figures
            log(f"[{name}] plot {spec.get('title')!r} failed: {exc}")


def write_report(report: dict[str, Any], out: Path) -> None:
    """Write ``report`` into ``out`` as ``results.json`` and ``results.md``."""
    (out / "results.json").write_text(json.dumps(jsonable(report), indent=1) + "\n", encoding="utf-8")
    (out / "results.md").write_text(render_markdown(report), encoding="utf-8")
