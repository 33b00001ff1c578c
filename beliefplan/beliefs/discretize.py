"""Discretization numerics: continuous measurements made into finitely many outcomes.

An expectimin search enumerates outcomes, so a continuous predicted
measurement is split into equally probable bins.  :func:`discretize_normal`
represents each bin by its conditional mean (the mixture keeps the mean);
:func:`discretize_fused_mean` represents each bin so that the probability a
threshold decision turns on (Fig. 2 of Miura & Shirai: "pass when
P(gap >= W) >= 1 - delta") is exactly that of the bin, a bivariate normal
probability computed by Owen's T (:func:`bivariate_normal_cdf`).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from .._lazy import deferred_module
from ..errors import InvalidProblem

# scipy.special (Owen's T, the normal quantiles) takes a few tenths of a second to import
special = deferred_module("scipy.special")

__all__ = ["discretize_normal", "discretize_fused_mean", "bivariate_normal_cdf", "normal_bin_edges",
           "normal_cells", "fused_mean_cells"]


def discretize_normal(mean: float, std: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Split a normal into ``n`` equal-probability bins; return their masses and conditional means.

    This is how a continuous predicted measurement becomes the finite outcome
    set that an expectimin search enumerates: bin ``k`` has probability ``1/n``
    and stands at :math:`E[Z \\mid Z \\in \\text{bin}_k]`, so the mixture of the
    representatives keeps the mean of :math:`Z` exactly.

    Examples
    --------
    >>> p, z = discretize_normal(0.0, 1.0, 2)
    >>> p.tolist(), [round(v, 6) for v in z.tolist()]
    ([0.5, 0.5], [-0.797885, 0.797885])
    """
    if n < 1:
        raise InvalidProblem(f"n must be >= 1, got {n!r}")
    if not std > 0:
        raise InvalidProblem(f"std must be > 0, got {std!r}")
    probs, cond = _standard_bins(int(n))
    return probs.copy(), mean + std * cond


_SQRT_2PI = float(np.sqrt(2.0 * np.pi))


def normal_bin_edges(n: int) -> np.ndarray:
    """Edges of ``n`` equally probable bins of a standard normal: its quantiles at ``0, 1/n, ..., 1``.

    The first and last are ``-inf`` and ``+inf``.

    Examples
    --------
    >>> normal_bin_edges(2).tolist()
    [-inf, 0.0, inf]
    """
    return np.asarray(special.ndtri(np.linspace(0.0, 1.0, n + 1)), dtype=float)


@functools.lru_cache(maxsize=64)
def _standard_bins(n: int) -> tuple[np.ndarray, np.ndarray]:
    if n == 1:
        return np.ones(1), np.zeros(1)
    edges = normal_bin_edges(n)
    pdf = np.exp(-(edges**2) / 2.0) / _SQRT_2PI  # the standard normal density; 0 at +-inf
    probs = np.full(n, 1.0 / n)
    cond = (pdf[:-1] - pdf[1:]) / probs
    cond.setflags(write=False)
    return probs, cond


def bivariate_normal_cdf(h: Any, k: Any, rho: Any) -> np.ndarray:
    """:math:`P(Z_1 \\le h, Z_2 \\le k)` for standard normals with correlation ``rho`` (broadcast).

    Exact to rounding, by Owen's T function (Owen 1956, eq. 2.1;
    :func:`scipy.special.owens_t`), with the limits at ``h = 0``, ``k = 0``
    and infinite arguments taken explicitly.  ``|rho| < 1``.

    Examples
    --------
    >>> round(float(bivariate_normal_cdf(0.0, 0.0, 0.5)), 12)  # 1/4 + asin(rho) / (2 pi)
    0.333333333333
    """
    h, k, r = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (h, k, rho)))
    if np.any(np.abs(r) >= 1.0) or np.any(np.isnan(h)) or np.any(np.isnan(k)):
        raise InvalidProblem("need |rho| < 1 and h, k not NaN")
    s = np.sqrt(1.0 - r * r)
    out = np.empty(h.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        hz, kz = h == 0.0, k == 0.0
        both = hz & kz
        out[both] = 0.25 + np.arcsin(r[both]) / (2.0 * np.pi)
        m = hz & ~kz  # Phi2(0, k) = Phi(k) / 2 - T(k, -rho / s)
        out[m] = 0.5 * special.ndtr(k[m]) - special.owens_t(k[m], -r[m] / s[m])
        m = kz & ~hz
        out[m] = 0.5 * special.ndtr(h[m]) - special.owens_t(h[m], -r[m] / s[m])
        m = ~(hz | kz)
        hm, km, rm, sm = h[m], k[m], r[m], s[m]
        beta = np.where(hm * km > 0, 0.0, 0.5)
        val = (0.5 * special.ndtr(hm) + 0.5 * special.ndtr(km)
               - special.owens_t(hm, (km - rm * hm) / (hm * sm))
               - special.owens_t(km, (hm - rm * km) / (km * sm)) - beta)
        out[m] = val
    # infinite arguments: the marginals
    out = np.where(np.isneginf(h) | np.isneginf(k), 0.0, out)
    out = np.where(np.isposinf(h) & np.isfinite(k), special.ndtr(k), out)
    out = np.where(np.isposinf(k) & np.isfinite(h), special.ndtr(h), out)
    out = np.where(np.isposinf(h) & np.isposinf(k), 1.0, out)
    return np.clip(out, 0.0, 1.0)


def discretize_fused_mean(
    mean: float, prior_std: float, post_std: Any, n: int, *, threshold: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bins of a predicted fused mean whose representatives keep :math:`P(X \\ge t)` exact.

    Before a look, the unknown :math:`X \\sim N(\\mu, \\sigma_0^2)`; after it, the
    posterior is :math:`N(m, \\sigma_1^2)` where the fused mean
    :math:`m \\sim N(\\mu, \\sigma_0^2 - \\sigma_1^2)`.  The range of ``m`` is split into
    ``n`` equal-probability bins.  Bin ``k`` is represented by the posterior
    :math:`N(m_k, \\sigma_1^2)` whose :math:`P(X \\ge t)` equals the exact
    :math:`P(X \\ge t \\mid m \\in \\text{bin}_k)`, a bivariate normal probability
    (:func:`bivariate_normal_cdf`; the correlation of ``m`` and ``X`` is
    :math:`\\sqrt{1 - \\sigma_1^2 / \\sigma_0^2}`).

    So the binned outcomes keep the decision-relevant probability a martingale:
    :math:`\\sum_k P(\\text{bin}_k) P(X \\ge t \\mid k) = P(X \\ge t)`, the
    expected cost of any decision linear in that probability (Fig. 2 a/c) is
    exact for the binned plan, and a bound linear in it is admissible.  The
    conditional-mean representatives of :func:`discretize_normal` keep the
    mean instead and misstate that probability (by up to a few per cent near
    the threshold).  Each :math:`m_k` lies inside its bin: where the bin's
    probability of :math:`X \\ge t` is 0 or 1 to double precision, the
    quantile would leave it, and a point just inside the bin's nearest edge
    stands for it.

    Parameters
    ----------
    mean, prior_std : float
        :math:`\\mu, \\sigma_0`.
    post_std : float or array_like (v,)
        :math:`\\sigma_1 < \\sigma_0` (vectorized, e.g. over viewpoints).
    n : int
        Number of bins (1: the whole range, :math:`m_1 = t + \\sigma_1 (\\mu - t) / \\sigma_0`).
    threshold : float
        :math:`t`.

    Returns
    -------
    probs : ndarray (n,)
        ``1/n`` each.
    reps : ndarray (..., n)
        :math:`m_k`.
    edges : ndarray (..., n - 1)
        Inner bin edges on ``m``.

    Examples
    --------
    >>> from scipy import stats
    >>> p, m, e = discretize_fused_mean(0.0, 1.0, 0.6, 4, threshold=0.1)
    >>> bool(abs((p * stats.norm.sf((0.1 - m) / 0.6)).sum() - stats.norm.sf(0.1)) < 1e-12)
    True
    """
    if n < 1:
        raise InvalidProblem(f"n must be >= 1, got {n!r}")
    if not prior_std > 0:
        raise InvalidProblem(f"prior_std must be > 0, got {prior_std!r}")
    s1 = np.asarray(post_std, dtype=float)
    if np.any(~(s1 > 0)) or np.any(s1 >= prior_std):
        raise InvalidProblem(f"post_std must be in (0, prior_std={prior_std!r}), got {post_std!r}")
    spread = np.sqrt(prior_std**2 - s1**2)
    rho = spread / prior_std
    c = (threshold - mean) / prior_std
    probs = np.full(n, 1.0 / n)
    e = normal_bin_edges(n)  # standard edges incl. -inf, +inf
    below = np.diff(bivariate_normal_cdf(e, np.asarray(c)[..., None] if np.ndim(c) else c,
                                         rho[..., None]), axis=-1)  # P(bin, X < t)
    q = np.clip(below * n, 0.0, 1.0)  # P(X < t | bin)
    tiny = np.finfo(float).tiny
    p_hi = np.clip(1.0 - q, tiny, 1.0)
    q_lo = np.clip(q, tiny, 1.0)
    z = np.where(q < 0.5, -special.ndtri(q_lo), special.ndtri(p_hi))
    edges = mean + spread[..., None] * e[1:-1]
    return probs, _inside_bins(threshold + s1[..., None] * z, edges, spread), edges


def _inside_bins(reps: np.ndarray, edges: np.ndarray, spread: np.ndarray) -> np.ndarray:
    """The representatives clipped a hair inside their bins (``edges``: the inner edges).

    Far in a tail, ``1 - q`` rounds to 0 or 1 and the quantile leaves the bin; the probability
    there is 0 or 1 to rounding, which the bin's nearest edge keeps as well.  A hair inside, so
    that a round trip through ``z`` stays in the bin.
    """
    lo = np.concatenate([np.full(edges.shape[:-1] + (1,), -np.inf), edges], axis=-1)
    hi = np.concatenate([edges, np.full(edges.shape[:-1] + (1,), np.inf)], axis=-1)
    inside = 1e-9 * spread[..., None]
    return np.clip(reps, lo + inside, hi - inside)




def _cells(mean: float, spread: float, cuts: Any) -> np.ndarray:
    """Standardized ends of the cells between ``cuts`` (with -inf and +inf), on a N(mean, spread^2)."""
    c = np.asarray(cuts, dtype=float).ravel()
    if c.size and (not np.all(np.isfinite(c)) or np.any(np.diff(c) <= 0)):
        raise InvalidProblem(f"cuts must be finite and increasing, got {c.tolist()!r}")
    return np.concatenate([[-np.inf], (c - mean) / spread, [np.inf]])


def normal_cells(mean: float, std: float, cuts: Any) -> tuple[np.ndarray, np.ndarray]:
    """:func:`discretize_normal` for cells between arbitrary ``cuts``: their masses and conditional means.

    Cell ``k`` is ``[cuts[k-1], cuts[k])`` (the first and last unbounded).  A
    cell of probability 0 to double precision stands at its nearest finite end.

    Examples
    --------
    >>> p, z = normal_cells(0.0, 1.0, [0.0])
    >>> p.tolist(), [round(v, 6) for v in z.tolist()]
    ([0.5, 0.5], [-0.797885, 0.797885])
    """
    if not std > 0:
        raise InvalidProblem(f"std must be > 0, got {std!r}")
    e = _cells(mean, std, cuts)
    probs = np.diff(special.ndtr(e))
    pdf = np.exp(-(e**2) / 2.0) / _SQRT_2PI
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = (pdf[:-1] - pdf[1:]) / probs
    ends = np.where(np.isfinite(e[:-1]), e[:-1], e[1:])
    cond = np.where(probs > 0, np.clip(cond, e[:-1], e[1:]), ends)
    return probs, mean + std * cond


def fused_mean_cells(
    mean: float, prior_std: float, post_std: float, cuts: Any, *, threshold: float
) -> tuple[np.ndarray, np.ndarray]:
    r""":func:`discretize_fused_mean` for cells of the fused mean between arbitrary ``cuts``.

    The fused mean :math:`m \sim N(\mu, \sigma_0^2 - \sigma_1^2)` is split at
    ``cuts`` (on the scale of :math:`m`); cell ``k`` has its exact probability
    and the representative :math:`m_k` whose :math:`N(m_k, \sigma_1^2)` gives
    the exact :math:`P(X \ge t \mid m \in \text{cell}_k)`.  This is how an
    outcome is cut where a plan made for another threshold changes branch
    (:meth:`beliefplan.SensorModel.outcomes_cut`).

    Returns
    -------
    probs : ndarray (len(cuts) + 1,)
    reps : ndarray (len(cuts) + 1,)

    Examples
    --------
    >>> from scipy import stats
    >>> p, m = fused_mean_cells(0.0, 1.0, 0.6, [-0.3, 0.2, 0.25], threshold=0.1)
    >>> bool(abs((p * stats.norm.sf((0.1 - m) / 0.6)).sum() - stats.norm.sf(0.1)) < 1e-12)
    True
    """
    if not prior_std > 0:
        raise InvalidProblem(f"prior_std must be > 0, got {prior_std!r}")
    s1 = float(post_std)
    if not 0 < s1 < prior_std:
        raise InvalidProblem(f"post_std must be in (0, prior_std={prior_std!r}), got {post_std!r}")
    spread = float(np.sqrt(prior_std**2 - s1**2))
    rho = spread / prior_std
    e = _cells(mean, spread, cuts)
    c = (threshold - mean) / prior_std
    probs = np.diff(special.ndtr(e))
    below = np.diff(bivariate_normal_cdf(e, c, rho))  # P(cell, X < t)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(probs > 0, np.clip(below / probs, 0.0, 1.0), 0.5)
    tiny = np.finfo(float).tiny
    z = np.where(q < 0.5, -special.ndtri(np.clip(q, tiny, 1.0)), special.ndtri(np.clip(1.0 - q, tiny, 1.0)))
    reps = threshold + s1 * z
    lo, hi = mean + spread * e[:-1], mean + spread * e[1:]
    inside = 1e-9 * spread
    return probs, np.clip(reps, lo + inside, hi - inside)
