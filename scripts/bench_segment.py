#!/usr/bin/env python3
"""hsg segment against sklearn-based TSC on the same files.

For 10, 100 and 1000 waypoint demos of about 300 steps (written by `hsg demos --env waypoints
--speed 0.9,1.1`), times `hsg segment` (best of --repeat runs, wall clock) and a plain Python
TSC built on scikit-learn's BayesianGaussianMixture, as a user would write it from the
reference (BerkeleyAutomation/tsc): per factor, windows of 2 steps, a DP-GMM over regimes (20
components), 0.95 mass cut, a,b,a smoothing, transitions, a DP-GMM over transition states (20),
rho pruning, a DP-GMM over times (5) per state cluster. sklearn's defaults otherwise (tol 1e-3,
max_iter 100, k-means init). Prints a table and writes it as JSON.

Start-up (--shipped DIR, the 10 shipped waypoint demos): whole commands as a user runs them,
process start included, best of --repeat-startup runs: `hsg --version`, `hsg segment DIR/*.csv`,
and the sklearn TSC as its own Python process (interpreter, imports and all) as well as in-process.

    python3 scripts/bench_segment.py --hsg target/release/hsg --work /tmp/hsg-bench --shipped demos/waypoints
"""
import argparse
import glob
import json
import os
import subprocess
import sys
import time
import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import BayesianGaussianMixture

warnings.filterwarnings("ignore", category=ConvergenceWarning)


def dpgmm(X, k, seed):
    k = min(k, len(X))
    return BayesianGaussianMixture(n_components=k, weight_concentration_prior_type="dirichlet_process",
                                   covariance_type="full", random_state=seed).fit(X)


def kept(model, mass):
    order = np.argsort(-model.weights_)
    cum = np.cumsum(model.weights_[order])
    return order[: int(np.searchsorted(cum, mass, side="right")) + 1]


def labels_among(model, X, comps):
    resp = model.predict_proba(X)
    return comps[np.argmax(resp[:, comps], axis=1)]


def tsc_factor(demos, cols, rho=0.8, window=2, seed=0):
    windows, spans = [], []
    for d in demos:
        x = d[:, cols]
        w = np.hstack([x[s: len(x) - window + 1 + s] for s in range(window)])
        spans.append((sum(len(v) for v in windows), len(w)))
        windows.append(w)
    W = np.vstack(windows)
    m = dpgmm(W, 20, seed)
    lab = labels_among(m, W, kept(m, 0.95))
    states, owners, times = [], [], []
    for i, (start, n) in enumerate(spans):
        l = lab[start: start + n].copy()
        for t in range(1, n - 1):
            if l[t - 1] == l[t + 1] and l[t] != l[t - 1]:
                l[t] = l[t - 1]
        for t in range(1, n):
            if l[t] != l[t - 1]:
                states.append(demos[i][t, cols]); owners.append(i); times.append(t)
    if not states:
        return []
    S, owners, times = np.array(states), np.array(owners), np.array(times, dtype=float)
    ms = dpgmm(S, 20, seed)
    slab = labels_among(ms, S, kept(ms, 0.95))
    subgoals = []
    for c in np.unique(slab):
        idx = np.where(slab == c)[0]
        if len(set(owners[idx])) / len(demos) < rho:
            continue
        T = times[idx].reshape(-1, 1)
        mt = dpgmm(T, 5, seed)
        tlab = labels_among(mt, T, kept(mt, 0.9))
        keep = [j for tc in np.unique(tlab) for j in idx[tlab == tc] if len(set(owners[idx[tlab == tc]])) / len(demos) >= rho]
        if keep:
            subgoals.append(S[keep].mean(axis=0).tolist())
    return subgoals


def sklearn_tsc(files):
    demos = [np.loadtxt(f, delimiter=",", skiprows=1) for f in files]
    # columns: t, x, y, has_key; factors (x, y) and (has_key), as hsg identifies them.
    return {"position": tsc_factor(demos, [1, 2]), "key": tsc_factor(demos, [3])}


def best_of(fn, repeat):
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def startup(args):
    """Whole-command times on the shipped demos; returns the rows printed."""
    files = sorted(glob.glob(os.path.join(args.shipped, "demo_*.csv")))
    out = os.path.join(args.work, "shipped-subgoals.json")
    run = lambda cmd: subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    version = best_of(lambda: run([args.hsg, "--version"]), args.repeat_startup)
    segment = best_of(lambda: run([args.hsg, "segment", *files, "--features", "x,y,has_key", "-q", "-o", out]),
                      args.repeat_startup)
    python_process = best_of(lambda: run([sys.executable, os.path.abspath(__file__), "--sklearn-only", *files]),
                             max(1, args.repeat_startup // 4))
    in_process = best_of(lambda: sklearn_tsc(files), max(1, args.repeat_startup // 4))
    rows = {"demos": len(files), "hsg_version_s": version, "hsg_segment_s": segment,
            "sklearn_process_s": python_process, "sklearn_in_process_s": in_process,
            "speedup_process": python_process / segment, "speedup_in_process": in_process / segment}
    print(f"start-up, {len(files)} shipped demos: hsg --version {1e3 * version:.1f} ms (goal < 10), "
          f"hsg segment {1e3 * segment:.1f} ms (goal < 50); sklearn TSC as a process {1e3 * python_process:.0f} ms "
          f"(x{rows['speedup_process']:.0f}), in-process {1e3 * in_process:.0f} ms (x{rows['speedup_in_process']:.0f}; goal x20)",
          flush=True)
    with open(os.path.join(args.work, "bench_startup.json"), "w") as f:
        json.dump(rows, f, indent=2)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hsg")
    ap.add_argument("--work")
    ap.add_argument("--sizes", default="10,100,1000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--shipped", help="a folder of demos for the start-up measurements")
    ap.add_argument("--repeat-startup", type=int, default=20)
    ap.add_argument("--sklearn-only", nargs="+", metavar="CSV", help="run the sklearn TSC on these files and exit")
    args = ap.parse_args()
    if args.sklearn_only:
        sklearn_tsc(args.sklearn_only)
        return
    if not (args.hsg and args.work):
        ap.error("--hsg and --work are needed")
    os.makedirs(args.work, exist_ok=True)
    if args.shipped:
        startup(args)
    rows = []
    for n in [int(s) for s in args.sizes.split(",")]:
        d = os.path.join(args.work, f"demos{n}")
        if not os.path.exists(os.path.join(d, "truth.json")):
            subprocess.run([args.hsg, "demos", "--env", "waypoints", "--n", str(n), "--seed", "7",
                            "--speed", "0.9,1.1", "-q", "-o", d], check=True)
        files = sorted(glob.glob(os.path.join(d, "demo_*.csv")))
        cmd = [args.hsg, "segment", *files, "--features", "x,y,has_key", "-q", "-o", os.path.join(d, "subgoals.json")]
        t_hsg = best_of(lambda: subprocess.run(cmd, check=True), args.repeat)
        result = {}
        t_py = best_of(lambda: result.update(sklearn_tsc(files)), 1 if n >= 1000 else args.repeat)
        hsg_out = json.load(open(os.path.join(d, "subgoals.json")))
        rows.append({"demos": n, "steps": sum(sum(1 for _ in open(f)) - 1 for f in files), "hsg_s": t_hsg,
                     "sklearn_s": t_py, "speedup": t_py / t_hsg,
                     "hsg_subgoals": sum(len(f["subgoals"]) for f in hsg_out["factors"]),
                     "sklearn_subgoals": sum(len(v) for v in result.values())})
        r = rows[-1]
        print(f"{n:5d} demos {r['steps']:7d} steps  hsg {t_hsg:8.3f} s  sklearn-TSC {t_py:8.3f} s  "
              f"x{r['speedup']:6.1f}  subgoals hsg {r['hsg_subgoals']} sklearn {r['sklearn_subgoals']}", flush=True)
    with open(os.path.join(args.work, "bench_segment.json"), "w") as f:
        json.dump(rows, f, indent=2)


if __name__ == "__main__":
    main()
