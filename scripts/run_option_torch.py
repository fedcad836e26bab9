#!/usr/bin/env python3
"""Runs a saved hsg option network in PyTorch, using only what its weights file says.

An option's network (RUN/options/ID.safetensors) carries in its safetensors metadata the input
features in order, how inputs are scaled, the activation, the layer widths and (PPO) the action
range. This script rebuilds the MLP from that alone and feeds it the rows of a demonstration CSV
(which names its columns): for a DQN option (the room) it prints each row's greedy action beside
the demonstrator's; for a PPO option (the maze) the policy's mean action, clipped to the action
range, beside the demonstrator's `action_0..action_7`.

    python3 scripts/run_option_torch.py runs/room-fixed/options/x+y_0.safetensors demos/room/demo_00.csv
    python3 scripts/run_option_torch.py runs/ant/options/x+y_0.safetensors demos/antmaze/demo_00.csv

Needs numpy and torch (make bench's venv has both); reads the file format directly (an 8-byte
header length, a JSON header, raw little-endian data), so the `safetensors` package is not needed.
"""
import argparse
import csv
import json
import struct

import numpy as np
import torch
import torch.nn as nn

DTYPES = {"F32": np.float32, "F64": np.float64, "I64": np.int64}


def read_safetensors(path):
    with open(path, "rb") as f:
        (n,) = struct.unpack("<Q", f.read(8))
        header = json.loads(f.read(n))
        data = f.read()
    metadata = header.pop("__metadata__", {})
    tensors = {}
    for name, info in header.items():
        start, end = info["data_offsets"]
        array = np.frombuffer(data[start:end], dtype=DTYPES[info["dtype"]]).reshape(info["shape"])
        tensors[name] = torch.from_numpy(array.copy())
    return tensors, metadata


class OptionNetwork(nn.Module):
    """The MLP hsg trains: layers l0, l1, .., out, the activation between them."""

    def __init__(self, sizes, activation):
        super().__init__()
        self.hidden = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-2], sizes[1:-1]))
        self.out = nn.Linear(sizes[-2], sizes[-1])
        self.activation = {"relu": torch.relu, "tanh": torch.tanh}[activation]

    def load(self, tensors, prefix=""):
        state = {}
        for i, _ in enumerate(self.hidden):
            state[f"hidden.{i}.weight"] = tensors[f"{prefix}l{i}.weight"]
            state[f"hidden.{i}.bias"] = tensors[f"{prefix}l{i}.bias"]
        state["out.weight"], state["out.bias"] = tensors[f"{prefix}out.weight"], tensors[f"{prefix}out.bias"]
        self.load_state_dict(state)

    def forward(self, x):
        for layer in self.hidden:
            x = self.activation(layer(x))
        return self.out(x)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("network")
    ap.add_argument("demo", help="a CSV with the network's input features as columns (and `action`)")
    ap.add_argument("--rows", type=int, default=10)
    args = ap.parse_args()
    tensors, meta = read_safetensors(args.network)
    if meta["format"].startswith("hsg PPO"):
        return run_policy(args, tensors, meta)
    sizes = [int(s) for s in meta["sizes"].split(",")]
    features = meta["inputs"].split(",")
    low = np.array([float(v) for v in meta["input_low"].split(",")])
    high = np.array([float(v) for v in meta["input_high"].split(",")])
    net = OptionNetwork(sizes, meta["activation"])
    net.load(tensors)
    print(f"{args.network}: {meta['format']}; inputs {features}; layers {sizes}")
    with open(args.demo) as f:
        rows = list(csv.DictReader(f))
    agree = 0
    for t, row in enumerate(rows):
        x = np.array([float(row[name]) for name in features])
        scaled = torch.tensor(2.0 * (x - low) / (high - low) - 1.0, dtype=torch.float32)
        with torch.no_grad():
            q = net(scaled.unsqueeze(0))[0]
        greedy = int(torch.argmax(q))
        agree += int("action" in row and greedy == int(float(row["action"])))
        if t < args.rows:
            print(f"row {t:3d}: greedy action {greedy:2d} (demo {row.get('action', '-')}), max Q {float(q.max()):.2f}")
    if rows and "action" in rows[0]:
        print(f"greedy action = the demo's in {agree} of {len(rows)} rows")


def run_policy(args, tensors, meta):
    """A PPO option: inputs normalised by the saved running statistics, the policy's mean action."""
    sizes = [int(s) for s in meta["policy_sizes"].split(",")]
    features = meta["inputs"].split(",")
    low, high = (float(v) for v in meta["action_range"].split(","))
    net = OptionNetwork(sizes, meta["activation"])
    net.load(tensors, "policy.")
    mean, var = tensors["obs_mean"].numpy(), tensors["obs_var"].numpy()
    print(f"{args.network}: {meta['format']}; {len(features)} inputs; layers {sizes}; inputs {meta['input_scaling']}")
    with open(args.demo) as f:
        rows = list(csv.DictReader(f))
    gaps = []
    for t, row in enumerate(rows):
        x = np.array([float(row[name]) for name in features])
        if meta["input_scaling"].startswith("clip"):
            x = np.clip((x - mean) / np.sqrt(var + 1e-8), -10, 10)
        with torch.no_grad():
            action = net(torch.tensor(x, dtype=torch.float32).unsqueeze(0))[0].clamp(low, high).numpy()
        demo = np.array([float(row[f"action_{j}"]) for j in range(len(action))]) if "action_0" in row else None
        if demo is not None:
            gaps.append(np.abs(action - demo).mean())
        if t < args.rows:
            shown = " ".join(f"{a:+.2f}" for a in action)
            print(f"row {t:3d}: mean action {shown}" + (f" (demo's: {gaps[-1]:.2f} apart on average)" if demo is not None else ""))
    if gaps:
        print(f"mean |policy - demo| over {len(gaps)} rows: {np.mean(gaps):.3f}")


if __name__ == "__main__":
    main()
