#!/usr/bin/env python3
"""MuJoCo's Ant-v5 through gymnasium, timed the way benches/antmaze.rs times hsg's antmaze:
control steps per second (frame skip 5) with uniform random actions, resetting when an episode
ends; and raw MuJoCo physics steps (mj_step) per second on the same model.

    make bench   (or: python scripts/bench_ant_mujoco.py --steps 20000)
"""
import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    env = gym.make("Ant-v5")
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, size=(args.steps, env.action_space.shape[0])).astype(np.float32)
    best = 0.0
    for _ in range(args.repeats):
        env.reset(seed=0)
        start = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        best = max(best, args.steps / (time.perf_counter() - start))
    print(f"gymnasium Ant-v5: {best:,.0f} control steps/s (frame skip {env.unwrapped.frame_skip}, "
          f"{1e3 / best:.3f} ms per step)")

    model, data = env.unwrapped.model, env.unwrapped.data
    physics = args.steps * 5
    best = 0.0
    for _ in range(args.repeats):
        mujoco.mj_resetData(model, data)
        start = time.perf_counter()
        for i in range(physics):
            data.ctrl[:] = actions[(i // 5) % args.steps]
            mujoco.mj_step(model, data)
        best = max(best, physics / (time.perf_counter() - start))
    print(f"raw MuJoCo {mujoco.__version__}: {best:,.0f} physics steps/s ({best / 5:,.0f} control steps/s)")


if __name__ == "__main__":
    main()
