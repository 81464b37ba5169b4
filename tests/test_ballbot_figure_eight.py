"""Ballbot-FigureEight: the reference shape, its registration, the LQR tracking it."""

import math

import gymnasium as gym
import numpy as np
import pytest

import nocgym
from nocgym.controllers.ballbot import BallbotLQR
from nocgym.envs.ballbot import BallbotEnv
from nocgym.envs.ballbot.figure_eight import FigureEight

ID = "nocgym/Ballbot-FigureEight-v0"


def run(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    if policy is not None:
        policy.reset()
    goals = [env.obs_layout.decode(obs)["goal"]]
    while True:
        action = policy.act(obs) if policy is not None else np.zeros(3)
        obs, _, terminated, truncated, info = env.step(action)
        goals.append(env.obs_layout.decode(obs)["goal"])
        if terminated or truncated:
            return info, np.array(goals)


def test_registration_runs_the_task_two_periods_with_the_lqr_off_the_leaderboard():
    reg = nocgym.ENVS[ID]
    assert set(reg.tags) == {"paper1", "ballbot"}
    assert reg.reference == "nocgym.controllers.ballbot:BallbotLQR"
    env = gym.make(ID)
    u = env.unwrapped
    assert isinstance(u.task, FigureEight) and u.task.name == "figure_eight"
    assert u.nominal_model().task == "figure_eight"
    assert u.duration == 2 * u.task.period == 30.0
    assert reg.max_episode_steps == round(u.duration / u.dt)
    assert u.profile.pushes != ()  # pushed, as in Balance
    env.close()


def test_reference_is_the_documented_figure_eight():
    task = FigureEight()
    a, period = task.amplitude, task.period
    assert (a, period) == (1.0, 15.0)
    t = np.linspace(0.0, period, 3001)
    ref = np.array([task.reference(s)[0] for s in t])
    rate = np.array([task.reference(s)[1] for s in t])
    # x = A sin(w t), y = (A / 2) sin(2 w t): 2 A wide, A across, yaw 0.
    w = 2 * math.pi / period
    np.testing.assert_allclose(ref[:, 0], a * np.sin(w * t), atol=1e-12)
    np.testing.assert_allclose(ref[:, 1], 0.5 * a * np.sin(2 * w * t), atol=1e-12)
    np.testing.assert_array_equal(ref[:, 2], 0.0)
    assert ref[:, 0].max() == pytest.approx(a) and ref[:, 0].min() == pytest.approx(-a)
    assert ref[:, 1].max() == pytest.approx(a / 2, rel=1e-5)
    # It crosses the start at 0, period / 2 and period, one lobe on either side of it.
    for s in (0.0, period / 2, period):
        np.testing.assert_allclose(task.reference(s)[0][:2], 0.0, atol=1e-12)
    assert np.all(ref[1:1500, 0] > 0) and np.all(ref[1501:-1, 0] < 0)
    # The rate is the derivative; the top speed sqrt(2) A w is at the crossing.
    np.testing.assert_allclose(np.gradient(ref, t, axis=0)[1:-1], rate[1:-1], atol=1e-4)
    speed = np.hypot(rate[:, 0], rate[:, 1])
    assert speed.max() == pytest.approx(math.sqrt(2) * a * w) == pytest.approx(speed[0])


def test_observed_goal_is_the_reference_at_the_observation_time():
    env = BallbotEnv(task=FigureEight(), action_units="physical")
    obs, _ = env.reset(seed=0)
    layout = env.obs_layout
    for k in range(1, 60):
        obs, *_ = env.step(np.zeros(3))
        goal, rate = env.task.reference(k * env.dt)
        blocks = layout.decode(obs)
        np.testing.assert_allclose(blocks["goal"], goal, atol=1e-6)
        np.testing.assert_allclose(blocks["goal_velocity"], rate, atol=1e-6)


def test_reference_lqr_tracks_the_figure_eight_under_nominal():
    """Seeds 0 and 1 give a tracking RMSE of 0.138 m and 0.129 m (tolerance 0.2 m)."""
    env = gym.make(ID, action_units="physical")
    policy = nocgym.ENVS[ID].reference_policy(env)
    assert isinstance(policy, BallbotLQR)
    info, goals = run(env.unwrapped, policy, seed=0)
    outcome = info["outcome"]
    assert info["is_success"] and outcome["falls"] == 0, outcome
    assert outcome["task_error_metric"] == "tracking_rmse"
    assert outcome["task_error"] == outcome["tracking_rmse"] < 0.16
    assert outcome["episode_time"] == pytest.approx(30.0)
    # The goal went round the whole figure: both lobes, twice across.
    assert goals[:, 0].max() > 0.99 and goals[:, 0].min() < -0.99
    env.close()


def test_doing_nothing_fails():
    env = gym.make(ID)
    info, _ = run(env.unwrapped, None, seed=0)
    assert not info["is_success"] and info["failure"] == "fell"
    assert info["outcome"]["episode_time"] < 5.0
    # Balancing on the spot would not do either: the goal's RMS distance from the start
    # over the episode is far beyond the tolerance.
    task = env.unwrapped.task
    t = np.arange(1, 6001) * 0.005
    rms = math.sqrt(np.mean([np.hypot(*task.reference(s)[0][:2]) ** 2 for s in t]))
    assert rms == pytest.approx(math.sqrt(0.5 + 0.125), rel=1e-3)
    assert task.verdict({"tracking_rmse": rms}) == "far_from_goal"
    env.close()


def test_mpc_tracks_the_first_lap_with_its_published_cost():
    """The published cost (the joystick's weights, 10x on position): a tracking RMSE of
    0.13-0.15 m over whole episodes, seeds 0-2; here the first lap, 15 s."""
    from nocgym.controllers.mpc import MPCPolicy

    env = gym.make(ID, duration=15.0)
    policy = MPCPolicy(env)
    assert policy.task.cost_name == "ballbot-figure-eight"
    info, goals = run(env.unwrapped, policy, seed=0)
    outcome = info["outcome"]
    assert info["is_success"] and outcome["falls"] == 0, outcome
    assert outcome["tracking_rmse"] < 0.2 and policy.failures == 0
    assert goals[:, 0].max() > 0.99 and goals[:, 0].min() < -0.99
    env.close()
