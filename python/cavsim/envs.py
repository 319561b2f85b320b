"""Gymnasium environments for CAV control.

``cavsim/Ring-v0``: a ring of human drivers with one or more CAVs (default:
the Sugiyama ring with one CAV, scenarios/ring_one_cav.toml). The action is
each CAV's acceleration within its bounds (``cav.accel_min``,
``cav.accel_max``); the observation, per CAV, its own speed (m/s), its
headway (front to front, m), its leader's speed (m/s) and the ``v*`` it is
given (m/s; the scenario's ``cav.v_star`` source). The episode starts after
``warmup`` seconds driven by the scenario's own laws (the CAVs' linear
controller included) and lasts ``episode_steps`` steps of ``substeps``
engine steps each.

The reward of a step is a weighted sum over the state after it:
``mean_speed`` (mean speed of all vehicles, m/s), minus ``speed_std``
(their speed standard deviation, m/s), minus ``fuel`` (mean tractive power
per unit mass ``v max(a, 0)``, W/kg, a fuel proxy), minus ``collision``
(collisions begun in the step). ``reward`` is a dict of these weights or
one name (weight 1). With ``terminate_on_collision`` a collision ends the
episode.

``cavsim/Platoon-v0``: the same on a straight platoon behind a head that
drives a profile or a recorded trace (``leader``; default:
scenarios/platoon_sine.toml).

:class:`RingVecEnv` steps ``num_envs`` independent episodes in one call,
in Rust, across cores; it equals ``num_envs`` single environments seeded
``seed + k``. Seeds: ``reset(seed=s)`` draws the episode from ``s`` (every
random draw of the scenario); ``reset()`` without a seed, and the vector
environment's autoreset, use the seed that follows the last one
(SplitMix64), so a sequence of episodes repeats exactly under a seed.
"""

from __future__ import annotations

import json
from typing import Any, Dict, Mapping, Optional, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from . import _cavsim
from ._api import Scenario, _source, load_scenario

REWARD_TERMS = ("mean_speed", "speed_std", "fuel", "collision")
DEFAULT_REWARD = {"speed_std": 1.0, "collision": 10.0}


def _weights(reward: Union[str, Mapping[str, float], None]):
    if reward is None:
        reward = DEFAULT_REWARD
    if isinstance(reward, str):
        reward = {reward: 1.0}
    unknown = set(reward) - set(REWARD_TERMS)
    if unknown:
        raise ValueError(
            f"unknown reward terms {sorted(unknown)}; known: {', '.join(REWARD_TERMS)}"
        )
    return tuple(float(reward.get(k, 0.0)) for k in REWARD_TERMS)


def _scenario(
    scenario: Optional[Scenario],
    default: str,
    cavs: Optional[int] = None,
    inventory: Optional[str] = None,
    leader: Optional[Mapping[str, Any]] = None,
):
    """(kind, text, dict or None) of the environment's scenario, with the
    keyword overrides applied to a dict of it."""
    if scenario is None:
        scenario = _cavsim.embedded(default)
    if cavs is None and inventory is None and leader is None:
        kind, text = _source(scenario)
        return kind, text
    d = dict(scenario) if isinstance(scenario, Mapping) else load_scenario(scenario)
    if cavs is not None:
        cav = dict(d.get("cav") or {})
        cav.pop("penetration", None)
        cav["count"] = int(cavs)
        d["cav"] = cav
    if inventory is not None:
        humans = dict(d["humans"])
        # the inventory's drivers bring their laws and delays (a `tau` left
        # in would override every driver's delay)
        for k in ("model", "params", "tau"):
            humans.pop(k, None)
        humans["inventory"] = str(inventory)
        d["humans"] = humans
    if leader is not None:
        d["leader"] = dict(leader)
    return "json", json.dumps(d)


def _core(
    scenario,
    default,
    num_envs,
    warmup,
    episode_steps,
    substeps,
    reward,
    terminate_on_collision,
    cavs=None,
    inventory=None,
    leader=None,
):
    kind, text = _scenario(scenario, default, cavs, inventory, leader)
    d = load_scenario(text) if kind != "json" else json.loads(text)
    t = d["time"]
    if warmup is None:
        warmup = float(t.get("warmup", 0.0))
    if episode_steps is None:
        length = float(t["duration"]) - warmup
        episode_steps = max(1, int(round(length / (float(t["dt"]) * substeps))))
    return _cavsim.EnvCore(
        kind,
        text,
        num_envs,
        float(warmup),
        int(episode_steps),
        int(substeps),
        _weights(reward),
        bool(terminate_on_collision),
    )


def _spaces(core):
    lo, hi = core.bounds
    m = len(lo)
    obs = spaces.Box(-np.inf, np.inf, shape=(m, 4), dtype=np.float32)
    act = spaces.Box(
        np.asarray(lo, dtype=np.float32), np.asarray(hi, dtype=np.float32), dtype=np.float32
    )
    return obs, act


def _info(row) -> Dict[str, Any]:
    seed, steps, collisions, mean, std = row
    return {
        "seed": seed,
        "steps": steps,
        "collisions": collisions,
        "mean_speed": mean,
        "speed_std": std,
    }


class RingEnv(gym.Env):
    """``cavsim/Ring-v0`` (module docstring). Keywords: ``scenario`` (path,
    TOML text or dict; default the embedded ring_one_cav), ``cavs`` (CAV
    count), ``inventory`` (a driver inventory from ``cavsim calibrate``:
    each human's law and delay drawn from it), ``warmup`` (s; default the scenario's), ``episode_steps``
    (default: the scenario's duration after warm-up), ``substeps`` (engine
    steps per action), ``reward``, ``terminate_on_collision``."""

    metadata = {"render_modes": []}
    _default = "ring_one_cav"

    def __init__(
        self,
        scenario: Optional[Scenario] = None,
        *,
        cavs: Optional[int] = None,
        inventory: Optional[str] = None,
        warmup: Optional[float] = None,
        episode_steps: Optional[int] = None,
        substeps: int = 1,
        reward: Union[str, Mapping[str, float], None] = None,
        terminate_on_collision: bool = False,
        **more,
    ):
        super().__init__()
        self._core = _core(
            scenario,
            self._default,
            1,
            warmup,
            episode_steps,
            substeps,
            reward,
            terminate_on_collision,
            cavs,
            inventory,
            **more,
        )
        self.observation_space, self.action_space = _spaces(self._core)
        self._m = self.action_space.shape[0]

    @property
    def cav_indices(self) -> list:
        return self._core.cav_indices

    @property
    def dt(self) -> float:
        """Seconds per environment step."""
        return self._core.dt

    @property
    def ring_length(self) -> Optional[float]:
        return self._core.ring_length

    @property
    def vehicles(self) -> int:
        return self._core.vehicles

    def reset(self, *, seed: Optional[int] = None, options=None):
        super().reset(seed=seed)
        obs = self._core.reset([seed])
        return obs[0], _info(self._core.info()[0])

    def step(self, action):
        # the info dict is filled at an episode's end only: building it every
        # step would cost a third of the step (README, "Python", speed)
        obs, reward, term, trunc = self._core.step1(action)
        return obs, reward, term, trunc, self.stats() if term or trunc else {}

    def stats(self) -> Dict[str, Any]:
        """The episode so far: its seed, steps, collisions since its start,
        and the mean and std of the speeds now."""
        return _info(self._core.info()[0])


class PlatoonEnv(RingEnv):
    """``cavsim/Platoon-v0``: :class:`RingEnv` on a straight platoon;
    ``leader`` sets the head's ``[leader]`` table (a profile, or
    ``{"profile": "trace", "file": ...}`` for a recorded one)."""

    _default = "platoon_sine"

    def __init__(self, scenario=None, *, leader: Optional[Mapping[str, Any]] = None, **kw):
        super().__init__(scenario, leader=leader, **kw)


class RingVecEnv(gym.vector.VectorEnv):
    """``num_envs`` independent :class:`RingEnv` episodes stepped in one
    call, in Rust, across cores (next-step autoreset: the step after an
    episode ends returns the new episode's first observation, reward 0).
    Same keywords as :class:`RingEnv`."""

    metadata = {"render_modes": [], "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        scenario: Optional[Scenario] = None,
        *,
        cavs: Optional[int] = None,
        inventory: Optional[str] = None,
        warmup: Optional[float] = None,
        episode_steps: Optional[int] = None,
        substeps: int = 1,
        reward: Union[str, Mapping[str, float], None] = None,
        terminate_on_collision: bool = False,
        default: str = "ring_one_cav",
        leader: Optional[Mapping[str, Any]] = None,
    ):
        self._core = _core(
            scenario,
            default,
            num_envs,
            warmup,
            episode_steps,
            substeps,
            reward,
            terminate_on_collision,
            cavs,
            inventory,
            leader,
        )
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = _spaces(self._core)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._m = self.single_action_space.shape[0]

    def reset(self, *, seed=None, options=None):
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + k for k in range(self.num_envs)]
        else:
            seeds = list(seed)
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seeds[0])
        obs = self._core.reset(seeds)
        return obs, self._infos()

    def step(self, actions):
        obs, reward, term, trunc = self._core.step(actions)
        return obs, reward, term, trunc, {}

    def stats(self) -> Dict[str, Any]:
        """Per episode (arrays): seed, steps, collisions since its start,
        mean and std of the speeds now."""
        return self._infos()

    def _infos(self) -> Dict[str, Any]:
        rows = self._core.info()
        cols = ("seed", "steps", "collisions", "mean_speed", "speed_std")
        return {c: np.asarray([r[k] for r in rows]) for k, c in enumerate(cols)}


def register_envs() -> None:
    """Register ``cavsim/Ring-v0``, ``cavsim/Platoon-v0`` and their vector
    forms with Gymnasium (done on ``import cavsim``)."""
    from gymnasium.envs.registration import register, registry

    if "cavsim/Ring-v0" in registry:
        return
    register(
        id="cavsim/Ring-v0",
        entry_point="cavsim.envs:RingEnv",
        vector_entry_point="cavsim.envs:RingVecEnv",
    )
    register(
        id="cavsim/Platoon-v0",
        entry_point="cavsim.envs:PlatoonEnv",
        vector_entry_point="cavsim.envs:_platoon_vec",
    )


def _platoon_vec(num_envs: int, **kw) -> RingVecEnv:
    kw.setdefault("default", "platoon_sine")
    return RingVecEnv(num_envs, **kw)
