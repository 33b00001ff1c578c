"""The ``beliefplan`` command line.

::

    beliefplan domains
    beliefplan plan DOMAIN|FILE.pomdp [--horizon H] [--prune EPS] [--no-memo] [--[no-]hill-climb]
                    [--no-bnb] [--time-budget S] [--node-budget N] [--param key=value ...]
                    [--scenario FILE.toml] [--json] [--plot FILE] [--expand] [--graph FILE]
    beliefplan simulate DOMAIN|FILE.pomdp --episodes N --seed S [planner options] [--json]
                    [--decompose | --baseline optimistic|hindsight|pessimistic|monolithic]
    beliefplan evaluate DOMAIN|FILE.pomdp PLAN.json [--param key=value ...] [--scenario FILE.toml]
                    [--json]

``plan`` prints, writes as JSON and draws the compressed plan (equivalent
sibling branches merged, :meth:`Plan.compress`) unless ``--expand`` asks for
every outcome as searched; ``--graph`` writes the policy graph
(:meth:`Plan.policy_graph`) as DOT (``.dot``, ``.gv``) or as a picture
(``.png``, ``.svg``, ``.pdf``).  ``evaluate`` reads a plan written by
``plan --json`` and prints the exact expected cost of following it on the
problem the options build (:func:`beliefplan.evaluate`), which may differ
from the one it was made for.

Sub-commands of plug-ins (such as ``stereo-match``) come from the entry-point
group ``beliefplan.commands``: each entry is a callable ``add_command(subparsers)``
that adds its parser (named as the entry point) and sets ``func`` to a handler
returning the exit code.  A plug-in is imported only when its sub-command is
the one given (so ``beliefplan domains`` or ``plan tiger`` never pay for OpenCV
or the two-box model); ``beliefplan --help`` lists the plug-ins by name.

``--decompose`` plans a problem whose belief is a product of independent
factors one factor at a time (:func:`beliefplan.decompose.plan_decomposed`);
the plan is made as it is reached, so ``plan`` shows it to ``--depth``
decisions (default 2) and writes JSON to that depth.  ``simulate --baseline``
runs one of the policies of :mod:`beliefplan.decompose.baselines` instead.

``FILE.pomdp`` (and APPL's ``FILE.pomdpx``) is recognized by its suffix in any
case (``.POMDP``, as in Cassandra's own collection, ``.Pomdp``, ...).

Every error prints one line on stderr and exits with status 2 (set
``BELIEFPLAN_DEBUG=1`` for the traceback).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Collection, Sequence
from typing import TYPE_CHECKING, Any, NoReturn

from . import progress
from .errors import BeliefPlanError
from .interfaces import Problem
from .jsonsafe import dumps
from .planner import plan as run_plan
from .plotting import write_atomically
from .registry import make, registry
from .simulate import simulate

if TYPE_CHECKING:  # importlib.metadata is imported when the plug-ins are first looked up
    from importlib.metadata import EntryPoint

__all__ = ["main", "build_parser", "parse_param", "write_atomically", "is_pomdp_path", "check_plot_path",
           "check_graph_path", "error_message", "Terminated"]

COMMAND_GROUP = "beliefplan.commands"

#: The suffix of Cassandra's POMDP files, compared without regard to case.
POMDP_SUFFIX = ".pomdp"
#: The file suffixes handed to the ``pomdp-file`` domain: Cassandra's format and APPL's factored XML.
POMDP_SUFFIXES = (".pomdp", ".pomdpx")

_BUILTIN_COMMANDS = ("domains", "plan", "simulate", "evaluate")

#: ``--horizon inf``: the discounted infinite horizon (an alpha-vector policy).
INFINITE = "inf"
#: APPL's policy files (``--policy``, and ``evaluate DOMAIN FILE.policy``).
POLICY_SUFFIX = ".policy"

#: ``simulate --baseline``: :data:`beliefplan.decompose.baselines.BASELINES` (listed here so that building
#: the parser imports nothing; a test checks the two agree).
_BASELINES = ("optimistic", "hindsight", "pessimistic", "monolithic")

#: ``--graph`` formats by suffix: Graphviz DOT text, or a picture drawn by :meth:`PolicyGraph.plot`.
GRAPH_DOT_SUFFIXES = (".dot", ".gv")
GRAPH_PICTURE_SUFFIXES = (".png", ".svg", ".pdf")


class UsageError(BeliefPlanError):
    """A command-line argument is malformed."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        # main prints "beliefplan: error: ": name the sub-command (if any) after it, not the program again
        command = self.prog.split(" ", 1)[1] if " " in self.prog else ""
        raise UsageError(f"{command}: {message}" if command else message)


class ScriptParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` for the studies' ``python -m`` scripts: a bad argument
    is one line on stderr, ``PROG: error: MESSAGE``, and exit status 2 (without the usage lines
    argparse would print first)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def parse_param(text: str) -> tuple[str, Any]:
    """Parse ``key=value``; the value is JSON when it parses as JSON, else a string.

    Examples
    --------
    >>> parse_param("accuracy=0.9"), parse_param("name=left"), parse_param("on=true")
    (('accuracy', 0.9), ('name', 'left'), ('on', True))
    """
    key, sep, raw = text.partition("=")
    key = key.strip().replace("-", "_")
    if not sep or not key.isidentifier():
        raise UsageError(f"--param expects key=value with a Python identifier as key, got {text!r}")
    raw = raw.strip()
    try:
        value: Any = json.loads(raw)
    except json.JSONDecodeError:
        low = raw.lower()
        value = {"true": True, "false": False, "none": None}.get(low, raw)
    if isinstance(value, float) and not math.isfinite(value):
        raise UsageError(f"--param {key}: value must be finite, got {raw!r}")
    return key, value


def check_plot_path(path: str | None) -> None:
    """Refuse a ``--plot`` path whose picture format matplotlib cannot write, before any work.

    Raises
    ------
    UsageError
        Naming the path, the format and the ones that are supported, or a missing folder.
    """
    if path is None:
        return
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    ext = os.path.splitext(path)[1].lstrip(".").lower()
    supported = Figure().canvas.get_supported_filetypes()
    if ext not in supported:
        raise UsageError(
            f"--plot {path!r}: unknown picture format {ext!r}; "
            f"expected one of {', '.join(sorted(supported))}"
        )
    _check_folder("--plot", path)


def _check_folder(flag: str, path: str) -> None:
    """Refuse an output ``path`` that is empty, a folder, or in a missing or unwritable folder
    (one line, before any work: :func:`beliefplan.files.check_output_file`)."""
    from .errors import OutputError
    from .files import check_output_file

    try:
        check_output_file(flag, path)
    except OutputError as exc:  # a bad argument of the command line
        raise UsageError(str(exc)) from None


def check_graph_path(path: str | None) -> None:
    """Refuse a ``--graph`` path that is neither DOT nor a picture format, or in no folder, before any work.

    Raises
    ------
    UsageError
        Naming the path, its extension and the ones that are supported, or the missing folder.
    """
    if path is None:
        return
    ext = os.path.splitext(path)[1].lower()
    if ext not in GRAPH_DOT_SUFFIXES + GRAPH_PICTURE_SUFFIXES:
        raise UsageError(
            f"--graph {path!r}: unknown extension {ext or '(none)'!r}; expected "
            f"{' or '.join(GRAPH_DOT_SUFFIXES)} (DOT text) or {', '.join(GRAPH_PICTURE_SUFFIXES)} (a picture)"
        )
    _check_folder("--graph", path)


def is_pomdp_path(target: str) -> bool:
    """Whether the ``plan``/``simulate`` target names a Cassandra POMDP file (suffix in any case).

    Examples
    --------
    >>> is_pomdp_path("tiger.95.pomdp"), is_pomdp_path("data/Hallway.POMDP"), is_pomdp_path("tiger")
    (True, True, False)
    >>> is_pomdp_path("RockSample_7_8.pomdpx")
    True
    """
    return target.casefold().endswith(POMDP_SUFFIXES)


def _problem(args: argparse.Namespace) -> Problem:
    params: dict[str, Any] = {}
    for text in args.param or ():
        k, v = parse_param(text)
        params[k] = v
    if getattr(args, "scenario", None):
        params["scenario"] = args.scenario
    target = args.domain
    if is_pomdp_path(target):
        from .files import check_input_file

        suffix = os.path.splitext(target)[1].lower()
        if os.path.isdir(target):
            raise UsageError(f"{target!r} is a folder, not a {suffix} file")
        if not os.path.exists(target):
            raise UsageError(f"no such {suffix} file: {target!r}")
        check_input_file(target, what=suffix, max_bytes=None)  # not a device, not a pipe
        return make("pomdp-file", path=target, **params)
    return make(target, **params)


def _plan(args: argparse.Namespace, problem: Problem) -> Any:
    horizon = args.horizon if args.horizon is not None else getattr(problem, "default_horizon", 3)
    if getattr(args, "decompose", False):
        given = [flag for flag, on in (("--prune", args.prune), ("--no-memo", args.no_memo),
                                       ("--hill-climb/--no-hill-climb", args.hill_climb is not None),
                                       ("--no-bnb", args.no_bnb), ("--time-budget", args.time_budget),
                                       ("--node-budget", args.node_budget)) if on]
        if horizon == INFINITE or args.target_gap is not None:
            given.append("--horizon inf/--target-gap")
        if given:
            raise UsageError(f"--decompose does not take {', '.join(given)} "
                             "(the search options of the joint planner)")
        return run_plan(problem, horizon=horizon, decompose=True)
    if horizon == INFINITE:
        return run_plan(problem, horizon=None, time_budget=args.time_budget, target_gap=args.target_gap)
    if args.target_gap is not None:
        raise UsageError("--target-gap applies to --horizon inf only")
    return run_plan(
        problem,
        horizon=horizon,
        prune_below=args.prune,
        memoize=not args.no_memo,
        hill_climb=args.hill_climb,
        branch_and_bound=not args.no_bnb,
        time_budget=args.time_budget,
        node_budget=args.node_budget,
    )


def _cmd_domains(args: argparse.Namespace) -> int:
    reg = registry()
    width = max((len(n) for n in reg), default=0)
    for name, spec in reg.items():
        print(f"{name:<{width}}  {spec.description}")
    return 0


def _write_graph(path: str, graph: Any) -> None:
    if os.path.splitext(path)[1].lower() in GRAPH_DOT_SUFFIXES:
        graph.write_dot(path)
    else:
        graph.plot(path)


def _cmd_plan(args: argparse.Namespace) -> int:
    check_plot_path(args.plot)
    check_graph_path(args.graph)
    if args.policy is not None:
        if args.horizon != INFINITE:
            raise UsageError("--policy writes an infinite-horizon policy: give --horizon inf")
        _check_folder("--policy", args.policy)
    problem = _problem(args)
    result = _plan(args, problem)
    if args.horizon == INFINITE:
        return _show_policy(args, problem, result)
    if args.decompose:  # made as it is reached: shown to a depth, never unfolded whole
        return _show_lazy(args, problem, result)
    args.depth = 6 if args.depth is None else args.depth
    shown = result if args.expand else result.compress()  # what is printed, written and drawn
    graph = result.policy_graph() if args.graph else None
    if args.plot:
        write_atomically(args.plot, lambda tmp: problem.plot_plan(shown, tmp))
    if graph is not None:
        _write_graph(args.graph, graph)
    from .plans.policy_graph import count_json, count_text

    if args.json:
        out = shown.to_dict()
        if graph is not None:
            out["policy_graph"] = {k: count_json(v) for k, v in graph.compression().items()}
        print(dumps(out))
    else:
        print(shown.render(max_depth=args.depth, expand=True))
        s = result.stats
        print(
            f"nodes expanded {s.nodes_expanded}, memo hits {s.memo_hits}, pruned {s.pruned} "
            f"(mass {s.pruned_mass:.3g}), branch-and-bound cut-offs {s.bb_cutoffs}, {s.seconds:.3f} s"
        )
        # the graph counted the tree and the plan already; without one, count them here
        sizes = graph.compression() if graph is not None else {
            "tree_nodes": result.tree_size(), "plan_nodes": sum(1 for _ in result.nodes())}
        print("size: " + ", ".join(f"{k.replace('_', ' ')} {count_text(v)}" for k, v in sizes.items()))
        if args.plot:
            print(f"picture written to {args.plot}")
        if args.graph:
            print(f"policy graph written to {args.graph}")
    return 0


def _show_policy(args: argparse.Namespace, problem: Problem, result: Any) -> int:
    """``plan --horizon inf``: the bounds, and the policy file, controller and picture asked for."""
    if args.policy:
        result.write_policy(args.policy)
    graph = result.policy_graph() if args.graph else None
    if graph is not None:
        _write_graph(args.graph, graph)
    if args.plot:
        write_atomically(args.plot, lambda tmp: _plot_bounds(result, tmp))
    if args.json:
        out = result.to_dict()
        if graph is not None:
            out["policy_graph"] = {"graph_nodes": graph.graph_nodes, "truncated": graph.truncated}
        print(dumps(out))
        return 0
    print(result.render())
    s = result.stats
    print(f"backups {s.backups}, vectors {s.vectors}, upper-bound points {s.points}, beliefs {s.beliefs}, "
          f"trials {s.trials}, {s.seconds:.3f} s")
    for flag, path in (("policy", args.policy), ("controller", args.graph), ("bounds picture", args.plot)):
        if path:
            print(f"{flag} written to {path}")
    return 0


def _plot_bounds(result: Any, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .plotting import save_figure

    h = np.asarray(result.history, dtype=float)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(h[:, 0], h[:, 1], label="lower bound (the policy's value)")
    ax.plot(h[:, 0], h[:, 2], label="upper bound")
    ax.set_xlabel("seconds")
    ax.set_ylabel("discounted reward at the start belief")
    ax.set_title(f"{result.problem_name}: bounds over time")
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def _show_lazy(args: argparse.Namespace, problem: Problem, result: Any) -> int:
    """``plan --decompose``: the plan to ``--depth`` decisions (default 2), as text, JSON, picture, graph."""
    depth = 2 if args.depth is None else args.depth
    graph = result.policy_graph() if args.graph else None  # (this makes every node)
    if args.plot:
        write_atomically(args.plot, lambda tmp: problem.plot_plan(result, tmp))
    if graph is not None:
        _write_graph(args.graph, graph)
    if args.json:
        print(dumps(result.to_dict(max_depth=depth)))
        return 0
    print(result.render(max_depth=depth, expand=args.expand))
    s = result.stats
    print(f"decomposed: {s.decisions} decisions made ({s.first_decision_seconds:.3f} s for the first, "
          f"{s.replan_seconds_max:.3f} s the longest after it), {s.stages} subproblems, "
          f"{s.nodes_expanded} search nodes, "
          + ("exact (a series)" if s.series else f"bound {result.bound:.4g}"))
    if args.plot:
        print(f"picture written to {args.plot}")
    if args.graph:
        print(f"policy graph written to {args.graph}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .simulate import MAX_EPISODES

    if args.episodes > MAX_EPISODES and args.horizon != INFINITE:  # before any work
        raise UsageError(f"--episodes {args.episodes}: at most {MAX_EPISODES:,} (docs/limits.md); "
                         "give --time-budget to run as many as fit in it")
    problem = _problem(args)
    start = time.perf_counter()
    if args.baseline is not None:
        if args.decompose or args.horizon == INFINITE:
            raise UsageError("--baseline excludes --decompose and --horizon inf")
        from .decompose import baselines

        if args.baseline == "hindsight":
            values = baselines.hindsight(problem, episodes=args.episodes, seed=args.seed)
            return _print_simulation(args, values, None, show=False)
        budgets = {"time_budget": args.time_budget, "node_budget": args.node_budget}
        result = baselines.baseline(problem, args.baseline,
                                    **(budgets if args.baseline == "monolithic" else {}))
    else:
        result = _plan(args, problem)
        if args.horizon == INFINITE:  # an alpha-vector policy, simulated on the problem's arrays
            from .plans.alpha import evaluate_alpha

            ev = evaluate_alpha(problem, result, episodes=args.episodes, seed=args.seed)
            if args.json:
                print(dumps(ev.to_dict()))
                return 0
            lo, hi = ev.ci95
            print(f"policy's bounds at the start: [{ev.lower:.6g}, {ev.upper:.6g}] (discounted reward)")
            print(f"mean discounted reward {ev.mean_reward:.6g} +- {ev.stderr:.3g} "
                  f"(95% CI [{lo:.6g}, {hi:.6g}]), "
                  f"{ev.episodes} episodes of {ev.steps} steps")
            return 0

    def progress(done: int, total: int) -> None:
        print(f"\r{done}/{total} episodes", end="", file=sys.stderr, flush=True)

    show = args.progress or (sys.stderr.isatty() and not args.json)
    left = None if args.time_budget is None else max(1e-9, args.time_budget - (time.perf_counter() - start))
    sim = simulate(  # the budget covers the search and the simulation
        problem, result, episodes=args.episodes, seed=args.seed, progress=progress if show else None,
        time_budget=left,
    )
    return _print_simulation(args, sim, result, show=show)


def _print_simulation(args: argparse.Namespace, sim: Any, result: Any, *, show: bool) -> int:
    if show:
        print(file=sys.stderr)
    if args.json:
        out = sim.to_dict()
        out["expected_reward"] = None if result is None else result.expected_reward
        out["bound"] = None if result is None else result.bound
        if args.baseline is not None:
            out["baseline"] = args.baseline
        print(dumps(out))
    else:
        lo, hi = sim.ci95
        if result is None:  # the hindsight baseline: a value, not a plan
            print(f"hindsight lower bound {sim.planned_cost:.6g} (every plan costs at least this)")
            print(f"hindsight cost        {sim.mean_cost:.6g} +- {sim.stderr:.3g} "
                  f"(95% CI [{lo:.6g}, {hi:.6g}]), {sim.episodes} worlds, each passage as it is there")
            return 0
        print(f"planned expected cost {sim.planned_cost:.6g} (bound {result.bound:.3g})")
        print(f"mean realized cost    {sim.mean_cost:.6g} +- {sim.stderr:.3g} (95% CI [{lo:.6g}, {hi:.6g}]), "
              f"{sim.episodes} episodes, z = {sim.z_score:.2f}")
        if getattr(sim, "partial", False):
            print(f"partial: the time budget ran out after {sim.episodes} of {sim.requested} episodes")
        for leaf, n in list(sim.leaf_counts.items())[: args.leaves]:
            print(f"  {n:>7}  {leaf}")
        if len(sim.leaf_counts) > args.leaves:
            print(f"  ... {len(sim.leaf_counts) - args.leaves} more leaves")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .plans.evaluation import evaluate
    from .plans.io import load_plan

    if args.plan.casefold().endswith(POLICY_SUFFIX):  # an alpha-vector policy: valued by simulation
        from .plans.alpha import evaluate_alpha, load_alpha_plan

        problem = _problem(args)
        policy = load_alpha_plan(args.plan, problem)
        pev = evaluate_alpha(problem, policy, episodes=args.episodes, seed=args.seed)
        if args.json:
            print(dumps(pev.to_dict()))
            return 0
        lo, hi = pev.ci95
        print(f"policy {args.plan} on {problem.name}: value at the start belief {pev.lower:.6g}")
        print(f"  simulated discounted reward {pev.mean_reward:.6g} +- {pev.stderr:.3g} "
              f"(95% CI [{lo:.6g}, {hi:.6g}]), {pev.episodes} episodes of {pev.steps} steps, "
              f"{pev.seconds:.3f} s")
        return 0
    plan = load_plan(args.plan)  # a bad file fails before the problem is built
    problem = _problem(args)
    ev = evaluate(problem, plan)
    if args.json:
        print(dumps(ev.to_dict()))
        return 0
    print(f"plan {args.plan} (made for {plan.problem_name or 'a problem'}) followed on {problem.name}:")
    print(f"  expected cost   {ev.expected_cost:.6g}"
          + (f" (reward {ev.expected_reward:.6g})" if ev.expected_reward is not None else ""))
    print(f"  plan's own cost {ev.planned_cost:.6g}")
    tiny = abs(ev.difference) <= 1e-9 * max(1.0, abs(ev.planned_cost))
    print(f"  difference      {'0 (equal up to round-off)' if tiny else f'{ev.difference:+.6g}'}")
    notes = [f"{ev.nodes} nodes evaluated", f"{ev.seconds:.3f} s"]
    if ev.cut_actions:
        notes.insert(1, f"outcomes cut at the plan's thresholds at {ev.cut_actions} "
                        + ("node" if ev.cut_actions == 1 else "nodes"))
    if ev.incomplete_mass > 0:
        notes.insert(1, f"probability {ev.incomplete_mass:.3g} of reaching a pruned or budget leaf "
                        "(valued 0)")
    print("  " + ", ".join(notes))
    return 0


def _number(convert: Any, ok: Any, expected: str) -> Any:
    """An argparse type: ``convert`` the text, then require ``ok(value)``."""

    def parse(text: str) -> Any:
        try:
            v = convert(text)
        except ValueError:
            v = None
        if v is None or not ok(v):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return v

    return parse


#: argparse types shared with the plug-in commands.
positive_int = _positive_int = _number(int, lambda v: v >= 1, "a whole number >= 1")
nonneg_int = _nonneg_int = _number(int, lambda v: v >= 0, "a whole number >= 0")
_probability = _number(float, lambda v: 0.0 <= v < 1.0, "a number in [0, 1)")
_seconds = _number(float, lambda v: v > 0 and math.isfinite(v), "seconds > 0")
_gap = _number(float, lambda v: v >= 0 and math.isfinite(v), "a number >= 0")


def _horizon(text: str) -> Any:
    """``--horizon``: a whole number >= 0, or ``inf`` for the discounted infinite horizon."""
    if text.strip().lower() in ("inf", "infinite", "infinity"):
        return INFINITE
    return _nonneg_int(text)


def _problem_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="domain parameter (repeatable)")
    p.add_argument("--scenario", metavar="FILE.toml", help="scenario file, for domains that take one")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _planner_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain", help="a registered domain name, a Cassandra .pomdp or an APPL .pomdpx file")
    p.add_argument("--horizon", type=_horizon,
                   help="most observation steps (default: the domain's), or inf for the discounted infinite "
                        "horizon (point-based solver; --time-budget, default 60 s, and --target-gap)")
    p.add_argument("--target-gap", type=_gap, metavar="G",
                   help="with --horizon inf: stop once upper - lower at the start is at most G "
                        "(default 1e-3)")
    p.add_argument("--prune", type=_probability, default=0.0, metavar="EPS",
                   help="do not expand outcomes with probability under EPS")
    p.add_argument("--no-memo", action="store_true", help="disable the transposition table")
    climb = p.add_mutually_exclusive_group()
    climb.add_argument("--hill-climb", dest="hill_climb", action="store_const", const=True, default=None,
                       help="hill-climb over the viewpoint graph (default: the domain's choice)")
    climb.add_argument("--no-hill-climb", dest="hill_climb", action="store_const", const=False,
                       help="try every viewpoint (exhaustive, exact)")
    p.add_argument("--no-bnb", action="store_true", help="disable branch-and-bound")
    p.add_argument("--time-budget", type=_seconds, metavar="S",
                   help="S seconds for the search and writing its plan (building the problem is not "
                        "included); simulate: for the episodes too, partial if they do not all fit")
    p.add_argument("--node-budget", type=_positive_int, metavar="N", help="stop after N decision nodes")
    p.add_argument("--decompose", action="store_true",
                   help="plan one factor at a time (problems that declare factors; docs/decomposition.md)")
    _problem_options(p)


def _command_entry_points() -> list[EntryPoint]:
    from importlib import metadata

    seen: set[str] = set()
    out = []
    for ep in metadata.entry_points(group=COMMAND_GROUP):
        if ep.name in _BUILTIN_COMMANDS or ep.name in seen:
            warnings.warn(f"command plug-in {ep.name!r} ({ep.value}) skipped: "
                          "that command name is taken", stacklevel=2)
            continue
        seen.add(ep.name)
        out.append(ep)
    return out


def _add_plugin(sub: Any, ep: EntryPoint) -> None:
    """Import the plug-in ``ep`` and let it add its sub-command to ``sub``.

    Raises
    ------
    BeliefPlanError
        If it cannot be imported, fails, or adds no sub-command named as its entry point.
    """
    try:
        ep.load()(sub)
    except Exception as exc:
        raise BeliefPlanError(
            f"command plug-in {ep.name!r} ({ep.value}) could not be loaded: {type(exc).__name__}: {exc}"
        ) from exc
    if ep.name not in sub.choices:
        raise BeliefPlanError(f"command plug-in {ep.name!r} ({ep.value}) added no sub-command of that name")


def _stand_in(ep: EntryPoint) -> Any:
    """The handler of a plug-in command not imported yet: import it, then parse the rest and run it."""

    def handler(args: argparse.Namespace) -> int:
        parser = _build_parser(load=(ep.name,), strict=True)
        real = _parse(parser, [ep.name, *args.plugin_args])  # --json -h: the help as JSON here too
        return int(real.func(real) or 0)

    return handler


def build_parser(load: Collection[str] = ()) -> argparse.ArgumentParser:
    """The argument parser, with the sub-commands of installed plug-ins.

    A plug-in command is named in ``--help`` without being imported: its
    stand-in parser takes the rest of the command line as it is, and its
    handler imports the plug-in, parses the rest with the plug-in's own parser
    and runs it.  So only the sub-command that is run is ever imported.

    Parameters
    ----------
    load : collection of str, optional
        Plug-in commands to import now and add with their own parsers
        (default: none).  One that fails to load is skipped with a warning.

    Returns
    -------
    argparse.ArgumentParser
        Parses into a namespace whose ``func(args)`` runs the sub-command and
        returns its exit code.
    """
    return _build_parser(load, strict=False)


def _build_parser(load: Collection[str], *, strict: bool) -> argparse.ArgumentParser:
    parser = _Parser(prog="beliefplan", description="Plan sensing and motion under uncertainty.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    d = sub.add_parser("domains", help="list the registered domains")
    d.set_defaults(func=_cmd_domains)

    p = sub.add_parser("plan", help="plan and print the contingent plan")
    _planner_options(p)
    p.add_argument("--plot", metavar="FILE", help="draw the plan to FILE (png, pdf, svg, ...)")
    p.add_argument("--depth", type=_positive_int, default=None,
                   help="text rendering depth (default 6; 2 with --decompose, whose JSON it also limits)")
    p.add_argument("--expand", action="store_true",
                   help="show every outcome as searched (default: equivalent siblings merged)")
    p.add_argument("--graph", metavar="FILE",
                   help="write the policy graph: .dot/.gv as DOT text, .png/.svg/.pdf as a picture")
    p.add_argument("--policy", metavar="FILE.policy",
                   help="with --horizon inf: write the alpha vectors as APPL policy XML "
                        "(SARSOP's pomdpsim runs it)")
    p.set_defaults(func=_cmd_plan)

    s = sub.add_parser("simulate", help="execute the plan in sampled worlds")
    _planner_options(s)
    s.add_argument("--episodes", type=_positive_int, required=True)
    s.add_argument("--seed", type=_nonneg_int, required=True)
    s.add_argument("--progress", action="store_true", help="show progress on stderr")
    s.add_argument("--leaves", type=_positive_int, default=12, help="leaves to list (default 12)")
    s.add_argument("--baseline", choices=_BASELINES, default=None,
                   help="run a baseline policy instead of the plan (problems that declare factors)")
    s.set_defaults(func=_cmd_simulate)

    e = sub.add_parser("evaluate", help="the exact expected cost of following a saved plan on a problem")
    e.add_argument("domain", help="a registered domain name, a Cassandra .pomdp or an APPL .pomdpx file")
    e.add_argument("plan", metavar="PLAN.json",
                   help="a plan written by `beliefplan plan ... --json`, or an APPL FILE.policy "
                        "(ours or SARSOP's)")
    e.add_argument("--episodes", type=_positive_int, default=1000,
                   help="for a .policy: simulated episodes (default 1000)")
    e.add_argument("--seed", type=_nonneg_int, default=0,
                   help="for a .policy: the simulation's seed (default 0)")
    _problem_options(e)
    e.set_defaults(func=_cmd_evaluate)

    for ep in _command_entry_points():
        if ep.name in load:
            try:
                _add_plugin(sub, ep)
            except BeliefPlanError as exc:  # a broken plug-in must not break the other commands
                if strict:
                    raise
                warnings.warn(str(exc), stacklevel=2)
            continue
        # NUL never occurs in a command-line word, so every word (--help included)
        # is kept, unparsed, for the plug-in's own parser
        stand_in = sub.add_parser(ep.name, help=f"plug-in command from {ep.module}",
                                  add_help=False, prefix_chars="\0")
        stand_in.add_argument("plugin_args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
        stand_in.set_defaults(func=_stand_in(ep))
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main process like Ctrl-C, so that no half-written file is left."""


def _on_sigterm(main_pid: int) -> Any:
    def handler(signum: int, frame: Any) -> None:
        if os.getpid() != main_pid:  # a worker process forked from us: die as SIGTERM would make it
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        raise Terminated()

    return handler


def error_message(exc: BaseException) -> str:
    """The one stderr line for an error, in our words: never a Python exception class name."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, MemoryError):
        return "error: out of memory: the problem is too large for this machine (docs/limits.md)"
    if isinstance(exc, RecursionError):
        return "error: the plan is nested too deeply to handle (docs/limits.md)"
    if isinstance(exc, (BeliefPlanError, OSError)):
        return f"error: {text}"
    return (f"internal error: {text or 'no message'} (a bug of beliefplan: please report it; "
            "BELIEFPLAN_DEBUG=1 shows where)")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0, or 2 on any error)."""
    debug = bool(os.environ.get("BELIEFPLAN_DEBUG"))
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm(os.getpid()))
    try:
        return _main(argv, debug)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    """``parser.parse_args(argv)``; with ``--json``, the help that ``-h`` prints is a JSON object
    ``{"help": text}`` (every output of ``--json`` is strict JSON)."""
    words = argv[:argv.index("--")] if "--" in argv else argv
    if "--json" not in words:
        return _one_value_each(parser, parser.parse_args(argv))
    text = io.StringIO()
    try:
        with contextlib.redirect_stdout(text):
            return _one_value_each(parser, parser.parse_args(argv))
    except SystemExit as exc:
        if exc.code in (0, None) and text.getvalue():
            print(json.dumps({"help": text.getvalue()}))
        raise


def _one_value_each(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.Namespace:
    """Refuse a positional argument that argparse filled with ``[]`` instead of a word.

    argparse does that for ``beliefplan evaluate tiger -- --`` (the second ``--`` is taken as
    the end of options again, and the plan's place gets an empty list); the command would then
    fail inside with a Python error.  A usage error, as any other missing argument.
    """
    stack = [parser]
    while stack:
        p = stack.pop()
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                stack.extend(action.choices.values())
            elif (not action.option_strings and action.nargs is None
                  and p.get_default("func") is getattr(args, "func", None)
                  and isinstance(getattr(args, action.dest, None), list)):
                p.error(f"the argument {action.metavar or action.dest} needs a value, not '--'")
    return args


def _main(argv: Sequence[str] | None, debug: bool) -> int:
    try:
        with warnings.catch_warnings():
            if not debug:
                warnings.simplefilter("ignore")
            parser = build_parser()
            args = _parse(parser, list(sys.argv[1:] if argv is None else argv))
            with progress.quiet(bool(getattr(args, "json", False))):
                return int(args.func(args) or 0)
    except SystemExit as exc:  # --help
        return int(exc.code or 0) if isinstance(exc.code, int) else 0
    except BrokenPipeError:  # the reader went away (e.g. `| head`): not an error of ours
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        except OSError:
            pass
        return 0
    except KeyboardInterrupt as exc:
        what = "terminated" if isinstance(exc, Terminated) else "interrupted"
        print(f"beliefplan: {what}", file=sys.stderr)
        return 2
    except Exception as exc:
        if debug:
            raise
        print(f"beliefplan: {error_message(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

