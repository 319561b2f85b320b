"""cavsim.run against the CLI's own files, and its validation errors."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import cavsim
from conftest import SCENARIOS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = None

# keys that name how the run was started, not what it computed
UNCOMPARED = ("provenance", "scenario_file")


def toml_dict(name):
    """The scenario file as a dict, read by Python's own TOML reader."""
    path = SCENARIOS / f"{name}.toml"
    if tomllib is None:
        return cavsim.load_scenario(path)
    with open(path, "rb") as f:
        return tomllib.load(f)


def cli_run(cli, path, out, seed):
    subprocess.run(
        [cli, "run", str(path), "--out", str(out), "--seed", str(seed)],
        check=True,
        capture_output=True,
    )
    with open(out / "summary.json") as f:
        return json.load(f)


@pytest.mark.parametrize(
    "name,seed", [("ring_one_cav", 3), ("sugiyama_ring", 1), ("platoon_sine", 11)]
)
def test_run_from_dict_equals_cli_summary(cli, tmp_path, name, seed):
    want = cli_run(cli, SCENARIOS / f"{name}.toml", tmp_path / "out", seed)
    got = cavsim.run(toml_dict(name), seed=seed).summary
    for k in UNCOMPARED:
        want.pop(k)
        got.pop(k)
    assert got == want
    assert got["seed"] == seed


def test_run_trajectories_equal_cli_csv(cli, tmp_path):
    path = SCENARIOS / "ring_one_cav.toml"
    cli_run(cli, path, tmp_path / "out", 2)
    with open(tmp_path / "out" / "trajectories.csv") as f:
        rows = list(csv.DictReader(f))
    traj = cavsim.run(path, seed=2).trajectories
    assert len(traj) == len(rows)
    for col, arr in (("t", traj.t), ("x", traj.x), ("v", traj.v), ("headway", traj.h)):
        np.testing.assert_allclose(arr, [float(r[col]) for r in rows], rtol=0, atol=1e-6)
    assert list(traj.kind[:3]) == [r["kind"] for r in rows[:3]]
    df = traj.to_pandas()
    assert list(df.columns) == ["t", "id", "kind", "x", "v", "a", "headway"]
    assert len(df) == len(rows)


def test_path_toml_text_and_dict_agree():
    path = SCENARIOS / "sugiyama_ring.toml"
    a = cavsim.run(path, trajectories=False).summary
    b = cavsim.run(path.read_text(), trajectories=False).summary
    c = cavsim.run(toml_dict("sugiyama_ring"), trajectories=False).summary
    for s in (a, b, c):
        for k in UNCOMPARED:
            s.pop(k)
    assert a == b == c
    assert a["speed_std"] > 0.5  # the jam forms: a real run, not a stub


def cli_error(cli, tmp_path, d):
    """The CLI's message for the same scenario written as a file."""
    from_file = tmp_path / "bad.toml"
    sc = dict(d)
    from_file.write_text(_to_toml(sc))
    r = subprocess.run([cli, "check", str(from_file)], capture_output=True, text=True)
    assert r.returncode != 0
    return r.stderr


def _to_toml(d, prefix=""):
    """A small TOML writer for the test's dicts (tables and scalars)."""
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {json.dumps(v)}")
    out = "\n".join(lines) + "\n"
    for k, v in tables:
        name = f"{prefix}{k}"
        out += f"[{name}]\n" + _to_toml(v, name + ".")
    return out


@pytest.mark.parametrize(
    "edit,key",
    [
        (lambda d: d["time"].update(dt=-1.0), "time.dt"),
        (lambda d: d["cav"].update(accel_max=-5.0), "cav.accel_max"),
        (lambda d: d["vehicles"].update(count=0), "vehicles.count"),
    ],
)
def test_validation_errors_name_the_key(cli, tmp_path, edit, key):
    d = toml_dict("ring_one_cav")
    edit(d)
    with pytest.raises(cavsim.ScenarioError) as e:
        cavsim.run(d)
    assert e.value.key == key
    assert f"key `{key}`" in str(e.value)
    # the same message as the CLI's for the same scenario as a file
    assert e.value.message in cli_error(cli, tmp_path, d)
    with pytest.raises(cavsim.ScenarioError):
        cavsim.Sim(d)


def test_unknown_and_mistyped_keys_are_named():
    d = toml_dict("ring_one_cav")
    d["time"]["dtt"] = 0.1
    with pytest.raises(cavsim.ScenarioError, match="dtt"):
        cavsim.run(d)
    d = toml_dict("ring_one_cav")
    d["time"]["dt"] = "fast"
    with pytest.raises(cavsim.ScenarioError) as e:
        cavsim.run(d)
    assert e.value.key == "time.dt"
    assert isinstance(e.value, ValueError)


def test_toml_syntax_error_has_line_and_column():
    with pytest.raises(cavsim.ScenarioError) as e:
        cavsim.run('name = "x"\n[road\ntype = 1\n')
    assert e.value.key.startswith("2:")


def test_missing_file_is_an_error(tmp_path):
    with pytest.raises(cavsim.ScenarioError, match="cannot read"):
        cavsim.run(tmp_path / "nope.toml")
