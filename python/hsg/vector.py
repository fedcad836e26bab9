"""The vectorised forms of hsg's environments: N copies stepped in one call into Rust, no
Python loop per copy (``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point", **settings)``, or the classes directly).

Copies reset on the step after their episode ends (Gymnasium's next-step autoreset): that step
ignores its action and returns the new episode's first observation, reward 0, no end flags.
``reset(seed=S)`` starts copy i at episode seed ``S + i``; later episodes of copy i take
``S + k N + i`` for its k-th episode, so a seeded vector run is reproducible.
"""

from __future__ import annotations

import json
from typing import Any, Optional

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _hsg
from .envs import spaces_of


class _VectorSimulator(VectorEnv):
    """``num_envs`` copies of one of hsg's simulators, named by ``_name``."""

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}
    _name = ""

    def __init__(self, num_envs: int = 1, render_mode: Optional[str] = None, **settings: Any):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self._sim = _hsg.VectorSimulator(self._name, json.dumps(settings), self.num_envs)
        probe = _hsg.Simulator(self._name, json.dumps(settings))
        self.feature_names = tuple(probe.feature_names())
        self.single_observation_space, self.single_action_space, self.action_names = spaces_of(probe)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rng = np.random.default_rng()

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None and not isinstance(seed, (int, np.integer)):
            raise ValueError("seed: pass one integer (copy i starts at seed + i) or None")
        if seed is not None:
            self._rng = np.random.default_rng(int(seed))
        first = int(seed) if seed is not None else int(self._rng.integers(0, 2**62))
        obs = np.empty((self.num_envs, len(self.feature_names)))
        self._sim.reset(first, obs)
        return obs, {}

    def step(self, actions):
        n = self.num_envs
        obs = np.empty((n, len(self.feature_names)))
        rewards, terminated, truncated, success = (np.empty(n) for _ in range(4))
        self._sim.step(np.ascontiguousarray(actions, dtype=np.float64).reshape(-1), obs, rewards, terminated, truncated, success)
        infos = {"success": success.astype(bool), "_success": np.ones(n, dtype=bool)}
        return obs, rewards, terminated.astype(bool), truncated.astype(bool), infos

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        frames = []
        for i in range(self.num_envs):
            pixels, height, width = self._sim.render(i)
            frames.append(np.frombuffer(pixels, dtype=np.uint8).reshape(height, width, 3))
        return tuple(frames)


class MontezumaRoomVector(_VectorSimulator):
    """``num_envs`` built-in rooms of Montezuma's Revenge (:class:`hsg.envs.MontezumaRoom`)."""

    _name = "room"


class AntMazeVector(_VectorSimulator):
    """``num_envs`` ant mazes (:class:`hsg.envs.AntMaze`)."""

    _name = "antmaze"
