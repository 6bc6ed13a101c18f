"""Fuzz suite (issue 14): hostile and careless inputs through the command line.

Every example runs ``arlkit.cli.main`` in-process (a subprocess per example would cost a
second each) and asserts what the README's Guarantees section promises:

* the exit status is 0 or 2 (2: bad input, named in one line by the code that checks it, not
  by the registry's net for a plugin's unexpected exception);
* nothing on stderr looks like a traceback, and stderr has at most one line;
* no file is written outside the example's temporary folder (the repository is compared
  before and after; paths outside the folder that the fuzzer names must not appear).

Three properties: component specs (``--env``, ``--agent``, ``--observer``, ``--record`` and the
numeric flags, plus ``arlkit plugins``), structured problem files (TOML and JSON, wrong types,
wrong shapes, huge numbers, ``true`` as a probability, duplicate keys) and raw problem files
(binary bytes, deep nesting, 5000-digit numbers, truncated text). Agent runs are kept tiny:
every run gets ``--episodes``/``--steps`` of at most 3 (or a refused value), and the search
planners get ``sims`` of at most 20 or a value the planner refuses (past its bound of 10^8,
or too large for an int64).

``ARLKIT_FUZZ=long`` runs 2,000 examples per property instead of 100.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import uuid
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from arlkit.cli import main
from arlkit.registry import get_registry

ROOT = Path(__file__).resolve().parents[1]
LONG = os.environ.get("ARLKIT_FUZZ") == "long"
FUZZ = settings(max_examples=2000 if LONG else 100, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                       HealthCheck.data_too_large, HealthCheck.filter_too_much])

# Folders that legitimately change while the suite runs (caches, this run's own files).
_SKIP_DIRS = {".git", ".venv", ".kcache", ".hypothesis", ".pytest_cache", "__pycache__", "results",
              "arlkit.egg-info"}
# Absolute paths the fuzzer names: none of them may exist afterwards (or be created).
OUTSIDE = [f"/tmp/arlkit-fuzz-{uuid.uuid4().hex}/x.rrd", "/no/such/dir/x.rrd", "/no/such/file.json"]


class _Snapshot(dict):
    """``{path: (mtime_ns, size)}`` of the repository's files (short repr for hypothesis' reports)."""

    def __repr__(self):
        return f"<snapshot of {len(self)} files under {ROOT}>"


def _snapshot() -> _Snapshot:
    files = _Snapshot()
    for top, dirs, names in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in _SKIP_DIRS]
        for name in names:
            path = os.path.join(top, name)
            try:
                st_ = os.stat(path)
            except OSError:
                continue
            files[path] = (st_.st_mtime_ns, st_.st_size)
    return files


@pytest.fixture(scope="module")
def repo_before():
    get_registry()  # load the plugins once, before any example
    return _snapshot()


@contextlib.contextmanager
def inside(folder: Path):
    old = os.getcwd()
    folder.mkdir(parents=True, exist_ok=True)
    os.chdir(folder)
    try:
        yield folder
    finally:
        os.chdir(old)


def check(argv, capsys, folder: Path):
    """Run ``arlkit argv`` in ``folder`` and assert the promises of the module docstring."""
    capsys.readouterr()
    with inside(folder):
        try:
            code = main(list(argv))
        except SystemExit as err:  # argparse --help, say
            code = err.code
    out, err = capsys.readouterr()
    assert code in (0, 2), (argv, code, err)
    assert "Traceback" not in err and "Traceback" not in out, (argv, err)
    assert len(err.splitlines()) <= 1, (argv, err)
    if code == 2:
        assert err.startswith(("arlkit: error: ", "arlkit run: ", "arlkit: ", "arlkit plugins: ")), (argv, err)
        # Only built-in components run here: their build() refuses input with an ArlkitError of its
        # own; the registry's net for a plugin's unexpected exception would hide a bug.
        assert "failed to build:" not in err and "build() returned" not in err, (argv, err)
    for path in OUTSIDE:
        assert not os.path.exists(path), (argv, path)
    # Shown by --hypothesis-show-statistics: how many examples ran and which errors came up.
    reason = re.sub(r"^(arlkit: error: |arlkit run: |arlkit: )(file: p\.?\w*: )?", "", err.strip())
    event(f"exit {code}" + (f": {reason[:40]}" if code == 2 else ""))
    return code, out, err


def assert_repo_unchanged(before):
    after = _snapshot()
    changed = sorted(p for p in set(before) | set(after) if before.get(p) != after.get(p))
    assert not changed, f"files outside the temporary folder changed: {changed[:5]}"


# --- values ----------------------------------------------------------------------------------------
HUGE = ["1" + "0" * 400, "9" * 5000, "99999999999999999999999", "1e308", "1e400", "-1e400"]
NUMBERS = ["0", "1", "2", "3", "-1", "0.5", "1.5", "-0", "nan", "inf", "-inf", "0x10", "1_0", "\uff11", " 2 "] + HUGE
WORDS = ["true", "false", "yes", "auto", "none", "known", "unknown", "x", "é", "\x00", "a b", ";", "0.2;0.8",
         "0.1;0.2;0.7", "1;;2", "0.5;nan", "a=b", "random", "delayed", "immediate", "episodic", "q-learner",
         "beta-bernoulli", "dirichlet", "known-rewards", "known-transitions", "depth", "x" * 300]
VALUES = st.sampled_from(NUMBERS + WORDS)
SMALL_COUNTS = st.sampled_from(["1", "2", "3", "0", "-1", "x", "1.0", "", "1" + "0" * 400, "7" * 5000,
                                "10000001", "99999999999999999999999"])
PATHS = st.sampled_from(["run.rrd", "sub/x.rrd", ".", "", " ", "/", "/dev/null", "/dev/full", "a\x00b.rrd",
                         "../up.rrd"] + OUTSIDE[:2])

ENVS = {"bandit": ["p", "trials"], "late-fork": ["n", "episodes", "transitions", "transition_alpha"],
        "early-fork": ["n", "episodes", "transitions", "transition_alpha", "rewards", "chain_b"],
        "double-loop": ["l", "steps", "discount"],
        "random-mdp": ["seed", "states", "actions", "steps", "reward_alpha", "transition_alpha", "transitions"],
        "file": ["path"], "nosuch": ["n"], "": []}
AGENTS = {"random": ["query_prob"], "optimal": [], "optimal-minus-queries": ["k"],
          "q-learner": ["query", "n", "mu", "epsilon", "lr", "discount"], "first-n": ["n", "epsilon"],
          "mcch": ["mu"], "psrl": ["rewards", "transitions", "reward_alpha"], "optimistic": ["bonus"],
          "bamcp": ["u", "u_scale", "depth", "reuse", "expansion", "rollout", "rewards", "transitions", "k",
                    "temperature", "max_nodes", "capacity", "q_init", "reward_alpha", "transition_alpha"],
          "bamcp++": ["u", "depth", "reuse", "k", "temperature", "rollout_lr", "q_init"], "nosuch": [], "": []}
# Junk keys too: unknown keys must be named, never ignored or crash.
JUNK_KEYS = ["colour", "", "n n", "N", "path", "sims", "__class__", "é"]


# Values each key takes when the fuzzer plays it straight (most of the time: the deep paths
# are only reached by inputs that are mostly right).
GOOD = ["1", "2", "3", "0.5"]
GOOD_BY_KEY = {"transitions": ["known", "unknown", "dirichlet", "known-transitions", "auto"],
               "rewards": ["beta-bernoulli", "known-rewards", "auto"], "query": ["always", "never", "first-n", "mcch"],
               "expansion": ["immediate", "delayed"], "rollout": ["q-learner", "episodic", "random"],
               "u_scale": ["none", "depth"], "reuse": ["true", "false"], "p": ["0.2;0.8", "0.5", "0.1;0.5;0.9"],
               "seed": ["0", "7"], "max_nodes": ["2", "100"], "capacity": ["2", "64"]}


@st.composite
def spec(draw, table):
    real = [n for n in table if n not in ("nosuch", "")]
    name = draw(st.sampled_from(real)) if draw(st.integers(0, 9)) else draw(st.sampled_from(sorted(table)))
    keys = table.get(name, [])
    chosen = draw(st.lists(st.sampled_from(keys + JUNK_KEYS) if draw(st.integers(0, 4)) == 0 or not keys
                           else st.sampled_from(keys), max_size=3, unique=True))
    pairs = []
    for key in chosen:
        if key == "path":
            value = draw(PATHS)
        elif draw(st.integers(0, 3)):
            value = draw(st.sampled_from(GOOD_BY_KEY.get(key, GOOD)))
        else:
            value = draw(VALUES)
        pairs.append(f"{key}={value}")
    if name in ("bamcp", "bamcp++"):  # a tiny search, whatever else the spec says
        # Refused values (past the bound, or too large for an int64) are fine: they never run.
        sims = draw(st.sampled_from(["5", "20", "0", "-1", "100000001", "99999999999999999999999", "1e9", "10**8"]))
        pairs = [p for p in pairs if not p.startswith("sims=")] + [f"sims={sims}"]
    sep = "," if draw(st.integers(0, 5)) else draw(st.sampled_from([", ", ";", ""]))  # ';', '': bad grammar
    return name + (":" + sep.join(pairs) if pairs or not draw(st.integers(0, 5)) else "")


@st.composite
def run_argv(draw):
    if draw(st.integers(0, 9)) == 0:  # `arlkit plugins` with or without junk
        return ["plugins"] + draw(st.lists(st.sampled_from(["--json", "--colour", "x", "--json=1"]), max_size=2))
    argv = ["run", "--env", draw(spec(ENVS)), "--agent", draw(spec(AGENTS))]
    flag = draw(st.sampled_from(["--episodes", "--steps"]))
    argv += [flag, draw(st.sampled_from(["1", "2", "3"])) if draw(st.integers(0, 5)) else draw(SMALL_COUNTS)]
    for flag, good, values in (("--cost", ["0", "0.5"], VALUES), ("--seed", ["0", "3"], VALUES),
                               ("--record", ["run.rrd"], PATHS), ("--tree-every", ["0", "5"], VALUES)):
        if draw(st.integers(0, 5)) == 0:
            argv += [flag, draw(st.sampled_from(good)) if draw(st.integers(0, 2)) else draw(values)]
    if draw(st.integers(0, 7)) == 0:
        keys = draw(st.lists(st.sampled_from(["tree_every", "q_every", "max_tree_nodes", "colour"]), max_size=2,
                             unique=True))
        argv += ["--observer", "rerun:" + ",".join([f"path={draw(PATHS)}"] + [f"{k}={draw(VALUES)}" for k in keys])]
    argv += draw(st.lists(st.sampled_from(["--json", "--per-step", "--quiet"]), max_size=2, unique=True))
    return argv


@FUZZ
@given(argv=run_argv())
def test_fuzz_specs_and_flags(argv, capsys, tmp_path_factory, repo_before):
    folder = tmp_path_factory.getbasetemp() / "fuzz-specs" / uuid.uuid4().hex[:8]
    (folder / "sub").mkdir(parents=True)  # so that sub/x.rrd is a real place to write
    check(argv, capsys, folder)
    assert_repo_unchanged(repo_before)


# --- problem files ---------------------------------------------------------------------------------
JUNK_LEAVES = [True, False, None, "0.5", "x", -0.1, 1.5, 1e308, float("inf"), float("nan"), 10**400, -(10**30),
               [], [0.5], {}, {"a": 1}]
SCALAR_JUNK = JUNK_LEAVES + [0, 1, 2, 3, 10**7, 10**7 + 1, 0.5, "", "toml", [1, 2]]
FIELDS = ["num_actions", "transitions", "reward_means", "reward_scale", "start_state", "episode_length", "episodes",
          "steps", "discount", "query_cost", "regular_rl", "transitions_known", "rewards_known",
          "transition_prior_alpha", "name"]


@st.composite
def problem_data(draw):
    """A problem file's table: valid more often than not, with mutations of every kind."""
    S = draw(st.integers(1, 4))
    num_actions = draw(st.lists(st.integers(1, 3), min_size=S, max_size=S))
    rows = []
    for s in range(S):
        per_action = []
        for a in range(num_actions[s]):
            target = draw(st.integers(0, S - 1))
            per_action.append([1.0 if j == target else 0.0 for j in range(S)])
        rows.append(per_action)
    data = {"num_actions": num_actions, "transitions": rows,
            "reward_means": [[draw(st.floats(0, 1)) for _ in range(n)] for n in num_actions]}
    if draw(st.booleans()):
        data["reward_scale"] = [[draw(st.sampled_from([0.0, 1.0, 2.5, 1e6])) for _ in range(n)] for n in num_actions]
    if draw(st.booleans()):
        data["episode_length"] = draw(st.integers(1, 4))
        if draw(st.booleans()):
            data["episodes"] = draw(st.integers(1, 10**7))  # up to the bound; --steps keeps the run short
    for key in draw(st.lists(st.sampled_from(["start_state", "discount", "query_cost", "regular_rl",
                                              "transitions_known", "rewards_known", "transition_prior_alpha",
                                              "name", "steps"]), max_size=3, unique=True)):
        data[key] = draw(st.sampled_from({"start_state": [0, S - 1], "discount": [0.95, 1.0],
                                          "query_cost": [0.0, 0.5, 1e6], "regular_rl": [True, False],
                                          "transitions_known": [True, False], "rewards_known": [True, False],
                                          "transition_prior_alpha": [0.2, 1.0], "name": ["p"],
                                          "steps": [1, 3]}[key]))
    # Mutations: a wrong leaf deep in a table, a wrong scalar, an unknown or missing field,
    # a huge table asked for by a tiny file.
    for _ in range(draw(st.integers(0, 2))):
        kind = draw(st.integers(0, 4))
        if kind == 0:
            s, j, leaf = draw(st.integers(0, S - 1)), draw(st.integers(0, S - 1)), draw(st.sampled_from(JUNK_LEAVES))
            with contextlib.suppress(KeyError, IndexError, TypeError):  # the table may be junk already
                if draw(st.booleans()):
                    data["transitions"][s][0][j] = leaf
                else:
                    data["reward_means"][s][0] = leaf
        elif kind == 1:
            data[draw(st.sampled_from(FIELDS))] = draw(st.sampled_from(SCALAR_JUNK))
        elif kind == 2:
            data[draw(st.sampled_from(["colour", "", "episodez", "Num_actions"]))] = 1
        elif kind == 3:
            data.pop(draw(st.sampled_from(FIELDS)), None)
        else:
            data["num_actions"] = [1, draw(st.sampled_from([10**4, 10**8, 10**30]))]
    return data


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(v))
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v if x is not None) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items() if x is not None) + "}"
    return repr(v)


def to_toml(data: dict) -> str:
    return "".join(f"{json.dumps(k)} = {_toml_value(v)}\n" for k, v in data.items() if v is not None)


RUN_AGENTS = st.sampled_from(["random", "random:query_prob=1", "optimal", "q-learner", "first-n:n=1", "mcch",
                              "psrl", "bamcp:sims=10"])


@FUZZ
@given(data=problem_data(), fmt=st.sampled_from(["json", "toml"]), agent=RUN_AGENTS, dup=st.booleans(),
       as_json=st.booleans())
def test_fuzz_problem_files(data, fmt, agent, dup, as_json, capsys, tmp_path_factory, repo_before):
    folder = tmp_path_factory.getbasetemp() / "fuzz-files" / uuid.uuid4().hex[:8]
    folder.mkdir(parents=True)
    duplicated = fmt == "json" and dup and len(data) > 1
    if fmt == "json":
        text = json.dumps(data)
        if duplicated:  # a key given twice: refused, never last-wins
            first = next(iter(data))
            text = text[:-1] + f", {json.dumps(first)}: {json.dumps(data[first])}}}"
    else:
        text = to_toml(data)
    (folder / f"p.{fmt}").write_text(text)
    argv = ["run", "--env", f"file:path=p.{fmt}", "--agent", agent, "--steps", "3"] + (["--json"] if as_json else [])
    code, out, err = check(argv, capsys, folder)
    if duplicated:
        assert code == 2 and "is given twice in one object" in err, err
    if code == 0 and as_json:
        result = json.loads(out)  # strict JSON: no Infinity or NaN
        assert result["steps"] == 3
    assert_repo_unchanged(repo_before)


@st.composite
def raw_file(draw):
    kind = draw(st.integers(0, 5))
    if kind == 0:
        return draw(st.binary(max_size=200))
    if kind == 1:
        depth = draw(st.sampled_from([10, 1000, 100_000]))
        return ("[" * depth + "]" * depth).encode() if draw(st.booleans()) else ('{"a":' * depth + "1" + "}" * depth).encode()
    if kind == 2:
        digits = draw(st.sampled_from([400, 4301, 5000]))
        key = draw(st.sampled_from(["steps", "query_cost", "num_actions"]))
        return f'{{"{key}": {"7" * digits}}}'.encode()
    if kind == 3:
        text = to_toml({"num_actions": [1], "transitions": [[[1.0]]], "reward_means": [[0.5]]})
        return text[: draw(st.integers(0, len(text)))].encode()  # truncated
    if kind == 4:
        return draw(st.text(max_size=200)).encode("utf-8", "surrogatepass")
    return draw(st.sampled_from([b"", b"[]", b"null", b"1", b'"x"', b"NaN", b"\xef\xbb\xbf{}", b"\x00" * 64]))


@FUZZ
@given(raw=raw_file(), suffix=st.sampled_from([".json", ".toml", ".JSON", ""]))
def test_fuzz_raw_problem_files(raw, suffix, capsys, tmp_path_factory, repo_before):
    folder = tmp_path_factory.getbasetemp() / "fuzz-raw" / uuid.uuid4().hex[:8]
    folder.mkdir(parents=True)
    (folder / f"p{suffix}").write_bytes(raw)
    check(["run", "--env", f"file:path=p{suffix}", "--agent", "random", "--steps", "2"], capsys, folder)
    assert_repo_unchanged(repo_before)
