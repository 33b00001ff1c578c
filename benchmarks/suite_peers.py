"""Peers on identical problems: pomdp-py on the classic Tiger (tiger-reset).

The problem: Kaelbling, Littman & Cassandra's Tiger with rewards (listen -1,
the right door +10, the tiger's door -100), listening accuracy 0.85, the
tiger placed anew at random after a door is opened, discount 0.95.  It is
built once for beliefplan (``make("tiger-reset")``) and once for pomdp-py, with
our own small pomdp-py model classes (listening leaves the state unchanged
exactly; opening resets it uniformly).

Compared, side by side in the same run:

* pomdp-py's exact finite-horizon value (``pomdp_py.value``: the recursive
  belief-tree expansion) against beliefplan's exact planner, horizons 1 up to
  where one pomdp-py call is predicted to exceed the budget (60 s in the full
  suite): both values, their difference, seconds and the time ratio;
* pomdp-py's ``ValueIteration`` (policy-tree enumeration): its value (the best
  policy tree at the uniform belief, exactly as its ``plan`` picks it) and time;
* a third, independent computation written here from the definition: a DP
  over Tiger's sufficient statistic (the count of growls heard on each side
  since the last reset), which also gives the infinite-horizon optimum (about
  19.37 in the literature);
* pomdp-py's ``POUCT`` at several simulation counts: how often it chooses the
  optimal first action (listen) at the uniform belief, the exact value of the
  action it chose, its own value estimate and the time per decision.
"""

from __future__ import annotations

import random
import statistics
import time
from typing import Any

import numpy as np

import beliefplan
from benchmarks.runner import Context, measure, paired_ratio

NAME = "peers"
TITLE = "Peers: pomdp-py on the classic Tiger (tiger-reset)"

GAMMA = 0.95
ACC = 0.85
LITERATURE_INFINITE = 19.371  # Tiger at discount 0.95 (e.g. Cassandra's tiger.95 solutions)
ACTIONS = ("listen", "open-left", "open-right")


# -------------------------------------------------- independent reference
def reference_values(horizon: int, discounts: Any = None) -> list[float]:
    """Exact optimal values at the uniform belief for horizons 0..``horizon``.

    An independent computation, written here from the definition and sharing no
    code with beliefplan or pomdp-py.  It uses Tiger's sufficient statistic: since
    the last door was opened, the belief depends only on ``n``, the number of
    "hear-left" minus "hear-right", ``P(left | n) = 1 / (1 + r**n)`` with
    ``r = (1 - 0.85) / 0.85``; the DP runs over the integers ``n`` with numpy.
    ``discounts(d)`` is the factor applied to the future at depth ``d`` (the
    root is depth 1); the default is the constant 0.95.
    """
    if discounts is None:
        return _count_dp(horizon, [GAMMA] * horizon)
    out = [0.0]
    for h in range(1, horizon + 1):
        out.append(_count_dp(h, [discounts(d) for d in range(1, h + 1)])[-1])
    return out


def _count_dp(horizon: int, factors: list[float]) -> list[float]:
    """Values at n = 0 for horizons 0..horizon; ``factors[d-1]`` discounts depth d's future.

    With the constant default every horizon comes out of one sweep (the last
    ``h`` depths of a longer problem are the ``h``-horizon problem).
    """
    n = np.arange(-horizon - 1, horizon + 2)
    r = (1.0 - ACC) / ACC
    with np.errstate(over="ignore"):
        p_left = 1.0 / (1.0 + np.power(r, n.astype(float)))
    p_hear_left = p_left * ACC + (1.0 - p_left) * (1.0 - ACC)
    open_left = p_left * -100.0 + (1.0 - p_left) * 10.0
    open_right = p_left * 10.0 + (1.0 - p_left) * -100.0
    zero = horizon + 1  # index of n = 0
    v = np.zeros(n.size)
    values = [0.0]
    constant = len(set(factors)) <= 1
    for step in range(horizon):
        g = factors[-1 - step]  # bottom-up: the deepest level first
        nxt_left = np.roll(v, -1)  # V(n + 1)
        nxt_right = np.roll(v, 1)  # V(n - 1)
        listen = -1.0 + g * (p_hear_left * nxt_left + (1.0 - p_hear_left) * nxt_right)
        v = np.maximum(listen, np.maximum(open_left, open_right) + g * v[zero])
        v[0] = v[-1] = np.nan  # the edges are never reached from n = 0 within the horizon
        if constant:
            values.append(float(v[zero]))
    return values if constant else [*([np.nan] * horizon), float(v[zero])]


# ------------------------------------------------------------ pomdp-py model
def _pomdp_py_tiger() -> dict[str, Any]:
    import pomdp_py

    S = [pomdp_py.SimpleState(s) for s in ("tiger-left", "tiger-right")]
    A = [pomdp_py.SimpleAction(a) for a in ACTIONS]
    Z = [pomdp_py.SimpleObservation(o) for o in ("hear-left", "hear-right")]
    side = {S[0]: 0, S[1]: 1}
    heard = {Z[0]: 0, Z[1]: 1}

    class Transition(pomdp_py.TransitionModel):
        def probability(self, next_state: Any, state: Any, action: Any) -> float:
            if action.name == "listen":
                return 1.0 if next_state == state else 0.0
            return 0.5

        def sample(self, state: Any, action: Any) -> Any:
            return state if action.name == "listen" else random.choice(S)

        def get_all_states(self) -> list[Any]:
            return list(S)  # a list: ValueIteration indexes it

    class Observation(pomdp_py.ObservationModel):
        def probability(self, observation: Any, next_state: Any, action: Any) -> float:
            if action.name != "listen":
                return 0.5
            return ACC if heard[observation] == side[next_state] else 1.0 - ACC

        def sample(self, next_state: Any, action: Any) -> Any:
            if action.name != "listen":
                return random.choice(Z)
            right = random.random() < ACC
            return Z[side[next_state]] if right else Z[1 - side[next_state]]

        def get_all_observations(self) -> list[Any]:
            return list(Z)

    class Reward(pomdp_py.RewardModel):
        def sample(self, state: Any, action: Any, next_state: Any) -> float:
            if action.name == "listen":
                return -1.0
            tiger_behind = (action.name == "open-left") == (side[state] == 0)
            return -100.0 if tiger_behind else 10.0

    class Policy(pomdp_py.RolloutPolicy):
        def sample(self, state: Any) -> Any:
            return random.choice(A)

        def rollout(self, state: Any, history: Any = None) -> Any:
            return random.choice(A)

        def get_all_actions(self, state: Any = None, history: Any = None) -> list[Any]:
            return list(A)

    models = {"T": Transition(), "O": Observation(), "R": Reward(), "pi": Policy()}

    def belief() -> Any:
        return pomdp_py.Histogram({S[0]: 0.5, S[1]: 0.5})

    def agent() -> Any:
        return pomdp_py.Agent(belief(), models["pi"], models["T"], models["O"], models["R"])

    return {"S": S, "A": A, "Z": Z, "belief": belief, "agent": agent, **models, "pomdp_py": pomdp_py}


def _vi_value(pp: dict[str, Any], h: int) -> float:
    """The value of the policy tree pomdp-py's ValueIteration.plan picks at the uniform belief."""
    vi = pp["pomdp_py"].ValueIteration(horizon=h, discount_factor=GAMMA)
    ag = pp["agent"]()
    trees = vi._build_policy_trees(1, ag)
    b = ag.cur_belief
    return max(sum(b[s] * t.values[s] for s in ag.all_states) for t in trees)


# ------------------------------------------------------------------ suite
def run(ctx: Context) -> dict[str, Any]:
    prof = ctx.profile
    try:
        pp = _pomdp_py_tiger()
    except ImportError as exc:
        msg = (f"pomdp-py is not installed ({exc}); install the optional extra with "
               "`pip install -e .[peers]` to compare against it")
        ctx.log(f"[peers] skipped: {msg}")
        return {"skipped": msg, "tables": [], "notes": []}
    pomdp_py = pp["pomdp_py"]
    problem = beliefplan.make("tiger-reset")
    budget = prof.peer_budget

    # ---- exact values: pomdp_py.value vs beliefplan vs the alpha-vector reference
    rows, data, times_pp = [], [], []
    h = 0
    stopped = None
    while True:
        h += 1
        growth = min(max(times_pp[-1] / times_pp[-2], 4.0), 12.0) if len(times_pp) >= 2 else 8.0
        predicted = times_pp[-1] * growth if times_pp else 0.0
        if predicted > budget:
            stopped = (h, predicted)
            break
        b0 = pp["belief"]()
        fns = {
            "pomdp-py": lambda h=h, b0=b0: pomdp_py.value(
                b0, pp["S"], pp["A"], pp["Z"], pp["T"], pp["O"], pp["R"], GAMMA, horizon=h),
            "beliefplan": lambda h=h: beliefplan.plan(problem, horizon=h),
        }
        t = measure(fns, repeats=prof.repeats, slow_seconds=prof.slow_seconds)
        times_pp.append(t["pomdp-py"].median)
        v_pp = float(t["pomdp-py"].result)
        v_bp = float(t["beliefplan"].result.expected_reward)
        ratio = paired_ratio(t["pomdp-py"], t["beliefplan"])
        data.append({"horizon": h, "pomdp_py_value": v_pp, "beliefplan_value": v_bp,
                     "pomdp_py": t["pomdp-py"].as_dict(), "beliefplan": t["beliefplan"].as_dict(),
                     "ratio": ratio})
        ctx.log(f"[peers] value h={h}: pomdp-py {t['pomdp-py'].median:.4f} s, "
                f"beliefplan {t['beliefplan'].median:.4f} s")
    ref = reference_values(1500)  # every horizon 0..1500 in one sweep
    for d in data:
        d["reference_value"] = ref[d["horizon"]]
        d["agree_1e-6"] = abs(d["pomdp_py_value"] - d["beliefplan_value"]) <= 1e-6
        rows.append([d["horizon"], d["beliefplan_value"], d["pomdp_py_value"], d["reference_value"],
                     abs(d["pomdp_py_value"] - d["beliefplan_value"]), d["agree_1e-6"],
                     d["beliefplan"]["median_s"], d["pomdp_py"]["median_s"],
                     f"{d['pomdp_py']['min_s']:.3g}-{d['pomdp_py']['max_s']:.3g} "
                     f"(n={len(d['pomdp_py']['samples_s'])})",
                     d["ratio"][0], f"{d['ratio'][1]:.3g}-{d['ratio'][2]:.3g}"])
    value_table = {
        "title": "Exact finite-horizon value at the uniform belief: beliefplan vs pomdp_py.value",
        "columns": ["h", "beliefplan", "pomdp-py", "independent DP", "|diff|", "agree 1e-6",
                    "beliefplan s", "pomdp-py s", "pomdp-py spread", "time ratio (pomdp-py / beliefplan)",
                    "ratio spread"],
        "rows": rows,
        "note": (f"pomdp-py stops at horizon {stopped[0] - 1}: horizon {stopped[0]} was predicted to "
                 f"take {stopped[1]:.0f} s per call (budget {budget:g} s)." if stopped else None),
    }

    # ---- ValueIteration (policy trees)
    vi_rows, vi_data = [], []
    n_trees, t_prev = 3, None
    ref_pp = reference_values(6, discounts=lambda d: float(np.float32(GAMMA)) ** d)
    for hv in range(1, 10):
        count = 3 if hv == 1 else None
        if hv > 1:
            n_trees = 3 * n_trees**2  # |A| * (trees one level down)^|Z|
            count = n_trees
        if t_prev is not None and t_prev[1] > 0 and t_prev[0] * count / t_prev[1] > budget:
            vi_note = (f"ValueIteration stops at horizon {hv - 1}: horizon {hv} has {count:,} policy "
                       f"trees, predicted {t_prev[0] * count / t_prev[1]:.3g} s (budget {budget:g} s).")
            break
        ag = pp["agent"]()
        vi = pomdp_py.ValueIteration(horizon=hv, discount_factor=GAMMA)
        tm = measure({"vi": lambda vi=vi, ag=ag: vi.plan(ag)}, repeats=prof.repeats,
                     slow_seconds=prof.slow_seconds, memory=False)["vi"]
        v = _vi_value(pp, hv)
        exact = ref[hv]
        t_prev = (tm.median, count)
        vi_data.append({"horizon": hv, "trees": count, "value": v, "exact": exact,
                        "compounded_discount_value": ref_pp[hv] if hv < len(ref_pp) else None,
                        "action": str(tm.result), **tm.as_dict()})
        vi_rows.append([hv, count, v, exact, v - exact,
                        ref_pp[hv] if hv < len(ref_pp) else None, str(tm.result), tm.median])
        ctx.log(f"[peers] ValueIteration h={hv}: {tm.median:.4f} s, value {v:.6f} (exact {exact:.6f})")
    else:  # pragma: no cover
        vi_note = ""
    vi_table = {
        "title": "pomdp-py ValueIteration (policy-tree enumeration) vs the exact value",
        "columns": ["h", "policy trees", "ValueIteration value", "exact (independent DP)", "difference",
                    "exact with discount 0.95^d at depth d (float32)", "chosen action", "seconds"],
        "rows": vi_rows,
        "note": vi_note,
    }

    # ---- POUCT
    v_inf = ref[-1]
    q_exact = {"listen": v_inf, "open-left": -45.0 + GAMMA * v_inf, "open-right": -45.0 + GAMMA * v_inf}
    # Q*(listen) = V*(b0) since listening is optimal at the uniform belief
    pouct_rows, pouct_data = [], []
    for sims in prof.pouct_sims:
        chosen, est, secs = [], [], []
        for trial in range(prof.pouct_trials):
            random.seed(ctx.seed + 7919 * trial + sims)  # pomdp-py draws from the global generator
            ag = pp["agent"]()
            planner = pomdp_py.POUCT(max_depth=20, discount_factor=GAMMA, num_sims=sims,
                                     planning_time=-1.0, exploration_const=50.0,
                                     rollout_policy=pp["pi"])
            if trial == 0:  # warm-up
                planner.plan(ag)
                ag = pp["agent"]()
                planner = pomdp_py.POUCT(max_depth=20, discount_factor=GAMMA, num_sims=sims,
                                         planning_time=-1.0, exploration_const=50.0,
                                         rollout_policy=pp["pi"])
            t0 = time.perf_counter()
            a = planner.plan(ag)
            secs.append(time.perf_counter() - t0)
            chosen.append(a.name)
            est.append(float(ag.tree[a].value))
        correct = sum(c == "listen" for c in chosen) / len(chosen)
        qv = statistics.mean(q_exact[c] for c in chosen)
        pouct_data.append({"sims": sims, "trials": len(chosen), "correct": correct,
                           "mean_exact_q": qv, "mean_estimate": statistics.mean(est),
                           "median_s": statistics.median(secs), "choices": chosen})
        pouct_rows.append([sims, len(chosen), correct, qv, statistics.mean(est),
                           statistics.median(secs), f"{min(secs):.3g}-{max(secs):.3g}"])
        ctx.log(f"[peers] POUCT {sims} sims: listen {correct:.0%}, {statistics.median(secs):.4f} s")
    # beliefplan's answer for the same decision, at a long horizon
    t_bp = measure({"bp": lambda: beliefplan.plan(problem, horizon=prof.peer_converge_max)}, repeats=1,
                   slow_seconds=prof.slow_seconds, memory=False)["bp"]
    listens = 1.0 if t_bp.result.first_action.name == "listen" else 0.0
    pouct_rows.append([f"beliefplan h={prof.peer_converge_max} (exact)", 1, listens,
                       q_exact[t_bp.result.first_action.name], t_bp.result.expected_reward,
                       t_bp.median, "—"])
    pouct_table = {
        "title": "pomdp-py POUCT at the uniform belief (max_depth 20, exploration 50, random rollouts)",
        "columns": ["simulations", "trials", "chose listen (optimal)", "exact Q of chosen action",
                    "POUCT's own estimate", "s per decision", "spread"],
        "rows": pouct_rows,
        "note": (f"Exact infinite-horizon Q-values at the uniform belief: listen {q_exact['listen']:.4f}, "
                 f"open a door {q_exact['open-left']:.4f}."),
    }

    # ---- convergence to the literature value
    conv_h = [h for h in (1, 2, 5, 10, 20, 50, 100, 200, 400) if h <= prof.peer_converge_max]
    conv_rows, conv = [], []
    ref_long = ref
    for hc in conv_h:
        r = beliefplan.plan(problem, horizon=hc)
        conv.append(r.expected_reward)
        conv_rows.append([hc, r.expected_reward, ref_long[hc], LITERATURE_INFINITE - r.expected_reward,
                          r.stats.seconds])
    conv_table = {
        "title": "beliefplan's finite-horizon values approach the infinite-horizon optimum "
                 f"({LITERATURE_INFINITE})",
        "columns": ["h", "beliefplan", "independent DP", "gap to 19.371", "seconds"],
        "rows": conv_rows,
        "note": f"The independent DP to horizon 1500 gives {v_inf:.6f}.",
    }

    notes = []
    if data:
        last = data[-1]
        notes.append(
            f"At the largest common horizon, **h = {last['horizon']}**: beliefplan "
            f"{last['beliefplan_value']:.9f}, pomdp-py {last['pomdp_py_value']:.9f} "
            f"(|diff| {abs(last['beliefplan_value'] - last['pomdp_py_value']):.2g}); beliefplan is "
            f"**{last['ratio'][0]:.0f}x** faster (spread {last['ratio'][1]:.0f}-{last['ratio'][2]:.0f}x)."
        )
        bad = [d["horizon"] for d in data if not d["agree_1e-6"]]
        notes.append("pomdp_py.value and beliefplan agree to 1e-6 at every horizon." if not bad else
                     f"pomdp_py.value and beliefplan disagree at horizons {bad}.")
    wrong = [d for d in vi_data if abs(d["value"] - d["exact"]) > 1e-6]
    if wrong:
        w = wrong[0]
        notes.append(
            f"pomdp-py's ValueIteration disagrees from horizon {w['horizon']} on "
            f"({w['value']:.6f} against {w['exact']:.6f}). The independent growl-count DP "
            "sides with beliefplan and pomdp_py.value; the same computation with the future at depth "
            "d discounted by 0.95^d (in float32) instead of 0.95 reproduces ValueIteration's numbers "
            "(last column), so ValueIteration compounds the discount (0.95^1 * 0.95^2 * ...) "
            "instead of applying 0.95 per step.")
    return {"tables": [value_table, vi_table, pouct_table, conv_table], "notes": notes,
            "plots": [{
                "id": "tiger-time", "title": "Tiger (tiger-reset): seconds per exact solve",
                "xlabel": "horizon", "ylabel": "seconds", "logy": True,
                "series": [
                    {"label": "pomdp_py.value", "x": [d["horizon"] for d in data],
                     "y": [d["pomdp_py"]["median_s"] for d in data]},
                    {"label": "beliefplan.plan", "x": [d["horizon"] for d in data],
                     "y": [d["beliefplan"]["median_s"] for d in data]},
                ]}, {
                "id": "tiger-convergence", "title": "beliefplan value vs horizon (tiger-reset)",
                "xlabel": "horizon", "ylabel": "value at the uniform belief", "logx": True,
                "series": [{"label": "beliefplan", "x": conv_h, "y": conv}],
                "hlines": [{"y": LITERATURE_INFINITE, "label": "infinite-horizon optimum 19.371"}]}],
            "data": {"values": data, "value_iteration": vi_data, "pouct": pouct_data,
                     "convergence": dict(zip(conv_h, conv)), "infinite_horizon": v_inf}}
