#!/usr/bin/env python3
"""hsg segment against sklearn-based TSC on the same files.

For 10, 100 and 1000 waypoint demos of about 300 steps (written by `hsg demos --env waypoints
--speed 0.9,1.1`), times `hsg segment` (best of --repeat runs, wall clock) and a plain Python
TSC built on scikit-learn's BayesianGaussianMixture, as a user would write it from the
reference (BerkeleyAutomation/tsc): per factor, windows of 2 steps, a DP-GMM over regimes (20
components), 0.95 mass cut, a,b,a smoothing, transitions, a DP-GMM over transition states (20),
rho pruning, a DP-GMM over times (5) per state cluster. sklearn's defaults otherwise (tol 1e-3,
max_iter 100, k-means init). Prints a table and writes it as JSON.

    python3 scripts/bench_segment.py --hsg target/release/hsg --work /tmp/hsg-bench
"""
import argparse
import glob
import json
import os
import subprocess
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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hsg", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--sizes", default="10,100,1000")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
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
