"""Where the robot may look again: the search grid and its excluded areas (Figs. 9-10, 12).

The observation points lie on a regular grid over the search area.  Before
the search, a point is excluded when a look from it

* may not resolve the correspondences: the worst-case Mahalanobis test of
  Figs. 9-10 (:func:`sensors.stereo.worst_case_resolves`) over every pair of
  one feature's hypotheses;
* may not see a feature: it leaves one of the images, its disparity falls
  outside the matcher's range, or the other box hides it (wherever that box's
  own hypotheses put it; :func:`sensors.stereo.occludes`).

The remaining points, each with the rig heading towards the centre of the gap,
are the planner's actions; the calibration measures the real look from them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from beliefplan import GaussianMixtureBelief, InvalidProblem
from sensors.stereo import (
    StereoRig,
    heading_towards,
    occludes,
    world_to_local,
    worst_case_resolves,
)

from .scenario import TwoBoxScenario
from .vision import FirstView, make_rig, outline_boxes

__all__ = ["Viewpoints"]


@dataclass(frozen=True, eq=False)
class Viewpoints:
    """The observation grid, why points are excluded, and the allowed viewpoints.

    Attributes
    ----------
    xs, zs : ndarray
        Grid coordinates (m).
    grid_points : ndarray (g, 2)
        Every grid point, row by row (``z`` outer).
    ambiguous, occluded, invisible : ndarray (g,) of bool
        Excluded because a look may not resolve the correspondences, because
        the other box may hide a feature, or because a feature may fall
        outside an image or the disparity range.
    allowed : ndarray (g,) of bool
        Neither of the above.
    points : ndarray (n, 2)
        The allowed points.
    poses : ndarray (n, 3)
        Their rig poses ``(x, z, heading)``, looking at ``look_at``.
    targets : list of (float, float)
        The allowed points rounded to 1e-6 m (action targets).
    index : dict
        Target -> row of ``points``.
    rig : StereoRig
        The scenario's rig at the origin, ``match_rows`` high (posed per look).
    look_at : ndarray (2,)
        Where every look points: the centre of the gap seen first.
    """

    xs: np.ndarray
    zs: np.ndarray
    grid_points: np.ndarray
    ambiguous: np.ndarray
    occluded: np.ndarray
    invisible: np.ndarray
    rig: StereoRig
    look_at: np.ndarray

    @cached_property
    def allowed(self) -> np.ndarray:
        return ~(self.ambiguous | self.occluded | self.invisible)

    @cached_property
    def points(self) -> np.ndarray:
        return self.grid_points[self.allowed]

    @cached_property
    def poses(self) -> np.ndarray:
        pts = self.points
        if not pts.size:
            return np.zeros((0, 3))
        return np.concatenate([pts, heading_towards(pts, self.look_at)[:, None]], -1)

    @cached_property
    def targets(self) -> list[tuple[float, float]]:
        return [(round(float(x), 6), round(float(z), 6)) for x, z in self.points]

    @cached_property
    def index(self) -> dict[tuple[float, float], int]:
        return {t: i for i, t in enumerate(self.targets)}

    def index_of(self, target: object) -> int:
        """Row of :attr:`points` of the allowed viewpoint ``target`` (an action's target).

        Raises
        ------
        InvalidProblem
            If ``target`` is not one of the allowed viewpoints (excluded here,
            or off this grid: a plan made for another scenario).
        """
        try:
            return self.index[target]  # type: ignore[index]
        except (KeyError, TypeError):
            raise InvalidProblem(f"viewpoint {target!r} is not an allowed observation point of this "
                                 f"two-box problem ({len(self.targets)} allowed)") from None

    def rig_at(self, i: int) -> StereoRig:
        """The rig posed at allowed viewpoint ``i`` (a row of :attr:`poses`)."""
        return self.rig.with_pose(tuple(self.poses[i]))

    @classmethod
    def from_view(cls, s: TwoBoxScenario, view: FirstView) -> Viewpoints:
        """Lay out the grid and run the exclusion tests for the hypotheses of the first ``view``.

        Parameters
        ----------
        s : TwoBoxScenario
            The search area and spacing, the rig, the matcher's disparity
            range and the confidence of the worst-case test.
        view : FirstView
            The features' mixtures after the first look.
        """
        rig = make_rig(s, band=True)
        look_at = np.asarray(view.look_at, dtype=float)
        nz, nx = s.grid_shape
        xs = s.search_x_min + s.search_spacing * np.arange(nx)
        zs = s.search_z_min + s.search_spacing * np.arange(nz)
        gx, gz = np.meshgrid(xs, zs)
        pts = np.stack([gx.ravel(), gz.ravel()], -1)
        poses = np.concatenate([pts, heading_towards(pts, look_at)[:, None]], -1)
        mixes = (view.left_mixture, view.right_mixture)
        masks = [_excluded(s, rig, mixes, pts[k:k + _CHUNK], poses[k:k + _CHUNK])
                 for k in range(0, len(pts), _CHUNK)]
        ambiguous, occluded, invisible = (np.concatenate([m[j] for m in masks]) if masks
                                          else np.zeros(0, dtype=bool) for j in range(3))
        return cls(xs, zs, pts, ambiguous, occluded, invisible, rig, look_at)


#: Grid points tested at once: the worst-case test holds about 70 kB per point.
_CHUNK = 512


def _excluded(s: TwoBoxScenario, rig: StereoRig, mixes: tuple[GaussianMixtureBelief, ...],
              pts: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exclusion tests of :meth:`Viewpoints.from_view` at ``pts``: ambiguous, occluded, invisible."""
    ambiguous = np.zeros(len(pts), dtype=bool)
    for mix in mixes:
        comps = mix.components
        for a in range(len(comps)):
            for b in range(a + 1, len(comps)):
                res = worst_case_resolves(
                    comps[a].mean, comps[b].mean, comps[b].cov, pts, rig,
                    cov_T=comps[a].cov, confidence=s.confidence,
                    disparity_range=(float(s.disparity_min), float(s.disparity_max)),
                )
                ambiguous |= ~res.resolves
    occluded = np.zeros(len(pts), dtype=bool)
    invisible = np.zeros(len(pts), dtype=bool)
    corners = (np.asarray(s.left_feature), np.asarray(s.right_feature))
    for side in (0, 1):
        other = 1 - side
        for comp in mixes[side].components:
            invisible |= ~rig.visible_from(comp.mean, poses)
            # the matcher only searches disparities in [disparity_min, disparity_max]
            disp = s.rig_baseline * s.rig_focal_px / world_to_local(comp.mean, poses)[1]
            invisible |= (disp < s.disparity_min) | (disp > s.disparity_max)
            # a front corner is never hidden by its own box from in front of it; the
            # other box may hide it, wherever that box's own hypotheses put it
            for oc in mixes[other].components:
                shift = [(0.0, 0.0), (0.0, 0.0)]
                shift[other] = tuple(oc.mean - corners[other])
                box = outline_boxes(s, *shift)[other]
                occluded |= occludes(pts, [box], comp.mean, rig=rig)
    return ambiguous, occluded, invisible
