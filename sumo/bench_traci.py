"""The coupled loop of `cavsim sumo couple` with SUMO's Python TraCI client,
for `cavsim sumo bench`: one simulationStep, one read of the subscription
results (road, lane position, speed of every vehicle) and one setSpeed per
CAV per step, with the same linear CAV controller.

usage: python bench_traci.py SPEC.json   (written by cavsim sumo bench)
prints one JSON line: {"loop_seconds": .., "steps": ..}
"""
import json
import os
import sys
import time

spec = json.load(open(sys.argv[1]))
sys.path.append(os.path.join(spec["sumo_home"], "tools"))
import traci  # noqa: E402
import traci.constants as tc  # noqa: E402

n, dt, L = spec["n"], spec["dt"], spec["length"]
elen, phi = spec["edge_len"], spec["phi"]
k1, k2, k3, l2, l3 = spec["k1"], spec["k2"], spec["k3"], spec["lambda2"], spec["lambda3"]
cavs = spec["cavs"]
ids = ["v%d" % i for i in range(n)]

traci.start([spec["sumo"], "-c", spec["cfg"]])
traci.simulationStep()
for vid in ids:
    traci.vehicle.subscribe(vid, (tc.VAR_ROAD_ID, tc.VAR_LANEPOSITION, tc.VAR_SPEED))
for i in cavs:
    traci.vehicle.setSpeedMode(ids[i], 0)
x = [0.0] * n
v = [0.0] * n
t0 = time.perf_counter()
for k in range(spec["steps"]):
    traci.simulationStep()
    res = traci.vehicle.getAllSubscriptionResults()
    for i, vid in enumerate(ids):
        r = res[vid]
        e = int(r[tc.VAR_ROAD_ID][1:])
        x[i] = (e * elen + r[tc.VAR_LANEPOSITION] - phi) % L
        v[i] = r[tc.VAR_SPEED]
    vstar = sum(v) / n
    for i in cavs:
        lead = n - 1 if i == 0 else i - 1
        h = (x[lead] - x[i]) % L
        a = k1 * (h - (l2 * v[i] + l3)) - k2 * (v[i] - vstar) + k3 * (v[lead] - v[i])
        traci.vehicle.setSpeed(ids[i], max(0.0, v[i] + a * dt))
elapsed = time.perf_counter() - t0
traci.close()
print(json.dumps({"loop_seconds": elapsed, "steps": spec["steps"]}))
