"""How hard the benchmark suites work: the ``tiny``, ``quick`` and ``full`` profiles.

``quick`` is the CI smoke run (under two minutes), ``full`` the recorded one
(``benchmarks/RESULTS.md``) and ``tiny`` exercises every code path for the
tests.  A suite reads the fields it needs from ``ctx.profile`` (see
:class:`benchmarks.suites.Context`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Profile", "PROFILES"]


@dataclass(frozen=True)
class Profile:
    """How hard the suites work.  ``quick`` is the CI smoke run, ``full`` the recorded one.

    ``tiny`` exists for the test-suite: it exercises every code path in seconds.
    """

    name: str
    repeats: int  # timed repeats of each side-by-side measurement
    slow_seconds: float  # calls slower than this are timed once more at most, memory not traced
    episodes: int  # simulation episodes per policy
    peer_budget: float  # seconds one pomdp-py call may be predicted to take
    pouct_sims: tuple[int, ...]
    pouct_trials: int
    peer_converge_max: int  # longest horizon of the convergence table
    core_horizons: int  # tiger-reset horizons 1..n with and without memoization
    core_nomemo_budget: float  # predicted seconds one no-memo call may take
    core_largest_budget: float  # "largest horizon solved in this many seconds"
    exhaustive_budget: float  # seconds the exhaustive DP may take when choosing a horizon
    max_horizon: int  # horizon cap when choosing one adaptively
    scaling_horizons: tuple[int, ...]
    scaling_halvings: int  # grid spacing halved this many times
    domains: tuple[str, ...] = ("tiger", "tiger-reset", "corridor", "light-dark", "two-box")
    # episodes per policy where each step renders and matches a stereo pair (two-box: ~0.05 s)
    rendering_episodes: int | None = None


PROFILES: dict[str, Profile] = {
    "tiny": Profile("tiny", repeats=1, slow_seconds=0.2, episodes=30, peer_budget=0.05,
                    pouct_sims=(10,), pouct_trials=2, peer_converge_max=10, core_horizons=3,
                    core_nomemo_budget=0.05,
                    core_largest_budget=0.05, exhaustive_budget=0.02, max_horizon=2,
                    scaling_horizons=(1, 2), scaling_halvings=1, domains=("tiger", "tiger-reset")),
    "quick": Profile("quick", repeats=3, slow_seconds=1.0, episodes=300, peer_budget=0.5,
                     pouct_sims=(10, 100, 1000), pouct_trials=10, peer_converge_max=100, core_horizons=10,
                     core_nomemo_budget=0.5, core_largest_budget=1.0, exhaustive_budget=0.3,
                     max_horizon=6, scaling_horizons=(1, 2, 4, 8, 16), scaling_halvings=2,
                     rendering_episodes=100),
    "full": Profile("full", repeats=5, slow_seconds=5.0, episodes=3000, peer_budget=60.0,
                    pouct_sims=(10, 100, 1000, 10000), pouct_trials=100,
                    peer_converge_max=400, core_horizons=10,
                    core_nomemo_budget=60.0, core_largest_budget=10.0, exhaustive_budget=5.0,
                    max_horizon=12, scaling_horizons=(1, 2, 4, 8, 16, 32, 64, 128, 256),
                    scaling_halvings=2),
}
