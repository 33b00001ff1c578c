"""Where the estimate lies within an outcome's cell, and the exact expected length of the final drive.

A look's outcome is a cell of the estimate after the look (a box along the
principal axes of the innovation's covariance ``S``,
:class:`beliefplan.measurement.AxesBins`).  The planner's belief at the
outcome is the Kalman posterior at the cell's conditional mean, but the robot
keeps the exact estimate of its real measurement, which lies anywhere in the
cell.  Its final drive ``move_cost * |goal - estimate|`` is convex in the
estimate, so its value at the cell's mean is below the average over the cell
(Jensen's inequality): at ``motion_noise=10, initial_std=100`` the middle
cell is about 87 m wide and the plan said 6,749 where the world pays 13,606
(issue 23).  :class:`CellBelief` is the posterior together with the
distribution of the estimate within its cell, and :func:`mean_distance`
computes ``E|p - estimate|`` over it.

The estimate's offset from the look's centre is ``U diag(a) w`` with ``w``
standard normal along the principal axes ``U`` of ``S`` (``a_i`` the estimate's
standard deviation along axis ``i``: ``K`` and ``S`` share their eigenvectors,
the noise being isotropic), and the cell is the box ``alpha_i <= w_i <
beta_i``: given the cell, ``w_1`` and ``w_2`` are independent truncated
standard normals.  For ``v = c - diag(a) w`` (``c`` the point in the cell's
frame)

.. math:: E\\,|v| = \\frac{2}{\\sqrt\\pi} \\int_0^\\infty E\\big[|v|^2 e^{-s^2 |v|^2}\\big]\\, ds,

from :math:`\\int_0^\\infty e^{-s^2 r^2} ds = \\sqrt\\pi / (2r)`.  The expectation
under the integral factorizes over the two axes, and each factor is a Gaussian
integral over an interval, in closed form with the normal CDF (the tilted
truncated normal's moments).  What is left is one integral over ``s``,
taken by the trapezoidal rule in ``u = ln s``, where the integrand decays
exponentially at both ends.  Its error is bounded, not estimated: the
integrand is analytic in the strip ``|Im u| < pi/4``, and on ``|Im u| <= pi/4 -
0.005`` its integral along a line is at most :math:`I / \\sqrt{\\sin 0.01}`, so
the rule's error is at most 8.3e-16 of ``I`` at the step used (Trefethen &
Weideman, "The exponentially convergent trapezoidal rule", SIAM Review 56,
2014, Theorem 5.1; :data:`RULE_BOUND`); the tails left out are bounded from
:math:`g \\le \tfrac{2}{\\sqrt\\pi} L^2 e^u` on the left and :math:`g \\le
\\min(\tfrac{2}{e\\sqrt\\pi} e^{-u}, 2\\sqrt\\pi\\, p_{max} e^{-3u})` on the right
(:math:`L^2 = E|v|^2`, :math:`p_{max}` the largest density of ``v``), at most
``TAIL * L``.  :func:`mean_distance` returns the bound with the value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import special

from beliefplan import GaussianBelief

__all__ = ["CellBelief", "EstimateCells", "mean_distance", "box_mean_distances", "STEP", "TAIL", "RULE_BOUND"]

#: The trapezoidal rule's step in ``u = ln s``.  The integrand is analytic in the strip ``|Im u| < pi/4``
#: (``Re s^2 > 0``); on ``|Im u| <= pi/4 - 0.005`` its integral along a line is at most
#: ``I / sqrt(sin 0.01)``, so the rule's error is at most ``2 I / sqrt(sin 0.01) / (e^(2 pi (pi/4 - 0.005)
#: / STEP) - 1)``, 8.3e-16 of the value (Trefethen & Weideman 2014, Theorem 5.1).
STEP = 0.13
_STRIP = math.pi / 4.0 - 0.005
#: The rule's error bound, relative to the value.
RULE_BOUND = 2.0 / math.sqrt(math.sin(2 * 0.005)) / math.expm1(2.0 * math.pi * _STRIP / STEP)
#: The tails of the rule are left out where they are at most ``TAIL`` times the cell's root mean square
#: distance ``L`` (the value is at least ``L / 3`` unless the point is within a hair of the cell's mass).
TAIL = 1e-17
_TWO_SQRT_PI = 2.0 / math.sqrt(math.pi)
_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)


def round_key(arr: Any, decimals: int) -> tuple[float, ...]:
    """``arr`` rounded to ``decimals``, flat, ``-0.0`` folded into ``0.0`` (as the beliefs' keys are)."""
    return tuple((np.round(np.asarray(arr, dtype=float).ravel(), decimals) + 0.0).tolist())


def _mass(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``Phi(hi) - Phi(lo)``, taken in the upper tail where both are there (no cancellation)."""
    upper = lo > 0
    return np.where(upper, special.ndtr(-lo) - special.ndtr(-hi), special.ndtr(hi) - special.ndtr(lo))


def _xpdf(x: np.ndarray) -> np.ndarray:
    """``x phi(x)``, 0 at the infinite ends."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(x), x * np.exp(-0.5 * x * x) * _INV_SQRT_2PI, 0.0)


def _moments(tau: Any, c: Any, a: Any, lo: Any, hi: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
    """Per axis, ``E[e^(-tau y^2)]`` and ``E[y^2 e^(-tau y^2)]`` for ``y = c - a w``, ``w`` standard normal
    truncated to ``[lo, hi)`` of mass ``z`` (broadcast).

    ``phi(w) e^(-tau (c - a w)^2)`` is ``e^(-tau c^2 / rho) / sqrt(rho)`` times the density of
    ``N(w0, 1/rho)``, ``rho = 1 + 2 tau a^2``, ``w0 = 2 tau a c / rho``, and ``c - a w0 = c / rho``: the
    second moment is that of the tilted normal truncated to the interval, about ``c``.
    """
    rho = 1.0 + 2.0 * tau * a * a
    sr = np.sqrt(rho)
    w0 = 2.0 * tau * a * c / rho
    lo_s, hi_s = sr * (lo - w0), sr * (hi - w0)
    mass = _mass(lo_s, hi_s)
    g = np.exp(-tau * c * c / rho) / sr / z
    pdf_lo = np.exp(-0.5 * np.square(lo_s)) * _INV_SQRT_2PI
    pdf_hi = np.exp(-0.5 * np.square(hi_s)) * _INV_SQRT_2PI
    cr = c / rho
    second = (cr * cr * mass - 2.0 * cr * (a / sr) * (pdf_lo - pdf_hi)
              + (a * a / rho) * (mass + _xpdf(lo_s) - _xpdf(hi_s)))
    return g * mass, g * np.maximum(second, 0.0)


def _ends(l2: np.ndarray, pmax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per cell, where the rule may stop on the left and on the right (``u0``, ``u1``).

    With ``g(u) = (2/sqrt(pi)) e^u E[D^2 e^(-e^(2u) D^2)]`` (``D = |v|``, ``L^2 = E D^2``): on the left
    ``g <= (2/sqrt(pi)) L^2 e^u``; on the right ``x e^(-s^2 x) <= 1/(e s^2)`` gives ``g <= (2/(e sqrt(pi)))
    e^(-u)``, and the density of ``v`` at most ``pmax`` gives ``g <= 2 sqrt(pi) pmax e^(-3u)``.  Each end
    is where its tail (a geometric sum over the nodes beyond it) is at most ``TAIL * L``.
    """
    el = np.sqrt(l2)
    u0 = np.log(TAIL * el / (_TWO_SQRT_PI * l2))
    slow = -np.log(TAIL * el / (_TWO_SQRT_PI / math.e))
    with np.errstate(divide="ignore"):
        fast = -np.log(TAIL * el / (2.0 * math.sqrt(math.pi) * pmax)) / 3.0
    return u0, np.fmin(slow, fast)


def _tails(l2: np.ndarray, pmax: np.ndarray, u0: float, u1: float) -> np.ndarray:
    """The bound on the tails of the rule beyond ``u0`` and ``u1`` (the sums of :func:`_ends`' bounds)."""
    left = _TWO_SQRT_PI * l2 * math.exp(u0) * STEP / math.expm1(STEP)
    right = np.fmin(_TWO_SQRT_PI / math.e * math.exp(-u1) * STEP / math.expm1(STEP),
                       2.0 * math.sqrt(math.pi) * pmax * math.exp(-3.0 * u1) * STEP / math.expm1(3.0 * STEP))
    return left + right


def _pmax(a: np.ndarray, lo: np.ndarray, hi: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Per axis, the largest density of ``c - a w`` (``w`` truncated to ``[lo, hi)`` of mass ``z``)."""
    nearest = np.clip(0.0, lo, hi)
    with np.errstate(divide="ignore"):
        return np.exp(-0.5 * nearest * nearest) * _INV_SQRT_2PI / (a * z)


def _nodes(u0: float, u1: float) -> np.ndarray:
    """The rule's nodes from ``u0`` to at least ``u1``, spaced exactly ``STEP``."""
    return u0 + STEP * np.arange(int(math.ceil((u1 - u0) / STEP)) + 1)


def mean_distance(point: Any, scale: Any, lows: Any, highs: Any) -> tuple[np.ndarray, np.ndarray]:
    """``E|point - diag(scale) w|`` for ``w`` a standard normal pair truncated to the box ``[lows, highs)``.

    Parameters
    ----------
    point : array_like (k, 2)
        The point, in the frame of the cell's principal axes, from the look's centre.
    scale : array_like (k, 2) or (2,)
        The estimate's standard deviation along each axis (``>= 0``).
    lows, highs : array_like (k, 2)
        The box, in standard deviations (``-inf`` and ``inf`` allowed; each of positive mass).

    Returns
    -------
    values : ndarray (k,)
    bounds : ndarray (k,)
        A bound on each value's error (the rule's and the tails', see the module).

    Examples
    --------
    >>> v, err = mean_distance([[0.0, 0.0]], [1.0, 1.0], [[-np.inf, -np.inf]], [[np.inf, np.inf]])
    >>> bool(abs(v[0] - np.sqrt(np.pi / 2)) < 1e-15 and err[0] < 2e-15)   # the Rayleigh mean
    True
    """
    c = np.atleast_2d(np.asarray(point, dtype=float))
    a = np.broadcast_to(np.abs(np.asarray(scale, dtype=float)), c.shape)
    lo = np.broadcast_to(np.asarray(lows, dtype=float), c.shape)
    hi = np.broadcast_to(np.asarray(highs, dtype=float), c.shape)
    z = _mass(lo, hi)
    _, sq = _moments(0.0, c, a, lo, hi, z)
    l2 = sq.sum(axis=1)  # E|v|^2
    pmax = np.prod(_pmax(a, lo, hi, z), axis=1)
    values, bounds = np.zeros(len(c)), np.zeros(len(c))
    for k in np.flatnonzero(l2 > 0):  # each cell on its own nodes
        u0, u1 = (float(e[0]) for e in _ends(l2[k:k + 1], pmax[k:k + 1]))
        u = _nodes(u0, u1)
        m0, m2 = _moments(np.exp(2.0 * u)[:, None], c[k], a[k], lo[k], hi[k], z[k])
        terms = np.exp(u) * (m2[:, 0] * m0[:, 1] + m0[:, 0] * m2[:, 1])
        values[k] = _TWO_SQRT_PI * STEP * float(np.sum(terms))
        bounds[k] = RULE_BOUND * values[k] + float(_tails(l2[k:k + 1], pmax[k:k + 1], u0, float(u[-1]))[0])
    return values, bounds


def box_mean_distances(point: Any, scale: Any, edges: Sequence[Any]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`mean_distance` in every box of a grid, row-major (the first axis's index major).

    ``edges[i]`` are the ends of axis ``i``'s intervals, in standard deviations (``-inf`` first, ``inf``
    last).  The boxes share their intervals, so each axis is integrated once per interval and node.
    """
    c = np.asarray(point, dtype=float)
    a = np.abs(np.asarray(scale, dtype=float))
    per_axis = []
    for i in range(2):
        e = np.asarray(edges[i], dtype=float)
        lo, hi = e[:-1], e[1:]
        per_axis.append((lo, hi, _mass(lo, hi)))
    sq = [_moments(0.0, c[i], a[i], lo, hi, z)[1] for i, (lo, hi, z) in enumerate(per_axis)]
    l2 = (sq[0][:, None] + sq[1][None, :]).ravel()
    dens = [_pmax(a[i], lo, hi, z) for i, (lo, hi, z) in enumerate(per_axis)]
    pmax = (dens[0][:, None] * dens[1][None, :]).ravel()
    pos = l2 > 0
    if not pos.any():
        return np.zeros(l2.size), np.zeros(l2.size)
    u0s, u1s = _ends(l2[pos], pmax[pos])
    u = _nodes(float(u0s.min()), float(u1s.max()))
    tau = np.exp(2.0 * u)[None, :]
    (m0x, m2x), (m0y, m2y) = (_moments(tau, c[i], a[i], lo[:, None], hi[:, None], z[:, None])
                              for i, (lo, hi, z) in enumerate(per_axis))
    w = np.exp(u) * (_TWO_SQRT_PI * STEP)
    values = (np.einsum("in,jn,n->ij", m2x, m0y, w) + np.einsum("in,jn,n->ij", m0x, m2y, w)).ravel()
    bounds = RULE_BOUND * values + _tails(l2, pmax, float(u[0]), float(u[-1]))
    return np.where(pos, values, 0.0), np.where(pos, bounds, 0.0)


class EstimateCells:
    """The cells of one look's outcomes: the estimate's distribution within each, for :class:`CellBelief`.

    The estimate's offset from the viewpoint is ``centre + axes @ (scale * w)``, ``w`` a standard normal
    pair, and cell ``k`` is ``lows[k] <= w < highs[k]``.

    Parameters
    ----------
    centre : array_like (2,)
        The estimate's offset at the centre of the innovation (the look's prior mean offset).
    axes : array_like (2, 2)
        The principal axes of ``S``, as columns.
    scale : array_like (2,)
        The estimate's standard deviation along each axis.
    lows, highs : array_like (k, 2)
        Each cell, in standard deviations along the axes.
    grid : pair of arrays, optional
        The ends of each axis's intervals when the cells are their grid, row-major
        (:func:`box_mean_distances`).
    """

    __slots__ = ("centre", "axes", "scale", "lows", "highs", "grid", "_distances", "_keys")

    def __init__(self, centre: Any, axes: Any, scale: Any, lows: Any, highs: Any,
                 grid: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.centre = np.asarray(centre, dtype=float)
        self.axes = np.asarray(axes, dtype=float)
        self.scale = np.asarray(scale, dtype=float)
        self.lows = np.atleast_2d(np.asarray(lows, dtype=float))
        self.highs = np.atleast_2d(np.asarray(highs, dtype=float))
        self.grid = grid
        self._distances: dict[tuple[float, float], np.ndarray] = {}
        self._keys: dict[int, tuple[Any, list[tuple[Any, ...]]]] = {}

    @classmethod
    def of_grid(cls, centre: Any, axes: Any, scale: Any, edges: tuple[Any, Any]) -> EstimateCells:
        """The cells of the grid of intervals between ``edges[0]`` and ``edges[1]`` (row-major)."""
        e0, e1 = (np.asarray(e, dtype=float) for e in edges)
        i, j = np.meshgrid(np.arange(len(e0) - 1), np.arange(len(e1) - 1), indexing="ij")
        lows = np.stack([e0[:-1][i.ravel()], e1[:-1][j.ravel()]], axis=1)
        highs = np.stack([e0[1:][i.ravel()], e1[1:][j.ravel()]], axis=1)
        return cls(centre, axes, scale, lows, highs, grid=(e0, e1))

    def __len__(self) -> int:
        return len(self.lows)

    def key(self, k: int, decimals: int) -> tuple[Any, ...]:
        """Cell ``k`` as a canonical hashable value (rounded like the beliefs' keys; made once per cells)."""
        made = self._keys.get(decimals)
        if made is None:
            shared = (round_key(self.centre, decimals), round_key(self.axes, decimals),
                      round_key(self.scale, decimals))
            lows, highs = (np.round(e, decimals) + 0.0 for e in (self.lows, self.highs))
            made = self._keys[decimals] = (shared, [(*shared, tuple(lo), tuple(hi)) for lo, hi
                                                    in zip(lows.tolist(), highs.tolist())])
        return made[1][k]

    def mean_distances(self, offset: Sequence[float]) -> np.ndarray:
        """``E|offset - estimate offset|`` in every cell (cached per point): :func:`mean_distance`."""
        at = (float(offset[0]), float(offset[1]))
        found = self._distances.get(at)
        if found is None:
            if len(self._distances) > 64:
                self._distances.clear()
            c = self.axes.T @ (np.asarray(at) - self.centre)
            if self.grid is not None:
                found, _ = box_mean_distances(c, self.scale, self.grid)
            else:
                found, _ = mean_distance(np.broadcast_to(c, self.lows.shape), self.scale, self.lows,
                                         self.highs)
            self._distances[at] = found
        return found


class CellBelief(GaussianBelief):
    """An outcome's Kalman posterior, with the distribution of the estimate within the outcome's cell.

    ``mean`` and ``cov`` are those of the :class:`~beliefplan.GaussianBelief`
    the look predicts (the posterior at the cell's conditional mean, the
    covariance of the position about the robot's own estimate); ``cells[index]``
    is where the estimate itself lies.  The key holds the cell, so beliefs of
    different cells are never one memo entry.  :meth:`mean_distance` is the
    exact expected distance from the estimate to a point, :meth:`sample`
    draws from the position's distribution (the estimate in the cell plus the
    posterior's spread about it).
    """

    __slots__ = ("cells", "index")
    cells: EstimateCells
    index: int

    @classmethod
    def of(cls, belief: GaussianBelief, cells: EstimateCells, index: int) -> CellBelief:
        """``belief`` (valid) with its cell ``cells[index]``."""
        self = object.__new__(cls)
        d = belief.key_decimals
        object.__setattr__(self, "mean", belief.mean)
        object.__setattr__(self, "cov", belief.cov)
        object.__setattr__(self, "key_decimals", d)
        object.__setattr__(self, "cells", cells)
        object.__setattr__(self, "index", index)
        object.__setattr__(self, "_key", (*belief.key, cells.key(index, d)))
        return self

    def mean_distance(self, offset: Sequence[float]) -> float:
        """``E|offset - m|`` over the estimate's offset ``m`` in the cell (:func:`mean_distance`)."""
        return float(self.cells.mean_distances(offset)[self.index])

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A position: an estimate drawn in the cell (inverse CDF), plus the posterior's spread about it."""
        c = self.cells
        lo, hi = special.ndtr(c.lows[self.index]), special.ndtr(c.highs[self.index])
        w = special.ndtri(lo + (hi - lo) * rng.random(2))
        estimate = c.centre + c.axes @ (c.scale * w)
        return estimate + rng.multivariate_normal(np.zeros(2), self.cov)
