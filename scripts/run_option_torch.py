#!/usr/bin/env python3
"""Runs a saved hsg option network in PyTorch, using only what its weights file says.

An option's network (RUN/options/ID.safetensors) carries in its safetensors metadata the input
features in order, their ranges and how inputs are scaled, the activation and the layer widths.
This script rebuilds the MLP from that alone, feeds it the rows of a demonstration CSV (which
names its columns), and prints each row's Q-values' greedy action beside the demonstrator's.

    python3 scripts/run_option_torch.py runs/room-short/options/x+y_0.safetensors demos/room/demo_00.csv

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

    def load(self, tensors):
        state = {}
        for i, _ in enumerate(self.hidden):
            state[f"hidden.{i}.weight"], state[f"hidden.{i}.bias"] = tensors[f"l{i}.weight"], tensors[f"l{i}.bias"]
        state["out.weight"], state["out.bias"] = tensors["out.weight"], tensors["out.bias"]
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


if __name__ == "__main__":
    main()
