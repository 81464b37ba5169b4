"""The Gymnasium/SB3 conventions every env id keeps.

float32 spaces; actions normalized to [-1, 1] around the nominal operating point by
default, physical units as an option; both checkers silent; an outcome on the last
step whether the env or a TimeLimit ends the episode; MJCF files that stand in plain
MuJoCo.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check

import nocgym
from nocgym.sim import ActionScaling

IDS = sorted(nocgym.ENVS)
# Checked on the cheaper ids; the camera envs follow the same base class.
CHEAP = [i for i in IDS if "Fiducial" not in i]


@pytest.mark.parametrize("env_id", IDS)
def test_both_checkers_are_silent(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(env_id)
        gymnasium_check(env.unwrapped, skip_render_check=True)
        sb3_check(env, warn=True)
        env.close()
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", IDS)
def test_spaces_are_float32_and_actions_normalized(env_id):
    env = gym.make(env_id)
    assert env.observation_space.dtype == np.float32
    assert env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32
    obs, *_ = env.step(env.action_space.sample())
    assert obs.dtype == np.float32
    env.close()


@pytest.mark.parametrize("env_id", CHEAP)
def test_zero_action_is_the_nominal_operating_point(env_id):
    env = gym.make(env_id).unwrapped
    s = env.action_scaling
    np.testing.assert_array_equal(s.to_physical(np.zeros(s.low.shape)), s.nominal)
    np.testing.assert_allclose(s.to_physical(-np.ones(s.low.shape)), s.low)
    np.testing.assert_allclose(s.to_physical(np.ones(s.low.shape)), s.high)
    physical = gym.make(env_id, action_units="physical").unwrapped
    np.testing.assert_array_equal(physical.action_space.low, s.low.astype(np.float32))
    np.testing.assert_array_equal(physical.action_space.high, s.high.astype(np.float32))
    assert physical.action_units == "physical" and env.action_units == "normalized"


def test_operating_points_are_the_physical_ones():
    hover = gym.make("nocgym/Hexrotor-Hover-v0").unwrapped
    np.testing.assert_allclose(hover.action_scaling.nominal, hover.nominal_model().hover_speed)
    hyq = gym.make("nocgym/HyQ-Stand-v0").unwrapped
    np.testing.assert_allclose(hyq.action_scaling.nominal, hyq.facts.standing_pose)
    pd_ff = gym.make("nocgym/HyQ-Stand-v0", action_mode="pd_ff").unwrapped
    tau = pd_ff.action_scaling.nominal[12:]
    assert np.abs(tau).max() > 10.0  # gravity compensation, not zero torque
    np.testing.assert_array_equal(gym.make("nocgym/Joint-v0").unwrapped.action_scaling.nominal, 0)


@pytest.mark.parametrize("env_id", ["nocgym/Joint-v0", "nocgym/Hexrotor-Hover-v0",
                                    "nocgym/HyQ-Stand-v0", "nocgym/Ballbot-Balance-v0"])
def test_normalized_and_physical_actions_drive_the_same_robot(env_id):
    norm = gym.make(env_id).unwrapped
    phys = gym.make(env_id, action_units="physical").unwrapped
    rng = np.random.default_rng(1)
    norm.reset(seed=4)
    phys.reset(seed=4)
    for _ in range(20):
        a = rng.uniform(-0.3, 0.3, norm.action_space.shape)
        o1, r1, *_ = norm.step(a)
        o2, r2, *_ = phys.step(norm.action_scaling.to_physical(a))
        np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-6)
        assert r1 == pytest.approx(r2, rel=1e-9, abs=1e-12)


def test_out_of_range_normalized_actions_are_clipped_and_flagged():
    env = gym.make("nocgym/Joint-v0").unwrapped
    env.reset(seed=0)
    *_, info = env.step(np.array([1.0], dtype=np.float32))
    assert not info["action_clipped"]
    *_, info = env.step(np.array([1.5]))
    assert info["action_clipped"]
    with pytest.raises(ValueError, match="NaN or inf at index 0"):
        env.step(np.array([np.inf]))


def test_action_scaling_refuses_a_nominal_point_on_the_bounds():
    with pytest.raises(ValueError, match="strictly inside"):
        ActionScaling(np.zeros(2), np.ones(2), np.array([0.5, 1.0]))
    with pytest.raises(ValueError, match="unknown action_units"):
        ActionScaling(np.zeros(1), np.ones(1), np.array([0.5]), "percent")
    s = ActionScaling(np.array([0.0]), np.array([10.0]), np.array([8.0]))
    np.testing.assert_allclose(s.to_env(s.to_physical(np.array([-0.5, 0.25]))), [-0.5, 0.25])


@pytest.mark.parametrize("env_id", CHEAP)
def test_registration_sets_the_episode_limit(env_id):
    assert gym.spec(env_id).max_episode_steps == nocgym.ENVS[env_id].max_episode_steps


@pytest.mark.parametrize("env_id", ["nocgym/Joint-v0", "nocgym/Hexrotor-GoTo-v0",
                                    "nocgym/Ballbot-GoTo-v0", "nocgym/HyQ-Stand-v0"])
def test_a_time_limit_episode_ends_with_its_outcome(env_id):
    env = gym.make(env_id, max_episode_steps=7)
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for k in range(7):  # noqa: B007 (k is the number of steps taken)
        _, _, terminated, truncated, info = env.step(zero)
        if terminated:
            break
    assert terminated or truncated
    assert k == 6 or terminated
    assert isinstance(info["is_success"], bool) and "outcome" in info
    assert info["outcome"]["is_success"] == info["is_success"]


@pytest.mark.parametrize("robot", ["hyq", "anymal"])
def test_mjcf_files_stand_on_their_home_keyframe(robot):
    from nocgym.assets import quadrupeds

    model = mujoco.MjModel.from_xml_path(str(quadrupeds.mjcf_path(robot)))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    feet = [model.geom(f"{leg.lower()}_foot").id for leg in quadrupeds.LEGS]
    bottoms = data.geom_xpos[feet, 2] - quadrupeds.foot_radius(robot)
    np.testing.assert_allclose(bottoms.min(), 0.0, atol=1e-6)  # on the floor, not in it
    mujoco.mj_step(model, data)
    assert abs(data.qvel[2]) < 0.05  # no contact impulse throws it up
