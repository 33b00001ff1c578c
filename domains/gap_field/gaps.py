"""A gap: its two walls and corners, its prior, where it can be looked at from, and how well.

A gap is the space between the inner ends of two thin walls that stand across
an edge of the roadmap.  Its width :math:`w` is the distance between the two
corners; the robot of width :math:`W` gets through when :math:`w \\ge W`.
Everything is computed in the gap's own frame: ``z`` along the way through
(from mouth ``a`` to mouth ``b``), ``x`` to the right, the centre at the
origin, the right corner at :math:`x = w/2`.

Prior
    Each gap has a blocking probability :math:`q = P(w < W)` (drawn
    uniformly, Aksakalli et al. 2016).  With the Gaussian belief the prior is
    :math:`N(\\mu, \\sigma^2)` with :math:`\\mu = W - \\sigma \\Phi^{-1}(q)`,
    so that :math:`P(w < W) = q` exactly.  With the mixture belief each corner
    has two correspondence hypotheses, the true position and a false one
    along the ray of the first view's left lens at ``false_disparity`` pixels
    less or more disparity (Figs. 7-9: the false match of a repeated texture),
    the true one with weight ``mixture_weight``; the four combinations'
    widths are the distances between their corners, and :math:`\\mu` is solved
    so that the mixture's :math:`P(w < W)` is ``q``.
Looks (section V.A, eq. 4)
    A look from viewpoint ``v`` points the stereo rig at each corner in turn
    and triangulates it with the quantization covariance of
    :func:`sensors.stereo.point_covariances`; the width is measured with the
    variance :math:`g^T (\\Sigma_L + \\Sigma_R) g` (eq. 4 linearized along the
    line :math:`g` between the corners), which grows with the distance.
Viewpoints
    The roadmap nodes within ``look_range`` (the layout says which may look
    at all) from which both corners are in front and seen with at least
    ``min_disparity``, not hidden behind a wall (:func:`sensors.stereo.occludes`:
    a view along the walls, from which one corner hides the other, is
    excluded), and, for a mixture, from which a look resolves every pair of a
    corner's hypotheses in the worst case of Figs. 9-10
    (:func:`sensors.stereo.worst_case_resolves`).  The nearest ``viewpoints``
    of them are kept, and the mouths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from beliefplan import InvalidProblem
from sensors.stereo import (
    Box,
    StereoRig,
    false_positions,
    occludes,
    point_covariances,
    worst_case_resolves,
)

from .layouts import GapSketch, Sketch
from .params import OWNER, GapFieldParams

__all__ = ["Hypothesis", "Gap", "build_gaps", "CONFIDENCE"]

#: Confidence of the worst-case test of Figs. 9-10 (the two-box domain's).
CONFIDENCE = 0.99
#: A blocking probability is kept this far inside (0, 1), so that the prior mean is finite.
_Q_EPS = 1e-9
#: The corners' geometry (viewpoints, looks) is that of a gap at least this wide (m).
_MIN_GEOMETRY_WIDTH = 0.05


def _ndtri(p: float) -> float:
    from scipy.special import ndtri

    return float(ndtri(p))


def p_narrow(mean: float, var: float, width: float) -> float:
    """:math:`P(w < W)` for :math:`w \\sim N(\\mu, \\sigma^2)` (Fig. 2's question, the other way round)."""
    return 0.5 * math.erfc((mean - width) / math.sqrt(2.0 * var))


@dataclass(frozen=True)
class Hypothesis:
    """One correspondence combination of a gap's two corners (a Gaussian prior has one, unlabelled).

    Attributes
    ----------
    label : str or None
        ``"L1-R1"`` ... ``"L2-R2"`` (1: the true match, 2: the false one); ``None`` for a Gaussian prior.
    weight : float
    mean, var : float
        The prior of the width under this combination (m, m^2).
    left, right : (float, float)
        The corners in the gap's frame under this combination.
    """

    label: str | None
    weight: float
    mean: float
    var: float
    left: tuple[float, float]
    right: tuple[float, float]


@dataclass(frozen=True, eq=False)
class Gap:
    """One uncertain gap, everything about it that does not change while planning.

    Attributes
    ----------
    index : int
    name : str
        ``"g0"``, ``"g1"``, ...
    sketch : GapSketch
        Mouths, centre, direction, one-way, the lengths driven through or back.
    blocking : float
        :math:`q = P(w < W)` under the prior.
    hypotheses : tuple of Hypothesis
    viewpoints : tuple of int
        The allowed viewpoints (roadmap nodes), nearest first.
    noise : ndarray (len(viewpoints), len(hypotheses))
        The variance (m^2) of a look's width measurement from each viewpoint, per hypothesis.
    excluded : dict
        Candidate node -> why it may not look (``"far"``, ``"behind"``, ``"occluded"``,
        ``"ambiguous"``), for the plots.
    walls : tuple of ndarray (4, 2)
        The two walls' corners in the world, for the plots.
    """

    index: int
    name: str
    sketch: GapSketch
    blocking: float
    hypotheses: tuple[Hypothesis, ...]
    viewpoints: tuple[int, ...]
    noise: np.ndarray
    excluded: dict[int, str]
    walls: tuple[np.ndarray, np.ndarray]

    @property
    def mouths(self) -> tuple[int, int]:
        return self.sketch.mouths

    def noise_at(self, viewpoint: int) -> np.ndarray:
        """The measurement variance per hypothesis of a look from ``viewpoint``."""
        return self.noise[self.viewpoints.index(viewpoint)]


class _Frame:
    """A gap's frame: ``z`` along its direction, ``x`` to the right, origin at the centre."""

    def __init__(self, g: GapSketch) -> None:
        self.c = np.asarray(g.centre, dtype=float)
        d = np.asarray(g.direction, dtype=float)
        self.d = d / np.linalg.norm(d)
        self.n = np.array([self.d[1], -self.d[0]])  # the robot's right when it goes along d

    def local(self, pts: Any) -> np.ndarray:
        q = np.asarray(pts, dtype=float) - self.c
        return np.stack([q @ self.n, q @ self.d], -1)

    def world(self, pts: Any) -> np.ndarray:
        q = np.asarray(pts, dtype=float)
        return self.c + q[..., :1] * self.n + q[..., 1:2] * self.d


def make_rig(p: GapFieldParams) -> StereoRig:
    """The field's stereo rig (posed per look)."""
    return StereoRig(baseline=p.rig_baseline, focal_px=p.rig_focal_px, pixel_sigma=p.rig_pixel_sigma)


def _aimed(view: np.ndarray, point: Any) -> np.ndarray:
    """Rig poses ``(x, z, heading)`` at ``view`` (k, 2) pointed at ``point`` (2,)."""
    d = np.asarray(point, dtype=float) - view
    return np.concatenate([view, np.arctan2(d[:, 0], d[:, 1])[:, None]], -1)


def _width_var(left: Any, right: Any, views: np.ndarray, rig: StereoRig) -> np.ndarray:
    """Eq. 4 linearized: the width variance seen from each of ``views`` (k, 2), aiming at each corner."""
    lf, rt = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    g = (rt - lf) / np.linalg.norm(rt - lf)
    cl = point_covariances(lf, _aimed(views, lf), rig)
    cr = point_covariances(rt, _aimed(views, rt), rig)
    return np.einsum("i,kij,j->k", g, cl + cr, g)


def _false_corner(true: np.ndarray, other: np.ndarray, view: np.ndarray, rig: StereoRig,
                  shift: float) -> tuple[np.ndarray, np.ndarray]:
    """The false match of ``true`` seen from ``view`` (Figs. 7-9) that widens the gap, and its covariance."""
    pose = _aimed(view[None], true)
    xl, xr = rig.with_pose(tuple(pose[0])).project(true)
    disparity = xl - xr
    cands = [dd for dd in (disparity - shift, disparity + shift) if dd > 0.5]
    pts, covs, _ = false_positions(true, pose, rig, cands, "left")
    k = int(np.argmax(np.linalg.norm(pts[0] - other, axis=-1)))
    return pts[0, k], covs[0, k]


def _walls(frame: _Frame, width: float, g: GapSketch, length: float) -> tuple[Box, Box]:
    z0, z1 = g.wall_z
    length = g.wall_length if g.wall_length is not None else length
    half = width / 2
    return (Box(-half - length, -half, z0, z1, texture="flat"),
            Box(half, half + length, z0, z1, texture="flat"))


def _prior(p: GapFieldParams, q: float, frame: _Frame, g: GapSketch, first: np.ndarray,
           rig: StereoRig) -> tuple[tuple[Hypothesis, ...], float]:
    """The hypotheses of a gap with blocking probability ``q`` (module docstring), and the true ``q``."""
    from scipy.optimize import brentq

    W = p.robot_width
    nominal = max(g.width if g.width is not None else W, _MIN_GEOMETRY_WIDTH)
    zf = g.wall_z[0]
    L1, R1 = np.array([-nominal / 2, zf]), np.array([nominal / 2, zf])
    view = frame.local(first)
    if p.layout == "two-box":  # the prior of the width is the first view's (section V.A)
        sd = float(np.sqrt(_width_var(L1, R1, view[None], rig)[0]))
    else:
        sd = p.prior_std
    if p.belief == "gaussian":
        if g.width is not None:
            hyp = Hypothesis(None, 1.0, g.width, sd * sd, tuple(L1), tuple(R1))
            return (hyp,), p_narrow(g.width, sd * sd, W)
        mean = W - sd * _ndtri(q)
        return (Hypothesis(None, 1.0, mean, sd * sd, tuple(L1), tuple(R1)),), q
    L2, _ = _false_corner(L1, R1, view, rig, p.false_disparity)
    R2, _ = _false_corner(R1, L1, view, rig, p.false_disparity)
    wt = p.mixture_weight
    combos = []
    base = float(np.linalg.norm(R1 - L1))
    for ln, lp, lw in (("L1", L1, wt), ("L2", L2, 1 - wt)):
        for rn, rp, rw in (("R1", R1, wt), ("R2", R2, 1 - wt)):
            var = float(_width_var(lp, rp, view[None], rig)[0]) if p.layout == "two-box" else sd * sd
            combos.append((f"{ln}-{rn}", lw * rw, float(np.linalg.norm(rp - lp)) - base, var,
                           (float(lp[0]), float(lp[1])), (float(rp[0]), float(rp[1]))))
    if g.width is not None:
        mu = g.width
        q = sum(w * p_narrow(mu + off, var, W) for _, w, off, var, _, _ in combos)
    else:
        def blocked(m: float) -> float:
            return sum(w * p_narrow(m + off, var, W) for _, w, off, var, _, _ in combos) - q

        span = 40.0 * max(math.sqrt(v) for *_, v, _, _ in combos) + max(abs(o) for _, _, o, *_ in combos)
        mu = float(brentq(blocked, W - span, W + span, xtol=1e-13, rtol=1e-13))
    hyps = tuple(Hypothesis(lab, w, mu + off, var, lp, rp) for lab, w, off, var, lp, rp in combos)
    return hyps, q


def _viewpoints(p: GapFieldParams, sketch: Sketch, g: GapSketch, frame: _Frame,
                hyps: tuple[Hypothesis, ...], rig: StereoRig,
                first: np.ndarray) -> tuple[list[int], dict[int, str]]:
    """The allowed viewpoints of a gap, nearest first, and why the other candidates are excluded.

    ``first`` is where the first view was taken (the gap's frame): the
    hypotheses' covariances in the worst-case test of Figs. 9-10 are its.
    """
    pos = np.asarray(sketch.positions, dtype=float)
    cands = list(range(len(pos))) if g.candidates is None else list(dict.fromkeys(g.candidates))
    local = frame.local(pos[cands])
    dist = np.linalg.norm(local, axis=-1)
    z0, z1 = g.wall_z
    true = hyps[0]
    walls = list(_walls(frame, max(true.right[0] - true.left[0], _MIN_GEOMETRY_WIDTH), g, p.wall_length))
    reason: dict[int, str] = {}
    ok = []
    for k, node in enumerate(cands):
        if dist[k] > p.look_range or dist[k] < 1e-9:
            reason[node] = "far"
        elif z0 - 1e-9 <= local[k, 1] <= z1 + 1e-9:  # beside the walls: the corners are seen edge-on
            reason[node] = "behind"
        else:
            ok.append(k)
    views = local[ok]
    far = np.zeros(len(ok), dtype=bool)
    hidden = np.zeros(len(ok), dtype=bool)
    amb = np.zeros(len(ok), dtype=bool)
    behind = views[:, 1] > z1 if len(ok) else np.zeros(0, dtype=bool)
    fb = rig.focal_px * rig.baseline
    for side in (False, True):  # in front of the walls, then behind them
        sel = behind == side
        if not sel.any():
            continue
        vs = views[sel]
        for corner in (true.left, true.right):  # the corner on the viewer's side
            pt = np.array([corner[0], corner[1] + (z1 - z0 if side else 0.0)])
            depth = np.linalg.norm(vs - pt, axis=-1)
            far[sel] |= fb / np.maximum(depth, 1e-12) < p.min_disparity
            hidden[sel] |= occludes(vs, walls, pt, rig=rig)
    if len(hyps) > 1 and len(ok):
        for pick in (lambda h: h.left, lambda h: h.right):
            pts = list(dict.fromkeys(pick(h) for h in hyps))
            T = np.asarray(pts[0])
            cov_t = point_covariances(T, _aimed(first[None], T), rig)[0]
            for F in pts[1:]:
                F = np.asarray(F)
                cov_f = point_covariances(F, _aimed(first[None], F), rig)[0]
                res = worst_case_resolves(T, F, cov_f, views, rig, cov_T=cov_t, confidence=CONFIDENCE)
                amb |= ~res.resolves
    allowed = []
    for j, k in enumerate(ok):
        node = cands[k]
        if far[j]:
            reason[node] = "far"
        elif hidden[j]:
            reason[node] = "occluded"
        elif amb[j]:
            reason[node] = "ambiguous"
        else:
            allowed.append((float(dist[k]), node))
    allowed.sort()
    mouths = [n for _, n in allowed if n in g.mouths]
    others = [n for _, n in allowed if n not in g.mouths][: p.viewpoint_count]
    keep = set(mouths + others)
    for _, n in allowed:
        if n not in keep:
            reason[n] = "not among the nearest"
    return [n for _, n in allowed if n in keep], reason


def build_gaps(p: GapFieldParams, sketch: Sketch) -> tuple[Gap, ...]:
    """Every gap of ``sketch``: prior, walls, viewpoints and the looks' noise (module docstring)."""
    rng = np.random.default_rng([p.seed, 1])
    rig = make_rig(p)
    pos = np.asarray(sketch.positions, dtype=float)
    out = []
    for i, g in enumerate(sketch.gaps):
        frame = _Frame(g)
        q = float(rng.uniform(p.blocking_min, p.blocking_max))
        q = min(max(q, _Q_EPS), 1.0 - _Q_EPS)
        hyps, q = _prior(p, q, frame, g, pos[sketch.first_views.get(i, sketch.start)], rig)
        first = frame.local(pos[sketch.first_views.get(i, sketch.start)])
        views, why = _viewpoints(p, sketch, g, frame, hyps, rig, first)
        local = frame.local(pos[views]) if views else np.zeros((0, 2))
        noise = np.zeros((len(views), len(hyps)))
        behind = local[:, 1] > g.wall_z[1]
        shift = g.wall_z[1] - g.wall_z[0]
        for j, h in enumerate(hyps):
            for side in (False, True):  # the corners on the viewer's side: the front ones, or the back ones
                sel = behind == side
                if sel.any():
                    dz = shift if side else 0.0
                    noise[sel, j] = _width_var((h.left[0], h.left[1] + dz), (h.right[0], h.right[1] + dz),
                                               local[sel], rig)
        if not np.all(np.isfinite(noise)) or np.any(noise <= 0):
            raise InvalidProblem(f"{OWNER}: gap {i} has a viewpoint whose look has no finite positive "
                                 "variance (a corner on its lens plane)")
        width = max(hyps[0].right[0] - hyps[0].left[0], _MIN_GEOMETRY_WIDTH)
        boxes = _walls(frame, width, g, p.wall_length)
        polys = tuple(frame.world(np.array([[b.x_min, b.z_min], [b.x_max, b.z_min], [b.x_max, b.z_max],
                                            [b.x_min, b.z_max]])) for b in boxes)
        out.append(Gap(i, f"g{i}", g, q, hyps, tuple(views), noise, why, polys))  # type: ignore[arg-type]
    return tuple(out)
