"""Agent steps per second from Python, random actions: hsg's room (gymnasium.make, and its
vectorised form) against ale_py's Montezuma's Revenge (gymnasium.make, RAM observations: its
fastest form) in the same run, on the same machine.

    python scripts/bench_python_env.py [--seconds 3] [--num-envs 64]

Each env steps for about --seconds with actions drawn up front (numpy), resetting on episode
ends; the rate counts agent steps (ALE's v5 env: frameskip 4, one agent step = 4 frames, as the
room's step is one agent step of the real game).
"""

import argparse
import time

import gymnasium as gym
import numpy as np

import hsg  # noqa: F401  (registers hsg/MontezumaRoom-v0)


def single_rate(env, seconds, seed=0):
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, env.action_space.n, size=1_000_000)
    env.reset(seed=seed)
    steps, start = 0, time.perf_counter()
    while True:
        for _ in range(1000):
            _, _, terminated, truncated, _ = env.step(actions[steps % len(actions)])
            steps += 1
            if terminated or truncated:
                env.reset()
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed


def vector_rate(env, seconds, seed=0):
    n = env.num_envs
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, env.single_action_space.n, size=(1000, n))
    env.reset(seed=seed)
    steps, start = 0, time.perf_counter()
    while True:
        for k in range(100):
            env.step(actions[k % len(actions)])
            steps += n
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--num-envs", type=int, default=64)
    args = parser.parse_args()
    import ale_py

    gym.register_envs(ale_py)
    ale = single_rate(gym.make("ALE/MontezumaRevenge-v5", obs_type="ram"), args.seconds)
    room = single_rate(gym.make("hsg/MontezumaRoom-v0"), args.seconds)
    vec = gym.make_vec("hsg/MontezumaRoom-v0", num_envs=args.num_envs, vectorization_mode="vector_entry_point")
    room_vec = vector_rate(vec, args.seconds)
    print(f"{'env':58} {'agent steps/s':>14} {'x ale_py':>9}")
    for name, rate in [
        ("ale_py ALE/MontezumaRevenge-v5 (obs_type=ram), gymnasium.make", ale),
        ("hsg/MontezumaRoom-v0, gymnasium.make", room),
        (f"hsg/MontezumaRoom-v0, make_vec num_envs={args.num_envs}", room_vec),
    ]:
        print(f"{name:58} {rate:14,.0f} {rate / ale:9.1f}")


if __name__ == "__main__":
    main()
