"""A configuration is one typed tree (issue 23, item 1): a parsed spec holds each part as its
config object, ``resolved_config`` is that tree unstructured (cattrs), and JSON read back
structures to an equal tree, for every registered component; old records still load."""

import json
from pathlib import Path

import attrs
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arlkit import make_problem
from arlkit.agents.base import resolve_for_task
from arlkit.compose import AutoPart, Parts, resolved_parts
from arlkit.errors import ArlkitError
from arlkit.params import REQUIRED, config_fields
from arlkit.registry import get_registry
from arlkit.resolved import resolved_config, run_config, structure_config

ROOT = Path(__file__).resolve().parents[1]
#: The kinds a run's configuration is made of (observers are not part of it).
KINDS = ("environment", "agent", "belief", "expansion", "selection", "backup", "rollout", "query-heuristic")

_NUMBERS = {int: st.integers(-3, 10**7), float: st.floats(-10.0, 1e6, allow_nan=False, allow_infinity=False)}


def _field_values(a: attrs.Attribute):
    kind, meta = a.metadata["kind"], a.metadata
    if meta.get("choices") is not None:
        values = st.sampled_from(tuple(meta["choices"]))
    elif kind in _NUMBERS:
        values = _NUMBERS[kind]
    elif kind is bool:
        values = st.booleans()
    elif kind in ("floats", "ints"):
        values = st.lists(_NUMBERS[float if kind == "floats" else int], min_size=1, max_size=6).map(tuple)
    elif kind is str:
        values = st.text("abcdefgh_-./0123456789", min_size=1, max_size=12)
    else:  # the nested list kinds of problem files: their defaults
        values = st.nothing()
    if meta.get("optional"):
        values = values | st.none()
    if a.default is not REQUIRED:
        values = st.just(a.default) | values  # defaults often: most keys of a real spec are
    return values


@st.composite
def component_config(draw, cls):
    """A valid config of ``cls``: each field a drawn value it accepts, or its default (a value
    its validator refuses, or a cross-field rule does, is replaced by the default)."""
    required = {a.name: draw(_field_values(a)) for a in config_fields(cls) if a.default is REQUIRED}
    values = dict(required)
    for a in config_fields(cls):
        if a.default is REQUIRED:
            continue
        value = draw(_field_values(a))
        try:
            cls(**{**values, a.name: value})
        except (ArlkitError, TypeError, ValueError):
            continue
        values[a.name] = value
    return cls(**values)


def _candidates(reg, slot):
    return [c for c in reg.components(slot.kind).values() if getattr(c.config, "target", slot.key) == slot.key]


@st.composite
def config_tree(draw, kind):
    """A registered component of ``kind`` with drawn keys and, for a composite config, each
    slot a drawn candidate part with drawn keys (or ``auto``, with keys for its candidates)."""
    reg = get_registry()
    comps = [c for c in reg.components(kind).values() if c.plugin in _BUILTIN_PLUGINS]
    comp = draw(st.sampled_from(comps))
    config = draw(component_config(comp.config))
    slots = getattr(comp.config, "part_slots", ())
    if not slots:
        return config
    parts = {}
    for slot in slots:
        cands = _candidates(reg, slot)
        if slot.default == "auto" and draw(st.booleans()):
            cand = draw(st.sampled_from(cands))
            part = draw(component_config(cand.config))
            values = {a.name: getattr(part, a.name) for a in config_fields(cand.config)}
            parts[slot.key] = AutoPart(slot.kind, tuple(sorted(values.items())))
        else:
            fixed = getattr(comp.config, "fixed_query", None)
            cand = reg.get(slot.kind, fixed) if slot.key == "query" and fixed else draw(st.sampled_from(cands))
            parts[slot.key] = draw(component_config(cand.config))
    return attrs.evolve(config, parts=Parts.of(parts, slots))


_BUILTIN_PLUGINS = {"environments", "beliefs", "baselines", "modelfree", "pathologies", "search", "exact", "gym"}


@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_config_tree_round_trips_through_json(kind, data):
    config = data.draw(config_tree(kind))
    text = json.dumps(resolved_config(config), allow_nan=False)
    again = structure_config(json.loads(text), kind)
    assert again == config
    assert json.dumps(resolved_config(again), allow_nan=False) == text


def test_the_round_trip_sees_a_changed_key():
    """The property can fail: a key changed in the JSON gives another tree."""
    config = get_registry().config("agent", "bamcp++:k=4,u=2")
    data = resolved_config(config)
    data["parts"]["expansion"]["k"] = 5
    assert structure_config(data, "agent") != config
    assert structure_config(resolved_config(config), "agent") == config


def test_a_parsed_spec_is_a_tree_of_typed_parts():
    reg = get_registry()
    config = reg.config("agent", "bamcp++:sims=100,k=4,selection=minmax,u_norm=0.25,reward_alpha=2")
    parts = config.parts
    assert isinstance(parts, Parts) and list(parts) == ["expansion", "selection", "backup", "rollout", "rewards",
                                                        "transitions"]
    assert parts["expansion"] == reg.get("expansion", "delayed").config(k=4)
    assert parts["selection"] == reg.get("selection", "minmax").config(u_norm=0.25)
    # the preset's own default for its default part's key (learn_from=estimates) is in the tree
    assert parts["rollout"].learn_from == "estimates"
    assert parts["rewards"] == AutoPart("belief", (("reward_alpha", (2.0,)),))
    assert parts["transitions"] == AutoPart("belief")
    with pytest.raises(attrs.exceptions.FrozenInstanceError):
        config.sims = 5  # type: ignore[misc]


def test_auto_beliefs_are_resolved_once_for_the_task():
    reg = get_registry()
    config = reg.config("agent", "bamcp++:reward_alpha=2,transition_alpha=0.3")
    bandit = resolve_for_task(config, make_problem("bandit").task())
    assert bandit.parts["rewards"] == reg.get("belief", "beta-bernoulli").config(reward_alpha=(2.0,))
    assert bandit.parts["transitions"] == reg.get("belief", "known-transitions").config()  # the bandit reveals them
    fork = resolve_for_task(config, make_problem("late-fork:transitions=unknown").task())
    assert fork.parts["transitions"] == reg.get("belief", "dirichlet").config(transition_alpha=(0.3,))
    assert resolve_for_task(bandit, make_problem("bandit").task()) is bandit  # nothing left to resolve
    assert not any(isinstance(p, AutoPart) for p in bandit.parts.values())


def test_a_config_built_in_python_gets_its_slots_defaults():
    from arlkit_plugins.search import BAMCPPlusPlusConfig

    config = BAMCPPlusPlusConfig(sims=100)
    assert config.parts == Parts()
    assert resolved_parts(config) == get_registry().config("agent", "bamcp++:sims=100").parts
    assert resolved_config(config) == resolved_config(get_registry().config("agent", "bamcp++:sims=100"))


def test_structure_refuses_what_is_no_config_in_one_line():
    data = resolved_config(get_registry().config("agent", "bamcp"))
    with pytest.raises(ArlkitError, match="has no part 'selectoin'"):
        structure_config({**data, "parts": {"selectoin": {"name": "ucb"}}}, "agent")
    with pytest.raises(ArlkitError, match="unknown key 'uu'"):
        structure_config({**data, "parts": {"selection": {"name": "ucb", "uu": 1}}}, "agent")
    with pytest.raises(ArlkitError, match="u must be"):
        structure_config({**data, "parts": {"selection": {"name": "ucb", "u": -1.0}}}, "agent")
    with pytest.raises(ArlkitError, match="with its component's name"):
        structure_config([1, 2], "agent")


def _committed_records():
    for path in sorted((ROOT / "docs" / "results").rglob("*.jsonl")):
        for line in path.read_text().splitlines():
            if line.strip():
                yield path, json.loads(line)


def _same_as_recorded(new, old, where):
    """``new`` (today's unstructured tree) says what ``old`` (a record's) says: keys added
    since may be there at their defaults, and a scalar recorded where a list is kept now
    (``reward_alpha: 0.5``, before it took one value per pair) is that list of one."""
    if isinstance(old, dict):
        assert isinstance(new, dict) and set(old) <= set(new), where
        for key in old:
            _same_as_recorded(new[key], old[key], f"{where}.{key}")
    elif isinstance(new, list) and not isinstance(old, list):
        assert new == [old], where
    else:
        assert new == old, where


def test_every_committed_record_structures_to_a_tree_that_says_the_same():
    seen, checked = set(), 0
    for path, record in _committed_records():
        config = record.get("config")
        if not config:
            continue
        for kind, key in (("agent", "agent"), ("environment", "env")):
            text = json.dumps(config[key], sort_keys=True)
            if text in seen:
                continue
            seen.add(text)
            tree = structure_config(config[key], kind)
            _same_as_recorded(resolved_config(tree), config[key], f"{path.name}:{record.get('key')}:{key}")
            checked += 1
    assert checked >= 50, checked  # the records were read (120 distinct configs when this was written)


def test_run_config_is_the_resolved_tree_unstructured():
    reg = get_registry()
    problem = make_problem("bandit")
    config = reg.config("agent", "bamcp:sims=50")
    out = run_config(reg.config("environment", "bandit"), config, problem, reg)
    assert out["agent"] == resolved_config(resolve_for_task(config, problem.task()))
    assert out["agent"]["parts"]["rewards"]["name"] == "beta-bernoulli"
    assert structure_config(json.loads(json.dumps(out["env"])), "environment") == reg.config("environment", "bandit")


# --- each spec parsed once per command ---------------------------------------------------------
@pytest.fixture
def parse_calls(monkeypatch):
    """Every spec the command parses, as ``(kind, spec)`` (the registry's one entry point for a
    spec, and the grammar's parser under it, which nothing else may call)."""
    import arlkit.compose
    import arlkit.registry
    import arlkit.spec

    calls, parses, composites = [], [], []
    config = arlkit.registry.Registry.config
    parse_spec = arlkit.spec.parse_spec
    parse_with_parts = arlkit.compose.parse_with_parts

    def counted_config(self, kind, spec):
        calls.append((kind, spec))
        return config(self, kind, spec)

    def counted_parse(text, **kwargs):
        parses.append(text)
        return parse_spec(text, **kwargs)

    def counted_parts(cls, values, registry, **kwargs):
        composites.append(kwargs.get("owner"))
        return parse_with_parts(cls, values, registry, **kwargs)

    monkeypatch.setattr(arlkit.registry.Registry, "config", counted_config)
    monkeypatch.setattr(arlkit.registry, "parse_spec", counted_parse)
    monkeypatch.setattr(arlkit.compose, "parse_with_parts", counted_parts)
    for module in ("arlkit.search.planner", "arlkit.agents.base", "arlkit_plugins.modelfree"):
        import importlib

        mod = importlib.import_module(module)
        if hasattr(mod, "parse_with_parts"):
            monkeypatch.setattr(mod, "parse_with_parts", counted_parts)
    return calls, parses, composites


@pytest.mark.parametrize("extra", [[], ["--seeds", "3"]])
def test_arlkit_run_parses_each_spec_once(parse_calls, capsys, extra):
    from arlkit.cli import main

    calls, parses, composites = parse_calls
    assert main(["run", "--env", "bandit", "--agent", "bamcp++:sims=30", "--episodes", "3", "--json", *extra]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["config"]["agent"]["parts"]["rewards"]["name"] == "beta-bernoulli"  # the run happened, resolved
    if extra:
        assert out["summary"]["runs"] == 3
    assert sorted(calls) == [("agent", "bamcp++:sims=30"), ("environment", "bandit")]
    assert sorted(parses) == ["bamcp++:sims=30", "bandit"]
    assert composites == ["bamcp++"]


def test_arlkit_evaluate_parses_each_spec_once(parse_calls, capsys):
    from arlkit.cli import main

    calls, parses, _ = parse_calls
    assert main(["evaluate", "--env", "bandit", "--agent", "first-n:n=2", "--episodes", "3", "--draws", "4",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)
    assert sorted(calls) == [("agent", "bayes-optimal"), ("agent", "first-n:n=2"), ("environment", "bandit")]
    assert sorted(parses) == ["bandit", "bayes-optimal", "first-n:n=2"]
