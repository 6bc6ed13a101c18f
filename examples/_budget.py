"""What the examples share: the budget (``ARLKIT_EXAMPLE_BUDGET=tiny``, what
tests/test_examples.py sets, runs each in seconds; unset, they run at a budget whose numbers
mean something) and the folder they write to (``ARLKIT_EXAMPLE_OUT``, else a new temporary one)."""

import os
import tempfile
from pathlib import Path

TINY = os.environ.get("ARLKIT_EXAMPLE_BUDGET", "").strip().lower() == "tiny"


def pick(tiny, full):
    """``tiny`` under ``ARLKIT_EXAMPLE_BUDGET=tiny``, else ``full``."""
    return tiny if TINY else full


def out_dir() -> Path:
    """The folder an example writes its files to."""
    given = os.environ.get("ARLKIT_EXAMPLE_OUT", "").strip()
    if given:
        Path(given).mkdir(parents=True, exist_ok=True)
        return Path(given)
    return Path(tempfile.mkdtemp(prefix="arlkit-example-"))
