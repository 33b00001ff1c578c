"""Generic pictures of plans (domains draw their own richer ones)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from typing import Any

__all__ = ["plot_plan_tree", "save_figure", "write_atomically"]


def write_atomically(path: str | os.PathLike[str], write: Callable[[str], Any]) -> None:
    """Call ``write(tmp_path)``, then move the result to ``path``; never leave a half-written file.

    The temporary file sits in the target's folder with the same extension
    (so that writers that pick a format from it, like matplotlib, still
    can), and the result gets an ordinary file's mode (``0o666`` less the umask).
    A system error while writing (a read-only folder, a full disk) is raised as
    :class:`~beliefplan.errors.OutputError` naming ``path``, not the temporary file.
    """
    from .errors import OutputError
    from .files import write_error

    given = os.fspath(path)
    path = os.path.abspath(given)
    if os.path.lexists(path) and not os.path.isfile(path):  # never replace a device, a pipe, a folder
        raise OutputError(f"cannot write {given!r}: not a regular file")
    ext = os.path.splitext(path)[1]
    try:
        fd, tmp = tempfile.mkstemp(prefix=".beliefplan-", suffix=ext, dir=os.path.dirname(path))
    except OSError as exc:
        raise write_error(given, exc) from None
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise write_error(given, exc) from None
        raise


def save_figure(fig: Any, path: str | os.PathLike[str], **savefig_kwargs: Any) -> None:
    """``fig.savefig(path, **savefig_kwargs)`` through :func:`write_atomically`.

    A path without an extension is written as PNG (matplotlib would otherwise
    add ``.png`` to the temporary file's name and leave it behind).
    """
    if not os.path.splitext(os.fspath(path))[1] and "format" not in savefig_kwargs:
        savefig_kwargs = {**savefig_kwargs, "format": "png"}
    write_atomically(path, lambda tmp: fig.savefig(tmp, **savefig_kwargs))


def _is_decision_node(node: Any) -> bool:
    # a plan node that branches on outcomes (plan.DecisionNode); duck-typed, so that this module
    # imports nothing of the core and interfaces -> plotting -> plan -> interfaces is no cycle
    return hasattr(node, "branches")


def plot_plan_tree(plan: Any, path: str | None = None, *, max_depth: int = 4) -> Any:
    """Draw the contingent tree of ``plan`` to ``max_depth`` decisions (matplotlib, Agg).

    Decision nodes are boxes labelled with the action, leaves with the final
    decision; edges carry the outcome label and probability.  Returns the
    figure; saves it to ``path`` when given.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    rows: list[tuple[float, int, str, str]] = []  # x, depth, text, kind
    edges: list[tuple[int, int, str]] = []
    leaves = [0]

    def place(n: Any, depth: int) -> int:
        idx = len(rows)
        rows.append((0.0, depth, "", ""))
        if _is_decision_node(n) and depth < max_depth:
            kids = []
            for b in n.branches:
                j = place(b.node, depth + 1)
                edges.append((idx, j, f"{b.text}\np={b.probability:.3f}"))
                kids.append(rows[j][0])
            x = sum(kids) / len(kids) if kids else float(leaves[0])
            rows[idx] = (x, depth, f"{n.action.name}\nE={n.expected_cost:.4g}", "decision")
        else:
            x = float(leaves[0])
            leaves[0] += 1
            if _is_decision_node(n):
                text, kind = f"{n.action.name} ...\nE={n.expected_cost:.4g}", "decision"
            else:
                what = n.decision.name if n.decision is not None else "stop"
                text, kind = f"{what}\nE={n.expected_cost:.4g}", "leaf"
            rows[idx] = (x, depth, text, kind)
        return idx

    place(plan.root, 0)
    width = max(6.0, 1.6 * leaves[0])
    depth = max(r[1] for r in rows) + 1
    fig, ax = plt.subplots(figsize=(min(width, 40.0), 1.6 * depth + 1))
    for i, j, label in edges:
        (x0, d0, _, _), (x1, d1, _, _) = rows[i], rows[j]
        ax.plot([x0, x1], [-d0, -d1], color="0.6", lw=1, zorder=1)
        ax.text((x0 + x1) / 2, -(d0 + d1) / 2, label, fontsize=7, ha="center", va="center",
                bbox=dict(fc="white", ec="none", alpha=0.8))
    for x, d, text, kind in rows:
        fc = "#cfe2ff" if kind == "decision" else "#d1f0d1"
        ax.text(x, -d, text, fontsize=8, ha="center", va="center",
                bbox=dict(boxstyle="round", fc=fc, ec="0.3"), zorder=2)
    ax.set_axis_off()
    title = f"{plan.problem_name}: expected cost {plan.expected_cost:.5g}"
    ax.set_title(title)
    ax.set_xlim(-1, leaves[0])
    ax.set_ylim(-depth + 0.4, 0.6)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path, dpi=120)
        plt.close(fig)
    return fig
