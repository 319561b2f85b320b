"""A PettingZoo parallel environment of the ring with several CAVs: each CAV
a member (``cav_<index>``, PettingZoo's ``agents``) observing what it
observes in ``cavsim/Ring-v0`` (own speed, headway, leader speed, ``v*``)
and choosing its own acceleration; the ring's reward is every member's. Same keywords as
:class:`cavsim.envs.RingEnv` (default: two CAVs)."""

from __future__ import annotations

from typing import Any, Dict

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from .envs import RingEnv


class RingParallelEnv(ParallelEnv):
    metadata = {"name": "cavsim_ring_v0", "render_modes": []}

    def __init__(self, scenario=None, *, cavs: int = 2, **kw: Any):
        self._env = RingEnv(scenario, cavs=cavs, **kw)
        self.possible_agents = [f"cav_{i}" for i in self._env.cav_indices]
        self.agents = []
        lo, hi = self._env.action_space.low, self._env.action_space.high
        self._act = {
            a: spaces.Box(lo[k : k + 1], hi[k : k + 1], dtype=np.float32)
            for k, a in enumerate(self.possible_agents)
        }
        self._obs = spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32)
        self.render_mode = None

    def observation_space(self, name: str) -> spaces.Box:
        return self._obs

    def action_space(self, name: str) -> spaces.Box:
        return self._act[name]

    def reset(self, seed=None, options=None):
        obs, info = self._env.reset(seed=seed)
        self.agents = list(self.possible_agents)
        return self._split(obs), {a: dict(info) for a in self.agents}

    def step(self, actions: Dict[str, np.ndarray]):
        a = np.array(
            [np.asarray(actions[g], dtype=np.float32).reshape(()) for g in self.possible_agents],
            dtype=np.float32,
        )
        obs, r, term, trunc, info = self._env.step(a)
        out = (
            self._split(obs),
            {g: r for g in self.agents},
            {g: term for g in self.agents},
            {g: trunc for g in self.agents},
            {g: dict(info) for g in self.agents},
        )
        if term or trunc:
            self.agents = []
        return out

    def _split(self, obs: np.ndarray) -> Dict[str, np.ndarray]:
        return {g: obs[k] for k, g in enumerate(self.possible_agents)}

    def close(self):
        pass
