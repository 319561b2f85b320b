"""Runs and the stepping simulation (the Rust side is ``cavsim._cavsim``)."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Optional, Tuple, Union

import numpy as np

from . import _cavsim

Scenario = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def _source(scenario: Scenario) -> Tuple[str, str]:
    """The Rust side's (kind, text) for a scenario argument: a mapping is
    sent as JSON, a path-like or a one-line string without ``=`` as a path,
    any other string as TOML text."""
    if isinstance(scenario, Mapping):
        return "json", json.dumps(scenario)
    if isinstance(scenario, os.PathLike):
        return "path", os.fspath(scenario)
    if isinstance(scenario, str):
        if "\n" in scenario or "=" in scenario:
            return "toml", scenario
        return "path", scenario
    raise TypeError(f"a scenario is a path, TOML text or a dict, not {type(scenario).__name__}")


def load_scenario(scenario: Union[str, "os.PathLike[str]"]) -> Dict[str, Any]:
    """A scenario file (or TOML text) as a dict, to change and pass back to
    :func:`run`, :class:`Sim` or an environment. Only its syntax is
    checked here. Relative file references in a dict are read from the
    current folder."""
    kind, text = _source(scenario)
    return json.loads(_cavsim.scenario_dict(kind, text))


def check(scenario: Scenario) -> None:
    """Validate a scenario and draw it for its seed, as ``cavsim check``;
    raises :class:`ScenarioError` naming the key."""
    _cavsim.check(*_source(scenario))


class Trajectories:
    """Every vehicle sampled at the output times, one row per (time,
    vehicle), as in trajectories.csv: ``t`` (s), ``id``, ``x`` (m, on the
    ring ``[0, L)``), ``v`` (m/s), ``a`` (m/s^2), ``h`` (headway, m)."""

    def __init__(self, cols: Dict[str, np.ndarray], cav_indices: list):
        self.t: np.ndarray = cols["t"]
        self.id: np.ndarray = cols["id"]
        self.x: np.ndarray = cols["x"]
        self.v: np.ndarray = cols["v"]
        self.a: np.ndarray = cols["a"]
        self.h: np.ndarray = cols["h"]
        self._cavs = np.asarray(cav_indices, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def kind(self) -> np.ndarray:
        """``"cav"`` or ``"hdv"`` per row."""
        return np.where(np.isin(self.id, self._cavs), "cav", "hdv")

    def to_pandas(self):
        """A DataFrame with trajectories.csv's columns
        ``t,id,kind,x,v,a,headway`` (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(
            {
                "t": self.t,
                "id": self.id,
                "kind": self.kind,
                "x": self.x,
                "v": self.v,
                "a": self.a,
                "headway": self.h,
            }
        )


class RunResult:
    """One run: ``summary`` is the dict summary.json holds; ``trajectories``
    the sampled states (empty when the scenario records none)."""

    def __init__(self, summary: Dict[str, Any], trajectories: Trajectories):
        self.summary = summary
        self.trajectories = trajectories

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"RunResult({s.get('scenario')!r}, seed {s.get('seed')}, "
            f"mean speed {s.get('mean_speed'):.3f} m/s, "
            f"speed std {s.get('speed_std'):.3f} m/s)"
        )


def run(
    scenario: Scenario,
    seed: Optional[int] = None,
    trajectories: Optional[bool] = None,
) -> RunResult:
    """Run a scenario as ``cavsim run`` does, writing no file.

    ``seed`` overrides the scenario's (``--seed``); ``trajectories``
    overrides its ``output.trajectories``. Raises :class:`ScenarioError`
    for a scenario that does not validate."""
    kind, text = _source(scenario)
    summary, cols = _cavsim.run(kind, text, seed, trajectories)
    summary = json.loads(summary)
    return RunResult(summary, Trajectories(cols, summary.get("cav_indices", [])))


class Sim:
    """A simulation stepped from Python.

    ``state()`` returns read-only NumPy views of the engine's arrays (no
    copy: they follow the simulation as it steps; copy them to keep a
    state). ``set_cav_accel(a)`` imposes the CAVs' accelerations for the
    next step only, instead of their controller: each value is clipped to
    its CAV's ``[accel_min, accel_max]`` (and capped by the CAV's safety
    rule if the scenario gives it one); a wrong count or a value that is
    not finite raises ``ValueError`` and leaves the step to the
    controller."""

    def __init__(self, scenario: Scenario, seed: Optional[int] = None):
        self._core = _cavsim.Sim(*_source(scenario), seed)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps of ``dt``."""
        self._core.step(n)

    def state(self) -> Dict[str, Any]:
        """``t`` (s) and views ``x`` (unwrapped front bumpers, m), ``v``
        (m/s), ``a`` (last step's accelerations, m/s^2), ``h`` (headways
        front to front, m), and ``position`` (``x`` on the ring, a copy)."""
        return self._core.state()

    def set_cav_accel(self, accel) -> None:
        """Impose the CAVs' accelerations (m/s^2, in ``cav_indices``
        order) for the next step; clipped to their bounds."""
        self._core.set_cav_accel(np.ascontiguousarray(accel, dtype=np.float64).ravel())

    def v_star(self) -> np.ndarray:
        """The ``v*`` each CAV was given in the last step (m/s)."""
        return np.asarray(self._core.v_star())

    def bounds(self) -> Tuple[np.ndarray, np.ndarray]:
        """Each vehicle's ``(accel_min, accel_max)`` (m/s^2)."""
        lo, hi = self._core.bounds()
        return np.asarray(lo), np.asarray(hi)

    @property
    def cav_indices(self) -> list:
        return self._core.cav_indices

    @property
    def kinds(self) -> list:
        return self._core.kinds

    @property
    def n(self) -> int:
        return self._core.n

    @property
    def dt(self) -> float:
        return self._core.dt

    @property
    def t(self) -> float:
        return self._core.t

    @property
    def steps(self) -> int:
        return self._core.steps

    @property
    def seed(self) -> int:
        return self._core.seed

    @property
    def name(self) -> str:
        return self._core.name

    @property
    def collisions(self) -> list:
        """Collisions so far as ``(t, follower, leader)``."""
        return self._core.collisions
