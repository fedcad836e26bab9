#!/usr/bin/env python3
"""The DQN of hsg's options written in Python with PyTorch, timed in training steps per second,
beside `hsg train` on the room (flat DQN and hierarchical) with the same settings.

Same learner as src/agent/dqn.rs: an MLP 12-64-64-18 (the room's 12 features, 18 actions) on
observations scaled to [-1, 1], replay 200,000, batch 32, a gradient step every 4th step after
1,000, Adam lr 1e-3, Huber loss, gradient norm clipped at 10, target network every 10,000 steps,
epsilon 1 -> 0.1 over 75,000 steps, one thread. Its environment is a stand-in that costs nothing
(random observations, an episode every 1,000 steps), so the Python figure is an upper bound on
what a Python DQN on the room would reach.

    make bench   (or: python scripts/bench_dqn_torch.py --hsg PATH --steps 100000)
"""
import argparse
import os
import re
import subprocess
import tempfile
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

OBS, ACTIONS = 12, 18


class Dqn:
    def __init__(self, rng, buffer_size=200_000, batch=32, learning_starts=1_000, train_freq=4,
                 target_update=10_000, lr=1e-3, gamma=0.99, eps_steps=75_000):
        def mlp():
            return nn.Sequential(nn.Linear(OBS, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(), nn.Linear(64, ACTIONS))
        self.q, self.target = mlp(), mlp()
        self.target.load_state_dict(self.q.state_dict())
        self.opt = torch.optim.Adam(self.q.parameters(), lr=lr)
        self.rng = rng
        self.obs = np.zeros((buffer_size, OBS), np.float32)
        self.next = np.zeros((buffer_size, OBS), np.float32)
        self.act = np.zeros(buffer_size, np.int64)
        self.rew = np.zeros(buffer_size, np.float32)
        self.done = np.zeros(buffer_size, np.float32)
        self.size, self.pos, self.steps = 0, 0, 0
        self.cap, self.batch, self.learning_starts = buffer_size, batch, learning_starts
        self.train_freq, self.target_update, self.gamma, self.eps_steps = train_freq, target_update, gamma, eps_steps

    def act_on(self, obs):
        eps = 1.0 + min(self.steps / self.eps_steps, 1.0) * (0.1 - 1.0)
        if self.rng.random() < eps:
            return int(self.rng.integers(ACTIONS))
        with torch.no_grad():
            return int(self.q(torch.from_numpy(obs).unsqueeze(0)).argmax(1).item())

    def observe(self, obs, a, r, nxt, done):
        i = self.pos
        self.obs[i], self.act[i], self.rew[i], self.next[i], self.done[i] = obs, a, r, nxt, done
        self.pos, self.size, self.steps = (i + 1) % self.cap, min(self.size + 1, self.cap), self.steps + 1
        if self.steps >= self.learning_starts and self.steps % self.train_freq == 0:
            self.learn()
        if self.steps % self.target_update == 0:
            self.target.load_state_dict(self.q.state_dict())

    def learn(self):
        idx = self.rng.integers(self.size, size=self.batch)
        obs, nxt = torch.from_numpy(self.obs[idx]), torch.from_numpy(self.next[idx])
        act, rew, done = torch.from_numpy(self.act[idx]), torch.from_numpy(self.rew[idx]), torch.from_numpy(self.done[idx])
        with torch.no_grad():
            target = rew + (1.0 - done) * self.gamma * self.target(nxt).max(1).values
        q = self.q(obs).gather(1, act.unsqueeze(1)).squeeze(1)
        loss = F.smooth_l1_loss(q, target)
        self.opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(self.q.parameters(), 10.0)
        self.opt.step()


def python_steps_per_second(steps):
    torch.set_num_threads(1)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    dqn = Dqn(rng)
    obs = rng.uniform(-1, 1, OBS).astype(np.float32)
    start = time.perf_counter()
    for t in range(steps):
        a = dqn.act_on(obs)
        nxt = rng.uniform(-1, 1, OBS).astype(np.float32)
        done = (t + 1) % 1000 == 0
        dqn.observe(obs, a, 0.0, nxt, float(done))
        obs = nxt
    return steps / (time.perf_counter() - start)


def hsg_steps_per_second(hsg, config, steps, work):
    """The whole `hsg train` command, process start included, in a fresh run directory."""
    run = tempfile.mkdtemp(dir=work)
    text = open(config).read()
    text = re.sub(r"(?m)^steps = .*$", f"steps = {steps}", text)
    text = re.sub(r"(?m)^run_dir = .*$", f'run_dir = "{run}/run"', text)
    path = os.path.join(run, "config.toml")
    with open(path, "w") as f:
        f.write(text)
    start = time.perf_counter()
    subprocess.run([hsg, "train", "--config", path, "-q"], check=True)
    return steps / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hsg", default="target/release/hsg")
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--anchor", help="another hsg binary (an earlier build) to time the same way, in the same run")
    args = parser.parse_args()
    py = python_steps_per_second(args.steps)
    print(f"Python + PyTorch {torch.__version__} DQN (stand-in env): {py:,.0f} steps/s")
    binaries = [("hsg", args.hsg)] + ([("anchor", args.anchor)] if args.anchor else [])
    with tempfile.TemporaryDirectory() as work:
        for name, config in [("flat DQN", "configs/room-dqn.toml"), ("hierarchical", "configs/room.toml")]:
            for label, binary in binaries:
                rate = hsg_steps_per_second(binary, config, args.steps, work)
                print(f"{label} train, {name} on the room: {rate:,.0f} steps/s ({rate / py:.1f}x)", flush=True)


if __name__ == "__main__":
    main()
