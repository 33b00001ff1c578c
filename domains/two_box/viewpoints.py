"""Where the robot may look again: the search grid and its excluded areas (Figs. 9-10, 12).

The observation points lie on a regular grid over the search area.  Before
the search, a point is excluded when a look from it

* may not resolve the correspondences: the worst-case Mahalanobis test of
  Figs. 9-10 (:func:`sensors.stereo.worst_case_resolves`) over every pair of
  one feature's hypotheses;
* may not see a feature: it leaves one of the images, its disparity falls
  outside the matcher's range, or the other box hides it (wherever that box's
  own hypotheses put it; :func:`sensors.stereo.occludes`).

Each point is tried with every heading of the scenario (``pan_count`` pans
``pan_step`` degrees apart around the heading towards the centre of the gap;
one by default, the paper's), and each pose is tested on its own: the heading
decides which wrong partners fall inside the images (Figs. 9-10) and whether
both features are in view.  The remaining poses are the planner's actions; the
calibration measures the real look from them.  An action's target is the
point ``(x, z)`` for the heading towards the gap and ``(x, z, pan)`` (pan in
degrees) for the others; the robot's pose after a look is the point
(:func:`position`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, cast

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

__all__ = ["Viewpoints", "position"]


def position(target: Any) -> tuple[float, float]:
    """Where a look's ``target`` is: ``(x, z)`` of ``(x, z)`` or ``(x, z, pan)``.

    >>> position((0.5, 1.25, -10.0)), position((0.5, 1.25))
    ((0.5, 1.25), (0.5, 1.25))
    """
    return (target[0], target[1])


@dataclass(frozen=True, eq=False)
class Viewpoints:
    """The observation grid, why points are excluded, and the allowed viewpoints.

    Attributes
    ----------
    xs, zs : ndarray
        Grid coordinates (m).
    grid_points : ndarray (g, 2)
        Every grid point, row by row (``z`` outer).
    pans : ndarray (p,)
        The headings tried at every point, in degrees from the heading
        towards ``look_at`` (``scenario.pan_offsets``; ``(0,)``: the paper's).
    ambiguous, occluded, invisible : ndarray (g * p,) of bool
        Per candidate pose (grid point ``c // p`` with pan ``c % p``):
        excluded because a look may not resolve the correspondences, because
        the other box may hide a feature, or because a feature may fall
        outside an image or the disparity range.  :meth:`at_every_pan`
        gives a per-point picture.
    allowed : ndarray (g * p,) of bool
        None of the above.
    points : ndarray (n, 2)
        The allowed poses' points (a point repeats for each allowed pan).
    pan_of : ndarray (n,)
        The allowed poses' pans (degrees).
    poses : ndarray (n, 3)
        Their rig poses ``(x, z, heading)``.
    targets : list of tuple
        Action targets: the point rounded to 1e-6 m, and the pan (degrees,
        rounded to 1e-6) unless it is 0.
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
    pans: np.ndarray
    ambiguous: np.ndarray
    occluded: np.ndarray
    invisible: np.ndarray
    rig: StereoRig
    look_at: np.ndarray

    @cached_property
    def allowed(self) -> np.ndarray:
        return ~(self.ambiguous | self.occluded | self.invisible)

    @cached_property
    def grid_poses(self) -> np.ndarray:
        """Every candidate pose ``(x, z, heading)``, (g * p, 3): each grid point with each pan."""
        return _poses(self.grid_points, self.pans, self.look_at)

    @cached_property
    def points(self) -> np.ndarray:
        return np.repeat(self.grid_points, len(self.pans), axis=0)[self.allowed]

    @cached_property
    def pan_of(self) -> np.ndarray:
        return np.tile(self.pans, len(self.grid_points))[self.allowed]

    @cached_property
    def poses(self) -> np.ndarray:
        return self.grid_poses[self.allowed]

    @cached_property
    def targets(self) -> list[tuple[float, ...]]:
        out: list[tuple[float, ...]] = []
        for (x, z), pan in zip(self.points, self.pan_of):
            t = (round(float(x), 6), round(float(z), 6))
            out.append(t if pan == 0 else (*t, round(float(pan), 6)))
        return out

    @cached_property
    def index(self) -> dict[tuple[float, ...], int]:
        return {t: i for i, t in enumerate(self.targets)}

    def at_every_pan(self, mask: np.ndarray) -> np.ndarray:
        """A per-pose ``mask`` (g * p,) as one per grid point (g,): true where it holds at every pan.

        ``at_every_pan(~allowed)`` marks the points with no allowed heading.
        """
        per_pan = np.asarray(mask, dtype=bool).reshape(len(self.grid_points), len(self.pans))
        return cast(np.ndarray, per_pan.all(axis=1))  # an array: the reduction keeps axis 0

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
            pass
        try:  # a target read back from JSON, or one with a pan of 0 written out
            key = tuple(round(float(v), 6) for v in target)  # type: ignore[attr-defined]
            return self.index[key if len(key) != 3 or key[2] != 0 else key[:2]]
        except (KeyError, TypeError, ValueError):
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
        pans = np.array(s.pan_offsets, dtype=float)
        poses = _poses(pts, pans, look_at)
        mixes = (view.left_mixture, view.right_mixture)
        masks = [_excluded(s, rig, mixes, poses[k:k + _CHUNK])
                 for k in range(0, len(poses), _CHUNK)]
        ambiguous, occluded, invisible = (np.concatenate([m[j] for m in masks]) if masks
                                          else np.zeros(0, dtype=bool) for j in range(3))
        return cls(xs, zs, pts, pans, ambiguous, occluded, invisible, rig, look_at)


#: Poses tested at once: the worst-case test holds about 70 kB per pose.
_CHUNK = 512


def _poses(pts: np.ndarray, pans: np.ndarray, look_at: np.ndarray) -> np.ndarray:
    """Each point of ``pts`` (g, 2) with each pan (degrees from the heading to ``look_at``): (g * p, 3)."""
    if not len(pts):
        return np.zeros((0, 3))
    heading = heading_towards(pts, look_at)[:, None] + np.radians(pans)[None, :]
    return np.concatenate([np.repeat(pts, len(pans), axis=0), heading.reshape(-1, 1)], -1)


def _excluded(s: TwoBoxScenario, rig: StereoRig, mixes: tuple[GaussianMixtureBelief, ...],
              poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exclusion tests of :meth:`Viewpoints.from_view` at ``poses`` (each with its heading)."""
    pts, headings = poses[:, :2], poses[:, 2]
    ambiguous = np.zeros(len(pts), dtype=bool)
    for mix in mixes:
        comps = mix.components
        for a in range(len(comps)):
            for b in range(a + 1, len(comps)):
                res = worst_case_resolves(
                    comps[a].mean, comps[b].mean, comps[b].cov, pts, rig,
                    cov_T=comps[a].cov, confidence=s.confidence,
                    disparity_range=(float(s.disparity_min), float(s.disparity_max)),
                    headings=headings,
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
                occluded |= occludes(pts, [box], comp.mean, rig=rig, headings=headings)
    return ambiguous, occluded, invisible
