"""The component-spec grammar ``NAME[:key=value,...]`` and its error messages."""

import attrs
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arlkit import ConfigError, SpecError, get_registry
from arlkit.params import REQUIRED, config_fields, param, shown
from arlkit.registry import component
from arlkit.spec import accepted_keys_text, config_from_data, config_from_values, format_spec, parse_spec


@component("environment", "probe")
@attrs.frozen
class Probe:
    """A test-only config with one field of every kind."""

    count: int = param(3, "an int", ge=1, le=10)
    rate: float = param(0.5, "a float", gt=0.0, lt=1.0)
    flag: bool = param(False, "a bool")
    mode: str = param("fast", "a choice", choices=("fast", "slow"))
    level: int = param(1, "a numeric choice", choices=(1, 2, 4))
    weights: tuple = param((0.2, 0.8), "floats", kind="floats", ge=0.0)
    sizes: tuple = param((1, 2), "ints", kind="ints", ge=1)
    limit: float | None = param(None, "optional", kind=float, gt=0.0, optional=True)
    label: str = param("x", "free text")


# --- the grammar -------------------------------------------------------------------------------
@pytest.mark.parametrize("text, name, values", [
    ("late-fork", "late-fork", {}),
    ("late-fork:", "late-fork", {}),
    ("late-fork:n=4", "late-fork", {"n": "4"}),
    ("  bamcp++ : sims = 20000 , k=10 ", "bamcp++", {"sims": "20000", "k": "10"}),
    ("bandit:p=0.2;0.8", "bandit", {"p": "0.2;0.8"}),
    ("file:path=/tmp/a=b.toml", "file", {"path": "/tmp/a=b.toml"}),  # only the first '=' splits
    ("file:path=C:/x.toml", "file", {"path": "C:/x.toml"}),  # only the first ':' splits
])
def test_parse_spec(text, name, values):
    assert parse_spec(text) == (name, values)


@pytest.mark.parametrize("text, match", [
    ("", r"empty environment spec; write NAME or NAME:key=value,key=value"),
    ("   ", r"empty environment spec"),
    (":n=3", r"has no name before ':'"),
    ("late-fork:n", r"'n' is not key=value"),
    ("late-fork:n=", r"'n=' is not key=value"),
    ("late-fork:=3", r"'=3' is not key=value"),
    ("late-fork:n=3,", r"'' is not key=value"),
    ("late-fork:n=3,n=4", r"key 'n' given twice"),
])
def test_parse_spec_errors(text, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(text, what="environment")


def test_values_of_every_kind():
    c = config_from_values(Probe, {"count": "7", "rate": "0.25", "flag": "yes", "mode": "slow", "level": "4",
                                   "weights": "0.1;0.2;0.7", "sizes": "3;4", "limit": "2.5", "label": "hi"})
    assert c == Probe(count=7, rate=0.25, flag=True, mode="slow", level=4, weights=(0.1, 0.2, 0.7),
                      sizes=(3, 4), limit=2.5, label="hi")
    assert config_from_values(Probe, {"limit": "auto"}).limit is None
    assert config_from_values(Probe, {"weights": "0.5"}).weights == (0.5,)
    for text, value in [("true", True), ("on", True), ("1", True), ("false", False), ("no", False), ("0", False)]:
        assert config_from_values(Probe, {"flag": text}).flag is value


@pytest.mark.parametrize("key, raw, message", [
    ("count", "0", "probe: count must be an integer, >= 1 and <= 10, got 0"),
    ("count", "11", "probe: count must be an integer, >= 1 and <= 10, got 11"),
    ("count", "2.5", "probe: count must be an integer, >= 1 and <= 10, got '2.5'"),
    ("rate", "1", "probe: rate must be a number, > 0.0 and < 1.0, got 1.0"),
    ("rate", "nan", "probe: rate must be a number, > 0.0 and < 1.0, got nan"),
    ("rate", "fast", "probe: rate must be a number, > 0.0 and < 1.0, got 'fast'"),
    ("flag", "maybe", "probe: flag must be true or false, got 'maybe'"),
    ("mode", "medium", "probe: mode must be one of fast, slow, got 'medium'"),
    ("level", "3", "probe: level must be one of 1, 2, 4, got 3"),
    ("level", "x", "probe: level must be one of 1, 2, 4, got 'x'"),
    ("weights", "0.2;-1", "probe: weights must be a list of numbers (separated by ';'), each entry >= 0.0, "
                          "got (0.2, -1.0)"),
    ("weights", "0.2;x", "probe: weights must be a list of numbers (separated by ';'), each entry >= 0.0, "
                         "got '0.2;x'"),
    ("weights", ";", "probe: weights must be a list"),
    ("sizes", "1;0", "probe: sizes must be a list of integers (separated by ';'), each entry >= 1, got (1, 0)"),
    ("limit", "-1", "probe: limit must be a number, > 0.0 (or auto), got -1.0"),
])
def test_bad_value_names_the_key_and_range(key, raw, message):
    with pytest.raises(SpecError) as info:
        config_from_values(Probe, {key: raw})
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("key, raw, message", [
    ("count", "1" * 5000, "probe: count must be an integer, >= 1 and <= 10, got '11111111111111111111111111"),
    ("count", "1" + "0" * 400, "probe: count must be an integer, >= 1 and <= 10, got 100000000000000000...000"),
    ("rate", "1" * 5000, "probe: rate must be a number, > 0.0 and < 1.0, got inf"),
    ("label", "x" * 5000, None),
])
def test_huge_values_are_refused_or_kept_and_quoted_short(key, raw, message):
    # Python's int() refuses more than 4300 digits (a ValueError deep inside); a 401-digit int
    # parses and fails its bound; either way the message quotes an abbreviated value.
    if message is None:
        assert config_from_values(Probe, {key: raw}).label == raw
        return
    with pytest.raises(SpecError) as info:
        config_from_values(Probe, {key: raw})
    assert str(info.value).startswith(message)
    assert len(str(info.value)) < 200


def test_shown_abbreviates_and_never_fails():
    assert shown("x" * 5000).count("x") < 80
    assert shown(10**400).startswith("1000") and len(shown(10**400)) < 50
    big = 1 << 20000  # beyond Python's int-to-text limit: repr() itself would raise
    assert shown(big) == "an integer of about 6020 digits"
    deep = []
    for _ in range(100_000):
        deep = [deep]
    assert len(shown(deep)) < 50
    assert "\n" not in shown("a\nb") and "\n" not in shown(type("Odd", (), {"__repr__": lambda self: "a\nb"})())


@attrs.frozen
class Tables:
    """A test-only config with a required field and nested list kinds (as problem files have)."""

    rows: tuple = param(REQUIRED, "per state, per action", kind="floats2", ge=0.0, le=1.0)
    cube: tuple = param((((0.5,),),), "three deep", kind="floats3", written_in="file")
    note: str | None = param(None, "optional", kind=str, optional=True, written_in="file")


def test_nested_list_kinds_and_required_fields():
    t = config_from_data(Tables, {"rows": [[0.5, 1], [0]], "cube": [[[1, 0], [0.5, 0.5]]]}, owner="tables")
    assert t.rows == ((0.5, 1.0), (0.0,)) and type(t.rows[0][1]) is float
    assert t.cube == (((1.0, 0.0), (0.5, 0.5)),)
    for rows, where in [([[0.5, 2.0]], "got 2.0 at rows[0][1]"), ([[True]], "got True at rows[0][0]"),
                        ([0.5], "got 0.5 at rows[0]"), ([[[0.5]]], "got [0.5] at rows[0][0]"),
                        ([["0.5"]], "got '0.5' at rows[0][0]"), ([], "got ()"), ("x", "got 'x'"),
                        ([[float("nan")]], "got nan at rows[0][0]"), ([[10**400]], "at rows[0][0]")]:
        with pytest.raises(ConfigError) as info:
            Tables(rows=rows)
        text = str(info.value)
        assert text.startswith("Tables: rows must be a list of lists of numbers, each entry >= 0.0 and <= 1.0, "), text
        assert text.endswith(where), text
    with pytest.raises(ConfigError, match=r"^Tables: note must be a string \(or leave it out\), got 3$"):
        Tables(rows=[[0.5]], note=3)
    with pytest.raises(ConfigError, match=r"^tables: missing required field 'rows' \(per state, per action\)$"):
        config_from_data(Tables, {}, owner="tables")
    with pytest.raises(ConfigError, match=r"^tables: unknown field 'colour'; accepted fields: rows, cube, note$"):
        config_from_data(Tables, {"rows": [[0.5]], "colour": 1}, owner="tables")
    # Text is never converted in data: "0.5" is not a number, as it would be in a spec.
    with pytest.raises(ConfigError, match=r"got '0.5' at rows\[0\]\[0\]"):
        config_from_data(Tables, {"rows": [["0.5"]]}, owner="tables")


def test_a_required_key_in_a_spec_is_named():
    with pytest.raises(SpecError, match=r"^tables: key 'rows' is required \(per state, per action\)"):
        config_from_values(Tables, {}, owner="tables")
    assert accepted_keys_text(Tables) == "rows=(required), cube=[[[0.5]]], note=auto"


def test_direct_construction_validates_too():
    with pytest.raises(ConfigError, match=r"probe: count must be an integer, >= 1 and <= 10, got True"):
        Probe(count=True)
    with pytest.raises(ConfigError, match=r"probe: count must be an integer.*got 2.0"):
        Probe(count=2.0)
    with pytest.raises(ConfigError, match=r"probe: label must be a string, got 3"):
        Probe(label=3)
    assert Probe(rate=0.5).rate == 0.5 and isinstance(Probe(weights=[1, 0]).weights[0], float)


def test_unknown_key_lists_accepted_keys_with_defaults():
    with pytest.raises(SpecError) as info:
        config_from_values(Probe, {"colour": "red"})
    assert str(info.value) == ("probe: unknown key 'colour'; accepted keys: count=3, rate=0.5, flag=false, "
                               "mode=fast, level=1, weights=0.2;0.8, sizes=1;2, limit=auto, label=x")
    assert accepted_keys_text(Probe) in str(info.value)


# --- through the registry: every component kind uses the same grammar ---------------------------
@pytest.mark.parametrize("kind, name", [("environment", "no-such-env"), ("agent", "nosuch"),
                                        ("belief", "gaussian")])
def test_unknown_name_lists_the_known_names(kind, name):
    reg = get_registry()
    with pytest.raises(SpecError) as info:
        reg.config(kind, name + ":x=1")
    known = sorted(reg.components(kind))
    assert str(info.value) == f"unknown {kind} {name!r}; known {kind}s: {', '.join(known)}"


def test_registry_errors_for_builtins():
    reg = get_registry()
    with pytest.raises(SpecError, match=r"^late-fork: unknown key 'm'; accepted keys: n=2, episodes=30, "
                                        r"transitions=known, transition_alpha=0.5$"):
        reg.config("environment", "late-fork:m=4")
    with pytest.raises(SpecError, match=r"^late-fork: n must be an integer, >= 1, got -1$"):
        reg.config("environment", "late-fork:n=-1")
    with pytest.raises(SpecError, match=r"^bandit: p must be a list of numbers \(separated by ';'\), each entry "
                                        r">= 0.0 and <= 1.0, got 1.5$"):
        reg.config("environment", "bandit:p=1.5")
    with pytest.raises(SpecError, match=r"^optimal: unknown key 'k'; accepted keys: \(none\)$"):
        reg.config("agent", "optimal:k=2")
    with pytest.raises(SpecError, match=r"^random: query_prob must be a number, >= 0.0 and <= 1.0, got 2.0$"):
        reg.config("agent", "random:query_prob=2")


def test_every_builtin_default_parses_back():
    # The defaults that `arlkit plugins` and the error messages show are valid spec values.
    reg = get_registry()
    for kind in ("environment", "belief", "agent"):
        for name, comp in reg.components(kind).items():
            if hasattr(comp.config, "from_spec_values") or comp.plugin not in ("environments", "beliefs",
                                                                                 "baselines"):
                continue
            values = {k: d for k, d, _, _ in comp.parameters() if d != ""}
            required = {k: "x" for k, d in values.items() if d == "(required)"}  # file: path
            values.update(required)
            assert reg.config(kind, name + (":" + ",".join(f"{k}={v}" for k, v in values.items())
                                            if values else "")) == comp.config(**required)


# --- format_spec is the inverse of parsing -----------------------------------------------------
def test_format_spec():
    assert format_spec("probe", Probe()) == "probe"
    assert format_spec("probe", Probe(count=4, flag=True, limit=2.0)) == "probe:count=4,flag=true,limit=2.0"
    assert format_spec("probe", Probe(weights=(0.1, 0.9))) == "probe:weights=0.1;0.9"


@settings(max_examples=100, deadline=None)
@given(st.builds(Probe, count=st.integers(1, 10),
                 rate=st.floats(0.0, 1.0, exclude_min=True, exclude_max=True),
                 flag=st.booleans(), mode=st.sampled_from(["fast", "slow"]), level=st.sampled_from([1, 2, 4]),
                 weights=st.lists(st.floats(0.0, 1e6), min_size=1, max_size=4).map(tuple),
                 sizes=st.lists(st.integers(1, 99), min_size=1, max_size=3).map(tuple),
                 limit=st.none() | st.floats(1e-6, 1e6), label=st.from_regex(r"[a-z][a-z0-9_.-]{0,8}", fullmatch=True)))
def test_format_then_parse_round_trips(config):
    name, values = parse_spec(format_spec("probe", config))
    assert name == "probe"
    assert config_from_values(Probe, values) == config


def test_config_fields_are_the_param_fields():
    assert [a.name for a in config_fields(Probe)] == ["count", "rate", "flag", "mode", "level", "weights",
                                                      "sizes", "limit", "label"]


def test_numpy_scalars_are_accepted_as_plain_values():
    # Sweeps often produce numpy scalars (np.arange, np.linspace); they mean the plain value.
    import numpy as np

    c = Probe(count=np.int64(4), rate=np.float32(0.25), weights=tuple(np.array([1, 2])), sizes=(np.int32(3),))
    assert c == Probe(count=4, rate=0.25, weights=(1.0, 2.0), sizes=(3,))
    assert type(c.count) is int and type(c.weights[0]) is float
    with pytest.raises(ConfigError, match="count must be an integer"):
        Probe(count=np.bool_(True))


@pytest.mark.parametrize("text", ["q-learner:query=mcch,mu=50", "bamcp:expansion=delayed,rollout=episodic,k=4,sims=5",
                                  "bamcp++:temperature=0.2", "bamcp:rewards=beta-bernoulli,reward_alpha=2.0"])
def test_format_spec_keeps_parts_and_their_keys(text):
    from arlkit import make_agent_config
    from arlkit.spec import format_spec

    config = make_agent_config(text)
    again = format_spec(config.component_name, config)
    assert make_agent_config(again) == config
    for pair in text.partition(":")[2].split(","):
        assert pair.split("=")[0] in again


def test_a_preset_sets_defaults_for_keys_of_its_default_part():
    """A PartSlot's ``values`` are the preset's defaults for its default part's keys: used
    when the spec does not set them, overridden by the spec, dropped when the spec picks
    another part, not spelled out by format_spec, and shown by listings."""
    from arlkit.compose import PartSlot, parse_with_parts, resolved_parts
    from arlkit.search.planner import SearchPlannerConfig

    reg = get_registry()
    slots = tuple(PartSlot(s.key, s.kind, s.default, s.help) for s in SearchPlannerConfig.part_slots
                  if s.key != "rollout") + (
        PartSlot("rollout", "rollout", "episodic", "rollout part", (("learn_from", "estimates"), ("temperature", "0.05"))),)

    @attrs.frozen
    class Preset(SearchPlannerConfig):
        part_slots = slots

    def rollout(values):
        config = parse_with_parts(Preset, values, reg, owner="preset")
        return config, config.parts["rollout"]

    _, ro = rollout({})
    assert (ro.learn_from, ro.temperature) == ("estimates", 0.05)
    config, ro = rollout({"temperature": "0.2"})
    assert (ro.learn_from, ro.temperature) == ("estimates", 0.2)
    assert format_spec("preset", config) == "preset:temperature=0.2"
    config, ro = rollout({"learn_from": "estimates", "temperature": "0.05"})
    assert format_spec("preset", config) == "preset"
    config, _ = rollout({"rollout": "q-learner"})  # another part: its own defaults
    assert config.parts["rollout"] == reg.get("rollout", "q-learner").config()  # its own defaults
    programmatic = attrs.evolve(config, parts={})
    ro = resolved_parts(programmatic)["rollout"]
    assert (ro.learn_from, ro.temperature) == ("estimates", 0.05)
    assert slots[-1].default_text() == "episodic (learn_from=estimates,temperature=0.05)"
    with pytest.raises(SpecError, match="learn_from"):
        rollout({"learn_from": "everything"})
