"""A flat agent from Python on hsg's built-in room: tabular Q-learning, CleanRL-style (one
file, read top to bottom, hyperparameters in one place), over N copies stepped in Rust.

    make python   # once: the package into the project's venv
    ~/.cache/hsg/venv/bin/python examples/q_learning_room.py --total-steps 2000000

What it shows: the Gymnasium API of `hsg/MontezumaRoom-v0` (vectorised, seeded, `info["success"]`)
with a standard algorithm a user already has. What it finds: a flat learner with epsilon-greedy
exploration rarely takes the key (100) and never opens a door (300) in a budget the hierarchical
agent solves the room in, which is the paper's point (docs/results.md has the flat DQN baseline).
"""

import argparse
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import hsg  # noqa: F401  (registers hsg/MontezumaRoom-v0)


@dataclass
class Args:
    seed: int = 1
    num_envs: int = 16
    total_steps: int = 1_000_000
    learning_rate: float = 0.1
    gamma: float = 0.99
    start_epsilon: float = 1.0
    end_epsilon: float = 0.05
    exploration_fraction: float = 0.5
    cell: float = 8.0  # the grid over (x, y), in room units


def parse() -> Args:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name, default in vars(Args()).items():
        parser.add_argument("--" + name.replace("_", "-"), type=type(default), default=default)
    return Args(**vars(parser.parse_args()))


def linear_schedule(start: float, end: float, duration: int, t: int) -> float:
    return max(end, start + (end - start) * t / duration)


def main():
    args = parse()
    envs = gym.make_vec("hsg/MontezumaRoom-v0", num_envs=args.num_envs, vectorization_mode="vector_entry_point")
    names = envs.unwrapped.feature_names
    x, y, key, ladder, rope, air = (names.index(n) for n in ["x", "y", "has_key", "on_ladder", "on_rope", "airborne"])
    n_actions = envs.single_action_space.n

    def cells(obs: np.ndarray) -> list:
        """The table's state of each copy: its grid cell, the key, and how it stands."""
        grid = (obs[:, [x, y]] // args.cell).astype(int)
        flags = obs[:, [key, ladder, rope, air]].astype(int)
        return [tuple(row) for row in np.hstack([grid, flags])]

    q: dict = {}
    rng = np.random.default_rng(args.seed)
    obs, _ = envs.reset(seed=args.seed)
    states = cells(obs)
    returns, lengths = np.zeros(args.num_envs), np.zeros(args.num_envs, dtype=int)
    done_before = np.zeros(args.num_envs, dtype=bool)
    episodes, keys, doors, start = 0, 0, 0, time.perf_counter()
    for step in range(0, args.total_steps, args.num_envs):
        epsilon = linear_schedule(args.start_epsilon, args.end_epsilon, int(args.exploration_fraction * args.total_steps), step)
        actions = np.array([
            rng.integers(n_actions) if rng.random() < epsilon else int(np.argmax(q.get(s, np.zeros(n_actions))))
            for s in states
        ])
        obs, rewards, terminated, truncated, infos = envs.step(actions)
        next_states = cells(obs)
        for i, (s, a, r, s2) in enumerate(zip(states, actions, rewards, next_states)):
            if done_before[i]:  # this step was the copy's autoreset: no transition to learn
                continue
            row = q.setdefault(s, np.zeros(n_actions))
            target = r + (0.0 if terminated[i] else args.gamma * q.get(s2, np.zeros(n_actions)).max())
            row[a] += args.learning_rate * (target - row[a])
            returns[i] += r
            lengths[i] += 1
            keys += int(r == 100)
            doors += int(infos["success"][i])
        done_before = terminated | truncated
        for i in np.flatnonzero(done_before):
            episodes += 1
            if episodes % 50 == 0:
                rate = (step + args.num_envs) / (time.perf_counter() - start)
                print(f"step {step:>9,}  episode {episodes:>5}  return {returns[i]:5.0f}  length {lengths[i]:5}  "
                      f"keys so far {keys}  doors {doors}  epsilon {epsilon:.2f}  table {len(q):,} states  {rate:,.0f} steps/s")
            returns[i], lengths[i] = 0, 0
        states = next_states
    print(f"{episodes} episodes, the key {keys} times, a door {doors} times in {args.total_steps:,} steps")


if __name__ == "__main__":
    main()
