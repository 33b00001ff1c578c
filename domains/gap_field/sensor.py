"""What a look at a gap predicts and reads: the field's :class:`~beliefplan.SensorModel`.

A look at gap ``K`` from viewpoint ``V`` measures the gap's width with the
stereo quantization noise of that viewpoint (section V.A of Miura & Shirai,
through :meth:`domains.gap_field.gaps.Gap.noise_at`); its outcomes are the
bins of the fused width (eq. 1-2, :func:`beliefplan.beliefs.fused_mean_cells`
with the threshold :math:`W`, so that :math:`P(w \\ge W)` is exact in every
bin), further cut where Fig. 2 decides differently.  A crossing's outcomes
are ``open`` (the far mouth) and ``blocked`` (back at the near one).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from beliefplan import Action, Belief, Condition, InvalidProblem, Outcome, Pose, Reading, SensorModel
from beliefplan.beliefs import fused_mean_cells, normal_bin_edges
from beliefplan.conditions import as_reading
from beliefplan.measurement import merge_cuts

from .belief import FieldBelief, GapBelief
from .params import OWNER

if TYPE_CHECKING:  # pragma: no cover
    from .problem import GapFieldProblem

__all__ = ["GapFieldSensor", "WIDTH"]

#: The measured variable of a look's outcomes: the fused width of the gap (metres).
WIDTH = "d"
#: A look that removes less than this share of the width's variance is uninformative.
_INFORMATIVE = 1e-12
#: Fig. 2's cuts are not made where the readings beyond them are less likely than this.
_NEGLIGIBLE = 1e-9
#: Most looks' outcomes kept (the cache is emptied beyond).
_CACHE = 200_000


class GapFieldSensor(SensorModel):
    """The looks and crossings of a gap field: their outcomes (eq. 1-2) and readings.

    Parameters
    ----------
    field : GapFieldProblem
        Its gaps, crossings and Fig. 2's rule (:meth:`GapFieldProblem.settle`).
    """

    def __init__(self, field: GapFieldProblem) -> None:
        from scipy.special import ndtri

        self.field = field
        self.W = field.params.robot_width
        self._std_edges = normal_bin_edges(field.params.bins)[1:-1]
        self._z_delta = float(ndtri(field.params.delta))  # < 0: P(w >= W) = delta at mean W + sd * z_delta
        self._look_cache: dict[Any, list[tuple[float, GapBelief, Condition, str]]] = {}

    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        """A look's bins of the fused width, or a crossing's ``open`` and ``blocked``."""
        return self.predict(belief, action)  # type: ignore[arg-type]

    def predict(self, b: FieldBelief, a: Action, extra: dict[Any, tuple[float, ...]] | None = None
                ) -> list[Outcome]:
        """The outcomes of a look (per hypothesis, the fused width's bins) or a crossing (open, blocked)."""
        f = self.field
        kind, i, j = f.parse(a)
        part = b.gaps[i]
        if part.done:
            raise InvalidProblem(f"{OWNER}: {a.name!r} acts on gap {f.gaps[i].name}, which is done")
        if kind == "cross":
            start, end, _, _ = f.crossing(i, j)
            p = f.p_open(b, i)
            out = []
            if p > 0.0:
                out.append(Outcome(p, b.replace(i, GapBelief.finished("passed")), end, "open",
                                   Condition(observation=("open",))))
            if p < 1.0:
                out.append(Outcome(1.0 - p, b.replace(i, GapBelief.finished("blocked")), start, "blocked",
                                   Condition(observation=("blocked",))))
            return out
        if kind != "look":
            raise InvalidProblem(f"{OWNER}: {a.name!r} is a decision, not an action")
        v = int(cast(int, a.target))
        key = (i, part.key, v)
        cells = self._look_cache.get(key) if extra is None else None
        if cells is None:
            cells = self._look_cells(part, i, v, extra)
            if extra is None:
                if len(self._look_cache) > _CACHE:
                    self._look_cache.clear()
                self._look_cache[key] = cells
        return [Outcome(pr, b.replace(i, post), v, tag, cond) for pr, post, cond, tag in cells]

    def _look_cells(self, part: GapBelief, i: int, v: int, extra: dict[Any, tuple[float, ...]] | None
                    ) -> list[tuple[float, GapBelief, Condition, str]]:
        """A look's outcomes ``(probability, posterior, condition, label)``, one per distinct posterior."""
        f = self.field
        noise = f.gaps[i].noise_at(v)
        names = f.gaps[i].hypotheses
        groups: dict[Any, list[tuple[float, GapBelief, Condition, str]]] = {}
        for label, weight, mean, var in part.hypotheses:
            if weight <= 0.0:
                continue
            h = next(n for n, hyp in enumerate(names) if hyp.label == label)
            cuts = None if extra is None else extra.get(Condition.interval(WIDTH, hypothesis=label).discrete)
            cells = self._cells(mean, var, float(noise[h]), part.looks + 1, label, cuts)
            for k, (prob, post, cond, tag) in enumerate(cells):
                if prob * weight > 0.0:  # cut for a plan (extra): every cell its own outcome
                    key = (label, post.key) if extra is None else (label, k)
                    groups.setdefault(key, []).append((prob * weight, post, cond, tag))
        out = []
        for g in groups.values():
            if len(g) == 1:
                out.append(g[0])
                continue
            cond = g[0][2]
            for c in g[1:]:
                cond = cond.union(c[2])
            out.append((sum(c[0] for c in g), g[0][1], cond, "|".join(c[3] for c in g)))
        return out

    def _cells(self, mean: float, var: float, R: float, looks: int, label: str | None,
               extra: Sequence[float] | None) -> list[tuple[float, GapBelief, Condition, str]]:
        """One hypothesis's look: cells of the fused width, exact in :math:`P(w \\ge W)`, and posteriors."""
        f = self.field
        post_var = 1.0 / (1.0 / var + 1.0 / R)
        moved = var - post_var
        prefix = f"{label} " if label else ""
        if not moved > _INFORMATIVE * var:
            part = f.settle(GapBelief([(label, 1.0, mean, var)], looks))
            cond = Condition.interval(WIDTH, hypothesis=label, unit="m")
            return [(1.0, part, cond, f"{prefix}d~{mean:.4f}")]
        spread, s0, s1 = math.sqrt(moved), math.sqrt(var), math.sqrt(post_var)
        edges = mean + spread * self._std_edges
        decide = [c for c in (self.W + s1 * self._z_delta, self.W - s1 * self._z_delta)
                  if _NEGLIGIBLE <= 0.5 * math.erfc((mean - c) / (spread * math.sqrt(2.0)))
                  <= 1 - _NEGLIGIBLE]
        points = merge_cuts(edges, decide)
        if extra:
            points = merge_cuts(points, extra)
        probs, reps = fused_mean_cells(mean, s0, s1, points, threshold=self.W)
        ends = (-math.inf, *points.tolist(), math.inf)
        tags = [f"{prefix}d~{m:.4f}" for m in reps.tolist()]
        if len(set(tags)) < len(tags):  # far from W the cells' representatives agree to 4 digits
            tags = [f"{t} [{k + 1}/{len(tags)}]" for k, t in enumerate(tags)]
        out = []
        for k, (pr, m) in enumerate(zip(probs.tolist(), reps.tolist())):
            part = f.settle(GapBelief([(label, 1.0, m, post_var)], looks))
            cond = Condition.interval(WIDTH, ends[k], ends[k + 1], hypothesis=label, unit="m")
            out.append((pr, part, cond, tags[k]))
        return out

    def outcomes_cut(self, belief: Belief, pose: Pose, action: Action,
                     cuts: dict[Any, tuple[float, ...]]) -> Sequence[Outcome] | None:
        """A look's outcomes with each report's cells also cut at ``cuts`` (a plan made for another field)."""
        f = self.field
        kind, _, _ = f.parse(action)
        if kind != "look":
            return None
        return self.predict(belief, action, dict(cuts))  # type: ignore[arg-type]

    # ---------------------------------------------------------------- readings
    def fused_reading(self, b: FieldBelief, i: int, label: str | None, R: float, z: float) -> Reading:
        """The reading of a measured width ``z`` (noise ``R``) under hypothesis ``label``: its fused mean."""
        f = self.field
        for lab, _, mean, var in b.gaps[i].hypotheses:
            if lab == label:
                post = 1.0 / (1.0 / var + 1.0 / R)
                return Reading(name=label, value=post * (mean / var + z / R))
        raise InvalidProblem(f"{OWNER}: the belief about gap {f.gaps[i].name} holds no hypothesis "
                             f"{label!r}")

    def reading(self, belief: Belief | None, pose: Pose, action: Action, measurement: Any) -> Reading:
        """A look's measured width (a number, or ``(hypothesis, width)``) as its fused reading; else as given.

        A :class:`~beliefplan.Reading` is taken as it is (its value already the
        fused width); a crossing's measurement is ``"open"`` or ``"blocked"``.
        """
        f = self.field
        kind, i, _ = f.parse(action)
        if kind == "look" and belief is not None and not isinstance(measurement, Reading):
            m = measurement
            label = None
            if isinstance(m, tuple) and len(m) == 2 and isinstance(m[0], str):
                label, m = m
            if isinstance(m, (int, float)) and not isinstance(m, bool) and math.isfinite(m):
                g = f.gaps[i]
                k = next((n for n, h in enumerate(g.hypotheses) if h.label == label), None)
                if k is None:
                    raise InvalidProblem(f"{OWNER}: gap {g.name} has no hypothesis {label!r}")
                noise = float(g.noise_at(int(cast(int, action.target)))[k])
                return self.fused_reading(cast(FieldBelief, belief), i, label, noise, float(m))
        return as_reading(measurement)

    def sample_reading(self, world: Any, belief: Belief, pose: Pose, action: Action,
                       rng: np.random.Generator) -> Reading:
        """A look measures the true width with the viewpoint's noise: the true hypothesis and the fused width.

        The viewpoints resolve the correspondences (Figs. 9-10), so the
        reading names the true hypothesis; its value is the posterior mean
        under ``belief``, the scale of the outcomes' intervals.  A crossing
        reads ``open`` or ``blocked``.
        """
        f = self.field
        kind, i, _ = f.parse(action)
        k, width = world[i]
        if kind == "cross":
            return Reading(name="open" if width >= self.W else "blocked")
        label = f.gaps[i].hypotheses[k].label
        R = float(f.gaps[i].noise_at(int(cast(int, action.target)))[k])
        z = width + float(rng.normal(0.0, math.sqrt(R)))
        return self.fused_reading(belief, i, label, R, z)  # type: ignore[arg-type]
