"""Asynchronous MPC in simulated time: plans take effect after their compute time."""

import gymnasium as gym
import numpy as np
import pytest

from nocgym.bench.episode import run_episode
from nocgym.bench.policy import ControllerPolicy
from nocgym.controllers.mpc import MPCPolicy


def actions(env, policy, steps):
    obs, _ = env.reset(seed=0)
    policy.reset(0)
    out = []
    for _ in range(steps):
        a = policy.act(obs)
        out.append(a)
        obs, *_ = env.step(a)
    return np.array(out)


@pytest.mark.parametrize(
    ("env_id", "method"),
    [("nocgym/Joint-v0", "ilqr"), ("nocgym/Hexrotor-Hover-v0", "ilqr"),
     ("nocgym/Hexrotor-Hover-v0", "gnms")],
)
def test_without_compute_time_asynchronous_is_the_synchronous_policy(env_id, method):
    env = gym.make(env_id)
    sync = actions(env, MPCPolicy(env, method=method), 150)
    policy = MPCPolicy(env, method=method, asynchronous=True)
    assert policy.set_latency("none") is True  # it charges its own compute time
    assert np.array_equal(actions(env, policy, 150), sync)


def test_asynchronous_gnms_acts_after_its_feedback_phase_and_prepares_in_between():
    env = gym.make("nocgym/Hexrotor-Hover-v0")  # 10 ms control steps
    policy = MPCPolicy(env, method="gnms", asynchronous=True)
    policy.set_latency("measured")
    obs, _ = env.reset(seed=0)
    policy.reset(0)
    for _ in range(60):
        obs, *_ = env.step(policy.act(obs))
    solves = policy.solves[3:]  # after the first cycles have measured the preparation
    # A plan's delay is its feedback phase (with a re-preparation when one overran)...
    assert all(s.delay == pytest.approx(s.seconds) for s in solves)
    prepared = [s for s in solves if "preparation" in s.phase]
    assert len(prepared) >= len(solves) - 1
    # the feedback phase is the short one: the point of the real-time iteration
    assert np.median([s.delay for s in solves]) < np.median(
        [s.phase["preparation"] for s in prepared])
    # ...and the updates start at the times their preparations were made for: whole
    # control steps apart, at least the plan delay plus the preparation.
    starts = np.array([s.t for s in solves])
    gaps = np.diff(starts)
    assert np.allclose(gaps / env.unwrapped.dt, np.round(gaps / env.unwrapped.dt))
    assert all(g >= s.delay for g, s in zip(gaps, solves, strict=False))
    assert np.isfinite(policy.act(obs)).all()


def test_a_plan_takes_effect_only_after_its_compute_time():
    env = gym.make("nocgym/Hexrotor-Hover-v0")  # 10 ms control steps
    policy = MPCPolicy(env, asynchronous=True)
    policy.set_latency(0.035)  # every update takes 35 ms of env time
    obs, _ = env.reset(seed=0)
    policy.reset(0)
    in_effect = []
    for _ in range(40):
        a = policy.act(obs)
        in_effect.append(policy._t_solve if policy.solution is not None else None)
        obs, *_ = env.step(a)
    starts = [s.t for s in policy.solves]
    # The solver is busy 35 ms, so it starts every 4th control step (0, 40, 80 ms ...).
    assert np.allclose(np.diff(starts), 0.04)
    assert all(s.delay == pytest.approx(0.035) for s in policy.solves)
    # The first plan is in effect from the step at 40 ms on, not before.
    assert in_effect[:4] == [None] * 4 and in_effect[4] == pytest.approx(starts[0])
    # At 80 ms the plan started at 40 ms takes over.
    assert in_effect[7] == pytest.approx(starts[0]) and in_effect[8] == pytest.approx(starts[1])
    stats = policy.stats()
    assert stats["mode"] == "asynchronous" and stats["plan_delay_max"] == pytest.approx(0.035)
    assert stats["latency"] == 0.035


def test_measured_latency_longer_than_a_control_step_charges_the_plan_not_the_command():
    env = gym.make("nocgym/Joint-v0")  # 1 ms control steps, far below one update
    policy = MPCPolicy(env, asynchronous=True, compute_scale=20.0)
    record = run_episode(env, ControllerPolicy(policy, {"kind": "class"}), 0, "measured")
    stats = record["measured"]["policy_stats"]
    assert record["error"] is None and record["steps"] == 2000
    assert "lag" not in record["measured"]  # no command was held: the plans were delayed
    assert stats["mode"] == "asynchronous" and stats["latency"] == "measured"
    assert stats["plan_delay_max"] > env.unwrapped.dt  # updates outlast control steps
    assert stats["solves"] < 2000 / policy.resolve_every  # so the solver ran less often
    assert record["is_success"], record["failure"]


def test_an_update_longer_than_the_horizon_restarts_and_never_emits_nan():
    env = gym.make("nocgym/Joint-v0")
    policy = MPCPolicy(env, asynchronous=True)
    policy.set_latency(2.0 * policy.horizon * policy.node_dt)
    a = actions(env, policy, 1500)
    assert np.isfinite(a).all() and len(policy.solves) >= 2


def test_synchronous_policies_keep_the_runners_command_lag():
    env = gym.make("nocgym/Joint-v0")
    policy = MPCPolicy(env)
    assert policy.set_latency("measured") is False
    record = run_episode(env, ControllerPolicy(policy, {"kind": "class"}), 0, "measured")
    assert record["measured"]["lag"]["max_physics_steps"] >= 1
    assert record["measured"]["policy_stats"]["mode"] == "synchronous"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"asynchronous": 1}, "asynchronous must be True or False"),
     ({"compute_scale": 0.0}, "compute_scale must be"),
     ({"compute_scale": float("nan")}, "compute_scale must be"),
     ({"compute_scale": True}, "compute_scale must be")],
)
def test_bad_asynchronous_options_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MPCPolicy("nocgym/Joint-v0", **kwargs)
    with pytest.raises(ValueError, match="latency must be"):
        MPCPolicy("nocgym/Joint-v0", asynchronous=True).set_latency(-1.0)
