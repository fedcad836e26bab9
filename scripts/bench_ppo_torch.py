#!/usr/bin/env python3
"""hsg's PPO against the same PPO in Python + PyTorch, in one run on one machine.

The Python side follows CleanRL's ppo_continuous_action.py (its structure and defaults, which are
baselines' ppo2 MuJoCo settings, the same as hsg's [ppo] defaults): one environment, 2,048-step
rollouts, 10 epochs of 32 minibatches, GAE 0.95, clip 0.2, tanh 64-64 actor and critic, a
state-independent log std, observation and reward normalisation, actions clipped; torch on one
thread. Two measurements:

1. The learner alone: on a stand-in environment that costs nothing (random 33-feature
   observations, random rewards, 8 actions, 1,000-step episodes), against
   `examples/ppo_standin.rs` (hsg's learner on the same stand-in). Goal: hsg >= 3x.
2. End to end: CleanRL's PPO on gymnasium's MuJoCo Ant-v5 against `hsg train --config
   configs/ant-ppo-paper.toml` (flat PPO on the rapier ant, process start included, as a user
   runs it; the paper's setting: no behaviour cloning, as CleanRL has none), at num_envs 1 and at num_envs = cores. Goal: hsg >= 2x.

    python3 scripts/bench_ppo_torch.py --hsg ~/.cache/hsg/target/release/hsg \\
        --standin ~/.cache/hsg/target/release/examples/ppo_standin

Needs numpy, torch and gymnasium[mujoco] (make bench's venv).
"""
import argparse
import os
import re
import subprocess
import tempfile
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
from torch.distributions.normal import Normal


class StandIn(gym.Env):
    """Costs nothing: random observations and rewards."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (33,), np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (8,), np.float32)

    def __init__(self):
        self.rng = np.random.default_rng(0)
        self.t = 0

    def reset(self, seed=None, options=None):
        self.t = 0
        return self.rng.standard_normal(33), {}

    def step(self, action):
        self.t += 1
        return self.rng.standard_normal(33), float(self.rng.uniform(-1, 1)), False, self.t >= 1000, {}


def wrapped(env, gamma):
    # CleanRL's wrappers for continuous control.
    env = gym.wrappers.FlattenObservation(env)
    env = gym.wrappers.RecordEpisodeStatistics(env)
    env = gym.wrappers.ClipAction(env)
    env = gym.wrappers.NormalizeObservation(env)
    env = gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, -10, 10), env.observation_space)
    env = gym.wrappers.NormalizeReward(env, gamma=gamma)
    env = gym.wrappers.TransformReward(env, lambda reward: np.clip(reward, -10, 10))
    return env


def layer(i, o, std=np.sqrt(2), bias=0.0):
    lin = nn.Linear(i, o)
    torch.nn.init.orthogonal_(lin.weight, std)
    torch.nn.init.constant_(lin.bias, bias)
    return lin


class Agent(nn.Module):
    def __init__(self, n_obs, n_act):
        super().__init__()
        self.critic = nn.Sequential(layer(n_obs, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, 1, std=1.0))
        self.actor_mean = nn.Sequential(layer(n_obs, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, n_act, std=0.01))
        self.actor_logstd = nn.Parameter(torch.zeros(1, n_act))

    def value(self, x):
        return self.critic(x)

    def action_and_value(self, x, action=None):
        mean = self.actor_mean(x)
        std = torch.exp(self.actor_logstd.expand_as(mean))
        dist = Normal(mean, std)
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.critic(x)


def cleanrl_ppo(env, total_steps, seed=0):
    """CleanRL's ppo_continuous_action loop, one environment; returns seconds taken."""
    gamma, lam, n_steps, epochs, minibatches, clip, vf, lr = 0.99, 0.95, 2048, 10, 32, 0.2, 0.5, 3e-4
    torch.manual_seed(seed)
    env = wrapped(env, gamma)
    n_obs, n_act = env.observation_space.shape[0], env.action_space.shape[0]
    agent = Agent(n_obs, n_act)
    opt = torch.optim.Adam(agent.parameters(), lr=lr, eps=1e-5)
    obs = torch.zeros((n_steps, n_obs))
    acts = torch.zeros((n_steps, n_act))
    logps, rews, dones, vals = (torch.zeros(n_steps) for _ in range(4))
    start = time.perf_counter()
    o, _ = env.reset(seed=seed)
    next_obs, next_done = torch.tensor(o, dtype=torch.float32), torch.zeros(())
    updates = max(1, total_steps // n_steps)
    for update in range(updates):
        opt.param_groups[0]["lr"] = lr * (1.0 - update / updates)
        for t in range(n_steps):
            obs[t], dones[t] = next_obs, next_done
            with torch.no_grad():
                a, logp, _, v = agent.action_and_value(next_obs.unsqueeze(0))
            vals[t], acts[t], logps[t] = v.flatten(), a[0], logp[0]
            o, r, term, trunc, _ = env.step(a[0].numpy())
            if term or trunc:
                o, _ = env.reset()
            rews[t] = float(r)
            next_obs, next_done = torch.tensor(o, dtype=torch.float32), torch.tensor(float(term or trunc))
        with torch.no_grad():
            next_value = agent.value(next_obs.unsqueeze(0)).reshape(())
            adv = torch.zeros(n_steps)
            last = 0.0
            for t in reversed(range(n_steps)):
                nonterminal = 1.0 - (next_done if t == n_steps - 1 else dones[t + 1])
                nv = next_value if t == n_steps - 1 else vals[t + 1]
                delta = rews[t] + gamma * nv * nonterminal - vals[t]
                last = delta + gamma * lam * nonterminal * last
                adv[t] = last
            ret = adv + vals
        size = n_steps // minibatches
        for _ in range(epochs):
            order = torch.randperm(n_steps)
            for s in range(0, n_steps, size):
                mb = order[s:s + size]
                _, newlogp, ent, newv = agent.action_and_value(obs[mb], acts[mb])
                ratio = (newlogp - logps[mb]).exp()
                a_mb = (adv[mb] - adv[mb].mean()) / (adv[mb].std() + 1e-8)
                pg = torch.max(-a_mb * ratio, -a_mb * torch.clamp(ratio, 1 - clip, 1 + clip)).mean()
                newv = newv.view(-1)
                v_clipped = vals[mb] + torch.clamp(newv - vals[mb], -clip, clip)
                v_loss = 0.5 * torch.max((newv - ret[mb]) ** 2, (v_clipped - ret[mb]) ** 2).mean()
                loss = pg + vf * v_loss
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
                opt.step()
    return time.perf_counter() - start, updates * n_steps


def hsg_train(hsg, steps, num_envs, work):
    run = os.path.join(work, f"ant-ppo-{num_envs}")
    start = time.perf_counter()
    subprocess.run([hsg, "train", "--config", "configs/ant-ppo-paper.toml", "--set", f"steps={steps}",
                    "--set", f"num_envs={num_envs}", "--set", f"run_dir={run}", "--force", "-q"], check=True)
    return time.perf_counter() - start


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hsg", required=True)
    ap.add_argument("--standin", required=True, help="the built examples/ppo_standin binary")
    ap.add_argument("--steps", type=int, default=20480, help="steps per measurement (a multiple of 2,048)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cores = os.cpu_count() or 1
    print(f"{cores} cores; torch {torch.__version__} on 1 thread; {args.steps} steps per measurement")

    py_s, py_n = cleanrl_ppo(StandIn(), args.steps)
    out = subprocess.run([args.standin, str(args.steps)], check=True, capture_output=True, text=True).stdout
    rust_rate = float(re.search(r"steps_per_second ([0-9.]+)", out).group(1))
    py_rate = py_n / py_s
    print(f"learner alone (stand-in env): Python + PyTorch {py_rate:,.0f} steps/s, hsg {rust_rate:,.0f} steps/s = {rust_rate / py_rate:.1f}x (goal 3x)")

    ant_s, ant_n = cleanrl_ppo(gym.make("Ant-v5"), args.steps)
    ant_rate = ant_n / ant_s
    with tempfile.TemporaryDirectory() as work:
        for n in sorted({1, cores}):
            secs = hsg_train(args.hsg, args.steps, n, work)
            rate = args.steps / secs
            print(f"end to end: CleanRL PPO on MuJoCo Ant-v5 {ant_rate:,.0f} steps/s; hsg train configs/ant-ppo-paper.toml "
                  f"(rapier ant, num_envs {n}, process start included) {rate:,.0f} steps/s = {rate / ant_rate:.1f}x (goal 2x)")


if __name__ == "__main__":
    main()
