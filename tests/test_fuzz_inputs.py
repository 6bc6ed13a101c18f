"""Fuzz suite (issue 14): hostile and careless inputs through the command line.

Every example runs ``arlkit.cli.main`` in-process (a subprocess per example would cost a
second each) and asserts what docs/guarantees.md promises:

* the exit status is 0 or 2 (2: bad input, named in one line by the code that checks it, not
  by the registry's net for a plugin's unexpected exception);
* nothing on stderr looks like a traceback, and stderr has at most one line besides
  ``arlkit: warning:`` lines (one per key that has no effect);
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
import sys
import json
import os
import re
import uuid
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from arlkit.cli import main
from arlkit.registry import get_registry

ROOT = Path(__file__).resolve().parents[1]
LONG = os.environ.get("ARLKIT_FUZZ") == "long"
FUZZ = settings(max_examples=2000 if LONG else 100, deadline=None, derandomize=not LONG, database=None,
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
    # One line says what is wrong; a run that goes ahead may add one warning line per key that
    # has no effect (two such keys in one command are two warnings, each on its own line).
    problems = [line for line in err.splitlines() if not line.startswith("arlkit: warning: ")]
    assert len(problems) <= 1, (argv, err)
    if code == 2:
        assert re.match(r"arlkit( [a-z-]+)?: ", err), (argv, err)  # arlkit's own line, or argparse's for a command
        # Only built-in components run here: their build() refuses input with an ArlkitError of its
        # own; the registry's net for a plugin's unexpected exception would hide a bug.
        assert "failed to build:" not in err and "build() returned" not in err, (argv, err)
    for path in OUTSIDE:
        assert not os.path.exists(path), (argv, path)
    # Shown by --hypothesis-show-statistics: how many examples ran and which errors came up.
    reason = re.sub(r"^(arlkit: error: |arlkit run: |arlkit: )(file: p\.?\w*: )?", "", err.strip())
    with contextlib.suppress(InvalidArgument):  # outside a hypothesis test (the directed tests below)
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


# --- inputs that name a module to import (issue 26, item 2) ---------------------------------------
PROBE = "arlkit_fuzz_import_probe"


@pytest.mark.parametrize("env_id", [f"{PROBE}:Foo-v0", f"{PROBE}.sub:Foo-v0", f" {PROBE}:Foo", f"{PROBE}:"])
def test_a_gym_id_naming_a_module_is_refused_and_nothing_is_imported(env_id, capsys, tmp_path, monkeypatch):
    pytest.importorskip("gymnasium")
    monkeypatch.delenv("ARLKIT_ALLOW_GYM_MODULES", raising=False)
    (tmp_path / f"{PROBE}.py").write_text("open('imported', 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    exp = tmp_path / "e.toml"
    exp.write_text(f'name = "e"\n[[groups]]\nname = "g"\nenv = "gym:id={env_id}"\nepisodes = 2\n'
                   f'[[agents]]\nname = "r"\nspec = "random"\n')
    for argv in (["run", "--env", f"gym:id={env_id}", "--agent", "random"],
                 ["reproduce", str(exp), "--dry-run", "--out", str(tmp_path / "o")]):
        code, out, err = check(argv, capsys, tmp_path)
        assert code == 2 and "ARLKIT_ALLOW_GYM_MODULES=1" in err, (argv, err)
        assert PROBE not in sys.modules and not (tmp_path / "imported").exists(), argv


def test_a_gym_id_naming_a_module_is_imported_when_the_user_allows_it(capsys, tmp_path, monkeypatch):
    pytest.importorskip("gymnasium")
    monkeypatch.setenv("ARLKIT_ALLOW_GYM_MODULES", "1")
    name = PROBE + "_allowed"
    (tmp_path / f"{name}.py").write_text("open('imported', 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    code, out, err = check(["run", "--env", f"gym:id={name}:Foo-v0", "--agent", "random"], capsys, tmp_path)
    sys.modules.pop(name, None)
    assert code == 2 and "NameNotFound" in err, err  # imported, then Gymnasium found no Foo in it
    assert (tmp_path / "imported").exists()


# --- outputs: a failed run replaces nothing, two outputs never share a file (issue 26, items 5, 6) -
def test_a_failed_run_leaves_the_recording_that_was_there(capsys, tmp_path):
    pytest.importorskip("rerun")
    (tmp_path / "keep.rrd").write_bytes(b"someone's recording")
    code, out, err = check(["run", "--env", "bandit", "--agent", "bayes-optimal:max_states=1", "--record",
                            "keep.rrd"], capsys, tmp_path)
    assert code == 2 and "max_states=1" in err, err
    assert (tmp_path / "keep.rrd").read_bytes() == b"someone's recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.rrd"], "a temporary file was left behind"


def test_a_run_that_succeeds_replaces_its_recording_in_one_rename(capsys, tmp_path):
    pytest.importorskip("rerun")
    (tmp_path / "new.rrd").write_bytes(b"old")
    code, out, err = check(["run", "--env", "bandit", "--episodes", "2", "--agent", "random", "--record", "new.rrd"],
                           capsys, tmp_path)
    assert code == 0 and "recording written to new.rrd" in out, err
    data = (tmp_path / "new.rrd").read_bytes()
    assert data != b"old" and data[:4] == b"RRF2"  # a complete Rerun file, not the old bytes
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.rrd"]


@pytest.mark.parametrize("argv", [
    ["--record", "o.rrd", "--observer", "rerun:path=o.rrd"],
    ["--record", "o.rrd", "--observer", "rerun:path=./sub/../o.rrd"],
    ["--observer", "rerun", "--observer", "rerun:path=run.rrd"],
])
def test_two_outputs_on_one_file_are_refused(argv, capsys, tmp_path):
    pytest.importorskip("rerun")
    (tmp_path / "sub").mkdir()
    code, out, err = check(["run", "--env", "bandit", "--episodes", "2", "--agent", "random"] + argv, capsys,
                           tmp_path)
    assert code == 2 and "two outputs cannot share one file" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"], "something was written"


def test_observer_rerun_says_where_it_wrote(capsys, tmp_path):
    pytest.importorskip("rerun")
    code, out, err = check(["run", "--env", "bandit", "--episodes", "2", "--agent", "random", "--observer", "rerun"],
                           capsys, tmp_path)
    assert code == 0 and "recording written to run.rrd" in out and (tmp_path / "run.rrd").exists(), (out, err)


# --- counts that would allocate without bound (issue 26, item 7) ----------------------------------
@pytest.mark.parametrize("argv, flag", [
    (["demo", "--seeds", "1000000000"], "--seeds"),
    (["demo", "--runs", "100001"], "--runs"),
    (["demo", "--workers", "100000"], "--workers"),
    (["evaluate", "--env", "bandit", "--agent", "random", "--draws", "100000000000"], "--draws"),
    (["evaluate", "--env", "bandit", "--agent", "random", "--workers", "257"], "--workers"),
    (["run", "--env", "bandit", "--agent", "random", "--seeds", "4", "--workers", "100000"], "--workers"),
    (["reproduce", "fig3", "--budget", "smoke", "--dry-run", "--workers", "100000"], "--workers"),
    (["bench", "--quick", "--nojit-sims", "100000000000"], "--nojit-sims"),
    (["bench", "--quick", "--sims", "100000001"], "--sims"),
])
def test_counts_past_their_bound_are_refused_before_any_work(argv, flag, capsys, tmp_path):
    from arlkit.limits import MAX_RUNS, MAX_WORKERS

    code, out, err = check(argv, capsys, tmp_path)
    assert code == 2 and f"argument {flag}: must be an integer 1.." in err, err
    bound = {"--workers": MAX_WORKERS, "--seeds": MAX_RUNS, "--runs": MAX_RUNS, "--draws": MAX_RUNS}.get(flag)
    if bound is not None:
        assert f"1..{bound}," in err, err
    assert list(tmp_path.iterdir()) == []


def test_the_api_refuses_the_same_counts():
    from arlkit.errors import ConfigError
    from arlkit.evaluation import evaluate
    from arlkit.experiments import execute_cells

    with pytest.raises(ConfigError, match="draws must be an integer 1..100,000"):
        evaluate("bandit", "random", draws=10**11)
    with pytest.raises(ConfigError, match="workers must be an integer 1..256"):
        execute_cells([], on_result=print, workers=100000)


# --- FIFOs where a file is read (issue 26, item 10) -----------------------------------------------
FIFO_EXPERIMENT = ('name = "f"\n[[groups]]\nname = "g"\nenv = "bandit"\nepisodes = 2\n'
                   '[[agents]]\nname = "r"\nspec = "random"\n')


def _fifo_cases(folder: Path):
    """``(argv, the FIFO's path)``: every file a command reads, given as a FIFO nobody writes."""
    (folder / "e.toml").write_text(FIFO_EXPERIMENT)
    for name in ("x.toml", "t.json", "x.rrd", "p.toml"):
        os.mkfifo(folder / name)
    for sub in ("report", "store", "meta"):
        (folder / sub).mkdir()
    os.mkfifo(folder / "report" / "runs.jsonl")
    os.mkfifo(folder / "store" / "runs.jsonl")
    (folder / "meta" / "runs.jsonl").write_text("")
    os.mkfifo(folder / "meta" / "experiment.json")
    return [
        (["reproduce", "x.toml", "--dry-run"], "x.toml"),
        (["experiment", "show", "x.toml"], "x.toml"),
        (["reproduce", "fig3", "--budget", "smoke", "--dry-run", "--tuned", "t.json", "--out", "o"], "t.json"),
        (["report", "report"], "runs.jsonl"),
        (["reproduce", "e.toml", "--out", "store", "--quiet", "--no-report"], "runs.jsonl"),
        (["reproduce", "e.toml", "--out", "report", "--dry-run"], "runs.jsonl"),
        (["report", "meta"], "experiment.json"),
        (["view", "x.rrd", "--log"], "x.rrd"),
        (["run", "--env", "bandit", "--episodes", "2", "--agent", "random", "--record", "x.rrd"], "x.rrd"),
        (["run", "--env", "file:path=p.toml", "--agent", "random"], "p.toml"),
    ]


_FIFO_DRIVER = """
import contextlib, io, json, sys
from arlkit.cli import main
for argv in json.loads(sys.argv[1]):
    print(json.dumps({"start": argv}), flush=True)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as e:
            code = e.code
    print(json.dumps({"argv": argv, "code": code, "err": err.getvalue()}), flush=True)
"""


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="FIFOs are POSIX")
def test_a_fifo_is_refused_everywhere_a_file_is_read_or_written(capsys, tmp_path):
    """In one child process with a timeout, so that a command that blocks on a FIFO fails the
    test (in this process it would hang the suite) and is named (the last case it started);
    one process for every case, as its start-up is most of each case's time."""
    import json
    import subprocess

    cases = _fifo_cases(tmp_path)
    try:
        proc = subprocess.run([sys.executable, "-c", _FIFO_DRIVER, json.dumps([argv for argv, _ in cases])],
                              cwd=tmp_path, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        lines = [json.loads(line) for line in out.splitlines()]
        started = [r["start"] for r in lines if "start" in r]
        finished = [r["argv"] for r in lines if "code" in r]
        pytest.fail(f"blocked on a FIFO: {started[-1]}" if len(started) > len(finished)
                    else f"timed out after {len(finished)} of {len(cases)} cases")
    assert proc.returncode == 0, proc.stderr
    results = [r for r in map(json.loads, proc.stdout.splitlines()) if "code" in r]
    assert [r["argv"] for r in results] == [argv for argv, _ in cases]
    for (argv, fifo), r in zip(cases, results):
        err = r["err"].strip()
        assert r["code"] == 2, (argv, r["code"], err)
        assert len(err.splitlines()) == 1 and "Traceback" not in err, (argv, err)
        assert fifo in err and ("FIFO" in err or "not a regular file" in err), (argv, err)


# --- stdout that cannot be written: one rule, exit 1 (issue 26, items 11, 13) ---------------------
STDOUT_COMMANDS = [["run", "--env", "bandit", "--episodes", "2", "--agent", "random"],
                   ["run", "--env", "bandit", "--episodes", "2", "--agent", "random", "--json"],
                   ["experiment", "list"], ["--help"], ["run", "--help"], ["plugins"],
                   ["reproduce", "fig3", "--budget", "smoke", "--dry-run", "--out", "o"]]


@pytest.mark.parametrize("how", ["closed", "full"])
@pytest.mark.parametrize("argv", STDOUT_COMMANDS, ids=lambda a: " ".join(a[:2]))
def test_unwritable_stdout_exits_1_with_one_line_for_every_command(argv, how, tmp_path):
    import subprocess

    if how == "full" and not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    redirect = ">&-" if how == "closed" else ">/dev/full"
    cmd = " ".join(["exec", sys.executable, "-c", "'import sys; from arlkit.cli import main; sys.exit(main())'"]
                   + [f"'{a}'" for a in argv] + [redirect])
    proc = subprocess.run(["bash", "-c", cmd], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    err = proc.stderr.strip()
    assert proc.returncode == 1, (argv, proc.returncode, err)
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err == ("arlkit: error: cannot write the output: "
                   + ("stdout is closed" if how == "closed" else "No space left on device")), err


# --- damaged recordings (issue 26, item 11) -------------------------------------------------------
def test_view_log_on_a_truncated_or_corrupted_recording_is_one_line(capsys, tmp_path):
    pytest.importorskip("rerun")
    code, _, err = check(["run", "--env", "bandit", "--episodes", "3", "--agent", "random", "--record", "ok.rrd"],
                         capsys, tmp_path)
    assert code == 0, err
    data = (tmp_path / "ok.rrd").read_bytes()
    (tmp_path / "cut.rrd").write_bytes(data[: len(data) // 3])
    flipped = bytearray(data)
    for i in range(200, len(flipped), 97):
        flipped[i] ^= 0xFF
    (tmp_path / "bad.rrd").write_bytes(bytes(flipped))
    (tmp_path / "head.rrd").write_bytes(data[:4] + b"\x00" * 64)
    for name in ("cut.rrd", "bad.rrd", "head.rrd"):
        code, out, err = check(["view", name, "--log"], capsys, tmp_path)
        assert code == 2 and name in err, (name, err)


# --- an allocation the machine refuses (issue 26, item 11) ----------------------------------------
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS as on Linux")
def test_a_tree_the_memory_limit_refuses_is_one_line(tmp_path):
    import resource
    import subprocess

    def limit():  # 800 MB of address space: enough for numba, not for 4,000,000 nodes (500 MB) on top
        resource.setrlimit(resource.RLIMIT_AS, (800 * 10**6, 800 * 10**6))

    proc = subprocess.run([sys.executable, "-c", "import sys; from arlkit.cli import main; sys.exit(main())", "run",
                           "--env", "bandit", "--episodes", "2", "--agent", "bamcp:sims=100,capacity=4000000"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600, preexec_fn=limit)
    err = proc.stderr.strip()
    assert proc.returncode == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, (proc.returncode, err)
    assert "out of memory" in err and "capacity" in err, err


# --- the smaller list (issue 26) ------------------------------------------------------------------
@pytest.mark.parametrize("argv, expected", [
    (["run", "--env", "bandit:p=0.5;;0.5", "--agent", "random"], "bandit: p must be a list of numbers"),
    (["run", "--env", "bandit", "--agent", "bamcp:sims=\uff11\uff10"], "bamcp: sims must be an integer"),
    (["run", "--env", "bandit", "--agent", "random", "--episodes", "\uff11\uff10"], "--episodes: must be an integer"),
    (["run", "--env", "bandit", "--agent", "random", "--seeds", "\uff13"], "--seeds: must be a range"),
    (["run", "--env", "categorical-bandit:levels=1;1", "--agent", "random"], "levels must be distinct numbers"),
    (["reproduce", "fig3", "--budget", "smoke", "--dry-run", "--out", "o", "--set", "runs=5", "--set", "runs=1"],
     "--set runs is given twice"),
])
def test_inputs_once_silently_accepted_are_one_line(argv, expected, capsys, tmp_path):
    code, out, err = check(argv, capsys, tmp_path)
    assert code == 2 and expected in err, err


def test_a_trailing_semicolon_still_ends_a_list(capsys, tmp_path):
    code, out, err = check(["run", "--env", "bandit:p=0.2;0.8;", "--episodes", "2", "--agent", "random", "--json"],
                           capsys, tmp_path)
    assert code == 0 and json.loads(out)["env"] == "bandit:p=0.2;0.8;", err


def test_experiment_show_without_budget_falls_back_as_reproduce_does(capsys, tmp_path):
    exp = tmp_path / "paper-only.toml"
    exp.write_text(FIFO_EXPERIMENT)  # defines no budget at all: its [vars] are the paper's
    code, out, err = check(["experiment", "show", str(exp)], capsys, tmp_path)
    assert code == 0 and "variables at budget paper" in out, (out, err)


@pytest.fixture(scope="module")
def escaped_recording(tmp_path_factory):
    """A recording whose decision log and notes hold terminal escape sequences (text from a
    recording is someone else's: a problem's or a plugin's name, a hand-made file)."""
    rr = pytest.importorskip("rerun")
    path = tmp_path_factory.mktemp("escaped") / "e.rrd"
    rec = rr.RecordingStream("arlkit")
    rec.save(str(path))
    rec.log("decisions/notes", rr.TextLog("note \x1b]0;owned\x07 from \x1b[31mred"), static=True)
    for t in range(3):
        rec.set_time("step", sequence=t)
        rec.log("decisions", rr.TextLog(f"t={t} s=0: \x1b[2Jcleared the screen"))
    rec.flush()
    rec.disconnect()
    return path


def test_view_log_escapes_control_characters_and_says_when_no_step_matches(escaped_recording, capsys, tmp_path):
    code, out, err = check(["view", str(escaped_recording), "--log"], capsys, tmp_path)
    assert code == 0 and "\x1b" not in out and "\x07" not in out, out
    assert "t=1 s=0: \\x1b[2Jcleared the screen" in out and "\\x07" in out, out  # shown as escapes
    code, out, err = check(["view", str(escaped_recording), "--log", "--steps", "99"], capsys, tmp_path)
    assert code == 2 and out == "" and "no decision at the steps asked for" in err, (out, err)


def test_view_print_command_quotes_the_path_and_web_addresses_are_checked(escaped_recording, capsys, tmp_path):
    import shlex
    import shutil

    hostile = tmp_path / "a;touch pwned $(id).rrd"
    shutil.copy(escaped_recording, hostile)
    code, out, err = check(["view", str(hostile), "--print-command"], capsys, tmp_path)
    assert code == 0 and shlex.split(out.strip())[-1] == str(hostile), out
    for argv, expected in ((["--port", "0"], "--port 0"), (["--grpc-port", "0"], "--grpc-port 0"),
                           (["--bind", "no such host!"], "--bind 'no such host!'")):
        code, out, err = check(["view", str(escaped_recording), "--web"] + argv, capsys, tmp_path)
        assert code == 2 and expected in err and "serving" not in err + out, (argv, err)


def test_the_web_address_brackets_an_ipv6_bind():
    pytest.importorskip("rerun")
    from arlkit_viewer.cli import web_address

    assert web_address("::1", 9090) == "http://[::1]:9090"
    assert web_address("127.0.0.1", 9090) == "http://127.0.0.1:9090"
    assert web_address("localhost", 80) == "http://localhost:80"


def test_the_bamcp_pp_unknown_key_error_lists_bamcp_pp_defaults(capsys, tmp_path):
    code, out, err = check(["run", "--env", "bandit", "--agent", "bamcp++:nope=1"], capsys, tmp_path)
    assert code == 2 and "bamcp++: unknown key 'nope'" in err, err
    assert "expansion=delayed" in err and "rollout=episodic" in err, err  # bamcp++'s, not bamcp's
