"""Pictures of a sweep: where each pattern of plan is optimal, and what the situations cost.

* :func:`phase_diagram` -- the situations over two swept parameters, coloured
  by the pattern of their optimal plan, with the regions of a fitted rule
  (:class:`~beliefplan.sweeps.rules.Rules`) and their borders drawn: the rule
  is asked on a fine mesh of the two parameters, the others held at their
  median over the sweep.
* :func:`cost_curve` -- expected cost and decision (the first action, coloured
  by pattern) against one parameter; with a rule, the pattern it gives along
  the parameter (the others at their median) as a band.

Both draw with matplotlib's Agg backend on a bare ``Figure`` (no pyplot
state) and save through :func:`beliefplan.plotting.save_figure` (atomically).
"""

from __future__ import annotations

import math
import os
import statistics
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import InvalidProblem
from .rules import Rules, ok_rows, pattern_counts

__all__ = ["phase_diagram", "cost_curve", "numeric_parameters", "MESH"]

#: Points per axis of the mesh on which a rule's regions are drawn.
MESH = 300
_WRAP = 90


def _number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) \
        and math.isfinite(float(v))


def numeric_parameters(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The parameters that are a number in every ok row and take more than one value."""
    good = ok_rows(rows)
    names: dict[str, None] = {}
    for r in good:
        names.update(dict.fromkeys(r["params"]))
    out = []
    for k in names:
        vals = [r["params"].get(k) for r in good]
        if all(_number(v) for v in vals) and len({float(v) for v in vals}) > 1:
            out.append(k)
    return out


def _check_axis(rows: Sequence[Mapping[str, Any]], name: str, flag: str) -> None:
    ok = numeric_parameters(rows)
    if name not in ok:
        raise InvalidProblem(f"{flag} {name!r} is not a numeric parameter that varies in the sweep; "
                             f"those are: {', '.join(ok) or '(none)'}")


def _palette(patterns: Sequence[str]) -> dict[str, Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if len(patterns) <= 10 else "tab20"]
    return {p: cmap(i % cmap.N) for i, p in enumerate(patterns)}


def _order(rows: Sequence[Mapping[str, Any]], rules: Rules | None) -> list[str]:
    """Patterns by their count in the rows; then those only the rule gives."""
    out = [pc.pattern for pc in pattern_counts(rows)]
    if rules is not None:
        out += [n["leaf"] for n in rules.tree if "leaf" in n and n["leaf"] not in out]
    return list(dict.fromkeys(out))


def _labels(order: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> dict[str, str]:
    """Legend entries ``P<k> (count): pattern``; a long pattern cut to two lines (the rules file has it)."""
    counts = {pc.pattern: pc.count for pc in pattern_counts(rows)}
    out = {}
    for i, p in enumerate(order):
        text = f"P{i + 1} ({counts.get(p, 0)}): {p}"
        if len(text) > 2 * _WRAP - 8:
            text = text[: 2 * _WRAP - 9] + "..."
        out[p] = textwrap.fill(text, _WRAP, subsequent_indent="      ")
    return out


def _medians(rows: Sequence[Mapping[str, Any]], rules: Rules, free: Sequence[str]) -> dict[str, float]:
    return {k: float(statistics.median(float(r["params"][k]) for r in rows if _number(r["params"].get(k))))
            for k in rules.parameters if k not in free}


def _figure(n_patterns_lines: int, width: float, height: float) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    legend = 0.15 * n_patterns_lines + 0.4  # inches: a 7-point legend line and a margin
    return Figure(figsize=(width, height + legend)), legend / (height + legend)


def _rules_take(rules: Rules | None, names: Sequence[str]) -> None:
    """Refuse an axis the rules do not use (one line, naming the parameter and those they take)."""
    for k in names:
        if rules is not None and k not in rules.parameters:
            raise InvalidProblem(f"the rules do not use parameter {k!r}; they take "
                                 f"{', '.join(rules.parameters) or '(none)'}")


def _setup(rows: Sequence[Mapping[str, Any]], rules: Rules | None, width: float,
           height: float) -> tuple[list[str], dict[str, Any], dict[str, str], Any, float]:
    """The patterns in legend order, their colours and labels, and a figure with room for the legend."""
    order = _order(rows, rules)
    labels = _labels(order, rows)
    fig, bottom = _figure(sum(labels[p].count("\n") + 1 for p in order), width, height)
    return order, _palette(order), labels, fig, bottom


def _save(fig: Any, path: str | os.PathLike[str] | None) -> None:
    if path is None:
        return
    from ..plotting import save_figure

    save_figure(fig, path, dpi=120)


def _legend(fig: Any, order: Sequence[str], labels: Mapping[str, str], colors: Mapping[str, Any],
            bottom: float) -> None:
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=colors[p], edgecolor="0.3", label=labels[p]) for p in order]
    fig.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.02, 0.0), fontsize=7, frameon=False,
               handlelength=1.2, borderaxespad=0.3)
    fig.subplots_adjust(bottom=bottom + 0.07, top=0.9)


def phase_diagram(rows: Iterable[Mapping[str, Any]], x: str, y: str, *, rules: Rules | None = None,
                  path: str | os.PathLike[str] | None = None, mesh: int = MESH,
                  title: str | None = None) -> Any:
    """The situations over parameters ``x`` and ``y``, coloured by pattern; a rule's regions and borders.

    Parameters
    ----------
    rows : iterable of dict
        Sweep rows (ok rows are drawn).
    x, y : str
        Two numeric parameters that vary in the sweep.
    rules : Rules, optional
        Draw its regions, predicted on a ``mesh`` x ``mesh`` grid over the
        rows' range of ``x`` and ``y`` with its other parameters at their median.
    path : path, optional
        Save the picture there (its format from the suffix; PNG without one).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InvalidProblem
        For ``x`` or ``y`` not a varying numeric parameter, ``x == y``, or a
        rule that does not take both.
    """
    rows = ok_rows(rows)
    if x == y:
        raise InvalidProblem(f"--x and --y must be two different parameters, got {x!r} twice")
    _check_axis(rows, x, "--x")
    _check_axis(rows, y, "--y")
    _rules_take(rules, (x, y))
    order, colors, labels, fig, bottom = _setup(rows, rules, 8.0, 6.0)
    ax = fig.add_subplot(1, 1, 1)
    xs = np.array([float(r["params"][x]) for r in rows])
    ys = np.array([float(r["params"][y]) for r in rows])
    note = ""
    if rules is not None:
        gx = np.linspace(xs.min(), xs.max(), mesh)
        gy = np.linspace(ys.min(), ys.max(), mesh)
        GX, GY = np.meshgrid(gx, gy)
        fixed = _medians(rows, rules, (x, y))
        cols = []
        for k in rules.parameters:
            cols.append(GX.ravel() if k == x else GY.ravel() if k == y else np.full(GX.size, fixed[k]))
        got = rules.predict_many(np.column_stack(cols)).reshape(GX.shape)
        index = {p: i for i, p in enumerate(order)}
        idx = np.vectorize(index.__getitem__)(got).astype(float)
        from matplotlib.colors import ListedColormap

        ax.pcolormesh(GX, GY, idx, cmap=ListedColormap([colors[p] for p in order]), vmin=-0.5,
                      vmax=len(order) - 0.5, alpha=0.22, shading="auto", rasterized=True)
        for p in np.unique(got):
            mask = (got == p).astype(float)
            if 0 < mask.mean() < 1:
                ax.contour(GX, GY, mask, levels=[0.5], colors="k", linewidths=1.2)
        if fixed:
            note = "rule regions with " + ", ".join(f"{k}={v:.4g}" for k, v in fixed.items()) + " (medians)"
        else:
            note = "rule regions and borders"
    size = float(np.clip(30000.0 / max(len(rows), 1), 6.0, 90.0))
    for p in order:
        sel = np.array([r["pattern"] == p for r in rows])
        if sel.any():
            ax.scatter(xs[sel], ys[sel], s=size, color=colors[p], edgecolors="0.2", linewidths=0.4, zorder=3)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    head = title or f"patterns of the optimal plans over {x} and {y} ({len(rows)} situations)"
    ax.set_title(head + (f"\n{note}" if note else ""), fontsize=9)
    ax.grid(True, alpha=0.25)
    _legend(fig, order, labels, colors, bottom)
    _save(fig, path)
    return fig


def cost_curve(rows: Iterable[Mapping[str, Any]], x: str, *, rules: Rules | None = None,
               path: str | os.PathLike[str] | None = None, mesh: int = MESH, title: str | None = None) -> Any:
    """Expected cost and decision against parameter ``x``, coloured by pattern.

    The upper panel is each situation's optimal expected cost (situations
    that share every other parameter are joined by a line); the lower one its
    first action.  With ``rules``, the lower panel has a band ``rule`` with the
    pattern the rule gives along ``x``, the other parameters at their median.

    Raises
    ------
    InvalidProblem
        For ``x`` not a varying numeric parameter, or a rule that does not take it.
    """
    rows = ok_rows(rows)
    _check_axis(rows, x, "--x")
    _rules_take(rules, (x,))
    order, colors, labels, fig, bottom = _setup(rows, rules, 8.0, 7.0)
    top, low = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    xs = np.array([float(r["params"][x]) for r in rows])
    cost = np.array([float(r["expected_cost"]) if r.get("expected_cost") is not None else math.nan
                     for r in rows])
    finite = np.isfinite(cost)
    _join_along(top, rows, x, xs, cost, finite)
    size = float(np.clip(8000.0 / max(len(rows), 1), 5.0, 40.0))
    first = _first_actions(rows)
    ticks = sorted(set(first))
    if rules is not None:
        ticks.append("rule")
    where = {a: i for i, a in enumerate(ticks)}
    for p in order:
        sel = np.array([r["pattern"] == p for r in rows])
        if not sel.any():
            continue
        top.scatter(xs[sel & finite], cost[sel & finite], s=size, color=colors[p], edgecolors="0.2",
                    linewidths=0.3, zorder=3)
        low.scatter(xs[sel], [where[a] for a, s in zip(first, sel) if s], s=size, color=colors[p],
                    edgecolors="0.2", linewidths=0.3, zorder=3)
    note = "" if rules is None else _rule_band(top, low, rows, rules, x, xs, mesh, colors, where["rule"])
    if not finite.all():
        note = (note + "; " if note else "") + f"{int((~finite).sum())} situations of infinite cost not drawn"
    low.set_yticks(range(len(ticks)))
    low.set_yticklabels(ticks, fontsize=7)
    fig.subplots_adjust(left=min(0.35, 0.1 + 0.009 * max(len(t) for t in ticks)))  # room for the action names
    low.set_ylim(-0.6, len(ticks) - 0.4)
    low.set_xlabel(x)
    low.set_ylabel("first action")
    top.set_ylabel("expected cost")
    top.grid(True, alpha=0.25)
    low.grid(True, axis="x", alpha=0.25)
    head = title or f"expected cost and decision against {x} ({len(rows)} situations)"
    top.set_title(head + (f"\n{note}" if note else ""), fontsize=9)
    _legend(fig, order, labels, colors, bottom)
    _save(fig, path)
    return fig


def _join_along(top: Any, rows: Sequence[Mapping[str, Any]], x: str, xs: np.ndarray, cost: np.ndarray,
                finite: np.ndarray) -> None:
    """Join by a line the situations that differ in ``x`` only (up to 60 such lines)."""
    groups: dict[str, list[int]] = {}
    for i, r in enumerate(rows):
        key = repr(sorted((k, repr(v)) for k, v in r["params"].items() if k != x))
        groups.setdefault(key, []).append(i)
    if len(groups) <= 60:
        for idx in groups.values():
            idx = [i for i in sorted(idx, key=lambda i: xs[i]) if finite[i]]
            if len(idx) > 1:
                top.plot(xs[idx], cost[idx], color="0.6", lw=0.8, zorder=1)


def _first_actions(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Each situation's first action, or its kind when there are too many viewpoints to name each."""
    first = [str(r.get("first_action")) for r in rows]
    if len(set(first)) > 25:
        from .patterns import action_kind

        first = [action_kind(a) for a in first]
    return first


def _rule_band(top: Any, low: Any, rows: Sequence[Mapping[str, Any]], rules: Rules, x: str, xs: np.ndarray,
               mesh: int, colors: Mapping[str, Any], row: int) -> str:
    """Draw the rule's pattern along ``x`` (the other parameters at their medians) as a band at
    ``row`` of the lower panel, its changes as dashed lines in both; return the note on the medians."""
    gx = np.linspace(xs.min(), xs.max(), mesh)
    fixed = _medians(rows, rules, (x,))
    X = np.column_stack([gx if k == x else np.full(mesh, fixed[k]) for k in rules.parameters])
    got = rules.predict_many(X)
    step = (gx[1] - gx[0]) if mesh > 1 else 1.0
    start = 0
    for i in range(1, mesh + 1):
        if i == mesh or got[i] != got[start]:
            low.barh(row, gx[i - 1] - gx[start] + step, left=gx[start] - step / 2, height=0.6,
                     color=colors[got[start]], edgecolor="none")
            if start > 0:
                low.axvline(gx[start] - step / 2, color="k", lw=0.8, ls="--")
                top.axvline(gx[start] - step / 2, color="k", lw=0.8, ls="--")
            start = i
    return "rule with " + ", ".join(f"{k}={v:.4g}" for k, v in fixed.items()) + " (medians)" if fixed else ""
