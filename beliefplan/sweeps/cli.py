"""The ``sweep`` (and ``rules``) sub-commands of the ``beliefplan`` CLI.

::

    beliefplan sweep DOMAIN --param NAME=lo:hi:step|lo:hi|a,b,c ... --out SWEEP
                     [--scenario FILE] [--horizon H] [--samples N --seed S]
                     [--workers N | --scheduler ADDRESS] [--json]

plans every situation (:func:`beliefplan.sweeps.run.sweep`), reporting on
stderr every few per cent; rerunning it resumes.  ``--json`` prints one
summary object.  The core CLI loads the ``add_*_command`` functions through
the entry-point group ``beliefplan.commands``; dask is imported only when a
sweep runs on it.
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_sweep_command"]


def _cmd_sweep(args: argparse.Namespace) -> int:
    from beliefplan import progress
    from beliefplan.jsonsafe import dumps

    from .run import sweep

    with progress.quiet(args.json):  # a plug-in's own namespace: the core CLI did not see --json
        result = sweep(args.domain, args.param or [], out=args.out, scenario=args.scenario,
                       horizon=args.horizon, samples=args.samples, seed=args.seed, workers=args.workers,
                       scheduler=args.scheduler)
    if args.json:
        print(dumps(result.to_dict()))
        return 0
    s = result.to_dict()
    print(f"{s['situations']} situations of {args.domain}: {s['ok']} planned, {s['errors']} errors "
          f"({s['planned']} planned now, {s['resumed']} resumed), {s['patterns']} patterns, "
          f"{s['seconds']:.1f} s")
    print(f"rows written to {s['rows']} and {s['parquet']}")
    return 0


def _workers(text: str) -> int:
    """``--workers``: checked at parse time (a huge count would start that many processes)."""
    from ..errors import InvalidProblem
    from .run import check_workers

    try:
        return check_workers(int(text) if len(text) < 12 else -1)
    except (ValueError, InvalidProblem):
        from .run import max_workers

        raise argparse.ArgumentTypeError(f"expected a whole number in [0, {max_workers()}], "
                                         f"got {text[:40]!r}") from None


def _scheduler(text: str) -> str:
    """``--scheduler``: its form checked at parse time (the connection when the sweep starts)."""
    from ..errors import InvalidProblem
    from .run import parse_scheduler

    try:
        parse_scheduler(text)
    except InvalidProblem as exc:
        raise argparse.ArgumentTypeError(str(exc).partition(": ")[2]) from None
    return text


def add_sweep_command(subparsers: Any) -> None:
    """Add ``beliefplan sweep`` to the CLI's sub-command parsers."""
    from beliefplan.cli import nonneg_int, positive_int

    from .run import MAX_WORKERS, WORKERS_PER_CORE

    p = subparsers.add_parser("sweep", help="plan many situations (a grid or random samples of parameters)",
                              description="Plan every combination of domain parameters, or random samples "
                                          "of them, and store one row per situation in the folder --out.")
    p.add_argument("domain", help="a registered domain name")
    p.add_argument("--param", action="append", metavar="NAME=SPEC",
                   help="a parameter's values: lo:hi:step (a grid, hi included when on it), a,b,c (a list), "
                        "or lo:hi (a range, with --samples); repeatable")
    p.add_argument("--out", required=True, metavar="SWEEP",
                   help="the sweep's folder: rows.jsonl, sweep.json, rows.parquet (rerun to resume)")
    p.add_argument("--scenario", metavar="FILE.toml", help="scenario file, for domains that take one")
    p.add_argument("--horizon", type=nonneg_int, help="most observation steps (default: the domain's)")
    p.add_argument("--samples", type=positive_int, metavar="N",
                   help="N random situations instead of the grid")
    p.add_argument("--seed", type=nonneg_int, metavar="S", help="the seed of --samples")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_workers, metavar="N",
                       help="local dask worker processes (default: every core; 0: plan in this process; "
                            f"at most {WORKERS_PER_CORE} per core and {MAX_WORKERS} in all)")
    where.add_argument("--scheduler", type=_scheduler, metavar="ADDRESS",
                       help="a running dask.distributed scheduler, [tcp://]HOST:PORT")
    p.add_argument("--json", action="store_true", help="print one JSON object summarizing the sweep")
    p.set_defaults(func=_cmd_sweep)


# ``add_rules_command`` (beliefplan rules) follows below.


# ------------------------------------------------------------------ rules
# ``beliefplan rules fit|show|apply|plot``: planning rules fitted to a sweep (beliefplan.sweeps.rules).
# scikit-learn and matplotlib are imported by the handlers that need them, never by building the parser.

__all__ += ["add_rules_command"]


def _rules_out_path(flag: str, path: str) -> None:
    """Refuse an output path that is empty, a folder, or in a missing or unwritable folder, before
    any work (one line, exit 2: :func:`beliefplan.files.check_output_file`)."""
    from ..files import check_output_file

    check_output_file(flag, path)


def _rules_params(texts: Any) -> dict[str, Any]:
    from ..cli import UsageError, parse_param

    params: dict[str, Any] = {}
    for text in texts or ():
        k, v = parse_param(text)
        if k in params:
            raise UsageError(f"--param {k} is given twice")
        params[k] = v
    return params


def _rules_fit(args: Any) -> int:
    from ..jsonsafe import dumps
    from .rules import fit_rules, read_sweep, summary_text

    _rules_out_path("--out", args.out)
    rows, meta = read_sweep(args.sweep)
    rules = fit_rules(rows, meta, max_depth=args.max_depth, test_fraction=args.test_fraction,
                      seed=args.seed)
    rules.save(args.out)
    if args.json:
        out = _rules_summary(rules)
        out["out"] = args.out
        print(dumps(out))
    else:
        print(summary_text(rules))
        print(f"rules written to {args.out}")
    return 0


def _rules_summary(rules: Any) -> dict[str, Any]:
    """The rules file without its kept situations' plans (what ``show --json`` prints)."""
    d = rules.to_dict()
    d.pop("situations", None)
    d["kept_situations"] = len(rules.situations)
    return d


def _rules_show(args: Any) -> int:
    from ..jsonsafe import dumps
    from .rules import Rules, summary_text

    rules = Rules.load(args.rules)
    if args.json:
        print(dumps(_rules_summary(rules)))
    else:
        print(summary_text(rules))
    return 0


def _rules_apply(args: Any) -> int:
    from ..jsonsafe import dumps
    from ..plans.io import plan_from_dict
    from .rules import Rules
    from .rules.situations import situation_problem

    rules = Rules.load(args.rules)
    params = _rules_params(args.param)
    predicted = rules.predict(params)  # refuses missing, unknown and non-numeric parameters
    # the domain refuses the values it forbids (robot_width=-1), in its own words, before any answer
    problem = situation_problem(rules.domain, {**rules.fixed, **params}, rules.scenario)
    chosen = rules.nearest(params, predicted)
    plan = plan_from_dict(chosen["plan"])
    outside = rules.inside(params)
    evaluated = None
    if args.evaluate:
        from ..plans.evaluation import evaluate

        evaluated = evaluate(problem, plan)
    if args.json:
        out = {"pattern": predicted, "params": params,
               "example": {"id": chosen["id"], "params": chosen["params"],
                           "expected_cost": chosen.get("expected_cost")},
               "outside_training_range": outside, "plan": chosen["plan"]}
        if evaluated is not None:
            out["evaluation"] = evaluated.to_dict()
        print(dumps(out))
        return 0
    print(f"pattern: {predicted}")
    shown = ", ".join(f"{k}={v}" for k, v in chosen["params"].items())
    print(f"plan of the nearest training situation of that pattern ({chosen['id'][:12]}: {shown}); "
          "the costs below are its own")
    if outside:
        print(f"note: {', '.join(outside)} outside the training range: the rule extrapolates")
    print(plan.render(max_depth=args.depth))
    if evaluated is not None:
        print(f"expected cost of this plan in the given situation: {evaluated.expected_cost:.6g}")
    return 0


def _rows_at(rows: list[dict[str, Any]], at: list[str]) -> list[dict[str, Any]]:
    """The rows whose parameters have the ``--at NAME=VALUE`` values (numbers to a relative 1e-9)."""
    import math

    from ..cli import parse_param
    from ..errors import InvalidProblem

    for text in at:
        key, value = parse_param(text)
        seen = sorted({repr(r["params"].get(key)) for r in rows}, key=str)
        if not any(key in r["params"] for r in rows):
            raise InvalidProblem(f"--at {text!r}: the sweep has no parameter {key!r}")

        def same(v: Any, value: Any = value) -> bool:
            if isinstance(v, (int, float)) and isinstance(value, (int, float)) and not isinstance(v, bool):
                return math.isclose(float(v), float(value), rel_tol=1e-9, abs_tol=1e-12)
            return bool(v == value)

        rows = [r for r in rows if same(r["params"].get(key))]
        if not rows:
            shown = ", ".join(seen[:12]) + (" ..." if len(seen) > 12 else "")
            raise InvalidProblem(f"--at {text!r}: no situation has {key}={value!r}; its values are {shown}")
    return rows


def _rules_plot(args: Any) -> int:
    from ..cli import check_plot_path
    from .plots import cost_curve, phase_diagram
    from .rules import Rules, read_sweep

    _rules_out_path("--out", args.out)
    check_plot_path(args.out)
    rules = Rules.load(args.rules) if args.rules else None
    rows, meta = read_sweep(args.sweep)
    if rules is not None and rules.domain != meta["domain"]:
        from ..errors import InvalidProblem

        raise InvalidProblem(f"--rules {args.rules!r} were fitted to domain {rules.domain!r}, "
                             f"the sweep is of {meta['domain']!r}")
    rows = _rows_at(rows, args.at or [])
    if args.y is None:
        cost_curve(rows, args.x, rules=rules, path=args.out)
        what = f"cost and decision against {args.x}"
    else:
        phase_diagram(rows, args.x, args.y, rules=rules, path=args.out)
        what = f"phase diagram over {args.x} and {args.y}"
    print(f"{what} written to {args.out}")
    return 0


def add_rules_command(subparsers: Any) -> Any:
    """Add ``rules`` (``fit``, ``show``, ``apply``, ``plot``) to an argparse ``subparsers`` object."""
    from ..cli import nonneg_int, positive_int

    def fraction(text: str) -> float:
        import argparse
        import math

        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not 0.0 <= v < 1.0:
            raise argparse.ArgumentTypeError(f"expected a number in [0, 1), got {text!r}")
        return v

    p = subparsers.add_parser(
        "rules", help="planning rules fitted to a sweep: fit, show, apply, plot",
        description="Fit a shallow decision tree from a sweep's situation parameters to the pattern of "
                    "their optimal plans, and use it in place of planning.")
    sub = p.add_subparsers(dest="rules_command", metavar="ACTION")
    sub.required = True

    f = sub.add_parser("fit", help="fit rules to a sweep and write them to a rules file")
    f.add_argument("sweep", metavar="SWEEP", help="a sweep's folder (or its rows file)")
    f.add_argument("--out", required=True, metavar="RULES.json", help="the rules file to write")
    f.add_argument("--max-depth", type=positive_int, default=3, metavar="D", help="of the tree (default 3)")
    f.add_argument("--test-fraction", type=fraction, default=0.25, metavar="F",
                   help="share of the situations held out (default 0.25)")
    f.add_argument("--seed", type=nonneg_int, default=0, metavar="S",
                   help="of the held-out split (default 0)")
    f.add_argument("--json", action="store_true", help="print one JSON object")
    f.set_defaults(func=_rules_fit)

    s = sub.add_parser("show", help="print a rules file: rules, patterns, accuracy, regret")
    s.add_argument("rules", metavar="RULES.json")
    s.add_argument("--json", action="store_true", help="print one JSON object (without the kept plans)")
    s.set_defaults(func=_rules_show)

    a = sub.add_parser("apply", help="the pattern and plan the rules give a situation")
    a.add_argument("rules", metavar="RULES.json")
    a.add_argument("--param", action="append", metavar="KEY=VALUE",
                   help="a parameter of the situation (repeatable; every parameter of the rules)")
    a.add_argument("--evaluate", action="store_true",
                   help="also compute the plan's exact expected cost in the situation")
    a.add_argument("--depth", type=positive_int, default=6, help="text rendering depth (default 6)")
    a.add_argument("--json", action="store_true", help="print one JSON object with the plan")
    a.set_defaults(func=_rules_apply)

    g = sub.add_parser("plot", help="a phase diagram (--x and --y) or a cost curve (--x only)")
    g.add_argument("sweep", metavar="SWEEP", help="a sweep's folder (or its rows file)")
    g.add_argument("--x", required=True, metavar="NAME", help="parameter along the horizontal axis")
    g.add_argument("--y", metavar="NAME",
                   help="parameter along the vertical axis: a phase diagram (without: cost and decision "
                        "against --x)")
    g.add_argument("--rules", metavar="RULES.json", help="draw the rules' regions and borders")
    g.add_argument("--at", action="append", metavar="NAME=VALUE",
                   help="only the situations with this parameter value (repeatable): a slice of a sweep "
                        "over more parameters than the picture's axes")
    g.add_argument("--out", required=True, metavar="FILE.png", help="the picture (png, pdf, svg, ...)")
    g.set_defaults(func=_rules_plot)
    return p
