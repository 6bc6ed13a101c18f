"""The examples' budget: ``ARLKIT_EXAMPLE_BUDGET=tiny`` (what tests/test_examples.py sets) runs
each in seconds; unset, they run at a budget whose numbers mean something."""

import os

TINY = os.environ.get("ARLKIT_EXAMPLE_BUDGET", "").strip().lower() == "tiny"


def pick(tiny, full):
    """``tiny`` under ``ARLKIT_EXAMPLE_BUDGET=tiny``, else ``full``."""
    return tiny if TINY else full
