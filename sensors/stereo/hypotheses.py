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


_EMPTY_TABLE_KEYS = ("feature", "lo", "hi", "votes", "peak", "has_candidate", "accepted", "chosen")

def _integral(x: np.ndarray, most: float) -> bool:
    """True when ``x`` holds whole numbers in ``0..most`` (so that they fit an int64 key)."""
    return bool(x.size) and float(x.min()) >= 0 and float(x.max()) <= most and bool(
        np.array_equal(x, np.floor(x))
    )


def _last_fullest(
    value: np.ndarray, col: np.ndarray, group: np.ndarray, first: np.ndarray, last: np.ndarray,
    nd: int,
) -> np.ndarray:
    """The ``col`` of the last largest ``value`` of each run of equal ``group`` (starting at ``first``).

    For whole-number values (the counts of a histogram) it is the running
    maximum of the key ``group * span + value * nd + col`` read at the end of
    each run (one pass; ``ufunc.reduceat`` costs about ten times more per run);
    otherwise two ``reduceat``.
    """
    n = int(first.size)
    span = (float(value.max()) + 1.0) * nd if value.size else 1.0
    if _integral(value, 2.0**40) and n * span < 2.0**62:
        key = group * np.int64(span) + value.astype(np.int64) * nd + col
        best = np.maximum.accumulate(key)[last]
        return best - best // nd * nd  # best % nd (a division by a scalar is several times faster)
    fullest = np.maximum.reduceat(value, first)
    return np.maximum.reduceat(np.where(value == fullest[group], col, -1), first)


def _cluster_table(
    hist: np.ndarray,
    cand: np.ndarray,
    opt: MatchOptions,
    top: np.ndarray | None = None,
    cand_cells: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Vectorized cluster analysis of many histograms (n_features, n_disp).

    A bin is non-empty when it holds at least ``bin_fraction`` of the largest
    bin (and at least one vote); runs of non-empty bins separated by at most
    ``max_gap`` empty bins form one cluster.  A cluster "contains" a candidate
    of the feature if the candidate lies within ``candidate_tolerance`` bins of
    it (the nearest such cluster, the left one first on a tie).  Returns one
    entry per cluster, features in order and each feature's clusters in order
    of disparity: ``feature``, ``lo``, ``hi`` (bin indices), ``votes``,
    ``peak`` (the last of the fullest bins), ``has_candidate``, ``accepted``
    and ``chosen`` (the feature's candidate nearest the peak, the lower on a
    tie; -1 if none).

    Only three passes touch every bin (the threshold, the list of the
    non-empty bins and a map of each bin's cluster); the rest works on that
    list (a few percent of the bins of a real image's histograms): two
    non-empty bins of a row are in one cluster when at most ``max_gap`` bins
    lie between them, a cluster's votes are the sum of its bins, the closed
    gaps included (summed in the order of the bins), and each own candidate
    reads its cluster from the map at its bin, else at the bins 1, 2, ...,
    ``candidate_tolerance`` away (left before right).  ``cand_cells`` is
    ``np.flatnonzero(cand)`` if already known.
    """
    nf, nd = hist.shape
    if nf == 0 or nd == 0:
        e = np.zeros(0, dtype=int)
        return {k: e for k in _EMPTY_TABLE_KEYS}
    if top is None:
        top = hist.max(axis=1, keepdims=True)
    cells = np.flatnonzero(hist >= np.maximum(1.0, opt.bin_fraction * top))  # row-major
    if cells.size == 0:
        e = np.zeros(0, dtype=int)
        return {k: e for k in _EMPTY_TABLE_KEYS}
    flat = np.ravel(hist)
    row = cells // nd  # divmod(cells, nd), by a division by a scalar (several times faster)
    col = cells - row * nd
    # empty bins between each non-empty bin and the next one of its cluster
    gap = col[1:] - col[:-1] - 1
    join = (row[1:] == row[:-1]) & (gap <= opt.max_gap)
    start = np.ones(cells.size, dtype=bool)
    start[1:] = ~join
    first = np.flatnonzero(start)  # of each cluster, among the non-empty bins
    last = np.empty_like(first)
    last[:-1] = first[1:] - 1
    last[-1] = cells.size - 1
    n_clusters = first.size
    cluster = np.cumsum(start) - 1  # of each non-empty bin
    feature, lo, hi = row[first], col[first], col[last]
    votes, label = _votes_and_labels(flat, cells, gap, join, cluster, n_clusters, nf * nd)
    # peak: the last of the fullest non-empty bins (a gap bin is below every one of them)
    value = flat[cells]
    peak = _last_fullest(value, col, cluster, first, last, nd)
    # the cluster each own candidate falls in, or the nearest within tolerance
    ckey = np.flatnonzero(cand) if cand_cells is None else cand_cells
    ccol, assigned = _candidate_clusters(label, ckey, nd, opt.candidate_tolerance)
    exists = votes > 0
    has_cand, accepted, chosen = _accepted_and_chosen(assigned, ccol, votes, feature, peak, nf, nd, opt)
    keys: slice | np.ndarray = slice(None) if exists.all() else np.nonzero(exists)[0]
    return {
        "feature": feature[keys],
        "lo": lo[keys],
        "hi": hi[keys],
        "votes": votes[keys],
        "peak": peak[keys],
        "has_candidate": has_cand[keys],
        "accepted": accepted[keys],
        "chosen": chosen[keys],
    }


def _accepted_and_chosen(assigned: np.ndarray, ccol: np.ndarray, votes: np.ndarray, feature: np.ndarray,
                         peak: np.ndarray, nf: int, nd: int,
                         opt: MatchOptions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per cluster: whether it holds an own candidate, whether it is accepted (a candidate, enough
    votes, absolutely and against the feature's biggest cluster), and the candidate nearest its
    peak (the lower on a tie; -1 if none)."""
    n_clusters = votes.size
    exists = votes > 0
    has = np.flatnonzero(assigned >= 0)
    ck, cb = assigned[has], ccol[has]
    has_cand = np.bincount(ck, minlength=n_clusters) > 0
    biggest = np.zeros(nf)
    np.maximum.at(biggest, feature[exists], votes[exists])
    biggest = biggest[feature]
    accepted = (
        exists
        & has_cand
        & (votes >= opt.min_cluster_votes)
        & (votes >= opt.min_cluster_fraction * biggest)
    )
    # the candidate nearest the peak, the lower on a tie: the least of dist * nd + bin
    nearest = np.full(n_clusters, nd * nd + nd, dtype=np.intp)
    np.minimum.at(nearest, ck, np.abs(cb - peak[ck]) * nd + cb)
    chosen = np.where(has_cand, nearest - nearest // nd * nd, -1)  # nearest % nd
    return has_cand, accepted, chosen


def _votes_and_labels(flat: np.ndarray, cells: np.ndarray, gap: np.ndarray, join: np.ndarray,
                      cluster: np.ndarray, n_clusters: int, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Each cluster's votes (every bin of it, the closed gaps included, summed in the order of the
    bins) and the cluster of every bin (-1 outside every cluster), for :func:`_cluster_table`."""
    fill = np.zeros(cells.size, dtype=np.intp)
    np.multiply(gap, join, out=fill[:-1])  # the gap where the bins join, else 0
    label = np.full(size, -1, dtype=np.int32 if n_clusters < 2**31 else np.intp)
    if fill.any():
        # each non-empty bin followed by the gap bins after it: src is the
        # non-empty bin each of these comes from (np.repeat(arange, fill + 1))
        filled = np.cumsum(fill)  # gap bins up to and with each non-empty bin's
        src = np.zeros(cells.size + int(filled[-1]), dtype=np.intp)
        src[(filled + np.arange(1, cells.size + 1))[:-1]] = 1
        np.cumsum(src, out=src)
        at = cells[src] + (np.arange(src.size) - src - (filled - fill)[src])
        of = cluster[src]
        votes = np.bincount(of, weights=flat[at], minlength=n_clusters)
        label[at] = of
    else:
        votes = np.bincount(cluster, weights=flat[cells], minlength=n_clusters)
        label[cells] = cluster
    return votes, label


def _candidate_clusters(label: np.ndarray, ckey: np.ndarray, nd: int,
                        tolerance: int) -> tuple[np.ndarray, np.ndarray]:
    """The bin of each own candidate in its histogram, and the cluster it falls in or the nearest
    within ``tolerance`` bins (-1: none): the label of its bin, then of the bins t = 1, 2, ... to
    its left and right in its own histogram (the left one on a tie)."""
    cf = ckey // nd
    ccol = ckey - cf * nd
    assigned = label[ckey].astype(np.intp)
    for t in range(1, tolerance + 1):
        miss = np.flatnonzero(assigned < 0)
        if miss.size == 0:
            break
        k, c = ckey[miss], ccol[miss]
        on_left = np.where(c >= t, label[np.maximum(k - t, 0)], -1)
        on_right = np.where(c + t < nd, label[np.minimum(k + t, label.size - 1)], -1)
        assigned[miss] = np.where(on_left >= 0, on_left, on_right)
    return ccol, assigned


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
    hist: np.ndarray,
    cand: np.ndarray,
    opt: MatchOptions,
    *,
    top: np.ndarray | None = None,
    cand_cells: np.ndarray | None = None,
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
    top : ndarray, shape (n_features, 1), optional
        ``hist.max(axis=1, keepdims=True)`` if already known
        (:func:`~sensors.stereo.disparity_histogram.pair_histograms` gives it).
    cand_cells : ndarray of int, optional
        ``np.flatnonzero(cand)`` (the own candidates as sorted flat indices)
        if already known.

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
    t = _cluster_table(hist, cand, opt, top, cand_cells)
    acc = np.flatnonzero(t["accepted"])  # indices: three takes beat three boolean masks
    feat, chosen, v = t["feature"][acc], t["chosen"][acc], t["votes"][acc]
    total = np.bincount(feat, weights=v, minlength=nf)
    weight = v / total[feat] if feat.size else v
    # heaviest first within each feature (stable); most features have one hypothesis
    count = np.bincount(feat, minlength=nf)
    several = np.flatnonzero(count[feat] > 1)
    if several.size:
        order = np.arange(feat.size)
        order[several] = several[np.lexsort((-weight[several], feat[several]))]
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
