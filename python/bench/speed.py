"""Environment steps per second of ``cavsim/Ring-v0``, single and
vectorised, against the same ring as a SUMO environment driven through
``traci`` and through ``libsumo``; and where one Python ``step`` call's time
goes.

The ring: scenarios/idm_ring_one_cav.toml (22 vehicles on 230 m, 21 IDM
humans, one CAV), with the CAV's acceleration bounded to [-3, 2] m/s^2 for
the action space. SUMO runs the same ring from ``cavsim sumo export`` (its
own IDM drives the humans); its environment step is what Ring-v0's is: set
the CAV's acceleration for one step, advance 0.1 s, read every speed
(one subscription), the CAV's leader, and form the observation and the
reward (the speeds' standard deviation).

    python python/bench/speed.py [--steps 20000] [--envs 256] [--json FILE]

Needs the cavsim package with gymnasium, ``traci==1.28.0`` and
``libsumo==1.28.0``, SUMO from ``sumo/install.sh`` and the ``cavsim``
binary ($CAVSIM_BIN, else target/release/cavsim).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

from cavsim._cavsim import Sim as RawSim
from cavsim.envs import RingEnv, RingVecEnv

REPO = pathlib.Path(__file__).resolve().parents[2]
DT = 0.1


def scenario(tmp: pathlib.Path) -> pathlib.Path:
    text = (REPO / "scenarios" / "idm_ring_one_cav.toml").read_text()
    # [cav] is the file's last table: bound the CAV for the action space
    path = tmp / "ring.toml"
    path.write_text(text + "accel_min = -3.0\naccel_max = 2.0\n")
    return path


def sumo_files(sc: pathlib.Path, tmp: pathlib.Path) -> tuple[str, pathlib.Path]:
    sumo = subprocess.run(
        ["sh", str(REPO / "sumo" / "install.sh")], check=True, capture_output=True, text=True
    ).stdout.strip()
    cli = os.environ.get("CAVSIM_BIN") or str(REPO / "target" / "release" / "cavsim")
    out = tmp / "sumo"
    subprocess.run(
        [cli, "sumo", "export", str(sc), "--out", str(out), "--sumo", sumo],
        check=True,
        capture_output=True,
    )
    return sumo, next(out.glob("*.sumocfg"))


def rate(fn, calls: int, repeats: int = 5) -> float:
    """Calls per second of ``fn``: the best of ``repeats`` runs of ``calls``
    (the best, as the machine's other load only ever slows a run)."""
    best = 0.0
    fn(max(1, calls // 10))  # warm caches and the thread pool
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(calls)
        best = max(best, calls / (time.perf_counter() - t0))
    return best


def cavsim_single(sc, steps):
    env = RingEnv(sc, warmup=0.0, episode_steps=20_000)
    env.reset(seed=1)
    a = np.zeros(1, dtype=np.float32)

    def go(n):
        step = env.step
        for _ in range(n):
            _, _, term, trunc, _ = step(a)
            if term or trunc:
                env.reset()

    core = env._core

    def core_only(n):
        for _ in range(n):
            core.step1(a)

    raw = RawSim("path", str(sc), 1)

    def call_only(n):
        for _ in range(n):
            raw.step(1)

    def engine(n):
        raw.step(n)

    return {
        "env.step": rate(go, steps),
        "core.step1": rate(core_only, steps),
        "Sim.step(1)": rate(call_only, steps),
        "engine": rate(engine, 10 * steps),
    }


def cavsim_vector(sc, steps, envs):
    vec = RingVecEnv(envs, sc, warmup=0.0, episode_steps=20_000)
    vec.reset(seed=1)
    a = np.zeros((envs, 1), dtype=np.float32)

    def go(n):
        for _ in range(n):
            vec.step(a)

    calls = max(1, steps // envs)
    return rate(go, calls) * envs


class SumoRing:
    """The ring as a SUMO environment through ``mod`` (traci or libsumo)."""

    def __init__(self, mod, sumo, cfg):
        self.t = mod
        args = [sumo, "-c", str(cfg), "--no-step-log", "--no-warnings", "--end", "1e6"]
        mod.start(args)
        c = mod.constants
        mod.simulationStep()
        self.ids = list(mod.vehicle.getIDList())
        for v in self.ids:
            mod.vehicle.subscribe(v, [c.VAR_SPEED])
        self.speed = c.VAR_SPEED

    def step(self, a: float):
        t = self.t
        t.vehicle.setAcceleration("v0", a, DT)
        t.simulationStep()
        res = t.vehicle.getAllSubscriptionResults()
        v = np.fromiter((res[i][self.speed] for i in self.ids), float, len(self.ids))
        lead = t.vehicle.getLeader("v0", 500.0)
        vl = res[lead[0]][self.speed] if lead else 0.0
        gap = lead[1] if lead else np.inf
        obs = np.array([[v[0], gap, vl, v.mean()]], dtype=np.float32)
        return obs, -float(v.std())

    def close(self):
        self.t.close()


def sumo_rate(modname, sumo, cfg, steps):
    import importlib

    mod = importlib.import_module(modname)
    env = SumoRing(mod, sumo, cfg)

    def go(n):
        for _ in range(n):
            env.step(0.0)

    r = rate(go, steps)
    env.close()
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--sumo-steps", type=int, default=3_000)
    ap.add_argument("--envs", type=int, default=256)
    ap.add_argument("--json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = pathlib.Path(d)
        sc = scenario(tmp)
        sumo, cfg = sumo_files(sc, tmp)
        single = cavsim_single(sc, args.steps)
        vector = cavsim_vector(sc, 10 * args.steps, args.envs)
        libsumo = sumo_rate("libsumo", sumo, cfg, args.sumo_steps)
        traci = sumo_rate("traci", sumo, cfg, args.sumo_steps // 3)
    res = {
        "vehicles": 22,
        "cavsim_single": single["env.step"],
        "cavsim_vector": vector,
        "vector_envs": args.envs,
        "cores": os.cpu_count(),
        "load_average": os.getloadavg(),
        "libsumo": libsumo,
        "traci": traci,
        "us_per_call": {k: 1e6 / v for k, v in single.items()},
    }
    print("environment steps per second, 22-vehicle ring (best of 5):")
    print(f"  cavsim Ring-v0, single     {single['env.step']:>12,.0f}")
    print(f"  cavsim vector ({args.envs} envs) {vector:>12,.0f}  on {os.cpu_count()} cores")
    print(f"  SUMO over libsumo          {libsumo:>12,.0f}")
    print(f"  SUMO over traci            {traci:>12,.0f}")
    print(
        f"ratios: single/libsumo {single['env.step'] / libsumo:.1f}, single/traci "
        f"{single['env.step'] / traci:.1f}, vector/libsumo {vector / libsumo:.1f}"
    )
    print(f"load average (1 min) at the end: {res['load_average'][0]:.2f}")
    print("one call (us): " + ", ".join(f"{k} {v:.2f}" for k, v in res["us_per_call"].items()))
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
