"""Reading ``runs.jsonl``: one reader for the result store and the report.

A results file holds one JSON object per line, each with a string ``key``. The last line may
be cut off by a crash mid-write (no final newline): it is not a record, and
:attr:`JsonlContents.complete_bytes` says where the complete lines end (the store truncates
the file there before appending). Any other line that is not a JSON object with a string
``key`` (binary bytes, a bare number, ``Infinity``, malformed JSON) is an error naming the
file and the line: such a file was edited or damaged by something other than arlkit, and
silently skipping lines would drop finished runs. A key seen twice keeps its first record
(the store never writes a key twice; the count of later copies is kept).
"""

from __future__ import annotations

from pathlib import Path

import attrs

from arlkit.errors import ArlkitError, ConfigError
from arlkit.experiments.files import loads_json, os_error

__all__ = ["JsonlContents", "parse_records", "read_records"]


@attrs.frozen
class JsonlContents:
    """What a results file holds.

    records: the first record of each key, in file order.
    duplicates: how many later records repeated a key already seen.
    complete_bytes: the length of the prefix that ends on a complete line.
    """

    records: dict
    duplicates: int
    complete_bytes: int


def parse_records(data: bytes, where: str) -> JsonlContents:
    """Parse the bytes of a results file (errors name ``where`` and the line number)."""
    records: dict[str, dict] = {}
    duplicates = 0
    pos = 0
    lineno = 0
    complete = 0
    while pos < len(data):
        nl = data.find(b"\n", pos)
        if nl < 0:  # a line cut off by a crash mid-write: not a record
            break
        line = data[pos:nl]
        lineno += 1
        pos = nl + 1
        complete = pos
        if not line.strip():
            continue
        try:
            text = line.decode("utf-8")
        except UnicodeDecodeError:
            raise ArlkitError(f"{where}: line {lineno} is not UTF-8 text (binary data?); fix or remove it") from None
        try:
            rec = loads_json(text, f"{where}: line {lineno}")
        except ConfigError as err:
            raise ArlkitError(f"{err}; fix or remove that line") from None
        if not isinstance(rec, dict):
            raise ArlkitError(f"{where}: line {lineno} is not a JSON object (a run record); fix or remove it")
        key = rec.get("key")
        if not isinstance(key, str) or not key:
            raise ArlkitError(f"{where}: line {lineno} has no string 'key' (not a run record); fix or remove it")
        if key in records:
            duplicates += 1
        else:
            records[key] = rec
    return JsonlContents(records=records, duplicates=duplicates, complete_bytes=complete)


def read_records(path: str | Path) -> JsonlContents:
    """Read a results file without locking or changing it (reports, dry runs)."""
    from arlkit.errors import ConfigError
    from arlkit.inputs import open_input

    p = Path(path)
    try:
        with open_input(p, "results file") as fh:
            data = fh.read()
    except ConfigError as err:
        if p.is_dir():
            raise ArlkitError(f"{p} is a directory, not a results file") from None
        raise ArlkitError(str(err)) from None
    except OSError as err:
        raise os_error(err, f"read {p}") from None
    return parse_records(data, str(p))
