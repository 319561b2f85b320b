"""Tune one CAV's linear gains on ``cavsim/Ring-v0`` by the cross-entropy
method, and compare them with the gains ``cavsim design`` computes for the
same humans.

The ring: 22 vehicles on 400 m (18.2 m each, about the drivers' calibrated
mean headways), the humans the six FVDM drivers of
tests/data/inventory_small.json (drawn per vehicle), one CAV. Without the
CAV's control the flow breaks into stop-and-go waves. The policy is the
CAV law of docs/model.md computed from the observation,

    a = k1 (h - h*) - k2 (v - v*) + k3 (v_leader - v),   h* = L / N,

and the return the negative speed standard deviation of the ring summed
over the episode, with 10,000 per collision (more than any episode's speed
term: the engine's vehicles overlap rather than stop when they collide, so
a smaller penalty would pay a policy that drives through its leader). Every generation's candidates run
as the episodes of one vector environment (one candidate each), stepped in
Rust across cores. Needs only numpy and gymnasium:

    python python/examples/tune_gains.py [--generations 12] [--seed 1]
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

import cavsim
from cavsim.envs import RingVecEnv

REPO = pathlib.Path(__file__).resolve().parents[2]
INVENTORY = REPO / "tests" / "data" / "inventory_small.json"
N, L = 22, 400.0
H_STAR = L / N
EPISODE = 2000  # steps of 0.1 s


def scenario() -> dict:
    return {
        "name": "ring_inventory_small",
        "seed": 1,
        "road": {"type": "ring", "length": L},
        "time": {"dt": 0.1, "duration": EPISODE * 0.1, "warmup": 0.0},
        "vehicles": {"count": N, "length": 4.5},
        "initial": {
            "spacing": "uniform",
            "speed": "equilibrium",
            "perturbation": {"vehicle": 5, "dx": 1.0},
        },
        "humans": {
            "inventory": str(INVENTORY),
            "accel_min": -9.0,
            "safety": {"decel": 6.0, "leader_decel": 6.0, "min_gap": 1.0},
        },
        "cav": {
            "count": 1,
            # the scenario needs gains; the episodes impose the policy's
            "gains": {"k1": 0.0, "k2": 0.0, "k3": 0.0},
            "v_star": {"source": "mean_speed"},
            "accel_min": -3.0,
            "accel_max": 2.0,
        },
    }


def returns(gains: np.ndarray, seeds) -> np.ndarray:
    """The episode return of each row of gains (k1, k2, k3), one episode
    per row and seed."""
    rows = np.repeat(gains, len(seeds), axis=0)
    env = RingVecEnv(
        len(rows),
        scenario(),
        episode_steps=EPISODE,
        warmup=0.0,
        reward={"speed_std": 1.0, "collision": 1e4},
    )
    obs, _ = env.reset(seed=[int(s) for s in seeds] * len(gains))
    total = np.zeros(len(rows))
    k1, k2, k3 = rows[:, 0:1], rows[:, 1:2], rows[:, 2:3]
    for _ in range(EPISODE - 1):  # the last step's autoreset is not scored
        v, h, vl, vs = (obs[:, :, j] for j in range(4))
        a = k1 * (h - H_STAR) - k2 * (v - vs) + k3 * (vl - v)
        obs, r, term, trunc, _ = env.step(a.astype(np.float32))
        total += r
    return total.reshape(len(gains), len(seeds)).mean(axis=1)


def cem(generations: int, seed: int, pop: int = 24, elite: int = 6):
    rng = np.random.default_rng(seed)
    mean, std = np.array([0.2, 1.0, 1.0]), np.array([0.2, 1.0, 1.0])
    train = [100, 101]
    for g in range(generations):
        cand = np.clip(rng.normal(mean, std, size=(pop, 3)), 0.0, [2.0, 4.0, 4.0])
        score = returns(cand, train)
        best = cand[np.argsort(score)[-elite:]]
        mean, std = best.mean(axis=0), best.std(axis=0) + 0.02
        print(
            f"generation {g + 1:2d}: best return {score.max():8.1f}, mean gains {np.round(mean, 3)}"
        )
    return mean


def main():
    ap = argparse.ArgumentParser(description="cross-entropy tuning of CAV gains on Ring-v0")
    ap.add_argument("--generations", type=int, default=12)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    learned = cem(args.generations, args.seed)
    # the linear theory's gains for the same drivers at the ring's headway,
    # with a gap term (a ring needs one to keep its flow; results/design.md)
    d = cavsim.design(INVENTORY, headway=H_STAR, k_min="0.05,0,0", grid=20, report_draws=20)
    designed = np.array([d["gains"][k] for k in ("k1", "k2", "k3")])
    held_out = [7, 8, 9, 10]
    table = {
        "no control (a = 0)": np.zeros(3),
        "cavsim design": designed,
        "cross-entropy": learned,
    }
    scores = returns(np.stack(list(table.values())), held_out)
    print(f"\nheld-out seeds {held_out}; return: minus the ring's speed std (m/s) summed")
    print(f"over {EPISODE - 1} steps, 10,000 a collision; per step: the mean speed std")
    for (name, g), s in zip(table.items(), scores):
        print(
            f"  {name:20s} k1 {g[0]:.3f}  k2 {g[1]:.3f}  k3 {g[2]:.3f}   "
            f"return {s:9.1f}  ({-s / (EPISODE - 1):.3f} m/s)"
        )


if __name__ == "__main__":
    main()
