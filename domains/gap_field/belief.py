"""The belief of a gap field: one independent factor per gap, and their product.

:class:`GapBelief` is what the robot believes about one gap: a mixture of
normals of its width, one per correspondence hypothesis (a single,
unlabelled one for the Gaussian prior), and how many looks it has taken at
it.  Once the gap can no longer be used -- it was passed, found too narrow,
or Fig. 2 has ruled it out for good (:math:`P(w \\ge W) \\le \\delta`, or
undecided with no look left) -- the factor is *done* and only the reason is
kept, which does not enter its key: every done gap is the same to the
future.  :class:`FieldBelief` is the tuple of the gaps' factors; the field's
belief is their product (the gaps are independent), which is what
:func:`domains.gap_field.factors.field_factors` declares.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

from beliefplan import Belief, InvalidBelief

__all__ = ["GapBelief", "FieldBelief", "DONE_REASONS"]

#: Why a gap is done: passed through, found too narrow at its mouth, or ruled out by Fig. 2.
DONE_REASONS = ("passed", "blocked", "ruled out")


class GapBelief(Belief):
    """One gap's factor: width hypotheses ``(label, weight, mean, var)`` and looks taken, or done.

    Parameters
    ----------
    hypotheses : sequence of (str or None, float, float, float)
        Empty when the gap is done.
    looks : int
        Looks taken at the gap.
    done : str, optional
        One of :data:`DONE_REASONS` when the gap can no longer be used.

    Examples
    --------
    >>> b = GapBelief([(None, 1.0, 0.7, 0.01)])
    >>> round(b.p_wide(0.6), 6), b.live
    (0.841345, True)
    >>> GapBelief.finished("passed") == GapBelief.finished("blocked")
    True
    """

    __slots__ = ("hypotheses", "looks", "done", "_key", "_p")
    hypotheses: tuple[tuple[str | None, float, float, float], ...]
    looks: int
    done: str | None
    _key: Hashable
    _p: dict[float, float]  # p_wide's memo, by width

    def __init__(self, hypotheses: Sequence[tuple[str | None, float, float, float]], looks: int = 0,
                 done: str | None = None) -> None:
        hyps = tuple((lab, float(w), float(m), float(v)) for lab, w, m, v in hypotheses)
        if done is None:
            if not hyps:
                raise InvalidBelief("a gap's belief needs at least one width hypothesis unless it is done")
            total = sum(h[1] for h in hyps)
            if any(not (h[1] >= 0) for h in hyps) or abs(total - 1.0) > 1e-6:
                raise InvalidBelief(f"a gap's hypothesis weights must be >= 0 and sum to 1, got {total!r}")
            for lab, _, m, v in hyps:
                if not (math.isfinite(m) and math.isfinite(v) and v > 0):
                    raise InvalidBelief(f"hypothesis {lab!r}: width normal ({m!r}, {v!r}) is not finite "
                                        "with a positive variance")
        elif done not in DONE_REASONS:
            raise InvalidBelief(f"done must be one of {DONE_REASONS}, got {done!r}")
        object.__setattr__(self, "hypotheses", () if done else hyps)
        object.__setattr__(self, "looks", int(looks))
        object.__setattr__(self, "done", done)
        key: Hashable = ("done",) if done else (
            self.looks, tuple((lab, round(w, 12) + 0.0, round(m, 10) + 0.0, float(f"{v:.10g}"))
                              for lab, w, m, v in hyps))
        object.__setattr__(self, "_key", key)
        object.__setattr__(self, "_p", {})

    @classmethod
    def finished(cls, reason: str) -> GapBelief:
        """A done gap (``reason`` one of :data:`DONE_REASONS`)."""
        return cls((), 0, reason)

    @property
    def key(self) -> Hashable:
        return self._key

    @property
    def live(self) -> bool:
        """Whether the gap may still be looked at or passed."""
        return self.done is None

    def p_wide(self, width: float) -> float:
        """:math:`P(w \\ge W) = \\sum_h w_h \\Phi((\\mu_h - W) / \\sigma_h)` (0 once done)."""
        hit = self._p.get(width)
        if hit is None:
            hit = self._p[width] = float(sum(wt * 0.5 * math.erfc((width - m) / math.sqrt(2.0 * v))
                                             for _, wt, m, v in self.hypotheses))
        return hit

    def sample(self, rng: np.random.Generator) -> tuple[int, float] | None:
        """``(hypothesis index, width)`` drawn from the belief; ``None`` once done."""
        if not self.hypotheses:
            return None
        w = np.array([h[1] for h in self.hypotheses])
        k = int(rng.choice(w.size, p=w / w.sum()))
        _, _, m, v = self.hypotheses[k]
        return k, float(rng.normal(m, math.sqrt(v)))

    def __repr__(self) -> str:
        if self.done:
            return f"GapBelief.finished({self.done!r})"
        return f"GapBelief({list(self.hypotheses)!r}, looks={self.looks})"

    def describe(self, width: float) -> str:
        """``w ~ 0.712 +- 0.100 m, P(pass) 0.87`` (or ``passed``), for plots and notes."""
        if self.done:
            return self.done
        if len(self.hypotheses) == 1:
            _, _, m, v = self.hypotheses[0]
            head = f"w ~ {m:.3f} +- {math.sqrt(v):.3f} m"
        else:
            head = f"{len(self.hypotheses)} hypotheses"
        return f"{head}, P(w >= W) {self.p_wide(width):.2f}"


class FieldBelief(Belief):
    """The product of the gaps' factors (:class:`GapBelief`), one per gap in order.

    Examples
    --------
    >>> b = FieldBelief([GapBelief([(None, 1.0, 0.7, 0.01)]), GapBelief.finished("passed")])
    >>> b.live
    (0,)
    >>> b.replace(1, GapBelief([(None, 1.0, 0.5, 0.01)])).live
    (0, 1)
    """

    __slots__ = ("gaps", "_key")
    gaps: tuple[GapBelief, ...]
    _key: tuple[Hashable, ...]

    def __init__(self, gaps: Sequence[GapBelief]) -> None:
        parts = tuple(gaps)
        if not all(isinstance(g, GapBelief) for g in parts):
            raise InvalidBelief("a FieldBelief holds one GapBelief per gap")
        object.__setattr__(self, "gaps", parts)
        object.__setattr__(self, "_key", tuple(g.key for g in parts))

    @property
    def key(self) -> Hashable:
        return self._key

    @property
    def live(self) -> tuple[int, ...]:
        """The gaps that may still be looked at or passed."""
        return tuple(i for i, g in enumerate(self.gaps) if g.live)

    def replace(self, i: int, part: GapBelief) -> FieldBelief:
        """The belief with gap ``i``'s factor replaced."""
        if not isinstance(part, GapBelief):
            raise InvalidBelief(f"a gap's factor must be a GapBelief, got {type(part).__name__}")
        parts = list(self.gaps)
        parts[i] = part
        key = list(self._key)
        key[i] = part.key
        out = object.__new__(FieldBelief)
        object.__setattr__(out, "gaps", tuple(parts))
        object.__setattr__(out, "_key", tuple(key))
        return out

    def sample(self, rng: np.random.Generator) -> tuple[Any, ...]:
        """Per gap ``(hypothesis, width)``; ``None`` for a done one (the problem samples its prior)."""
        return tuple(g.sample(rng) for g in self.gaps)

    def __repr__(self) -> str:
        return f"FieldBelief({list(self.gaps)!r})"
