"""Figures of section V: uncertainty map (Fig. 4), LDHs (Fig. 7), mixtures (Fig. 8), ambiguity.

Every function draws with matplotlib's Agg backend, returns the Figure and,
given ``path``, saves it atomically through the core
:func:`beliefplan.plotting.save_figure` (temporary file, then rename), in the
format :func:`picture_format` reads from the path.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from beliefplan.beliefs import GaussianMixtureBelief  # noqa: E402
from beliefplan.plugins import save_figure  # noqa: E402

from .hypotheses import Feature  # noqa: E402
from .render import Box  # noqa: E402
from .viewpoint_map import UncertaintyMap  # noqa: E402

__all__ = ["picture_format", "plot_uncertainty_map", "plot_ldh", "plot_mixture", "plot_ambiguity_map"]


def picture_format(path: str | os.PathLike[str]) -> str:
    """The matplotlib format of a picture saved to ``path``: its extension, PNG without one.

    Passed as ``format=`` to :func:`beliefplan.plotting.save_figure`, so that a
    path without an extension still gets a whole PNG file (matplotlib would
    otherwise append ``.png`` to the temporary file's name, and the rename
    would leave an empty file behind).

    Examples
    --------
    >>> picture_format("fig4.svg"), picture_format("out/fig4")
    ('svg', 'png')
    """
    return os.path.splitext(os.fspath(path))[1].lstrip(".") or "png"


def _finish(fig: Any, path: str | os.PathLike[str] | None) -> Any:
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path, format=picture_format(path))
    return fig


def _draw_boxes(ax: Any, boxes: Sequence[Box]) -> None:
    for b in boxes:
        ax.add_patch(
            plt.Rectangle(
                (b.x_min, b.z_min), b.x_max - b.x_min, b.z_max - b.z_min, color="0.3", zorder=3
            )
        )


def plot_uncertainty_map(
    umap: UncertaintyMap,
    *,
    which: str = "width",
    boxes: Sequence[Box] = (),
    path: str | os.PathLike[str] | None = None,
) -> Any:
    """Fig. 4: brighter = less uncertain distance measurement from that viewpoint."""
    data = getattr(umap, which)
    fig, ax = plt.subplots(figsize=(6, 5))
    extent = (umap.xs[0], umap.xs[-1], umap.zs[0], umap.zs[-1])
    im = ax.imshow(data, origin="lower", extent=extent, cmap="gray_r", aspect="auto")
    fig.colorbar(im, ax=ax, label=f"{which} of the distance ({umap.k_sigma:g} sigma cut)"
                 if which == "width" else "95 % interval width")
    f1, f2 = umap.features
    ax.plot([f1[0], f2[0]], [f1[1], f2[1]], "r.", ms=10)
    _draw_boxes(ax, boxes)
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_title("Uncertainty of the distance between features (Fig. 4)")
    return _finish(fig, path)


def plot_ldh(
    features: Sequence[Feature],
    *,
    titles: Sequence[str] | None = None,
    true_disparity: float | None = None,
    path: str | os.PathLike[str] | None = None,
) -> Any:
    """Fig. 7: the LDH of each feature, accepted clusters in black, peaks and weights marked."""
    n = len(features)
    fig, axes = plt.subplots(1, max(n, 1), figsize=(5 * max(n, 1), 3.5), squeeze=False)
    for k, feat in enumerate(features):
        ax = axes[0, k]
        d = np.asarray(feat.disparities)
        h = np.asarray(feat.histogram)
        colors = np.full(d.size, "0.75", dtype=object)
        for c in feat.clusters:
            sel = (d >= c.lo) & (d <= c.hi)
            colors[sel] = "black" if c.accepted else "0.55"
        ax.bar(d, h, width=1.0, color=list(colors))
        for disp, w in feat.hypotheses:
            ax.annotate(
                f"{disp:.1f}\n({w:.2f})",
                (disp, h[np.argmin(np.abs(d - disp))]),
                textcoords="offset points",
                xytext=(0, 4),
                ha="center",
                fontsize=8,
            )
        if true_disparity is not None:
            ax.axvline(true_disparity, color="r", ls="--", lw=1)
        ax.set_xlabel("disparity (px)")
        ax.set_ylabel("votes")
        ax.set_title(titles[k] if titles else f"feature ({feat.row}, {feat.col})")
    return _finish(fig, path)


def plot_mixture(
    mixtures: Sequence[GaussianMixtureBelief],
    *,
    xs: Any,
    zs: Any,
    boxes: Sequence[Box] = (),
    path: str | os.PathLike[str] | None = None,
) -> Any:
    """Fig. 8: density of feature mixtures on a grid (darker = more probable)."""
    gx, gz = np.meshgrid(np.asarray(xs, float), np.asarray(zs, float))
    pts = np.stack([gx, gz], -1)
    dens = np.zeros(gx.shape)
    for m in mixtures:
        dens += np.asarray(m.pdf(pts)).reshape(gx.shape)
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.imshow(
        np.log1p(dens), origin="lower", cmap="gray_r", aspect="auto",
        extent=(gx.min(), gx.max(), gz.min(), gz.max()),
    )
    for m in mixtures:
        for lab, c, w in zip(m.labels, m.components, m.weights, strict=True):
            ax.annotate(f"{lab} ({w:.2f})", tuple(c.mean), fontsize=8, color="tab:blue")
    _draw_boxes(ax, boxes)
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_title("Distributions of the feature points (Fig. 8)")
    return _finish(fig, path)


def plot_ambiguity_map(
    xs: Any,
    zs: Any,
    resolves: Any,
    *,
    occluded: Any = None,
    points: Sequence[Any] = (),
    boxes: Sequence[Box] = (),
    path: str | os.PathLike[str] | None = None,
) -> Any:
    """Views that cannot resolve the ambiguity (gray), occluded views (hatched); Fig. 12."""
    xs = np.asarray(xs, float)
    zs = np.asarray(zs, float)
    fig, ax = plt.subplots(figsize=(6, 5))
    extent = (xs[0], xs[-1], zs[0], zs[-1])
    bad = ~np.asarray(resolves, dtype=bool)
    ax.imshow(bad, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=2.5, aspect="auto")
    if occluded is not None:
        ax.contourf(xs, zs, np.asarray(occluded, float), levels=[0.5, 1.5], colors="none",
                    hatches=["//"])
    for p in points:
        ax.plot(p[0], p[1], "r.", ms=10)
    _draw_boxes(ax, boxes)
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_title("Views that cannot resolve the ambiguity (gray)")
    return _finish(fig, path)
