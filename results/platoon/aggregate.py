"""Seeded repeats of a platoon scenario: per-position speed std over seeds.

Usage: python3 aggregate.py RUNS_DIR [OFF_DIR]

RUNS_DIR/<seed>/summary.json are `cavsim run --seed <seed>` outputs. With
OFF_DIR (the same seeds with `humans.noise` removed: the same drivers, since
noise draws from streams of its own, docs/safety.md), a seed is "steady" if
no position of its noise-free run has a speed std above 0.01 m/s and no
position of its noisy run one above 1 m/s (stop-and-go at 5.3 m/s); the
others carry a driver that oscillates on its own or once the noise kicks it.
Prints markdown: the std per position (mean and 95 % t-interval over steady
seeds, median over all seeds) and the ratio of the steady seeds' mean std at
position k to that at position 1, with a 95 % bootstrap interval over seeds
(2000 resamples, seeded). Standard library only.
"""

import json
import math
import os
import random
import statistics
import sys

# two-sided 97.5 % Student t quantiles by degrees of freedom
T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365,
        8: 2.306, 9: 2.262, 10: 2.228, 11: 2.201, 12: 2.179, 13: 2.160,
        14: 2.145, 15: 2.131, 16: 2.120, 17: 2.110, 18: 2.101, 19: 2.093}


def load(d):
    out = {}
    for s in sorted(os.listdir(d), key=int):
        with open(os.path.join(d, s, "summary.json")) as f:
            out[int(s)] = json.load(f)
    return out


def interval(xs):
    m = statistics.fmean(xs)
    if len(xs) < 2:
        return m, m, m
    h = T975.get(len(xs) - 1, 1.96) * statistics.stdev(xs) / math.sqrt(len(xs))
    return m, m - h, m + h


def ratio(runs, seeds, boots, k):
    def r(ss):
        return (sum(runs[s]["std_along_platoon"][k] for s in ss)
                / sum(runs[s]["std_along_platoon"][1] for s in ss))
    if not seeds:
        return (math.nan,) * 3
    rs = sorted(r(b) for b in boots)
    return r(seeds), rs[int(0.025 * len(rs))], rs[int(0.975 * len(rs)) - 1]


def main():
    runs = load(sys.argv[1])
    off = load(sys.argv[2]) if len(sys.argv) > 2 else {}
    steady = [s for s in runs
              if max(runs[s]["std_along_platoon"]) <= 1.0
              and (s not in off or max(off[s]["std_along_platoon"]) <= 0.01)]
    rng = random.Random(1)
    boots = [[rng.choice(steady) for _ in steady] for _ in range(2000)]
    n = len(runs[next(iter(runs))]["std_along_platoon"])
    print(f"seeds {sorted(runs)}; steady {len(steady)}: {steady}")
    print()
    print("| position | std mean, steady seeds (m/s) | 95 % interval | median, all seeds "
          "| mean std(k) / mean std(1), steady | 95 % interval |")
    print("|---|---|---|---|---|---|")
    for k in range(1, n):
        xs = [runs[s]["std_along_platoon"][k] for s in steady]
        allk = [runs[s]["std_along_platoon"][k] for s in runs]
        m, lo, hi = interval(xs) if xs else (math.nan,) * 3
        g, glo, ghi = ratio(runs, steady, boots, k)
        print(f"| {k} | {m:.3f} | [{lo:.3f}, {hi:.3f}] | {statistics.median(allk):.3f} "
              f"| {g:.2f} | [{glo:.2f}, {ghi:.2f}] |")


if __name__ == "__main__":
    main()
