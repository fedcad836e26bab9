"""hsg from Python: Transition State Clustering on your own arrays, and hsg's simulators as
Gymnasium environments.

- :func:`segment` runs ``hsg segment`` on CSV paths or 2-D arrays and returns what it writes
  (subgoals.json's content), the same numbers as the CLI.
- ``gymnasium.make("hsg/MontezumaRoom-v0")`` (the built-in first room of Montezuma's Revenge)
  and ``gymnasium.make("hsg/AntMaze-v0")`` (the ant in the U-maze); their settings are the keys
  of a train config's ``[room]`` and ``[antmaze]`` sections, as keyword arguments.
  ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` gives the vectorised
  forms (:mod:`hsg.vector`), which step N copies in Rust.

Errors are ``ValueError`` for bad input (with the CLI's message) and ``RuntimeError`` otherwise.
"""

from __future__ import annotations

import json
import logging
import os
from typing import Any, Iterable, Optional, Sequence, Union

import gymnasium
import numpy as np

from . import _hsg

__all__ = ["segment"]

_log = logging.getLogger("hsg")

Demo = Union[str, "os.PathLike[str]", np.ndarray]


def segment(
    demos: Iterable[Demo],
    features: Optional[Union[str, Sequence[str]]] = None,
    *,
    columns: Optional[Sequence[str]] = None,
    factors: Optional[Union[str, "os.PathLike[str]"]] = None,
    **params: Any,
) -> dict:
    """Subgoals of demonstrations by TSC, as ``hsg segment`` finds them.

    ``demos`` holds CSV paths and/or 2-D arrays (rows are time steps); arrays need ``columns``,
    their column names (the CSV header: features, and optionally ``t``, ``reward``, ``action``,
    ``episode``), or are DataFrames with their own. ``features`` names the features (a list, or
    ``"x,y,has_key"``); without it (and without ``factors``, a factors.json path) the features
    are chosen from the demos, as the CLI does, and the choice is logged to the ``hsg`` logger.
    ``params`` are the CLI's flags by name, ``rho=0.8``, ``regime_components=20``,
    ``no_goals=True`` (see ``hsg segment --help``).

    Returns subgoals.json's content as a dict.
    """
    inputs: list = []
    for i, demo in enumerate(demos):
        if isinstance(demo, (str, os.PathLike)):
            inputs.append(os.fspath(demo))
            continue
        names = list((getattr(demo, "columns", None) if columns is None else columns) or [])
        table = np.ascontiguousarray(np.asarray(demo, dtype=np.float64))
        if table.ndim != 2:
            raise ValueError(f"demos[{i}]: expected a 2-D array (rows are time steps), got {table.ndim} dimensions")
        if not names:
            raise ValueError(f"demos[{i}]: an array needs `columns`, the names of its {table.shape[1]} columns")
        if len(names) != table.shape[1]:
            raise ValueError(f"demos[{i}]: `columns` names {len(names)} columns, the array has {table.shape[1]}")
        inputs.append((f"demos[{i}]", [str(n) for n in names], table.astype("<f8", copy=False).tobytes()))
    flags: list = []
    if features is not None:
        flags += ["--features", features if isinstance(features, str) else ",".join(features)]
    if factors is not None:
        flags += ["--factors", os.fspath(factors)]
    for key, value in params.items():
        flag = "--" + key.replace("_", "-")
        if isinstance(value, bool):
            flags += [flag] if value else []
        else:
            flags += [flag, str(value)]
    text, chosen = _hsg.segment(inputs, flags)
    for line in chosen:
        _log.info("%s", line)
    return json.loads(text)


gymnasium.register(
    id="hsg/MontezumaRoom-v0",
    entry_point="hsg.envs:MontezumaRoom",
    vector_entry_point="hsg.vector:MontezumaRoomVector",
)
gymnasium.register(
    id="hsg/AntMaze-v0",
    entry_point="hsg.envs:AntMaze",
    vector_entry_point="hsg.vector:AntMazeVector",
)
