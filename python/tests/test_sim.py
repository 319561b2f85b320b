"""cavsim.Sim: stepping equals a run; state views; imposed accelerations."""

import numpy as np
import pytest

import cavsim
from conftest import SCENARIOS

RING = SCENARIOS / "ring_one_cav.toml"


def test_stepping_equals_a_run():
    traj = cavsim.run(RING, seed=4).trajectories
    sim = cavsim.Sim(RING, seed=4)
    n = sim.n
    # the run samples every 0.5 s (output interval) = 5 steps of 0.1 s
    k = 40
    sim.step(5 * k)
    rows = slice(k * n, (k + 1) * n)
    np.testing.assert_array_equal(traj.t[rows], np.full(n, sim.t))
    np.testing.assert_array_equal(traj.v[rows], sim.state()["v"])
    np.testing.assert_array_equal(traj.x[rows], sim.state()["position"])


def test_state_views_follow_the_sim_and_are_read_only():
    sim = cavsim.Sim(SCENARIOS / "sugiyama_ring.toml")
    st = sim.state()
    before = np.array(st["x"])
    sim.step(10)
    assert not np.array_equal(before, st["x"])  # the view sees the step
    np.testing.assert_array_equal(st["x"], sim.state()["x"])
    with pytest.raises(ValueError):
        st["v"][0] = 1.0


def test_set_cav_accel_is_clipped_to_the_bounds_for_one_step():
    sim = cavsim.Sim(RING, seed=1)
    (cav,) = sim.cav_indices
    lo, hi = sim.bounds()
    assert (lo[cav], hi[cav]) == (-3.0, 2.0)  # the scenario's cav.accel_*
    sim.step(100)
    sim.set_cav_accel([10.0])
    sim.step()
    assert sim.state()["a"][cav] == 2.0
    sim.set_cav_accel(np.array([-10.0]))
    sim.step()
    assert sim.state()["a"][cav] == -3.0
    sim.set_cav_accel([0.625])
    sim.step()
    assert sim.state()["a"][cav] == 0.625
    sim.step()  # the controller again
    assert sim.state()["a"][cav] != 0.625


def test_set_cav_accel_refuses_bad_input():
    sim = cavsim.Sim(RING)
    for bad in ([1.0, 2.0], [], [np.nan], [np.inf]):
        with pytest.raises(ValueError):
            sim.set_cav_accel(bad)
    # a refused value leaves the step to the controller: as an untouched sim
    other = cavsim.Sim(RING)
    sim.step(20)
    other.step(20)
    np.testing.assert_array_equal(sim.state()["v"], other.state()["v"])


def test_imposed_accelerations_change_the_run():
    a, b = cavsim.Sim(RING), cavsim.Sim(RING)
    for _ in range(50):
        a.set_cav_accel([-1.0])
        a.step()
        b.step()
    (cav,) = a.cav_indices
    assert a.state()["v"][cav] < b.state()["v"][cav] - 1.0
    assert len(a.v_star()) == 1
