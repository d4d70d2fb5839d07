"""The Gymnasium environments: check_env, the documented reward, determinism, the vector
environment against single ones, and bad actions."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import slider_twin as st
from slider_twin.gym import ENV_ID, SliderEnv, SliderVecEnv


@pytest.mark.parametrize("action", ["wrench", "duties"])
def test_check_env_passes(hold, action):
    check_env(SliderEnv(hold, action=action), skip_render_check=True)


def test_the_registered_id_makes_the_environment():
    env = gym.make(ENV_ID)
    obs, info = env.reset(seed=3)
    assert obs.shape == (12,) and obs.dtype == np.float64
    check_env(env.unwrapped, skip_render_check=True)


def test_the_reward_is_the_documented_one(hold):
    """All eight valves open for one tick: delivered thrust T_max each (the ideal valves
    of the fixture), so dV = 8 T_max dt / m; the error term and the violations come from
    the observation after the tick."""
    w_dv, w_viol = 0.7, 2.5
    env = SliderEnv(hold, action="duties", delta_v_weight=w_dv, violation_penalty=w_viol)
    env.reset(seed=1)
    obs, r, term, trunc, _ = env.step(np.ones(8))
    tmax = hold.get("platform.thrust_max_n")
    m = hold.get("platform.mass_kg")
    dt = hold.control_period_s
    e, b = obs[0:3], obs[6:9]
    n_viol = int(np.sum(np.abs(e) >= b))
    want = -np.mean((e / b) ** 2) - w_dv * 8 * tmax * dt / m - w_viol * n_viol
    assert r == pytest.approx(want, rel=1e-12)
    assert not term and not trunc


def test_observation_is_errors_and_bounds_of_the_next_tick(hold):
    """The first observation is the fixture's initial error: the pose (0.45, -0.40, 0.5)
    against a hold at the origin (plus the motion capture's noise, under 5 mm), and the
    bounds at t = 0 are rho0 = (0.7, 0.7, 1.2), rho0_d = (0.5, 0.5, 0.8)."""
    env = SliderEnv(hold)
    obs, _ = env.reset(seed=2)
    np.testing.assert_allclose(obs[0:3], [0.45, -0.40, 0.5], atol=5e-3)
    np.testing.assert_allclose(obs[6:9], [0.7, 0.7, 1.2], rtol=1e-12)
    np.testing.assert_allclose(obs[9:12], [0.5, 0.5, 0.8], rtol=1e-12)


def test_truncation_at_the_duration_and_optional_termination(hold):
    short = hold.edit({"duration_s": 1.0, "metrics.peak_after_s": 0.0})
    env = SliderEnv(short)
    env.reset()
    flags = [env.step(np.zeros(3))[3] for _ in range(short.n_ticks)]
    assert flags == [False] * (short.n_ticks - 1) + [True]
    # pushing hard away from the centre leaves the shrinking x bound: terminated
    env = SliderEnv(hold, terminate_on_violation=True)
    env.reset()
    high = env.action_space.high
    for k in range(hold.n_ticks):
        _, _, term, trunc, _ = env.step(np.array([high[0], 0.0, 0.0]))
        if term:
            break
    assert term and not trunc


def test_same_seed_same_episode_and_another_seed_another(hold):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.5, 0.5, size=(40, 3))

    def episode(seed):
        env = SliderEnv(hold)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            out.append(env.step(a)[0])
        return np.array(out)

    assert np.array_equal(episode(5), episode(5))
    assert not np.array_equal(episode(5), episode(6))  # the motion capture's noise


@pytest.mark.parametrize("threads", [1, 2])
def test_the_vector_environment_equals_n_single_ones_bit_for_bit(hold, threads):
    n, steps = 6, 60
    seeds = [11, 12, 13, 14, 15, 16]
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.8, 0.8, size=(steps, n, 3))
    vec = SliderVecEnv(hold, n, threads=threads)
    obs_v, _ = vec.reset(seed=seeds)
    singles = [SliderEnv(hold) for _ in range(n)]
    obs_s = np.array([e.reset(seed=s)[0] for e, s in zip(singles, seeds)])
    assert np.array_equal(obs_v, obs_s)
    for k in range(steps):
        ov, rv, tv, trv, _ = vec.step(actions[k])
        outs = [e.step(actions[k][i]) for i, e in enumerate(singles)]
        assert np.array_equal(ov, np.array([o[0] for o in outs]))
        assert np.array_equal(rv, np.array([o[1] for o in outs]))
        assert list(tv) == [o[2] for o in outs] and list(trv) == [o[3] for o in outs]
    # the twins differ (their seeds), so this compared six different episodes
    assert len({ov[i].tobytes() for i in range(n)}) == n


def test_the_vector_environment_resets_by_mask(hold):
    short = hold.edit({"duration_s": 0.5, "metrics.peak_after_s": 0.0})
    vec = SliderVecEnv(short, 3)
    first, _ = vec.reset(seed=[1, 2, 3])
    for _ in range(short.n_ticks):
        _, _, _, trunc, _ = vec.step(np.zeros((3, 3)))
    assert trunc.all()
    with pytest.raises(RuntimeError, match="twin 0 is done"):
        vec.step(np.zeros((3, 3)))
    obs, _ = vec.reset(seed=[1, 2, 3], options={"reset_mask": [True, True, True]})
    assert np.array_equal(obs, first)


def test_bad_actions_name_the_shape_or_the_value_and_change_nothing(hold):
    env = SliderEnv(hold)
    ref = SliderEnv(hold)
    env.reset(seed=4)
    ref.reset(seed=4)
    with pytest.raises(ValueError, match=r"shape \(2,\), expected \(3,\)"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match=r"\[1\] is NaN"):
        env.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match=r"\[0\] is inf"):
        env.step([np.inf, 0.0, 0.0])
    a = np.array([0.2, -0.1, 0.01])
    assert np.array_equal(env.step(a)[0], ref.step(a)[0])
    duty = SliderEnv(hold, action="duties")
    duty.reset()
    with pytest.raises(ValueError, match=r"\[7\] is 1.5 \(a duty is in \[0, 1\]\)"):
        duty.step(np.array([0.0] * 7 + [1.5]))
    vec = SliderVecEnv(hold, 4)
    vec.reset()
    with pytest.raises(ValueError, match=r"shape \(3, 3\), expected \(4, 3\)"):
        vec.step(np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"\[2, 1\] is NaN"):
        bad = np.zeros((4, 3))
        bad[2, 1] = np.nan
        vec.step(bad)
