"""scripts/mutation_check.py stays pointed at the code: every mutation's text occurs exactly once
in the file it names, so moving code (as the module splits of issue 23 did) cannot make the
check report 'stale' and count nothing."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _mutations():
    spec = importlib.util.spec_from_file_location("mutation_check", ROOT / "scripts" / "mutation_check.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.MUTATIONS


@pytest.mark.parametrize("mutation", _mutations(), ids=lambda m: m.name)
def test_every_mutation_finds_its_text_once(mutation):
    text = (ROOT / mutation.path).read_text()
    assert text.count(mutation.old) == 1, f"{mutation.name}: {mutation.old!r} in {mutation.path}"
    for test in mutation.tests:
        assert (ROOT / test.split("::")[0]).exists(), f"{mutation.name}: {test}"
