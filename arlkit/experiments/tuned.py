"""Tuned-hyperparameter files (``tuned.json``): what a ``tune`` report writes and
``table1``/``fig3`` read to fill placeholders such as ``{BAMCP++.u}``.

:class:`TunedFile` is the file's model (attrs, validated like an experiment file);
:func:`load_tuned` finds and reads the file an experiment uses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import attrs

from arlkit.errors import ConfigError
from arlkit.experiments.files import loads_json, read_text
from arlkit.experiments.fields import is_name, is_scalar, or_none, table_field, table_of
from arlkit.experiments.spec import Experiment, build, check_data
from arlkit.params import param

__all__ = ["TunedFile", "tuned_from_dict", "load_tuned"]


@attrs.frozen
class TunedFile:
    """A ``tuned.json`` file.

    params ({}): ``{"AGENT.KEY": value}``, the global choice. per_group ({}): ``{group:
    {"AGENT.KEY": value}}``, consulted first for that group. scores ({}): the grid's numbers
    (shown, never read back). global_group (None), experiment (None), budget (None): where
    the values came from. note (None): free text for a person (where a hand-assembled file's
    values came from), never read.
    """

    component_name = "tuned file"
    params: dict = table_field(dict, "the global choice", table_of(is_scalar),
                               "a table of \"AGENT.KEY\" = value (a string, number or boolean)")
    per_group: dict = table_field(dict, "the choice per group", table_of(table_of(is_scalar)),
                                  "a table of group = {\"AGENT.KEY\" = value}")
    scores: dict = table_field(dict, "the grid's numbers", lambda v: isinstance(v, dict), "a table")
    global_group: str | None = table_field(None, "the group tuned globally", or_none(is_name), "a group name")
    experiment: str | None = param(None, "the tune experiment", kind=str, optional=True)
    budget: str | None = param(None, "its budget", kind=str, optional=True)
    note: str | None = param(None, "free text for a person, never read", kind=str, optional=True)


def tuned_from_dict(data: Any, where: str) -> TunedFile:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: must hold {{\"params\": {{...}}, \"per_group\": {{...}}}}, got a "
                          f"{type(data).__name__}")
    # The scores are shown, never read back: files written before NaN became null keep working.
    check_data({k: v for k, v in data.items() if k != "scores"}, where)
    return build(TunedFile, data, where)


def load_tuned(exp: Experiment, budget: str, out: Path, tuned_path: str | Path | None = None
               ) -> tuple[TunedFile, str]:
    """The tuned hyperparameters an experiment reads, and a sentence saying where from.

    ``tuned_path`` if given; else ``tuned.json`` in the output folder ``out`` itself; else
    the default results folder under the current directory, where ``arlkit reproduce
    <exp.tuned>`` writes it (``results/<exp.tuned>/<budget>/tuned.json``); else none (the
    file's ``[vars]`` defaults). Nothing else is looked at: a folder beside or above ``out``
    (``/tmp`` for ``--out /tmp/a/b``) may be anyone's. The sentence names the file read, with
    its absolute path, and goes into ``experiment.json`` and the report.
    """
    if tuned_path is not None:
        p = Path(tuned_path)
        where = f"--tuned {str(p)!r}"
    elif exp.tuned:
        candidates = [Path(out) / "tuned.json", Path("results") / exp.tuned / budget / "tuned.json"]
        found = [c for c in candidates if c.is_file()]
        if not found:
            looked = " or ".join(dict.fromkeys(str(c) for c in candidates))
            return TunedFile(), (f"none found at {looked}: using the defaults in {Path(exp.source).name} "
                                 f"(run 'arlkit reproduce {exp.tuned} --budget {budget}' first, or pass --tuned)")
        p = found[0]
        where = f"tuned file {str(p)!r}"
    else:
        return TunedFile(), ""
    tuned = tuned_from_dict(loads_json(read_text(p, "tuned file"), where, allow_nan=True), where)
    params = ", ".join(f"{k}={v}" for k, v in tuned.params.items())
    return tuned, f"from {p.resolve()} ({params})"
