"""The hypotheses of an edge feature: its LDH's clusters (section V.B, steps 3 and 4, Figs. 5-8).

The local disparity histogram of a feature (:mod:`.disparity_histogram`) is
cut into clusters, runs of non-empty bins.  A bin counts as non-empty when it
holds at least ``bin_fraction`` of the histogram's largest bin (real images
put a few stray votes in nearly every bin), and runs separated by at most
``max_gap`` empty bins form one cluster.

3. Clusters that are too small, or that contain none of the feature's own
   candidate disparities, are dropped (clusters A, B and D of Fig. 5);
4. each remaining cluster is a possible disparity of the feature, weighted by
   its normalized number of votes.  The disparity is the feature's own
   candidate in the cluster nearest the cluster peak.

A repetitive texture (stripes) thus yields two or more hypotheses, which
:func:`feature_mixture` turns into a :class:`~beliefplan.GaussianMixtureBelief`
of the feature's position (Fig. 8).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from beliefplan.beliefs import GaussianBelief, GaussianMixtureBelief
from beliefplan.errors import InvalidProblem

from .match_options import MatchOptions
from .rig import StereoRig

__all__ = ["Cluster", "Feature", "feature_clusters", "accepted_hypotheses", "feature_mixture"]


@dataclass(frozen=True)
class Cluster:
    """A run of non-empty LDH bins: disparities ``lo..hi``, ``votes``, peak and verdict."""

    lo: int
    hi: int
    votes: float
    peak: int
    has_candidate: bool
    accepted: bool


@dataclass(frozen=True)
class Feature:
    """An edge feature of the left image with its possible disparities.

    Attributes
    ----------
    row, col : int
        Pixel of the feature in the left image.
    hypotheses : tuple of (float, float)
        ``(disparity, weight)`` pairs, heaviest first; weights sum to one.
    disparities : tuple of int
        Disparity of each LDH bin.
    histogram : tuple of float
        Votes in each bin of the feature's LDH.
    clusters : tuple of Cluster
        All clusters of the LDH, accepted or not.
    candidates : tuple of int
        The feature's own candidate disparities.
    contrast : float
        Gradient magnitude at the feature.
    """

    row: int
    col: int
    hypotheses: tuple[tuple[float, float], ...]
    disparities: tuple[int, ...] = ()
    histogram: tuple[float, ...] = ()
    clusters: tuple[Cluster, ...] = ()
    candidates: tuple[int, ...] = ()
    contrast: float = 0.0

    @property
    def unique(self) -> bool:
        """True when exactly one hypothesis survived."""
        return len(self.hypotheses) == 1


def _cluster_table(hist: np.ndarray, cand: np.ndarray, opt: MatchOptions) -> dict[str, np.ndarray]:
    """Vectorized cluster analysis of many histograms (n_features, n_disp).

    A bin is non-empty when it holds at least ``bin_fraction`` of the largest
    bin (and at least one vote); runs of non-empty bins separated by at most
    ``max_gap`` empty bins form one cluster.  A cluster "contains" a candidate
    of the feature if the candidate lies within ``candidate_tolerance`` bins of
    it.  Returns one entry per cluster: ``feature``, ``lo``, ``hi`` (bin
    indices), ``votes``, ``peak``, ``has_candidate``, ``accepted`` and
    ``chosen`` (the feature's candidate nearest the peak, -1 if none).
    """
    nf, nd = hist.shape
    if nf == 0 or nd == 0:
        e = np.zeros(0, dtype=int)
        return {k: e for k in ("feature", "lo", "hi", "votes", "peak", "has_candidate",
                               "accepted", "chosen")}
    top = hist.max(axis=1, keepdims=True)
    mask = hist >= np.maximum(1.0, opt.bin_fraction * top)
    if opt.max_gap > 0:  # close interior gaps of at most max_gap empty bins
        idx = np.arange(nd)
        last = np.maximum.accumulate(np.where(mask, idx, -1), axis=1)
        nxt = np.minimum.accumulate(np.where(mask, idx, nd)[:, ::-1], axis=1)[:, ::-1]
        mask = mask | ((last >= 0) & (nxt < nd) & (nxt - last - 1 <= opt.max_gap))
    prev = np.zeros_like(mask)
    prev[:, 1:] = mask[:, :-1]
    run = np.cumsum(mask & ~prev, axis=1) * mask  # 0 = no cluster, 1.. = cluster id
    stride = nd + 1
    keyfull = np.where(mask, np.arange(nf)[:, None] * stride + run, -1)
    sel = mask.ravel()
    key_m = keyfull.ravel()[sel]
    hist_m = hist.ravel()[sel]
    bins_m = np.tile(np.arange(nd), nf)[sel]
    size = nf * stride
    votes = np.bincount(key_m, weights=hist_m, minlength=size)
    lo = np.full(size, nd)
    np.minimum.at(lo, key_m, bins_m)
    hi = np.full(size, -1)
    np.maximum.at(hi, key_m, bins_m)
    order = np.lexsort((hist_m, key_m))  # peak: the last of each key by votes
    ks = key_m[order]
    last = np.ones(ks.size, dtype=bool)
    last[:-1] = ks[1:] != ks[:-1]
    peak = np.full(size, -1)
    peak[ks[last]] = bins_m[order][last]
    # assign each own candidate to the cluster it falls in, or one within tolerance
    assigned = keyfull.copy()
    for t in range(1, opt.candidate_tolerance + 1):
        from_left = np.full_like(keyfull, -1)
        from_left[:, t:] = keyfull[:, :-t] if t < nd else -1
        from_right = np.full_like(keyfull, -1)
        from_right[:, :-t] = keyfull[:, t:] if t < nd else -1
        near = np.where(from_left >= 0, from_left, from_right)
        assigned = np.where(assigned >= 0, assigned, near)
    cf, cbin = np.nonzero(cand & (assigned >= 0))
    ckey = assigned[cf, cbin]
    has_cand = np.bincount(ckey, minlength=size) > 0
    exists = votes > 0
    exists[np.arange(nf) * stride] = False
    biggest = np.zeros(nf)
    np.maximum.at(biggest, np.arange(size) // stride, np.where(exists, votes, 0.0))
    accepted = (
        exists
        & has_cand
        & (votes >= opt.min_cluster_votes)
        & (votes >= opt.min_cluster_fraction * np.repeat(biggest, stride))
    )
    chosen = np.full(size, -1)
    dist = np.abs(cbin - peak[ckey])
    order = np.lexsort((dist, ckey))
    ck, cb = ckey[order], cbin[order]
    first = np.ones(ck.size, dtype=bool)
    first[1:] = ck[1:] != ck[:-1]
    chosen[ck[first]] = cb[first]
    keys = np.nonzero(exists)[0]
    return {
        "feature": keys // stride,
        "lo": lo[keys],
        "hi": hi[keys],
        "votes": votes[keys],
        "peak": peak[keys],
        "has_candidate": has_cand[keys],
        "accepted": accepted[keys],
        "chosen": chosen[keys],
    }


def feature_clusters(
    hist: np.ndarray, cand: np.ndarray, disparities: np.ndarray, opt: MatchOptions
) -> tuple[Cluster, ...]:
    """Every cluster of one feature's LDH, accepted or not, in order of disparity.

    Parameters
    ----------
    hist : ndarray, shape (n_disp,)
        The feature's LDH.
    cand : ndarray of bool, shape (n_disp,)
        The feature's own candidate disparities.
    disparities : ndarray of int, shape (n_disp,)
        The disparity of each bin.
    opt : MatchOptions
    """
    t = _cluster_table(hist[None, :], cand[None, :], opt)
    return tuple(
        Cluster(
            lo=int(disparities[lo]),
            hi=int(disparities[hi]),
            votes=float(votes),
            peak=int(disparities[peak]),
            has_candidate=bool(has),
            accepted=bool(acc),
        )
        for lo, hi, votes, peak, has, acc in zip(
            t["lo"], t["hi"], t["votes"], t["peak"], t["has_candidate"], t["accepted"], strict=True
        )
    )


def accepted_hypotheses(
    hist: np.ndarray, cand: np.ndarray, opt: MatchOptions
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Hypotheses of many features: ``(feature_index, disparity_index, weight, offsets)``.

    Accepted clusters are the hypotheses, heaviest first, weighted by their
    normalized votes; the disparity is the feature's own candidate nearest to
    the cluster's peak.

    Parameters
    ----------
    hist : ndarray, shape (n_features, n_disp)
        The features' LDHs (:func:`~sensors.stereo.disparity_histogram.disparity_histograms`).
    cand : ndarray of bool, shape (n_features, n_disp)
        Each feature's own candidate disparities.
    opt : MatchOptions

    Returns
    -------
    feature_index, disparity_index : ndarray of int, shape (n_hypotheses,)
        The feature of each hypothesis and the bin of its disparity, features in
        order and each feature's hypotheses heaviest first.
    weight : ndarray of float, shape (n_hypotheses,)
        Weights; those of one feature sum to one.
    offsets : ndarray of int, shape (n_features + 1,)
        Hypotheses of feature ``i`` are ``offsets[i]:offsets[i+1]``.
    """
    nf = hist.shape[0]
    t = _cluster_table(hist, cand, opt)
    acc = t["accepted"]
    feat, chosen, v = t["feature"][acc], t["chosen"][acc], t["votes"][acc]
    total = np.bincount(feat, weights=v, minlength=nf)
    weight = v / total[feat] if feat.size else v
    order = np.lexsort((-weight, feat))
    feat, chosen, weight = feat[order], chosen[order], weight[order]
    if opt.max_hypotheses is not None:
        rank = np.arange(feat.size) - np.searchsorted(feat, feat)
        keep = rank < opt.max_hypotheses
        feat, chosen, weight = feat[keep], chosen[keep], weight[keep]
        weight = weight / np.bincount(feat, weights=weight, minlength=nf)[feat]
    offsets = np.concatenate([[0], np.cumsum(np.bincount(feat, minlength=nf))])
    return feat, chosen, weight, offsets


def feature_mixture(
    feature: Feature,
    rig: StereoRig,
    *,
    labels: Sequence[str] | None = None,
) -> GaussianMixtureBelief:
    """The feature's position as a mixture of normals, one per hypothesis (Fig. 8).

    Each hypothesis of disparity :math:`D` is triangulated from
    :math:`X_L = \\text{col}`, :math:`X_R = \\text{col} - D` with ``rig`` and
    gets the quantization covariance of section V.A at that point; weights
    are the hypotheses' normalized cluster sizes.  Labels default to
    ``"h0", "h1", ...`` in order of decreasing weight.

    Raises
    ------
    InvalidProblem
        If the feature has no hypothesis, a disparity is not positive, or the
        number of labels is wrong.
    """
    if not feature.hypotheses:
        raise InvalidProblem(f"feature at ({feature.row}, {feature.col}) has no hypothesis")
    hyps = sorted(feature.hypotheses, key=lambda h: -h[1])
    if labels is None:
        labels = tuple(f"h{i}" for i in range(len(hyps)))
    labels = tuple(labels)
    if len(labels) != len(hyps):
        raise InvalidProblem(f"{len(labels)} labels for {len(hyps)} hypotheses")
    comps = []
    for d, _ in hyps:
        p = rig.triangulate(float(feature.col), float(feature.col) - d)
        comps.append(GaussianBelief(p, rig.point_covariance(p)))
    w = np.array([h[1] for h in hyps], dtype=float)
    return GaussianMixtureBelief(w / w.sum(), comps, labels)
