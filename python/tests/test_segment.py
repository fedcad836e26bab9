"""``hsg.segment`` against the CLI: the same subgoals.json on the shipped demos, from paths and
from arrays; errors as ValueErrors naming the argument."""

import json
import subprocess

import numpy as np
import pytest

import hsg


def cli_segment(hsg_binary, root, demos, tmp_path, *flags):
    out = tmp_path / "subgoals.json"
    subprocess.run([hsg_binary, "segment", *map(str, demos), *flags, "-o", str(out), "-q"], check=True, cwd=root)
    return json.loads(out.read_text())


CASES = [("waypoints", ["x", "y", "has_key"]), ("waypoints", None), ("room", ["x", "y", "has_key"]), ("room", None)]


@pytest.mark.parametrize("folder, features", CASES)
def test_segment_on_paths_returns_the_clis_subgoals_json(hsg_binary, root, tmp_path, folder, features):
    demos = sorted(str(p) for p in (root / "demos" / folder).glob("demo_*.csv"))
    flags = ["--features", ",".join(features)] if features else []
    assert hsg.segment(demos, features) == cli_segment(hsg_binary, root, demos, tmp_path, *flags)


def read_table(path):
    header = path.read_text().splitlines()[0].split(",")
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2), header


@pytest.mark.parametrize("folder, features", CASES)
def test_segment_on_arrays_finds_the_same_subgoals(hsg_binary, root, tmp_path, folder, features):
    demos = sorted((root / "demos" / folder).glob("demo_*.csv"))
    tables = [read_table(d) for d in demos]
    assert all(t[1] == tables[0][1] for t in tables)
    flags = ["--features", ",".join(features)] if features else []
    expected = cli_segment(hsg_binary, root, demos, tmp_path, *flags)
    got = hsg.segment([t[0] for t in tables], features, columns=tables[0][1])
    # The same numbers; only the demos' names differ (demos[i] for an array).
    assert got["factors"] == expected["factors"]
    assert [d["file"] for d in got["demos"]] == [f"demos[{i}]" for i in range(len(demos))]
    strip = lambda ds: [{k: v for k, v in d.items() if k != "file"} for d in ds]  # noqa: E731
    assert strip(got["demos"]) == strip(expected["demos"])


def test_segment_takes_the_clis_parameters_by_name(root):
    demos = sorted(str(p) for p in (root / "demos" / "waypoints").glob("demo_*.csv"))
    plain = hsg.segment(demos, "x,y,has_key")
    other = hsg.segment(demos, "x,y,has_key", regime_components=3, no_goals=True)
    assert other != plain


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"rhoo": 0.5}, "rhoo"),
        ({"rho": 2}, "--rho"),
        ({"regime_components": "many"}, "regime-components"),
        ({"features": "x,nope"}, "nope"),
    ],
)
def test_a_bad_argument_raises_a_value_error_naming_it(root, kwargs, message):
    demos = sorted(str(p) for p in (root / "demos" / "waypoints").glob("demo_*.csv"))
    with pytest.raises(ValueError, match=message):
        hsg.segment(demos, **kwargs)


def test_bad_arrays_raise_value_errors_naming_the_demo():
    good = np.zeros((5, 2))
    with pytest.raises(ValueError, match=r"demos\[0\].*columns"):
        hsg.segment([good])
    with pytest.raises(ValueError, match=r"demos\[1\].*the array has 3"):
        hsg.segment([good, np.zeros((5, 3))], columns=["x", "y"])
    bad = good.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"demos\[0\].*row 3, column \"y\""):
        hsg.segment([bad], columns=["x", "y"])
    with pytest.raises(ValueError, match="nothing.csv"):
        hsg.segment(["nothing.csv"])
