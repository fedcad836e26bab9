"""hsg's built-in simulators as Gymnasium environments: :class:`MontezumaRoom` (registered as
``hsg/MontezumaRoom-v0``) and :class:`AntMaze` (``hsg/AntMaze-v0``).

Keyword arguments are the keys of a train config's ``[room]`` or ``[antmaze]`` section
(``max_steps``, ``end_on_door``, ``actions``...; docs/training.md); an unknown key or a bad value
raises ``ValueError`` naming it. ``reset(seed=S)`` starts the episode ``hsg replay --seed S``
plays; a reset without a seed draws the episode's seed from the environment's ``np_random``.
Observations are float64 arrays in the order of :attr:`feature_names` (the CSV columns of hsg's
demos); ``info["success"]`` says a step solved the task (a door opened, the goal reached).
"""

from __future__ import annotations

import json
from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _hsg


class _Simulator(gymnasium.Env):
    """One of hsg's simulators, named by ``_name``."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}
    _name = ""

    def __init__(self, render_mode: Optional[str] = None, **settings: Any):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._sim = _hsg.Simulator(self._name, json.dumps(settings))
        self.feature_names = tuple(self._sim.feature_names())
        self.observation_space, self.action_space, self.action_names = spaces_of(self._sim)
        self._discrete = isinstance(self.action_space, spaces.Discrete)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(0, 2**63))
        obs = np.empty(len(self.feature_names))
        self._sim.reset(int(episode_seed), obs)
        return obs, {}

    def step(self, action):
        act = int(action) if self._discrete else np.asarray(action, dtype=np.float64).reshape(-1).tolist()
        obs = np.empty(len(self.feature_names))
        reward, terminated, truncated, success = self._sim.step(act, obs)
        return obs, reward, terminated, truncated, {"success": success}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        pixels, height, width = self._sim.render()
        return np.frombuffer(pixels, dtype=np.uint8).reshape(height, width, 3)


def spaces_of(sim) -> tuple:
    """(observation space, action space, action names) of a ``_hsg`` simulator."""
    low, high = sim.observation_bounds()
    observation = spaces.Box(np.array(low), np.array(high), dtype=np.float64)
    kind = sim.action_space()
    if kind[0] == "discrete":
        return observation, spaces.Discrete(len(kind[1])), tuple(kind[1])
    _, dim, lo, hi = kind
    return observation, spaces.Box(lo, hi, (dim,), dtype=np.float32), None


class MontezumaRoom(_Simulator):
    """The first room of Montezuma's Revenge, built in: 18 Atari actions, the agent's and the
    skull's state as features, reward 100 for the key and 300 for a door (hsg's ``room``)."""

    _name = "room"


class AntMaze(_Simulator):
    """MuJoCo's ant (on rapier3d) in a U-shaped maze: 8 joint torques, reward 1 at the goal
    (hsg's ``antmaze``)."""

    _name = "antmaze"
