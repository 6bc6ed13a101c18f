"""``python -m arlkit.cli``: the ``arlkit`` command. It runs the one :mod:`arlkit.cli` the
command modules import (so that :func:`arlkit.cli.common.result_stream` is the same)."""

import sys

from arlkit.cli import main

__all__: list[str] = []

sys.exit(main())
