"""The analysis commands from Python against the CLI's files, and the
example."""

import json
import subprocess
import sys

import pytest

import cavsim
from conftest import REPO

INVENTORY = REPO / "tests" / "data" / "inventory_small.json"


def without_provenance(d):
    """What the run computed: not when, nor how long it took."""
    d = dict(d)
    for k in ("provenance", "seconds"):
        d.pop(k, None)
    return d


def test_design_equals_the_cli_design_json(cli, tmp_path):
    out = tmp_path / "design.json"
    opts = ["--grid", "10", "--report-draws", "10", "--k-min", "0.05,0,0"]
    subprocess.run(
        [cli, "design", "--inventory", str(INVENTORY), "--out", str(out), *opts],
        check=True,
        capture_output=True,
    )
    want = json.loads(out.read_text())
    got = cavsim.design(INVENTORY, grid=10, report_draws=10, k_min="0.05,0,0")
    assert without_provenance(got) == without_provenance(want)
    assert got["gains"]["k1"] >= 0.05


def test_command_errors_are_exceptions(tmp_path):
    with pytest.raises(ValueError, match="--grid"):
        cavsim.design(INVENTORY, grid="many")
    with pytest.raises(RuntimeError, match="nope.json"):
        cavsim.design(tmp_path / "nope.json")
    bad = tmp_path / "bad.toml"
    bad.write_text(
        (REPO / "scenarios" / "sweep_ring.toml").read_text().replace("dt = 0.1", "dt = -0.1")
    )
    with pytest.raises(cavsim.ScenarioError) as e:
        cavsim.sweep(bad)
    assert e.value.key == "time.dt"


def test_the_example_runs(tmp_path):
    r = subprocess.run(
        [sys.executable, str(REPO / "python" / "examples" / "tune_gains.py"), "--generations", "1"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "cross-entropy" in r.stdout and "cavsim design" in r.stdout


def test_sweep_rate_zero_equals_a_run_of_the_scenario():
    sc = REPO / "scenarios" / "sweep_ring.toml"  # penetration 0, seed 100
    r = cavsim.sweep(sc, penetration="0,0.1", seeds=1)
    assert [row["rate"] for row in r["summary"]] == [0.0, 0.1]
    assert (r["manifest"]["seeds"], r["manifest"]["rates"]) == ([100], [0.0, 0.1])
    run = cavsim.run(sc, trajectories=False).summary
    zero = r["summary"][0]
    assert zero["speed_std_mean"] == run["speed_std"]
    assert zero["mean_speed_mean"] == run["mean_speed"]
    # two CAVs at 10 % damp the jam the humans alone form
    assert r["summary"][1]["speed_std_mean"] < 0.01 < zero["speed_std_mean"]


def _drop_timing(v):
    """A JSON value without its provenance and wall times."""
    if isinstance(v, dict):
        return {k: _drop_timing(x) for k, x in v.items() if k not in ("provenance", "seconds")}
    if isinstance(v, list):
        return [_drop_timing(x) for x in v]
    return v


@pytest.mark.parametrize(
    "cmd,inp,opts,file",
    [
        (
            "calibrate",
            "tests/data/calibrate/i80_pairs_extract.csv",
            {"generations": 15},
            "inventory.json",
        ),
        ("spectra", "tests/data/ngsim/i80_pairs_a_head8.csv", {"bootstrap": 50}, None),
    ],
)
def test_calibrate_and_spectra_equal_the_cli_files(cli, tmp_path, cmd, inp, opts, file):
    out = tmp_path / (file or "dir")
    flags = [a for k, v in opts.items() for a in (f"--{k}", str(v))]
    subprocess.run(
        [cli, cmd, str(REPO / inp), "--out", str(out), *flags], check=True, capture_output=True
    )
    want = json.loads((out if file else out / "spectra.json").read_text())
    got = getattr(cavsim, cmd)(REPO / inp, **opts)
    assert _drop_timing(got) == _drop_timing(want)
    assert got  # a real result, not an empty file
