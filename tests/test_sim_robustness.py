"""The base env under bad conditions: MuJoCo errors, refused actions, odd profiles."""

import gymnasium as gym
import numpy as np
import pytest

import nocgym.envs.hexrotor.robot as hexrotor
from nocgym.envs.joint import MASS, JointEnv


def test_a_mujoco_error_in_the_loop_raises_instead_of_ending_the_process(monkeypatch):
    build = hexrotor.build_mjcf
    # An arena too small for the floor contacts of a crash, large enough for free flight.
    monkeypatch.setattr(
        hexrotor,
        "build_mjcf",
        lambda *a, **k: build(*a, **k).replace(
            '<mujoco model="firefly">', '<mujoco model="firefly"><size memory="6K"/>', 1
        ),
    )
    env = hexrotor.HexrotorEnv(action_units="physical", profile="ideal")
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="MuJoCo stopped inside the physics loop"):
        for _ in range(400):
            env.step(np.zeros(6))
    obs, _ = env.reset(seed=0)  # the env is usable again after a reset
    assert np.isfinite(obs).all()


def test_a_refused_action_changes_nothing():
    profile = {"wind": [{"body": "slider", "gust_std": 1.0, "gust_time": 0.1}]}
    actions = [np.array([5.0 * np.sin(0.1 * k)]) for k in range(40)]

    def run(bad_at):
        env = JointEnv(action_units="physical", profile=profile)
        obs, _ = env.reset(seed=2)
        out = [obs]
        for k, a in enumerate(actions):
            if k == bad_at:
                with pytest.raises(ValueError, match="NaN"):
                    env.step(np.array([np.nan]))
            out.append(env.step(a)[0])
        return np.array(out)

    np.testing.assert_array_equal(run(bad_at=None), run(bad_at=20))


def test_scalar_randomization_and_winds_on_one_body():
    env = JointEnv(action_units="physical", profile={"randomize": {"mass": 1.1}})
    env.reset(seed=0)
    assert env.model.body_mass[env.model.body("slider").id] == pytest.approx(1.1 * MASS)
    two = {
        "wind": [{"body": "slider", "mean": [1.0, 0, 0]}, {"body": "slider", "mean": [2.0, 0, 0]}]
    }
    env = JointEnv(action_units="physical", profile=two)
    env.reset(seed=0)
    for _ in range(100):
        _, _, _, _, info = env.step(np.zeros(1))
    assert info["true_state"]["velocity"] == pytest.approx(3.0 / MASS * 0.1, rel=1e-9)


def test_render_fps_is_the_control_rate_and_buffers_are_checked():
    assert gym.make("nocgym/Joint-v0").unwrapped.metadata["render_fps"] == 1000
    assert gym.make("nocgym/Ballbot-Balance-v0").unwrapped.metadata["render_fps"] == 200
    env = JointEnv(action_units="physical")
    with pytest.raises(ValueError, match="float64"):
        env.observe_channels(np.zeros(4, dtype=np.float32), {"position": ["position"]})
