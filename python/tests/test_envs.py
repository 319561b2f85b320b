"""The Gymnasium environments: the checker, seeds, the vector form."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cavsim  # noqa: F401  (registers the environments)
from cavsim.envs import RingEnv, RingVecEnv


@pytest.mark.parametrize("env_id", ["cavsim/Ring-v0", "cavsim/Platoon-v0"])
def test_check_env_passes(env_id):
    env = gym.make(env_id, episode_steps=50)
    with warnings.catch_warnings():
        # the checker's advice on unbounded and unnormalised boxes
        warnings.simplefilter("ignore", UserWarning)
        check_env(env.unwrapped, skip_render_check=True)


def rollout(env, seed, steps, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for _ in range(steps):
        a = rng.uniform(env.action_space.low, env.action_space.high)
        obs, r, term, trunc, _ = env.step(a.astype(np.float32))
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs)
    return np.array(out), np.array(rewards)


def test_seeded_episodes_repeat_exactly():
    # noisy humans: the seed draws every driver's noise
    kw = dict(cavs=2, episode_steps=40, warmup=5.0)
    a = rollout(RingEnv(_noisy_ring(), **kw), 7, 100)
    b = rollout(RingEnv(_noisy_ring(), **kw), 7, 100)
    c = rollout(RingEnv(_noisy_ring(), **kw), 8, 100)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def _noisy_ring():
    d = cavsim.load_scenario(cavsim._cavsim.embedded("ring_one_cav"))
    d["humans"]["noise"] = {"sigma": 0.3, "tau": 2.0}
    return d


def test_actions_move_the_cav_and_are_clipped():
    env = RingEnv(episode_steps=30)
    obs0, _ = env.reset(seed=1)
    hi = env.action_space.high
    for _ in range(10):
        obs, *_ = env.step(hi * 100)  # clipped to accel_max
    clipped = obs[0, 0]
    env.reset(seed=1)
    for _ in range(10):
        obs, *_ = env.step(hi)
    assert obs[0, 0] == clipped
    assert clipped > obs0[0, 0] + 0.9 * 10 * env.dt * hi[0]


def test_vector_env_equals_single_envs():
    n, steps, length = 3, 70, 25
    kw = dict(scenario=_noisy_ring(), cavs=2, episode_steps=length, warmup=2.0)
    vec = RingVecEnv(n, **kw)
    singles = [RingEnv(**kw) for _ in range(n)]
    rng = np.random.default_rng(3)
    vobs, _ = vec.reset(seed=20)
    sobs = [e.reset(seed=20 + k)[0] for k, e in enumerate(singles)]
    np.testing.assert_array_equal(vobs, np.stack(sobs))
    done = [False] * n
    ended = 0
    for _ in range(steps):
        act = rng.uniform(-3, 2, size=(n, 2)).astype(np.float32)
        vobs, vrew, vterm, vtrunc, _ = vec.step(act)
        for k, e in enumerate(singles):
            if done[k]:  # next-step autoreset
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, _ = e.step(act[k])
            done[k] = te or tr
            ended += done[k]
            np.testing.assert_array_equal(vobs[k], o)
            assert vrew[k] == r
            assert (vterm[k], vtrunc[k]) == (te, tr)
    assert ended == 2 * n  # every episode ended twice: autoresets compared


def test_reward_terms_and_errors():
    env = RingEnv(reward="mean_speed", episode_steps=5)
    obs, _ = env.reset(seed=0)
    _, r, *_ = env.step(np.zeros(1, dtype=np.float32))
    assert 4.0 < r < 6.0  # the ring's mean speed, m/s
    with pytest.raises(ValueError, match="unknown reward"):
        RingEnv(reward="speed")
    with pytest.raises(ValueError, match="no CAV"):
        RingEnv(cavsim._cavsim.embedded("sugiyama_ring"))


def test_pettingzoo_parallel_env():
    from pettingzoo.test import parallel_api_test, parallel_seed_test

    from cavsim.multi import RingParallelEnv

    env = RingParallelEnv(episode_steps=40)
    assert env.possible_agents == ["cav_0", "cav_11"]
    parallel_api_test(env, num_cycles=60)
    parallel_seed_test(lambda: RingParallelEnv(episode_steps=40))
    # each member's action reaches its own CAV: equal to the single env's
    single = RingEnv(cavs=2, episode_steps=40)
    o1, _ = env.reset(seed=5)
    o2, _ = single.reset(seed=5)
    for _ in range(10):
        o1, *_ = env.step({"cav_0": np.array([1.5]), "cav_11": np.array([-2.0])})
        o2, *_ = single.step(np.array([1.5, -2.0], dtype=np.float32))
    np.testing.assert_array_equal(np.stack([o1["cav_0"], o1["cav_11"]]), o2)
    assert o2[0, 0] > o2[1, 0]


def test_inventory_and_warmup_configure_the_ring(cli, tmp_path):
    import csv
    import subprocess

    from conftest import REPO
    from test_run import _to_toml, toml_dict

    inventory = REPO / "tests" / "data" / "inventory_small.json"
    d = toml_dict("ring_one_cav")
    d["road"]["length"] = 400.0
    env = RingEnv(d, inventory=str(inventory), warmup=20.0, episode_steps=5)
    obs, _ = env.reset(seed=4)
    # the same ring as a file, run by the CLI: the CAV's state at t = 20 s
    d["humans"] = {k: v for k, v in d["humans"].items() if k not in ("model", "params", "tau")}
    d["humans"]["inventory"] = str(inventory)
    path = tmp_path / "ring.toml"
    path.write_text(_to_toml(d))
    out = tmp_path / "out"
    subprocess.run([cli, "run", str(path), "--out", str(out), "--seed", "4"], check=True)
    with open(out / "trajectories.csv") as f:
        row = next(r for r in csv.DictReader(f) if float(r["t"]) == 20.0 and r["kind"] == "cav")
    # the CSV's 6 decimals and the observation's float32
    np.testing.assert_allclose(obs[0, :2], [float(row["v"]), float(row["headway"])], atol=5e-6)
    # drawn from the inventory, not the file's FVDM humans
    plain, _ = RingEnv(toml_dict("ring_one_cav"), warmup=20.0, episode_steps=5).reset(seed=4)
    assert not np.array_equal(plain, obs)


def test_platoon_behind_a_recorded_head(tmp_path):
    from cavsim.envs import PlatoonEnv

    lead = tmp_path / "lead.csv"
    lead.write_text("t,v\n0,10\n10,10\n15,5\n400,5\n")
    d = cavsim.load_scenario(cavsim._cavsim.embedded("platoon_sine"))
    # the shipped CAVs aim at a fixed 10 m/s; here they hear the platoon's speed
    d["cav"]["v_star"] = {"source": "mean_speed"}
    env = PlatoonEnv(d, leader={"profile": "trace", "file": str(lead)}, warmup=100.0)
    obs, _ = env.reset(seed=1)
    # the platoon has followed the recorded head down to 5 m/s
    np.testing.assert_allclose(obs[:, 0], 5.0, atol=0.05)
    np.testing.assert_allclose(obs[:, 2], 5.0, atol=0.05)
    profiled, _ = PlatoonEnv(warmup=100.0).reset(seed=1)
    assert profiled[:, 0].min() > 9.0  # the default sine around 10 m/s
