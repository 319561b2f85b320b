"""The analysis commands of the ``cavsim`` CLI, run in this process, each
returning what its JSON file holds (the files are also written, to ``out``
or a temporary folder).

Keyword options become the command's ``--options``: ``k_max="2,4,4"`` is
``--k-max 2,4,4``, ``ensemble=True`` is ``--ensemble``, a tuple gives
several values (``noise=(0.2, 2)`` is ``--noise 0.2 2``), ``None`` and
``False`` are left out. ``cavsim <command> --help`` lists each command's
options.
"""

from __future__ import annotations

import csv
import json
import os
import pathlib
import tempfile
from typing import Any, Dict, List, Optional, Union

from . import _cavsim

PathLike = Union[str, "os.PathLike[str]"]


def _options(options: Dict[str, Any]) -> List[str]:
    args: List[str] = []
    for k, v in options.items():
        flag = "--" + k.replace("_", "-")
        if v is None or v is False:
            continue
        if v is True:
            args.append(flag)
        elif isinstance(v, (list, tuple)):
            args += [flag, *map(str, v)]
        else:
            args += [flag, str(v)]
    return args


def command(*args: Any, **options: Any) -> None:
    """Run any ``cavsim`` command, e.g. ``command("check", "ring.toml")``."""
    _cavsim.command(
        [os.fspath(a) if isinstance(a, os.PathLike) else str(a) for a in args] + _options(options)
    )


def _read_json(path: pathlib.Path) -> Dict[str, Any]:
    with open(path) as f:
        return json.load(f)


def _run_into(out: Optional[PathLike], file: Optional[str], run) -> Any:
    if out is not None:
        return run(pathlib.Path(out))
    with tempfile.TemporaryDirectory() as d:
        p = pathlib.Path(d)
        return run(p / file if file else p)


def design(inventory: PathLike, out: Optional[PathLike] = None, **options: Any) -> Dict[str, Any]:
    """``cavsim design --inventory INVENTORY``: the CAV gains that stabilise
    the most humans; returns design.json (``out``: that file's path)."""

    def go(path: pathlib.Path):
        command("design", "--inventory", inventory, "--out", path, **options)
        return _read_json(path)

    return _run_into(out, "design.json", go)


def calibrate(*inputs: PathLike, out: Optional[PathLike] = None, **options: Any) -> Dict[str, Any]:
    """``cavsim calibrate INPUT...``: each driver's law fitted to the pairs;
    returns inventory.json (``out``: that file's path)."""

    def go(path: pathlib.Path):
        command("calibrate", *inputs, "--out", path, **options)
        return _read_json(path)

    return _run_into(out, "inventory.json", go)


def spectra(*inputs: PathLike, out: Optional[PathLike] = None, **options: Any) -> Dict[str, Any]:
    """``cavsim spectra INPUT...``: the leaders' speed spectra; returns
    spectra.json (``out``: the folder)."""

    def go(path: pathlib.Path):
        command("spectra", *inputs, "--out", path, **options)
        return _read_json(path / "spectra.json")

    return _run_into(out, None, go)


def sweep(scenario: PathLike, out: Optional[PathLike] = None, **options: Any) -> Dict[str, Any]:
    """``cavsim sweep SCENARIO``: the penetration-rate sweep; returns
    ``{"manifest": sweep.json, "summary": the rows of sweep_summary.csv}``
    (numbers as floats, empty cells None; ``out``: the folder)."""

    def go(path: pathlib.Path):
        command("sweep", scenario, "--out", path, **options)
        with open(path / "sweep_summary.csv") as f:
            rows = [{k: _number(v) for k, v in r.items()} for r in csv.DictReader(f)]
        return {"manifest": _read_json(path / "sweep.json"), "summary": rows}

    return _run_into(out, None, go)


def _number(s: str) -> Any:
    """A CSV cell: a float, None where empty (a measure without a value)."""
    if s == "":
        return None
    try:
        return float(s)
    except ValueError:
        return s
