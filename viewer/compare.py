"""``arlkit compare``: several agents on one environment and one seed, side by side.

    arlkit compare --env bandit --agent bamcp:sims=20000 --agent bamcp++:sims=20000 \\
        --seed 0 --record compare.rrd

Each agent runs on the same problem with the same run seed (so the environment's random
stream starts the same). With ``--record`` they go into one recording, each under its own
entity path ``agents/{label}/...`` (the recorder's entities, see
:mod:`arlkit_viewer.recorder`), with a blueprint that puts their trees, root-Q races and
decision logs in columns side by side. Step ``t``'s search sits at ``sim`` in
``(t * S, t * S + sims]`` with ``S`` the largest budget, so the runs line up step by step on
the ``sim`` timeline even when their budgets differ.
"""

from __future__ import annotations

import sys

from arlkit.cli.common import AgentListAction, add_horizon_args, bounded, output_path, parse_label, result_stream
from arlkit.errors import ArlkitError

__all__ = ["add_compare", "cmd_compare", "agent_labels", "compare_runs"]


def _label(spec: str) -> str:
    name = spec.split(":", 1)[0]
    name = name.replace("++", "-pp").replace("+", "-p")
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name) or "agent"


def agent_labels(specs: list[str], names: list[str | None] | None = None) -> list[str]:
    """Entity-path labels for the agents: the agent's own name where ``names`` gives one
    (``--label NAME=SPEC``), else the component name (``bamcp++`` -> ``bamcp-pp``), with
    ``-2``, ``-3``, ... for a label that repeats."""
    names = list(names or [None] * len(specs))
    labels = [_label(s) if n is None else _label(n) for s, n in zip(specs, names)]
    out = []
    for k, lab in enumerate(labels):
        out.append(lab if labels.count(lab) == 1 else f"{lab}-{labels[:k + 1].count(lab)}")
    return out


def add_compare(p):
    p.add_argument("--env", required=True, help="environment spec, e.g. bandit")
    p.add_argument("--agent", dest="agents", action=AgentListAction, metavar="SPEC",
                   help="an agent spec (repeat: --agent A --agent B; specs contain commas, so one flag each)")
    p.add_argument("--label", dest="agents", action=AgentListAction, type=parse_label, metavar="NAME=SPEC",
                   help="an agent with a name of its own (its rows and its entity path agents/NAME), in order "
                        "with --agent")
    add_horizon_args(p)
    p.add_argument("--seed", type=bounded(int, ge=0), default=0, help="the run seed every agent gets (default 0)")
    p.add_argument("--record", metavar="FILE.rrd", type=output_path,
                   help="write one Rerun recording with every agent side by side")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def compare_runs(env: str, agents: list[str], *, seed: int = 0, episodes=None, steps=None, cost=None,
                 record: str | None = None, progress=None, names: list[str | None] | None = None) -> list[dict]:
    """Run every agent spec on ``env`` with ``seed``; with ``record`` write one recording.
    ``names``: the agents' own names (None: labelled by component name).
    Returns one dict per agent: ``agent``, ``label``, ``entity`` (its entity-path prefix), the
    run (:class:`arlkit.runner.RunResult`) and ``exact`` (the recorder's note on Q*)."""
    from arlkit.cli.common import load_problem_from_args
    from arlkit.registry import get_registry
    from arlkit.runner import run

    if len(agents) < 2:
        raise ArlkitError("compare needs at least two agents: --agent A --agent B")
    reg = get_registry()
    problem = load_problem_from_args(env, episodes, steps, cost)
    configs = [reg.config("agent", spec) for spec in agents]  # every spec is checked before any run
    labels = agent_labels(agents, names)
    repeated = sorted({n for n in (names or []) if n is not None and list(names).count(n) > 1})
    if repeated:
        raise ArlkitError(f"compare: the name {repeated[0]!r} is given to two agents; name each agent once")
    prefixes = [f"agents/{lab}" for lab in labels]
    stream = None
    recorders = [None] * len(agents)
    if record:
        from arlkit_viewer.blueprint import compare_blueprint
        from arlkit_viewer.recorder import RerunRecorder
        from arlkit_viewer.recording_file import open_stream

        stride = max([int(getattr(c, "sims", 0) or 0) for c in configs] + [1])
        stream, pending = open_stream(record, "arlkit-compare",
                                       compare_blueprint(prefixes, agents, sims_per_step=stride))
        stream.send_recording_name(f"{env}  seed {seed}  " + " vs ".join(agents))
        recorders = [RerunRecorder(stream=stream, prefix=p, send_blueprint=False, sim_stride=stride)
                     for p in prefixes]
    out = []
    completed = False
    try:
        for spec, config, label, prefix, recorder in zip(agents, configs, labels, prefixes, recorders):
            if progress:
                progress(spec)
            result = run(problem, config, seed=seed, agent_name=spec, observers=[recorder] if recorder else ())
            out.append({"agent": spec, "label": label, "entity": prefix, "result": result,
                        "exact": recorder.exact_note if recorder else None})
        completed = True
    finally:
        if stream is not None:
            stream.flush()
            stream.disconnect()
            pending.commit() if completed else pending.discard()  # a failed compare leaves no recording
    return out


def _first_difference(runs: list[dict]):
    """The first step where the agents' decisions differ, or None."""
    first = runs[0]["result"]
    T = first.steps
    for t in range(T):
        decisions = {(bool(r["result"].queried[t]), int(r["result"].actions[t])) for r in runs}
        if len(decisions) > 1:
            return t
    return None


def cmd_compare(args) -> int:
    progress = None
    if not args.quiet and not args.json:
        progress = lambda spec: print(f"running {spec} ...", file=sys.stderr, flush=True)  # noqa: E731
    given = args.agents or []
    runs = compare_runs(args.env, [spec for _, spec in given], seed=args.seed, episodes=args.episodes,
                        steps=args.steps, cost=args.cost, record=args.record, progress=progress,
                        names=[None if label == spec else label for label, spec in given])
    for r, (label, _) in zip(runs, given):
        r["name"] = label
    diff = _first_difference(runs)
    if args.json:
        from arlkit.cli.common import finite_json

        out = {"env": args.env, "seed": args.seed, "record": args.record, "first_difference": diff,
               "agents": [{"agent": r["agent"], "name": r["name"], "label": r["label"], "entity": r["entity"],
                           **{k: v for k, v in r["result"].to_dict().items() if k not in ("agent", "env", "seed")}}
                          for r in runs]}
        print(finite_json(out), file=result_stream())
        return 0
    width = max(len(r["name"]) for r in runs)
    print(f"env {args.env}  seed {args.seed}  ({len(runs)} agents, the same run seed)")
    print(f"{'agent':<{width}}  {'return':>7} {'earned':>7} {'queries':>7}  queried at steps")
    for r in runs:
        res = r["result"]
        steps = [int(t) for t in res.queried.nonzero()[0]]
        shown = ", ".join(map(str, steps[:12])) + (", ..." if len(steps) > 12 else "") if steps else "-"
        print(f"{r['name']:<{width}}  {res.total_return:>7.4g} {res.earned:>7.4g} {res.queries:>7}  {shown}")
    for r in runs:
        if r["name"] != r["agent"]:
            print(f"  {r['name']} = {r['agent']}")
    if diff is None:
        print("the agents took the same decision at every step")
    else:
        words = "; ".join(f"{r['label']}: {'query' if r['result'].queried[diff] else 'no query'}, "
                          f"a={int(r['result'].actions[diff])}" for r in runs)
        print(f"first step where the decisions differ: t={diff} ({words})")
    if args.record:
        print(f"recording written to {args.record}, each agent under agents/<label>/  (open it with: "
              f"arlkit view {args.record})")
    return 0
