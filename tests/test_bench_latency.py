"""The compute-time lag of ``latency="measured"``: the previous command holds, then the new one."""

import gymnasium as gym
import numpy as np
import pytest

import nocgym  # noqa: F401  (registers the envs)


def joint(profile="ideal"):
    env = gym.make("nocgym/Joint-v0", profile=profile, action_units="physical").unwrapped
    env.reset(seed=0)
    return env


def test_a_lag_holds_the_previous_command_for_whole_physics_steps():
    env = joint()  # ideal actuator: what is applied is what was commanded
    env.step(np.array([10.0]))
    assert env.set_command_lag(0.00035) == 4  # 0.35 ms at 10 kHz: the 5th step gets it
    env.step(np.array([-20.0]))
    assert env.applied[:, 0].tolist() == [10.0] * 4 + [-20.0] * 6
    env.step(np.array([5.0]))  # a lag applies to one step only
    assert env.applied[:, 0].tolist() == [5.0] * 10


def test_a_lag_is_capped_at_one_control_step_and_bad_lags_are_refused():
    env = joint()
    env.step(np.array([1.0]))
    assert env.set_command_lag(0.0004) == 4  # exactly 4 steps does not round up to 5
    assert env.set_command_lag(0.5) == env.decimation
    env.step(np.array([2.0]))
    assert env.applied[:, 0].tolist() == [1.0] * 10
    for bad in (-1e-3, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="command lag"):
            env.set_command_lag(bad)


def test_zero_lag_and_a_reset_leave_the_env_as_it_was():
    a, b = joint("nominal"), joint("nominal")
    rng = np.random.default_rng(0)
    for _ in range(50):
        u = rng.uniform(-50, 50, size=1)
        a.set_command_lag(0.0)
        oa, *_ = a.step(u)
        ob, *_ = b.step(u)
        assert np.array_equal(oa, ob)
    a.set_command_lag(0.0008)
    a.reset(seed=1)  # a reset forgets a pending lag
    b.reset(seed=1)
    oa, *_ = a.step(np.array([3.0]))
    ob, *_ = b.step(np.array([3.0]))
    assert np.array_equal(oa, ob) and np.array_equal(a.applied, b.applied)


def test_a_compute_lag_eats_the_gain_margin():
    """Paper VI's point, with compute time as the delay: PD gains x12, close to the
    nominal margin of 13.7, settle without lag and barely with 0.9 ms of it per step."""
    from nocgym.controllers import JointPD

    def worst_settle_error(lag):
        env = gym.make("nocgym/Joint-v0", profile="nominal")
        pd = JointPD.from_env(env, scale=12)
        obs, _ = env.reset(seed=3)
        while True:
            env.unwrapped.set_command_lag(lag)
            obs, _, terminated, truncated, info = env.step(pd.act(obs))
            if terminated or truncated:
                return info["outcome"]["worst_settle_error"]

    assert worst_settle_error(0.0009) > 100 * worst_settle_error(0.0)
