"""The event files ``hsg train`` writes, read back by TensorBoard's own reader."""

import csv
import subprocess

import numpy as np
import pytest

event_accumulator = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")


def test_a_short_runs_event_file_holds_the_scalars_metrics_csv_holds(hsg_binary, root, tmp_path):
    run, amdp = tmp_path / "run", tmp_path / "amdp.json"
    # The room's abstract MDP as `make room-amdp` builds it (a fresh clone has no out/).
    demos = sorted(str(p) for p in (root / "demos" / "room").glob("demo_*.csv"))
    subgoals = tmp_path / "subgoals.json"
    subprocess.run([hsg_binary, "segment", *demos, "--features", "x,y,has_key", "-o", str(subgoals), "-q"], check=True)
    subprocess.run([hsg_binary, "build", str(subgoals), "--env", "room", "-o", str(amdp), "-q"], check=True)
    subprocess.run(
        [
            hsg_binary, "train", "--config", "configs/room-fixed.toml", "--set", f'amdp="{amdp}"',
            "--set", "steps=12000", "--set", f'run_dir="{run}"', "--set", "dqn.learning_starts=1000", "-q",
        ],
        check=True,
        cwd=root,
    )
    acc = event_accumulator.EventAccumulator(str(run), size_guidance={event_accumulator.SCALARS: 0})
    acc.Reload()
    with open(run / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 5
    for tag, column in [("episode/return", "return"), ("episode/length", "length"), ("episode/success", "success")]:
        events = acc.Scalars(tag)
        assert [e.step for e in events] == [int(r["step"]) for r in rows], tag
        assert np.allclose([e.value for e in events], [float(r[column]) for r in rows]), tag
    tags = acc.Tags()["scalars"]
    for expected in ["option/x+y_0/epsilon", "option/x+y_0/reach_rate", "option/x+y_0/loss"]:
        assert expected in tags, (expected, tags)
    epsilons = [e.value for e in acc.Scalars("option/x+y_0/epsilon")]
    assert epsilons == sorted(epsilons, reverse=True) and epsilons[0] < 1.0, "epsilon decays"
