"""The point-based infinite-horizon solver: its bounds against optima computed independently.

The independent optimum: exact value iteration over alpha vectors for two
states (a vector is a line over ``p = P(state 1)``; each iteration keeps the
upper envelope of the backed-up lines, computed exactly by the convex-hull
trick), run until the tail :math:`\\gamma^k \\cdot` span is below 1e-9.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from strategies import POMDPSpec, pomdp_specs

from beliefplan.errors import InvalidProblem
from beliefplan.pomdp.arrays import SparseArrays
from beliefplan.pomdp.factored import Factored
from beliefplan.pomdp.pointbased import _Lower, solve
from beliefplan.pomdp.policy import simulate_policy
from beliefplan.pomdp.upper import Sawtooth, fast_informed_bound


# ----------------------------------------------------------------- the independent optimum
def _envelope(lines: np.ndarray) -> np.ndarray:
    """The lines (rows ``(v0, v1)``: value ``(1-p) v0 + p v1``) on the upper envelope over ``[0, 1]``."""
    slope = lines[:, 1] - lines[:, 0]
    order = np.lexsort((lines[:, 0], slope))  # by slope, then intercept
    kept: list[np.ndarray] = []
    for ln in lines[order]:
        # nearly the same slope (within 1e-12): the one with the larger intercept is above the other
        # less 1e-12 on [0, 1]; keep it (lexsort put the larger intercept later only for equal slopes)
        if kept and math.isclose(kept[-1][1] - kept[-1][0], ln[1] - ln[0], abs_tol=1e-12):
            if kept[-1][0] >= ln[0]:
                continue
            kept.pop()
        while len(kept) >= 2:
            a, b = kept[-2], kept[-1]
            # b is useless if the crossing of a and ln is left of the crossing of a and b
            sa, sb, sl = a[1] - a[0], b[1] - b[0], ln[1] - ln[0]
            if (ln[0] - a[0]) * (sb - sa) >= (b[0] - a[0]) * (sl - sa):
                kept.pop()
            else:
                break
        kept.append(ln)
    env = np.array(kept)
    # restrict to [0, 1]: a line is kept if it is the maximum somewhere in [0, 1]
    grid = np.linspace(0.0, 1.0, 1 + 2**12)
    keep = []
    for i in range(len(env)):
        # its interval on the envelope
        lo = -np.inf if i == 0 else _cross(env[i - 1], env[i])
        hi = np.inf if i == len(env) - 1 else _cross(env[i], env[i + 1])
        if hi >= 0.0 and lo <= 1.0 and hi >= lo:
            keep.append(i)
    del grid
    return env[keep]


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    sa, sb = a[1] - a[0], b[1] - b[0]
    return float((a[0] - b[0]) / (sb - sa))


def exact_bracket_2states(T, O, C, D, start, g, steps: int = 120,  # noqa: N803, E741
                          max_lines: int | None = None) -> tuple[float, float]:
    r"""An interval holding the optimal discounted reward at ``start`` of a two-state POMDP.

    Exact value iteration over lines from :math:`V_0 = 0` (rewards ``-C``,
    decisions ``-D``) for ``steps`` steps gives :math:`V_k`; what the steps
    after ``k`` can add lies in :math:`\gamma^k [R_{min}, R_{max}] / (1 - \gamma)`.
    Each step's lines are rounded to a grid of ``quantum`` (nearly equal lines
    would otherwise pile up: a discount of 0.5 once kept thousands whose slopes
    differed by 1e-11); that moves each :math:`V_k` by at most
    ``quantum / 2 / (1 - gamma)``, and the interval is widened by twice that and by 1e-8 of the
    value (the floating-point envelope's own error).
    ``max_lines``: inside a Hypothesis test, an example whose value function needs more lines is
    rejected (the reference's cross sums grow with the square of the lines: one example ran for
    hours), not counted.
    """
    quantum = 1e-9
    T, O, R = np.asarray(T, float), np.asarray(O, float), -np.asarray(C, float)  # noqa: E741
    dec = np.zeros((0, 2)) if D is None else -np.asarray(D, float)
    G = np.zeros((1, 2))
    for _ in range(steps):
        new = [dec] if len(dec) else []
        for a in range(len(R)):
            total = None
            for o in range(O.shape[2]):
                # projected vectors: T_a diag(O_a[:, o]) alpha, for each alpha in G
                proj = (T[a] @ (O[a][:, o][:, None] * G.T)).T
                proj = _envelope(proj) if len(proj) > 1 else proj
                total = (
                    proj
                    if total is None
                    else _envelope((total[:, None, :] + proj[None, :, :]).reshape(-1, 2))
                )
            new.append(R[a] + g * total)
        G = _envelope(np.unique(np.round(np.vstack(new) / quantum) * quantum, axis=0))
        if max_lines is not None:
            assume(len(G) <= max_lines)
    v = float((G @ np.asarray(start, float)).max())
    lo_r = min(float(R.min()), float(dec.min(initial=np.inf)) * (1 - g), 0.0)
    hi_r = max(float(R.max()), float(dec.max(initial=-np.inf)) * (1 - g), 0.0)
    tail = g**steps / (1 - g)
    # the envelope's merges of nearly parallel lines and its crossings in floating point leave
    # the iteration short of the optimum by up to about 1e-9 relative (18.954 came out as
    # 18.95399998 on a two-observation model): a relative slack of 1e-8 covers it
    rounding = quantum / (1 - g) + 1e-8 * max(1.0, abs(v))
    return v + tail * lo_r - rounding - 1e-9, v + tail * hi_r + rounding + 1e-9


def _arrays(spec) -> SparseArrays:
    return SparseArrays.from_dense(spec.T, spec.O, spec.C, spec.start, spec.discount, spec.D)


def test_exact_values_agree_with_the_finite_horizon_search():
    import beliefplan

    hear = [[0.85, 0.15], [0.15, 0.85]]
    half = [[0.5, 0.5], [0.5, 0.5]]
    tiger = beliefplan.make("tiger-reset")
    for h in (1, 3, 6):
        lo, hi = exact_bracket_2states(
            [np.eye(2), half, half],
            [hear, half, half],
            [[1.0, 1.0], [100.0, -10.0], [-10.0, 100.0]],
            None,
            [0.5, 0.5],
            0.95,
            steps=h,
        )
        v = beliefplan.plan(tiger, horizon=h).expected_reward
        g = 0.95**h / 0.05
        assert math.isclose(lo + 100 * g, v, abs_tol=1e-6) and math.isclose(hi - 10 * g, v, abs_tol=1e-6)


def test_tiger_bounds_meet_at_the_literature_value():
    hear = [[0.85, 0.15], [0.15, 0.85]]
    half = [[0.5, 0.5], [0.5, 0.5]]
    T, O, C = [np.eye(2), half, half], [hear, half, half], [[1.0, 1.0], [100.0, -10.0], [-10.0, 100.0]]  # noqa: E741
    sol = solve(SparseArrays.from_dense(T, O, C, [0.5, 0.5], 0.95), time_budget=30, target_gap=1e-3)
    assert sol.gap <= 1e-3
    assert sol.lower - 1e-3 <= 19.3713 <= sol.upper + 1e-3  # Cassandra's tiger.95 solution, 19.3713


def _bracket_check(spec, steps: int, trials: int, max_lines: int | None = None) -> None:
    lo, hi = exact_bracket_2states(spec.T, spec.O, spec.C, spec.D, spec.start, spec.discount, steps=steps,
                                   max_lines=max_lines)
    sol = solve(_arrays(spec), time_budget=5.0, target_gap=1e-6, max_trials=trials)
    assert sol.lower <= hi
    assert sol.upper >= lo


# value 5.852258674991129 (exact rational value iteration): the envelope above once merged two
# lines of nearly equal slope and put its interval 6e-10 below it
_NEAR_PARALLEL = POMDPSpec(
    T=(((0.0, 1.0), (1.0, 0.0)), ((1.0, 0.0), (0.0, 1.0))),
    O=(((0.0, 1.0), (0.0, 1.0)), ((0.9411233248004818, 0.05887667519951815), (0.0, 1.0))),
    C=((0.0, 0.0), (-4.0, 0.0)), start=(0.6666666666666666, 0.3333333333333333), D=None, discount=0.5,
)


_STAY = POMDPSpec(  # value 9.477 / (1 - 0.5) = 18.954 exactly; the reference gave 18.95399998
    T=(((1.0, 0.0), (0.0, 1.0)), ((1.0, 0.0), (0.0, 1.0))),
    O=(((0.46420581655480986, 0.5357941834451901), (0.4226703210649961, 0.5773296789350039)),
       ((0.0, 1.0), (0.0, 1.0))),
    C=((0.92, -9.477), (0.0, 0.0)), start=(0.0, 1.0), D=None, discount=0.5,
)


@settings(max_examples=6, suppress_health_check=[HealthCheck.filter_too_much])
@given(pomdp_specs(states=(2, 2), actions=(1, 2), observations=(1, 2), discount=0.5))
@example(spec=_NEAR_PARALLEL)
@example(spec=_STAY)
def test_bounds_bracket_the_exact_optimum(spec):
    _bracket_check(spec, steps=40, trials=8, max_lines=40)


@pytest.mark.slow
@settings(max_examples=30, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(pomdp_specs(states=(2, 2), actions=(1, 3), observations=(1, 3), discount=0.8))
def test_bounds_bracket_the_exact_optimum_long(spec):
    _bracket_check(spec, steps=120, trials=80, max_lines=40)


@settings(max_examples=10)
@given(pomdp_specs(states=(2, 3), actions=(1, 3), observations=(1, 3), discount=0.75))
def test_bounds_are_monotone_over_time(spec):
    sol = solve(_arrays(spec), time_budget=2.0, target_gap=1e-6, max_trials=8)
    h = np.array(sol.history)
    assert np.all(np.diff(h[:, 1]) >= 0) and np.all(np.diff(h[:, 2]) <= 0)
    assert np.all(h[:, 1] <= h[:, 2] + 1e-9)
    # the policy's value at the start is the lower bound reported
    assert math.isclose(sol.policy.value(spec.start), sol.lower, rel_tol=1e-9, abs_tol=1e-9)


def _earns(spec, seed, trials: int, episodes: int) -> None:
    sol = solve(_arrays(spec), time_budget=1.0, target_gap=1e-3, max_trials=trials)
    sim = simulate_policy(sol.policy, episodes=episodes, seed=seed)
    # one-sided: the simulated mean is not significantly below the guarantee (z > -4.5 over all examples)
    assert sim.mean + 4.5 * sim.stderr + sim.tail >= sol.lower - 1e-9


@settings(max_examples=6)
@given(pomdp_specs(states=(2, 3), actions=(2, 3), observations=(2, 3), discount=0.5), st.integers(0, 2**31))
def test_the_policy_earns_its_lower_bound(spec, seed):
    _earns(spec, seed, trials=5, episodes=400)


@pytest.mark.slow
@settings(max_examples=30)
@given(pomdp_specs(states=(2, 3), actions=(2, 3), observations=(2, 3), discount=0.7), st.integers(0, 2**31))
def test_the_policy_earns_its_lower_bound_long(spec, seed):
    _earns(spec, seed, trials=30, episodes=3000)


@settings(max_examples=40)
@given(st.integers(2, 6), st.integers(1, 30), st.integers(0, 2**31))
def test_pruning_never_changes_the_lower_bound(n, count, seed):
    rng = np.random.default_rng(seed)
    low = _Lower(n, cap=2)
    kept = []
    for i in range(count):
        v = rng.normal(size=n).round(1)  # rounding makes ties and dominated vectors common
        kept.append(v)
        low.add(v, i, 0.0)
    B = rng.dirichlet(np.ones(n), size=200)
    B[: min(n, 200)] = np.eye(n)[: min(n, 200)]
    assert np.allclose((B @ low.matrix).max(axis=1), (B @ np.array(kept).T).max(axis=1), atol=1e-12)
    assert low.m <= count


@settings(max_examples=40)
@given(st.integers(2, 5), st.integers(1, 25), st.integers(0, 2**31))
def test_sawtooth_pruning_never_changes_the_bound(n, count, seed):
    rng = np.random.default_rng(seed)
    c = rng.uniform(5, 10, size=n)
    pruned, full = Sawtooth(c), Sawtooth(c)
    for _ in range(count):
        b = rng.dirichlet(np.ones(n))
        if rng.random() < 0.3:
            b[rng.integers(n)] = 0.0
            b /= b.sum()
        v = float(c @ b) - rng.uniform(0, 3)
        pruned.add(b, v)
        full._B = np.vstack([full._B[: full.m], b, np.zeros((1, n))])  # the same points, none removed
        full._v = np.append(full._v[: full.m], [v, 0.0])
        full.m += 1
        full._pack()
    B = rng.dirichlet(np.ones(n), size=300).T
    assert np.allclose(pruned.values(B), full.values(B), atol=1e-9)
    assert len(pruned) <= count


@settings(max_examples=10)
@given(pomdp_specs(states=(2, 3), actions=(1, 3), observations=(1, 3), discount=0.9))
def test_fast_informed_bound_dominates_the_solver_upper_bound_start(spec):
    fm = Factored(_arrays(spec))
    fib = fast_informed_bound(fm)
    sol = solve(_arrays(spec), time_budget=1.0, target_gap=1e-6, max_trials=5)
    top = float((fib.Q @ np.asarray(spec.start)).max())
    assert sol.history[0][2] <= top + 1e-9
    assert sol.upper <= sol.history[0][2] + 1e-12


def _momdp(seed: int):
    """A random model whose observation reveals the next state's observed part ``x`` (2 values)."""
    rng = np.random.default_rng(seed)
    nx, ny, nz, na = 2, 2, 2, 2
    S = nx * ny
    T = rng.dirichlet(np.ones(S), size=(na, S))
    Oy = rng.dirichlet(np.ones(nz), size=(na, S))
    O = np.zeros((na, S, nx * nz))  # noqa: E741
    for s2 in range(S):
        x2 = s2 // ny
        O[:, s2, x2 * nz : (x2 + 1) * nz] = Oy[:, s2]
    C = rng.uniform(-5, 5, size=(na, S)).round(2)
    start = np.zeros(S)
    start[:ny] = 1.0 / ny
    return SparseArrays.from_dense(T, O, C, start, 0.8), np.arange(S) // ny


@pytest.mark.parametrize("seed", [1, 2])
def test_an_observed_part_gives_the_same_optimum(seed):
    arrays, observed = _momdp(seed)
    flat = solve(arrays, time_budget=5, target_gap=1e-3)
    split = solve(arrays, time_budget=5, target_gap=1e-3, observed=observed)
    assert split.policy.model.n_groups == 2
    assert flat.lower <= split.upper + 1e-9 and split.lower <= flat.upper + 1e-9


def test_options_are_checked_before_any_work():
    arrays = SparseArrays.from_dense([np.eye(2)], [np.eye(2)], [[1.0, 2.0]], [0.5, 0.5], 1.0)
    with pytest.raises(InvalidProblem, match="discount below 1"):
        solve(arrays)
    arrays = SparseArrays.from_dense([np.eye(2)], [np.eye(2)], [[1.0, 2.0]], [0.5, 0.5], 0.9)
    for bad in (
        dict(time_budget=-1),
        dict(target_gap=float("nan")),
        dict(max_trials=-2),
        dict(time_budget=None, target_gap=0.0),
        dict(blas_threads=0),
        dict(blas_threads=True),
    ):
        with pytest.raises(InvalidProblem):
            solve(arrays, **bad)


def test_an_episode_in_an_absorbing_state_still_takes_its_decision():
    # found by Hypothesis: no action moves or rewards, but the decision pays 1 in state 0
    eye = np.eye(3)
    obs = [[1.0, 0.0]] * 3
    arrays = SparseArrays.from_dense([eye, eye], [obs, obs], np.zeros((2, 3)), [1.0, 0.0, 0.0], 0.7,
                                     D=[[-1.0, 0.0, 0.0]])
    sol = solve(arrays, time_budget=1.0, target_gap=1e-6, max_trials=5)
    sim = simulate_policy(sol.policy, episodes=50, seed=1)
    assert sol.lower == pytest.approx(1.0) and sim.mean == pytest.approx(1.0)


@pytest.mark.parametrize("kernels", ["numpy", pytest.param("numba", marks=pytest.mark.slow)])
@pytest.mark.parametrize("sweeps", [True, False], ids=["sweeps", "no-sweeps"])
@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(spec=pomdp_specs(states=(2, 2), actions=(1, 2), observations=(1, 2), discount=0.5))
def test_both_kernels_with_and_without_sweeps_bracket_the_optimum(kernels, sweeps, spec):
    # max_lines: an example whose reference needs more lines is rejected (one ran for 242 s in the reference)
    lo, hi = exact_bracket_2states(spec.T, spec.O, spec.C, spec.D, spec.start, spec.discount, steps=40,
                                   max_lines=40)
    sol = solve(_arrays(spec), time_budget=5.0, target_gap=1e-6, max_trials=6, kernels=kernels, sweeps=sweeps)
    assert sol.stats.kernels == kernels
    assert sol.lower <= hi and sol.upper >= lo


def _controller_values(S, iters: int = 400, nodes=None, const=None) -> dict[int, np.ndarray]:
    """Every vector's controller value by plain iteration of its recursion, written out with dense arrays.

    ``nodes`` and ``const``: iterate only the ids ``nodes``, the other continuations held at their
    values in ``const`` (and ``nodes`` reaching a continuation in neither left out).
    """
    fm = S.fm
    T, O = fm.arrays.dense()  # noqa: N806, E741
    vals = {}
    live = {}
    for x, L in enumerate(S.lower):
        for r in range(L.m):
            live[int(L.ids[r])] = (x, r)
            vals[int(L.ids[r])] = L.V[r].copy()
    if nodes is not None:
        nodes = set(nodes)
        while True:  # leave out the nodes that reach a continuation neither iterated nor constant
            bad = {v for v in nodes for _bi, _c, ks in S.refs[v][2] for k in ks
                   if int(k) not in nodes and int(k) not in const}
            if not bad:
                break
            nodes -= bad
        live = {v: live[v] for v in nodes}
        vals = {**{k: np.asarray(v, dtype=float) for k, v in const.items()}, **{v: vals[v] for v in nodes}}
        fixed = set()
    else:
        fixed = {vid for vid in live if vid not in S.refs}
    for _ in range(iters):
        new = {}
        for vid, (x, _r) in live.items():
            if vid in fixed:
                new[vid] = vals[vid]
                continue
            _, a, refs = S.refs[vid]
            grp = fm.groups[x]
            v = fm.R[x][a].copy()
            for bi, cols, kids in refs:
                bt = fm.batches(x)[bi]
                g2 = fm.groups[bt.x2]
                for col, kid in zip(cols, kids):
                    o = int(bt.obs[col])
                    # the constants as they were (no alias since): the ids the copies were solved with
                    child = vals[int(kid)] if nodes is not None else vals[S._resolve(int(kid))]
                    v = v + fm.discount * T[a][np.ix_(grp, g2)] @ (O[a][g2, o] * child)
            new[vid] = v
        vals = new if nodes is None else {**vals, **new}
    return vals if nodes is None else {v: vals[v] for v in nodes}


@settings(max_examples=5, deadline=None)
@given(pomdp_specs(states=(2, 3), actions=(1, 2), observations=(1, 2), discount=0.6))
def test_controller_evaluation_raises_each_vector_to_its_controllers_value(spec):
    import time

    from beliefplan.pomdp.pointbased import SolverOptions, _Solver

    S = _Solver(_arrays(spec), SolverOptions(time_budget=5, max_trials=3, sweeps=False), time.perf_counter())
    S.run()
    before = {int(L.ids[r]): L.V[r].copy() for L in S.lower for r in range(L.m)}
    want = _controller_values(S)
    if not S.evaluate_controller():  # nothing to evaluate: no kept vector has continuations
        assert not any(int(L.ids[r]) in S.refs for L in S.lower for r in range(L.m))
        return
    for L in S.lower:
        for r in range(L.m):
            vid = int(L.ids[r])
            assert np.all(L.V[r] >= before[vid] - 1e-12)  # never lowers a vector
            assert np.allclose(L.V[r], np.maximum(before[vid], want[vid]), atol=1e-7)


@settings(max_examples=10, deadline=None)
@given(pomdp_specs(states=(2, 3), actions=(2, 3), observations=(2, 3), discount=0.6), st.integers(0, 2**31))
def test_pruning_at_sampled_beliefs_keeps_the_bound_there_and_the_policy_sound(spec, seed):
    import time

    from beliefplan.pomdp.pointbased import SolverOptions, _Solver

    S = _Solver(_arrays(spec), SolverOptions(time_budget=5, max_trials=6, prune=False), time.perf_counter())
    sol = S.run()
    before = [S.lower_value(x, b) for x, b in S.node_xb]
    S.prune_lower()
    after = [S.lower_value(x, b) for x, b in S.node_xb]
    assert np.allclose(before, after, atol=1e-12)
    assert all(L.m > 0 for L in S.lower)  # no group is left without a lower bound
    live = {int(L.ids[r]) for L in S.lower for r in range(L.m)}
    for vid in live:  # closed under continuations
        for _bi, _cols, kids in S.refs.get(vid, (0, 0, []))[2]:
            assert all(S._resolve(int(k)) in live for k in kids)
    from beliefplan.pomdp.policy import AlphaPolicy

    pol = AlphaPolicy([L.matrix.copy() for L in S.lower], [L.act[: L.m].copy() for L in S.lower], S.fm)
    assert math.isclose(pol.value(spec.start), sol.lower, rel_tol=1e-9, abs_tol=1e-9)
    sim = simulate_policy(pol, episodes=600, seed=seed)
    assert sim.mean + 4.5 * sim.stderr + sim.tail >= sol.lower - 1e-9


def test_without_numba_the_numpy_twins_run(monkeypatch):
    import sys
    import time

    import beliefplan.pomdp as pomdp_pkg
    from beliefplan.pomdp import pointbased
    from beliefplan.pomdp.pointbased import SolverOptions, _Solver

    # numba cannot be imported: neither can the compiled kernels
    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.delitem(sys.modules, "beliefplan.pomdp.kernels", raising=False)
    monkeypatch.delattr(pomdp_pkg, "kernels", raising=False)
    assert pointbased._compiled() is None
    hear = [[0.85, 0.15], [0.15, 0.85]]
    half = [[0.5, 0.5], [0.5, 0.5]]
    eye, reset = np.eye(2), np.full((2, 2), 0.5)
    arrays = SparseArrays.from_dense([eye, reset, reset], [hear, half, half],
                                     [[1.0, 1.0], [-10.0, 100.0], [100.0, -10.0]], [0.5, 0.5], 0.95)
    sol = solve(arrays, time_budget=5.0, target_gap=1e-3, kernels="auto")
    assert sol.stats.kernels == "numpy" and sol.upper - sol.lower <= 1e-3
    # the switch 'auto' makes after a while keeps the numpy twins
    S = _Solver(arrays, SolverOptions(time_budget=5, max_trials=1), time.perf_counter())  # noqa: N806
    S.use_compiled()
    assert S.kernels == "numpy"
    with pytest.raises(InvalidProblem, match="numba"):
        solve(arrays, time_budget=1.0, kernels="numba")


def _improved(spec, trials: int):
    """A solver after ``trials`` trials without policy improvement, then one improvement step."""
    import time

    from beliefplan.pomdp.pointbased import SolverOptions, _Solver

    S = _Solver(_arrays(spec), SolverOptions(time_budget=5, max_trials=trials, improve=False),  # noqa: N806
                time.perf_counter())
    S.run()
    S.evaluate_controller()
    return S


# found by Hypothesis: a copy continues with a kept vector whose own continuation another copy
# replaced, so the kept vector's controller is worth more than its value when the copy was solved
_TRANSITIVE = POMDPSpec(
    T=(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
       ((0.5159439764328906, 0.3464778541526694, 0.13757816941444004),
        (0.5047285091913718, 0.4952714908086282, 0.0), (0.058328261310610675, 0.9416717386893894, 0.0)),
       ((0.5016009716241581, 0.07386551838357072, 0.4245335099922712),
        (0.602196245129295, 0.0, 0.3978037548707049), (0.0, 1.0, 0.0))),
    O=(((1.0, 0.0), (0.0, 1.0), (0.7845881595881595, 0.2154118404118404)),
       ((0.5370569280343717, 0.4629430719656284), (1.0, 0.0), (1.0, 0.0)),
       ((0.7864263803680981, 0.2135736196319018), (1.0, 0.0), (1.0, 0.0))),
    C=((0.0, 0.811, 0.0), (0.0, 0.0, 3.853), (-3.106, 0.0, 6.136)), start=(0.0, 1.0, 0.0), D=None,
    discount=0.6,
)


@settings(max_examples=3, deadline=None)
@given(pomdp_specs(states=(2, 3), actions=(1, 3), observations=(1, 3), discount=0.6), st.integers(0, 2**31))
@example(spec=_TRANSITIVE, seed=0)
def test_policy_improvement_adds_controller_values_and_never_lowers_the_bound(spec, seed):
    _improvement_check(spec, seed)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(pomdp_specs(states=(2, 3), actions=(1, 3), observations=(1, 3), discount=0.6), st.integers(0, 2**31))
def test_policy_improvement_adds_controller_values_and_never_lowers_the_bound_long(spec, seed):
    _improvement_check(spec, seed)


def _improvement_check(spec, seed) -> None:
    S = _improved(spec, trials=3)  # noqa: N806
    rng = np.random.default_rng(seed)
    probes = {x: np.vstack([rng.dirichlet(np.ones(S.fm.size(x)), size=20), np.eye(S.fm.size(x))])
              for x in range(S.fm.n_groups)}
    before = {x: (P @ S.lower[x].V[: S.lower[x].m].T).max(axis=1) for x, P in probes.items()}
    start_before = sum(p * S.lower_value(x, b) for x, p, b in S.root)
    snap = {int(L.ids[r]): L.V[r].copy() for L in S.lower for r in range(L.m)}
    first_new = S.n_ids
    S.improve_controller()
    for x, P in probes.items():  # V_L falls nowhere
        assert np.all((P @ S.lower[x].V[: S.lower[x].m].T).max(axis=1) >= before[x] - 1e-12)
    assert sum(p * S.lower_value(x, b) for x, p, b in S.root) >= start_before - 1e-12
    # each node's value, by iterating its recursion on the dense model (0.6^90 < 1e-19 of the span)
    want = _controller_values(S, iters=90)
    live = {int(L.ids[r]) for L in S.lower for r in range(L.m)}
    for L in S.lower:
        for r in range(L.m):
            vid = int(L.ids[r])
            assert np.all(L.V[r] <= want[vid] + 1e-7)  # at most what executing its controller earns
            kids = [int(k) for _bi, _c, ks in S.refs.get(vid, (0, 0, []))[2] for k in ks]
            assert all(S._resolve(k) in live for k in kids)  # closed under continuations
    # the copies are solved exactly: their recursion, the vectors kept before as the constants they
    # were, iterated on the dense model (copies that lead to a copy merged away are left out)
    copies = {vid for vid in S.refs if vid >= first_new}
    exact = _controller_values(S, iters=90, nodes=copies, const=snap)
    where = {int(L.ids[r]): (x, r) for x, L in enumerate(S.lower) for r in range(L.m)}
    for vid, v in exact.items():
        x, r = where[vid]
        assert np.allclose(S.lower[x].V[r], v, atol=1e-7)


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(pomdp_specs(states=(2, 2), actions=(1, 2), observations=(1, 2), discount=0.5))
@example(spec=_NEAR_PARALLEL)
@example(spec=_STAY)
def test_policy_improvement_keeps_the_bounds_around_the_exact_optimum(spec):
    lo, hi = exact_bracket_2states(spec.T, spec.O, spec.C, spec.D, spec.start, spec.discount, steps=40,
                                   max_lines=40)
    S = _improved(spec, trials=4)  # noqa: N806
    S.improve_controller()
    assert sum(p * S.lower_value(x, b) for x, p, b in S.root) <= hi
    sol = solve(_arrays(spec), time_budget=5.0, target_gap=1e-6, max_trials=6, improve=True)
    assert sol.lower <= hi and sol.upper >= lo


def _tiger() -> SparseArrays:
    hear = [[0.85, 0.15], [0.15, 0.85]]
    half = [[0.5, 0.5], [0.5, 0.5]]
    T, O, C = [np.eye(2), half, half], [hear, half, half], [[1.0, 1.0], [100.0, -10.0], [-10.0, 100.0]]  # noqa: E741
    return SparseArrays.from_dense(T, O, C, [0.5, 0.5], 0.95)


def test_policy_improvement_closes_tigers_listening_cycle():
    # without it, each trial's vectors continue with the last trial's: the gap closes about 8x a trial
    # (Tiger at 0.95 then needs about 8 trials for 1e-4); re-pointing closes the cycle at once
    sol = solve(_tiger(), time_budget=5.0, target_gap=1e-4, max_trials=3)
    assert sol.gap <= 1e-4
    assert abs(sol.lower - 19.3713) <= 1e-4  # Cassandra's tiger.95 solution, 19.3713
    off = solve(_tiger(), time_budget=5.0, target_gap=1e-4, max_trials=3, improve=False)
    assert off.gap > 1e-3


@pytest.mark.parametrize("seed", [3, 4])
def test_pruning_leaves_every_group_a_vector(seed, monkeypatch):
    # group 1 is never reached from the start (nothing leaves group 0) and, with no corner backups,
    # holds no backed-up belief: pruning once emptied it, and a later visit saw a lower bound of -inf
    import time

    from beliefplan.pomdp import pointbased
    from beliefplan.pomdp.pointbased import SolverOptions, _Solver

    monkeypatch.setattr(pointbased, "CORNER_MAX_STATES", 0)
    rng = np.random.default_rng(seed)
    T = np.zeros((2, 4, 4))  # noqa: N806
    for a in range(2):
        T[a, :2, :2] = rng.dirichlet(np.ones(2), size=2)
        T[a, 2:, 2:] = rng.dirichlet(np.ones(2), size=2)
    O = np.zeros((2, 4, 4))  # noqa: E741
    O[:, :2, :2] = rng.dirichlet(np.ones(2), size=(2, 2))
    O[:, 2:, 2:] = rng.dirichlet(np.ones(2), size=(2, 2))
    arrays = SparseArrays.from_dense(T, O, rng.uniform(-5, 5, size=(2, 4)), [0.5, 0.5, 0.0, 0.0], 0.8)
    S = _Solver(arrays, SolverOptions(time_budget=5, max_trials=4, prune=False), time.perf_counter(),  # noqa: N806
                observed=np.array([0, 0, 1, 1]))
    S.run()
    S.prune_lower()
    assert all(L.m > 0 for L in S.lower)
    assert np.isfinite(S.lower_value(1, np.array([0.5, 0.5])))


@settings(max_examples=5, deadline=None)
@given(pomdp_specs(states=(2, 3), actions=(1, 3), observations=(1, 3), discount=0.7))
def test_the_blas_threads_change_no_bound(spec):
    one = solve(_arrays(spec), time_budget=5.0, target_gap=1e-6, max_trials=4, blas_threads=1)
    free = solve(_arrays(spec), time_budget=5.0, target_gap=1e-6, max_trials=4, blas_threads=None)
    assert math.isclose(one.lower, free.lower, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(one.upper, free.upper, rel_tol=1e-9, abs_tol=1e-9)
