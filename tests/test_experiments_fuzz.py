"""Fuzzing the experiment commands: experiment files, --tuned files and results files.

Every property runs the CLI in this process (``arlkit.cli.main``) on generated input and
asserts what the CLI promises for any input: it returns 0 or 2 (an exception escaping
``main`` would be a traceback and fails the test), prints at most one line on stderr, and
touches no file outside its output folder. The inputs mix structured documents (the real
keys with values of every JSON/TOML kind, valid and not), mutations of valid files (bytes
deleted, inserted, lines duplicated) and raw bytes.

Examples per property: 50 in the normal run (deterministic: ``derandomize``), 2,000 with
``ARLKIT_FUZZ=long`` (random, a different sample each time).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arlkit.cli import main

LONG = os.environ.get("ARLKIT_FUZZ") == "long"
FUZZ = settings(max_examples=2000 if LONG else 50, deadline=None, derandomize=not LONG, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                       HealthCheck.data_too_large])

# --- values --------------------------------------------------------------------------------
# No lone surrogates: TOML cannot encode them, and they would only test the TOML parser.
text = st.text(alphabet=st.characters(exclude_categories=["Cs"]), max_size=12)
scalars = (st.none() | st.booleans() | st.integers(-3, 12) | st.integers() | st.floats(allow_nan=True)
           | text | st.sampled_from(["{runs}", "{h}", "{nope}", "range(3)", "range(1000000000)",
                                                   "range(2, 1)", "{h}{h}", "bandit", "random", "../../x"]))
json_values = st.recursive(scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(text, c, max_size=4),
                           max_leaves=12)


def toml_value(v) -> str:
    """A TOML rendering of a JSON-like value (invalid TOML is fine: it is part of the test)."""
    if v is None:
        return '""'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{toml_string(k)} = {toml_value(x)}" for k, x in v.items()) + "}"


def toml_string(v: str) -> str:
    out = []
    for ch in v:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


ENVS = ["bandit", "bandit:p=0.2;0.8", "late-fork:n={n}", "late-fork:n=2", "random-mdp:seed={h}"]
BAD_ENVS = ["nosuch-env", "bandit:p=2", "late-fork:n=-1", "bandit:p={q}"]
AGENTS = ["random", "optimal", "random:query_prob={q}", "first-n:n={h}", "optimal-minus-queries:k=1",
          "first-n:n=1,epsilon=0.1"]
BAD_AGENTS = ["nosuch-agent", "random:query_prob=7", "first-n:n={q}"]


@st.composite
def experiment_documents(draw, wild: bool) -> str:
    """A TOML experiment with the real keys. ``wild``: any key may hold any value, and bad
    names, specs and bogus keys appear; otherwise values are plausible (the file often
    plans and runs, so the report sees real records)."""
    def pick(good, bad=()):
        choice = st.sampled_from(list(good) + (list(bad) if wild else []))
        return st.integers(0, 7).flatmap(lambda i: json_values if wild and i == 0 else choice)

    def maybe_key():
        return draw(st.integers(0, 2)) > 0 if not wild else draw(st.booleans())

    lines = []
    top = {"name": pick(["fz", "x y"], ["a|b", "../../up", ""]),
           "report": pick([["table"], ["curve"], ["table", "scatter"], ["query-prob"], ["q-vs-sims"]],
                          ["tune", ["pie"]]),
           "x": pick(["episodes", "n", "q"]), "metric": pick(["return", "queries", "earned"], ["cost"]),
           "mode": pick(["run"], ["first-decision", "walk"]), "record": pick([["queried"], ["rewards", "actions"]],
                                                                             ["states", ["x"]]),
           "cost": pick([0.5, 0], [-1, 1e308]), "seed": pick([0, 7, 2 ** 63 - 1], [-1, 2 ** 64]),
           "chunk_sims": pick([0, 10], ["{h}"]), "tuned": pick([], ["tune", "../x"]), "bogus": pick([], [1])}
    for key, strategy in top.items():
        if key == "name" and (not wild or draw(st.booleans())) or key != "name" and maybe_key():
            value = draw(strategy) if (wild or key not in ("tuned", "bogus")) else None
            if value is not None:
                lines.append(f"{key} = {toml_value(value)}")
    if maybe_key():
        lines.append("[vars]")
        for key in draw(st.lists(st.sampled_from(["runs", "h", "n", "q", "sims", "a"]), max_size=5, unique=True)):
            lines.append(f"{key} = {toml_value(draw(pick([1, 2, [1, 2]], ['{h}', '{a}', 0.5, 0])))}")
    if maybe_key():
        lines.append("[budgets.smoke]")
        for key in draw(st.lists(st.sampled_from(["runs", "h"] + (["zz"] if wild else [])), max_size=2, unique=True)):
            lines.append(f"{key} = {toml_value(draw(pick([1, 2], [0, 3])))}")
    if wild and draw(st.booleans()):
        lines.append("[tune]")
        lines.append(f"global = {toml_value(draw(pick(['g', 'h'])))}")
    for _ in range(draw(st.integers(0 if wild else 1, 2))):
        lines.append("[[groups]]")
        fields = {"name": pick(["g", "h"]), "env": pick(ENVS, BAD_ENVS),
                  "grid": pick([{"n": [1, 2]}, {"episodes": "{h}"}, {"n": "range(1, 3)"}, {"episodes": [1, 2]}],
                               [{"q": [0.0, 0.5]}, {"n": "range(1000000000)"}]),
                  "runs": pick([1, 2, "{runs}"], [0, "{nope}"]), "episodes": pick([1, 2, 4], [0]),
                  "steps": pick([], [0, 3]), "agents": pick([["a"]], [["b"], "a"]),
                  "paper": pick([{"a": "1.0[0.5]"}, {"a": 3}], [{"a": "x[y]"}]), "cost": pick([0.5], ["{q}"])}
        for key, strategy in fields.items():
            if key in ("name", "env") or maybe_key():
                value = draw(strategy) if (wild or key != "steps") else None
                if value is not None:
                    lines.append(f"{key} = {toml_value(value)}")
    for i in range(draw(st.integers(0 if wild else 1, 2))):
        lines.append("[[agents]]")
        fields = {"name": pick(["a", "b"][i:i + 1] if not wild else ["a", "b"]), "spec": pick(AGENTS, BAD_AGENTS),
                  "grid": pick([{"q": [0.0, 0.5]}, {"h": [1, 2]}], [{"n": [1]}])}
        for key, strategy in fields.items():
            if key in ("name", "spec") or maybe_key():
                lines.append(f"{key} = {toml_value(draw(strategy))}")
    if maybe_key():
        lines.append("[[references]]")
        lines.append(f"label = {toml_value(draw(pick(['line'])))}")
        lines.append(f"slope = {toml_value(draw(pick([0.5, -1.0])))}")
    return "\n".join(lines) + "\n"


VALID = """name = "fz"
report = ["table", "curve", "query-prob", "scatter"]
record = ["queried"]
x = "episodes"
[vars]
runs = 2
h = [1, 3]
[[groups]]
name = "g"
env = "bandit:p=0.2;0.8"
grid = { episodes = "{h}" }
runs = "{runs}"
paper = { a = "1.0[0.5]" }
[[agents]]
name = "a"
spec = "random:query_prob={q}"
grid = { q = [0.0, 0.5] }
[[agents]]
name = "b"
spec = "optimal"
"""


@st.composite
def mutated(draw, text: str) -> bytes:
    """``text`` with a few random edits: slices deleted, bytes inserted, lines duplicated."""
    data = bytearray(text.encode())
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "insert", "duplicate", "replace"]))
        i = draw(st.integers(0, len(data)))
        if op == "delete":
            del data[i:i + draw(st.integers(1, 20))]
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=8) | st.sampled_from(
                [b"[", b"]", b"{", b'"', b"\n[[groups]]\n", b"=", b"\x00", b"\xff"]))
        elif op == "duplicate":
            lines = bytes(data).split(b"\n")
            k = draw(st.integers(0, max(len(lines) - 1, 0)))
            lines.insert(k, lines[k] if lines else b"")
            data = bytearray(b"\n".join(lines))
        else:
            for old, new in ((b"2", b"-2"), (b"runs", b"runz"), (b"0.5", b"true"), (b"episodes", b"steps")):
                if draw(st.booleans()):
                    data = bytearray(bytes(data).replace(old, new, 1))
    return bytes(data)


experiment_bytes = (experiment_documents(wild=False).map(str.encode) | experiment_documents(wild=True).map(str.encode)
                    | mutated(VALID) | st.binary(max_size=200))


# --- the harness ---------------------------------------------------------------------------
def _snapshot(root: Path, skip: Path) -> dict:
    out = {}
    for p in root.rglob("*"):
        if skip == p or skip in p.parents:
            continue
        st_ = p.lstat()
        out[str(p)] = (st_.st_size, st_.st_mtime_ns, p.is_dir())
    return out


def run_cli(capsys, argv: list[str], ws: Path, out: Path) -> int:
    """``main(argv)`` in ``ws`` (the working directory): 0 or 2, at most one stderr line, and
    nothing outside ``out`` created or changed."""
    capsys.readouterr()
    before = _snapshot(ws, out)
    cwd = os.getcwd()
    os.chdir(ws)
    try:
        code = main(argv)
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    assert code in (0, 2), (argv, code, err)
    assert len(err.strip().splitlines()) <= 1, err
    assert "Traceback" not in err, err
    assert _snapshot(ws, out) == before, "a file outside the output folder was touched"
    return code


# --- the properties ------------------------------------------------------------------------
@FUZZ
@given(data=experiment_bytes)
def test_any_experiment_file(capsys, data):
    with tempfile.TemporaryDirectory() as tmp:
        ws = Path(tmp)
        exp = ws / "exp.toml"
        exp.write_bytes(data)
        out = ws / "out"
        for argv in (["reproduce", str(exp), "--dry-run", "--out", str(out)],
                     ["reproduce", str(exp), "--dry-run", "--out", str(out), "--budget", "smoke",
                      "--set", "runs=3"],
                     ["experiment", "show", str(exp)]):
            run_cli(capsys, argv, ws, out)
        # Files that plan run for real (small: the values above are small), then report.
        if run_cli(capsys, ["reproduce", str(exp), "--dry-run", "--out", str(out)], ws, out) == 0:
            if run_cli(capsys, ["reproduce", str(exp), "--out", str(out), "--quiet", "--no-plots", "--no-rerun"],
                       ws, out) == 0:
                run_cli(capsys, ["report", str(out), "--no-plots", "--no-rerun"], ws, out)


def _maybe(strategy):
    """Mostly ``strategy``, sometimes any value at all."""
    return st.integers(0, 7).flatmap(lambda i: json_values if i == 0 else strategy)


tuned_documents = st.one_of(
    st.fixed_dictionaries({}, optional={
        "params": _maybe(st.dictionaries(st.sampled_from(["BAMCP++.u", "BAMCP++.k", "First-N.n", "MCCH.mu", "x"]),
                                         _maybe(st.sampled_from([1, 3.0, 20.0, -1, "ten"])))),
        "per_group": _maybe(st.dictionaries(st.sampled_from(["Late4-30", "Rand-25", "nope"]), json_values)),
        "scores": json_values, "global_group": json_values, "experiment": json_values, "budget": json_values,
        "other": json_values}).map(lambda d: json.dumps(d, allow_nan=True).encode()),
    json_values.map(lambda v: json.dumps(v).encode()),
    mutated('{"params": {"BAMCP++.u": 3.0, "First-N.n": 1}, "per_group": {"Late4-30": {"MCCH.mu": 200.0}}}'),
    st.binary(max_size=100))


@FUZZ
@given(data=tuned_documents)
def test_any_tuned_file(capsys, data):
    with tempfile.TemporaryDirectory() as tmp:
        ws = Path(tmp)
        tuned = ws / "tuned.json"
        tuned.write_bytes(data)
        out = ws / "out"
        run_cli(capsys, ["reproduce", "table1", "--budget", "smoke", "--tuned", str(tuned), "--dry-run",
                         "--out", str(out)], ws, out)


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished results folder (runs.jsonl and experiment.json) to damage."""
    root = tmp_path_factory.mktemp("fuzz-results")
    exp = root / "exp.toml"
    exp.write_text(VALID)
    assert main(["reproduce", str(exp), "--out", str(root / "res"), "--quiet", "--no-report"]) == 0
    return root


def _record_variants(lines: list[bytes]):
    recs = [json.loads(line) for line in lines]
    field = st.sampled_from(sorted({k for r in recs for k in r}) + ["extra"])
    changed = st.tuples(st.integers(0, len(recs) - 1), field, json_values).map(
        lambda t: json.dumps({**recs[t[0]], t[1]: t[2]}, allow_nan=True).encode())
    dropped = st.tuples(st.integers(0, len(recs) - 1), field).map(
        lambda t: json.dumps({k: v for k, v in recs[t[0]].items() if k != t[1]}).encode())
    return changed | dropped | json_values.map(lambda v: json.dumps(v, allow_nan=True).encode()) \
        | st.binary(max_size=40) | st.sampled_from(lines)


@pytest.mark.slow  # fuzz: 50 generated results folders
@FUZZ
@given(data=st.data())
def test_any_results_folder(capsys, finished, data):
    src_lines = (finished / "res" / "runs.jsonl").read_bytes().splitlines()
    meta = json.loads((finished / "res" / "experiment.json").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        ws = Path(tmp)
        out = ws / "res"
        out.mkdir()
        lines = data.draw(st.lists(_record_variants(src_lines), max_size=6))
        cut = data.draw(st.sampled_from([b"", b"\n", b'{"key": "cut off'])) if lines else b""
        (out / "runs.jsonl").write_bytes(b"\n".join(lines) + (b"\n" if lines else b"") + cut)
        choice = data.draw(st.sampled_from(["keep", "field", "experiment field", "random", "bytes", "absent"]))
        if choice == "keep":
            text = json.dumps(meta)
        elif choice == "field":
            text = json.dumps({**meta, data.draw(st.sampled_from(sorted(meta))): data.draw(json_values)},
                              allow_nan=True)
        elif choice == "experiment field":
            key = data.draw(st.sampled_from(sorted(meta["experiment"]) + ["name", "name"]))
            value = data.draw(st.sampled_from(["../../x", "/abs", "a b"]) | json_values)
            text = json.dumps({**meta, "experiment": {**meta["experiment"], key: value}}, allow_nan=True)
        elif choice == "random":
            text = json.dumps(data.draw(json_values), allow_nan=True)
        else:
            text = None
        if choice == "bytes":
            (out / "experiment.json").write_bytes(data.draw(st.binary(max_size=60)))
        elif text is not None:
            (out / "experiment.json").write_text(text)
        exp = ws / "exp.toml"
        exp.write_text(VALID)
        for argv in (["report", str(out), "--no-rerun"],
                     ["report", str(out / "runs.jsonl"), "--no-plots", "--no-rerun"],
                     ["reproduce", str(exp), "--out", str(out), "--dry-run"],
                     ["reproduce", str(exp), "--out", str(out), "--quiet", "--no-plots", "--no-rerun"]):
            run_cli(capsys, argv, ws, out)


# --- where tuned values may come from (issue 26, item 3) -------------------------------------
TUNED_TOY = """
name = "tuned-toy"
tuned = "tt"
[vars]
"R.q" = 0.25
runs = 1
[budgets.smoke]
runs = 1
[[groups]]
name = "bandit"
env = "bandit:p=0.2;0.8"
episodes = 2
runs = "{runs}"
[[agents]]
name = "R"
spec = "random:query_prob={R.q}"
"""


def _tuned_file(path: Path, q: float):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"params": {"R.q": q}}))


def test_tuned_values_are_read_only_from_tuned_the_out_folder_or_the_default_results_folder(tmp_path, capsys,
                                                                                          monkeypatch):
    exp = tmp_path / "t.toml"
    exp.write_text(TUNED_TOY)
    ws = tmp_path / "ws"
    ws.mkdir()
    monkeypatch.chdir(ws)
    out = tmp_path / "shared" / "a" / "b"
    # Planted where the old fallback looked: OUT/../../tt/smoke/tuned.json (a world-writable /tmp, say).
    _tuned_file(tmp_path / "shared" / "tt" / "smoke" / "tuned.json", 0.75)

    def planned_q(*extra):
        capsys.readouterr()
        assert main(["reproduce", str(exp), "--budget", "smoke", "--out", str(out), "--dry-run", *extra]) == 0
        text = capsys.readouterr().out
        return text

    assert "none found" in planned_q()  # the planted file is not read
    _tuned_file(ws / "results" / "tt" / "smoke" / "tuned.json", 0.5)  # the documented default folder
    assert f"from {ws / 'results' / 'tt' / 'smoke' / 'tuned.json'} (R.q=0.5)" in planned_q()
    out.mkdir(parents=True)
    (out / ".arlkit-results").touch()  # an arlkit results folder (an unmarked one with files is refused)
    _tuned_file(out / "tuned.json", 0.125)  # the output folder itself comes first
    assert f"from {out / 'tuned.json'} (R.q=0.125)" in planned_q()
    given = tmp_path / "mine.json"
    _tuned_file(given, 1.0)
    assert f"from {given} (R.q=1.0)" in planned_q("--tuned", str(given))
    # The source is named in the run's provenance (experiment.json) and the run used its value.
    out2 = tmp_path / "o2"
    assert main(["reproduce", str(exp), "--budget", "smoke", "--out", str(out2), "--quiet", "--no-report",
                 "--tuned", str(given)]) == 0
    meta = json.loads((out2 / "experiment.json").read_text())
    assert meta["tuned_source"].startswith(f"from {given} ")
    (rec,) = [json.loads(line) for line in (out2 / "runs.jsonl").read_text().splitlines()]
    assert rec["agent_spec"] == "random:query_prob=1.0"


# --- [vars] lists that refer to each other (issue 26, item 8) ---------------------------------
def _list_bomb(levels: int, use: int) -> str:
    """``a0`` a list of ten numbers, each ``aN`` ten ``"{aN-1}"``: ``a9`` written out is 10^10
    numbers (about 34 GB), from an 894-byte file."""
    lines = ['name = "bomb"', "[vars]", "a0 = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]"]
    lines += [f"a{n} = [" + ", ".join([f'"{{a{n - 1}}}"'] * 10) + "]" for n in range(1, levels + 1)]
    lines += ["[[groups]]", 'name = "g"', 'env = "bandit"', "episodes = 2", f'grid = {{ x = "{{a{use}}}" }}',
              "[[agents]]", 'name = "r"', 'spec = "random"']
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("use", [9, 8, 5])
def test_a_list_variable_bomb_is_refused_before_it_is_built(tmp_path, capsys, use):
    import time

    exp = tmp_path / "bomb.toml"
    exp.write_text(_list_bomb(9, use))
    assert len(exp.read_bytes()) < 1000
    for argv in (["reproduce", str(exp), "--dry-run", "--out", str(tmp_path / "o")],
                 ["experiment", "show", str(exp)]):
        started = time.perf_counter()
        code = run_cli(capsys, argv, tmp_path, tmp_path / "o")
        elapsed = time.perf_counter() - started
        assert code == 2
        assert elapsed < 10, f"{argv[0]} took {elapsed:.1f} s"


def test_the_list_bomb_error_is_one_short_line(tmp_path, capsys):
    exp = tmp_path / "bomb.toml"
    exp.write_text(_list_bomb(9, 9))
    capsys.readouterr()
    assert main(["reproduce", str(exp), "--dry-run", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and len(err) < 400, err[:500]
    assert "more than 1,000,000 entries" in err, err


def test_lists_of_lists_below_the_bound_still_expand(tmp_path, capsys):
    exp = tmp_path / "ok.toml"
    exp.write_text(_list_bomb(2, 1).replace('grid = { x = "{a1}" }', 'grid = { episodes = "{a0}" }'))
    capsys.readouterr()
    assert main(["reproduce", str(exp), "--dry-run", "--out", str(tmp_path / "o")]) == 0
    assert "10 runs" in capsys.readouterr().out
