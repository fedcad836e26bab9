#!/usr/bin/env python3
"""Steps until MuJoCo's ant (gymnasium Ant-v5) tips over under random actions: the anchor for
examples/ant_hops.rs, which measures hsg's antmaze the same way (20 episodes per noise level,
no healthy-height ceiling; tipped over = torso below 0.3 m or tilted past 90 degrees).

    ~/.cache/hsg/venv/bin/python scripts/ant_tip_over_mujoco.py   (the venv of `make bench`)
"""
import gymnasium as gym
import numpy as np


def main():
    for name, std in [("uniform", -1), ("gauss 1.0", 1.0), ("gauss 0.5", 0.5), ("gauss 0.14", 0.14)]:
        env = gym.make("Ant-v5", terminate_when_unhealthy=False)
        rng = np.random.default_rng(0)
        lengths, highest = [], []
        for episode in range(20):
            env.reset(seed=episode)
            n, zmax = 0, 0.0
            while True:
                a = rng.uniform(-1, 1, 8) if std < 0 else np.clip(rng.normal(0, std, 8), -1, 1)
                env.step(a)
                q = env.unwrapped.data.qpos
                zmax = max(zmax, q[2])
                _, x, y, _ = q[3:7]
                up = 1 - 2 * (x * x + y * y)  # z component of the torso's z axis
                n += 1
                if up < 0 or q[2] < 0.3 or n >= 1000:
                    break
            lengths.append(n)
            highest.append(zmax)
        lengths.sort()
        highest.sort()
        print(f"{name}: steps until tipped over, median {lengths[10]} ({lengths[0]}-{lengths[-1]}); highest torso median {highest[10]:.2f} m")


if __name__ == "__main__":
    main()
