"""Per-pair prior tables from the flat lists a spec can write (``reward_alpha=4;0.5``).

A spec value is a list of numbers separated by ``;``. A belief's prior key accepts a list of
one of a few lengths, each with one meaning, so that no length is ambiguous:

* 1 value: the same prior for every entry;
* ``inner`` values (where the table has an inner axis that may be given alone, e.g. one
  concentration per reward level): the same row for every pair;
* ``S * A`` values: one per state-action pair, row-major over the padded ``[S, A]`` table
  (``A`` the most actions of any state; entries of actions a state lacks are ignored);
* ``S * A * inner`` values: the whole ``[S, A, inner]`` table, row-major.

Anything else is one line naming the key, the length given and the lengths allowed.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from arlkit.errors import ConfigError
from arlkit.limits import check_array
from arlkit.problem import TaskSpec

__all__ = ["pair_table"]


def pair_table(owner: str, key: str, values: Sequence[float], task: TaskSpec, *, inner: int | None = None,
               inner_symbol: str = "K", inner_name: str = "", inner_alone: bool = False,
               per_pair_rows: bool = True) -> np.ndarray:
    """``values`` as a ``[S, A]`` table (``inner=None``) or a ``[S, A, inner]`` one.

    With an inner axis (``inner_symbol`` names its size in messages, ``inner_name`` one of
    its entries): ``inner_alone`` accepts ``inner`` values (one row for every pair);
    ``per_pair_rows`` accepts ``S * A`` values (one number per pair, repeated along the
    inner axis). A caller turns on at most the one whose length cannot be mistaken for
    another's. The entries' own bounds (> 0 and so on) are the config field's, checked
    before this is called.
    """
    S, A = int(task.num_states), int(task.max_actions)
    shape = (S, A) if inner is None else (S, A, int(inner))
    check_array(owner, f"the {key} table [{', '.join(map(str, shape))}]", shape)
    arr = np.asarray(values, dtype=np.float64).ravel()
    n = arr.size
    lengths = {1: "1 (every pair)"}
    if inner is not None and inner_alone:
        lengths.setdefault(int(inner), f"{inner_symbol} = {inner} (one per {inner_name}, the same for every pair)")
    if inner is None or per_pair_rows:
        lengths.setdefault(S * A, f"S*A = {S * A} (one per state-action pair, row-major over [S, A] = [{S}, {A}])")
    if inner is not None:
        lengths.setdefault(S * A * int(inner), f"S*A*{inner_symbol} = {S * A * int(inner)} (row-major over "
                                               f"[{S}, {A}, {inner}])")
    if n not in lengths:
        options = list(lengths.values())
        allowed = ", ".join(options[:-1]) + " or " + options[-1]
        raise ConfigError(f"{owner}: {key} lists {n} value{'' if n == 1 else 's'}; give {allowed} "
                          f"for {task.name or 'this environment'}")
    if n == 1:
        return np.full(shape, float(arr[0]))
    if inner is not None and inner_alone and n == inner:
        return np.broadcast_to(arr, shape).copy()
    if n == S * A and (inner is None or per_pair_rows):
        table = arr.reshape(S, A)
        return table if inner is None else np.repeat(table[:, :, None], inner, axis=2)
    return arr.reshape(shape).copy()
