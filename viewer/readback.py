"""Read a recording back into plain Python (for tests and for analysis in code).

``read_recording(path)`` returns ``{entity_path: [row, ...]}`` where each row is a dict of
its timeline values (``"step"``, ``"sim"``, ...; absent for static rows) and its components
by column name (``"Scalars:scalars"``, ``"GraphNodes:node_ids"``, ``"TextLog:text"``, ...),
each a Python list. Rows keep the order they were logged in. It works on a complete file and
on one cut short by a crash: without a footer Rerun scans the whole file; if the process was
killed in the middle of writing a message, the torn message at the end is dropped and every
complete message before it is read (:func:`complete_prefix_length`).
"""

from __future__ import annotations

import os
import struct
import tempfile
import warnings
from pathlib import Path

__all__ = ["read_recording", "scalar_series", "tree_at", "complete_prefix_length"]

_STREAM_HEADER = 12  # b"RRF2", 4 version bytes, 4 encoding-option bytes
_MESSAGE_HEADER = 16  # u64 kind, u64 payload length (little endian)
_END_OF_STREAM = 0  # message kind that precedes the footer


def complete_prefix_length(data: bytes) -> int:
    """Length of the longest prefix of an ``.rrd`` byte string that ends on a message
    boundary (Rerun 0.41's framing: a 12-byte stream header, then messages each with a
    16-byte header). A file that ends with a torn message is readable up to this length."""
    if data[:4] != b"RRF2":
        raise ValueError("not a Rerun recording (no RRF2 header)")
    off = _STREAM_HEADER
    while off + _MESSAGE_HEADER <= len(data):
        kind, length = struct.unpack_from("<QQ", data, off)
        end = off + _MESSAGE_HEADER + length
        if end > len(data):
            break
        off = end
        if kind == _END_OF_STREAM:
            return len(data)  # a finished file: the footer follows
    return off


def _read_chunks(path: str):
    import rerun.chunk as rc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "RRD file has no footer": expected after a crash
        reader = rc.RrdReader(path)
        if not reader.recordings():  # killed before anything but the store info was written
            return []
        return reader.stream().to_chunks()

_SKIP = {"rerun.controls.RowId", "log_time", "log_tick"}


def read_recording(path) -> dict[str, list[dict]]:
    path = str(Path(path))
    try:
        chunks = _read_chunks(path)
    except Exception:
        # A torn last message, or a file still being written: read one snapshot of its bytes,
        # up to its last complete message. (Checking the file again instead would race a live
        # writer that completes the message in between, and re-raise on a readable file.)
        data = Path(path).read_bytes()
        n = complete_prefix_length(data)
        fd, tmp = tempfile.mkstemp(suffix=".rrd")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data[:n])
            chunks = _read_chunks(tmp)
        finally:
            os.unlink(tmp)
    rows: dict[str, list[tuple[bytes, dict]]] = {}
    for ch in chunks:
        batch = ch.to_record_batch()
        names = batch.schema.names
        cols = {n: batch.column(n) for n in names if n not in _SKIP}
        row_ids = batch.column("rerun.controls.RowId").to_pylist() if "rerun.controls.RowId" in names else None
        for k in range(batch.num_rows):
            row = {n: c[k].as_py() for n, c in cols.items()}
            rid = row_ids[k] if row_ids is not None else b""
            rows.setdefault(ch.entity_path, []).append((rid, row))
    return {e: [r for _, r in sorted(v, key=lambda x: x[0])] for e, v in rows.items()}


def scalar_series(rows: list[dict], timeline: str = "sim") -> tuple[list[int], list[float]]:
    """``(times, values)`` of a scalar entity's rows on ``timeline`` (static rows skipped)."""
    times, values = [], []
    for r in rows:
        if timeline in r and r.get("Scalars:scalars") is not None:
            times.append(int(r[timeline]))
            values.append(float(r["Scalars:scalars"][0]))
    return times, values


def tree_at(rows: list[dict], step: int) -> dict:
    """The last tree logged at real step ``step``: ``{"node_ids", "edges", "positions",
    "labels", "radii", "sim"}`` (edges as ``(parent_id, child_id)`` string pairs)."""
    hit = None
    for r in rows:
        if r.get("step") == step and r.get("GraphNodes:node_ids") is not None:
            hit = r
    if hit is None:
        raise KeyError(f"no tree logged at step {step}")
    return {"node_ids": hit["GraphNodes:node_ids"],
            "edges": [(e["first"], e["second"]) for e in (hit.get("GraphEdges:edges") or [])],
            "positions": hit.get("GraphNodes:positions"), "labels": hit.get("GraphNodes:labels"),
            "radii": hit.get("GraphNodes:radii"), "sim": hit.get("sim"),
            "directed": (hit.get("GraphEdges:graph_type") or [None])[0]}
