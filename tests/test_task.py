"""Tasks are resolved by name, by ``module:Class`` or as objects, and refuse what is not
theirs by name."""

from __future__ import annotations

import math

import gymnasium as gym
import pytest

from nocgym.envs.joint import JointEnv
from nocgym.envs.joint.steps import TrackSteps
from nocgym.sim.task import resolve_task

KNOWN = {"steps": "nocgym.envs.joint.steps:TrackSteps"}


def test_a_task_is_found_by_name_by_path_or_given_built():
    assert isinstance(resolve_task("steps", KNOWN, {}), TrackSteps)
    by_path = resolve_task("nocgym.envs.joint.steps:TrackSteps", {}, {"step_size": 0.2})
    assert by_path.step_size == 0.2
    built = TrackSteps(step_size=0.05)
    assert resolve_task(built, KNOWN, {}) is built
    env = JointEnv(task=built)
    assert env.task is built and env.duration == built.duration


def test_unknown_tasks_and_misplaced_options_are_refused_by_name():
    with pytest.raises(ValueError, match=r"unknown task 'jump'.*\['steps'\]"):
        resolve_task("jump", KNOWN, {})
    with pytest.raises(ValueError, match=r"not a nocgym\.sim\.task\.Task subclass"):
        resolve_task("nocgym.envs.joint.robot:JointEnv", KNOWN, {})
    with pytest.raises(TypeError, match="pass them to the task's constructor"):
        resolve_task(TrackSteps(), KNOWN, {"step_size": 0.2})
    with pytest.raises(TypeError, match=r"task 'steps'.*yaw_weight"):
        gym.make("nocgym/Joint-v0", yaw_weight=1.0)


def test_a_task_s_arguments_pass_the_env_checks():
    with pytest.raises(ValueError, match=r"TrackSteps: tracking_weight must be in \[0"):
        TrackSteps(tracking_weight=-1.0)
    with pytest.raises(ValueError, match="JointEnv: step_interval must be a finite number"):
        JointEnv(step_interval=math.nan)


def test_the_outcome_names_the_task_error():
    env = gym.make("nocgym/Joint-v0")
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(env.action_space.sample() * 0)
        done = terminated or truncated
    out = info["outcome"]
    assert out["task_error_metric"] == "tracking_rmse"
    assert out["task_error"] == out["tracking_rmse"] > 0
    assert out["is_success"] is False and out["failure"] == "not_settled"


def test_a_task_runs_in_one_env_only():
    task = TrackSteps()
    first, second = JointEnv(task=task), JointEnv(task=task)
    first.reset(seed=0)
    with pytest.raises(ValueError, match="already runs in another env"):
        second.reset(seed=0)


def test_a_robot_s_tasks_are_found_by_their_names():
    from nocgym.envs.ballbot import BallbotEnv

    for name in BallbotEnv.TASKS:
        assert BallbotEnv(task=name).task.name == name
