"""The MPC policy in the envs: tasks solved, cost files validated, never NaN."""

import math
import re

import gymnasium as gym
import numpy as np
import pytest

from nocgym.controllers.mpc import MPCPolicy, cost_path, load_cost
from nocgym.controllers.mpc.run import main as run_main


def episode(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    policy.reset()
    done, info, actions = False, {}, []
    while not done:
        a = policy.act(obs)
        actions.append(a)
        obs, _, term, trunc, info = env.step(a)
        done = term or trunc
    return info["outcome"], np.array(actions)


def test_hexrotor_flies_through_the_tilted_window_rolled_with_it():
    env = gym.make("nocgym/Hexrotor-Window-v0")
    out, actions = episode(env, MPCPolicy(env), seed=3)
    p = out["pass"]
    assert out["is_success"] and p["window"] == "right"
    assert abs(p["offset"][0]) < 0.03 and abs(p["offset"][1]) < 0.03
    assert abs(math.degrees(p["roll_error"])) < 4.0
    assert abs(p["time_error"]) < 0.05
    assert np.isfinite(actions).all()


def test_two_window_switch_replans_through_the_other_window():
    env = gym.make("nocgym/Hexrotor-TwoWindow-v0")
    out, _ = episode(env, MPCPolicy(env), seed=1)  # switches from left to right
    assert out["initial_target"] == "left" and out["target"] == "right"
    assert out["is_success"] and out["pass"]["window"] == "right"


def test_ballbot_goes_to_the_goal_within_5_cm():
    env = gym.make("nocgym/Ballbot-GoTo-v0")
    out, _ = episode(env, MPCPolicy(env), seed=0)
    assert out["is_success"] and out["final_position_error"] < 0.05


def test_gnms_real_time_iterations_hold_the_hover():
    env = gym.make("nocgym/Hexrotor-Hover-v0", duration=3.0)
    policy = MPCPolicy(env, method="gnms")
    out, _ = episode(env, policy, seed=0)
    assert out["is_success"], out
    stats = policy.stats()
    assert stats["method"] == "gnms" and stats["failures"] == 0
    assert all("preparation" in s.phase for s in policy.solves[:-1])


def test_joint_tracks_its_steps():
    env = gym.make("nocgym/Joint-v0", profile="ideal")
    out, _ = episode(env, MPCPolicy(env), seed=0)
    assert out["is_success"] and out["tracking_rmse"] < 0.05


def test_every_published_cost_file_loads_and_builds_its_policy():
    ids = {
        "hexrotor-hover": "nocgym/Hexrotor-Hover-v0",
        "hexrotor-goto": "nocgym/Hexrotor-GoTo-v0",
        "hexrotor-window": "nocgym/Hexrotor-Window-v0",
        "hexrotor-two-window": "nocgym/Hexrotor-TwoWindow-v0",
        "ballbot-balance": "nocgym/Ballbot-Balance-v0",
        "ballbot-goto": "nocgym/Ballbot-GoTo-v0",
        "ballbot-joystick": "nocgym/Ballbot-Joystick-v0",
        "ballbot-figure-eight": "nocgym/Ballbot-FigureEight-v0",
        "joint": "nocgym/Joint-v0",
    }
    for name, env_id in ids.items():
        assert cost_path(name).exists()
        policy = MPCPolicy(env_id)
        assert policy.task.cost_name == name
        assert policy.config == load_cost(name)


@pytest.mark.parametrize(
    ("cost", "message"),
    [
        ({"solver": {"horizn": 2.0}}, "unknown cost key 'solver.horizn'"),
        ({"cost": {"Q": [1.0, 2.0]}}, "'cost.Q' must be a list of 12 numbers"),
        ({"cost": {"R": [1, 1, 1, 1, 1, "x"]}}, "'cost.R' must hold numbers only"),
        ({"solver": {"method": 3}}, "'solver.method' must be a string"),
        ({"solver": {"resolve_every": 0}}, "resolve_every"),
        ({"solver": {"warm_start": "guess"}}, "warm_start"),
        ({"solver": {"integrator": "leapfrog"}}, "unknown integrator"),
        ("no-such-cost", "no published cost file 'no-such-cost'"),
    ],
)
def test_bad_cost_configs_are_refused_by_name(cost, message):
    env = gym.make("nocgym/Hexrotor-Hover-v0")
    with pytest.raises(ValueError, match=re.escape(message)):
        MPCPolicy(env, cost=cost)


def test_resolve_interval_must_fit_whole_nodes():
    env = gym.make("nocgym/Ballbot-Balance-v0")  # 5 ms control steps, 10 ms nodes
    with pytest.raises(ValueError, match=r"whole number of solver\.dt"):
        MPCPolicy(env, cost={"solver": {"resolve_every": 1}})


def test_a_failing_solver_falls_back_and_never_returns_nan(monkeypatch):
    env = gym.make("nocgym/Hexrotor-Hover-v0", duration=1.0)
    policy = MPCPolicy(env)
    obs, _ = env.reset(seed=0)
    policy.reset()
    for _ in range(5):  # a valid law first
        obs, *_ = env.step(policy.act(obs))
    calls = {"n": 0}

    def broken(x0):
        calls["n"] += 1
        raise RuntimeError("the backward sweep failed")

    monkeypatch.setattr(policy.ocp, "solve", broken)
    for _ in range(20):
        a = policy.act(obs)
        assert np.isfinite(a).all()
        obs, _, term, *_ = env.step(a)
        assert not term
    assert calls["n"] == 20 and policy.failures == 20
    assert not any(s.ok for s in policy.solves[-20:])
    assert "error: the backward sweep failed" in policy.solves[-1].status
    # Without any valid solution the LQR about the goal acts.
    policy.reset()
    obs, _ = env.reset(seed=1)
    a = policy.act(obs)
    assert np.isfinite(a).all() and policy.fallbacks == 1


def test_a_failing_gnms_preparation_never_escapes_act(monkeypatch):
    env = gym.make("nocgym/Hexrotor-Hover-v0", duration=1.0)
    policy = MPCPolicy(env, method="gnms")
    obs, _ = env.reset(seed=0)
    policy.reset()
    obs, *_ = env.step(policy.act(obs))

    def broken():
        raise RuntimeError("the backward sweep failed (cost not convex)")

    monkeypatch.setattr(policy.ocp, "prepare", broken)
    for _ in range(10):
        a = policy.act(obs)
        assert np.isfinite(a).all()
        obs, _, term, *_ = env.step(a)
        assert not term
    # The first update still had the preparation made before; every later one has to
    # prepare again, fails, and the last valid law acts.
    assert policy.failures == 9


def test_nan_observation_is_refused():
    env = gym.make("nocgym/Ballbot-Balance-v0")
    policy = MPCPolicy(env)
    obs, _ = env.reset(seed=0)
    obs = obs.copy()
    obs[0] = np.nan
    a = policy.act(obs)  # the solver refuses the state; the fallback acts
    assert np.isfinite(a).all() and policy.failures == 1


def test_policy_rejects_envs_it_has_no_model_for():
    env = gym.make("nocgym/Fiducial-Localization-v0")
    with pytest.raises(ValueError, match="MPCPolicy has no model"):
        MPCPolicy(env)
    # The quadrupeds' model sends torques and joint targets: only in pd_ff mode.
    with pytest.raises(ValueError, match="pd_ff"):
        MPCPolicy(gym.make("nocgym/HyQ-Stand-v0"))


def test_run_command_writes_metrics_plots_and_summary(tmp_path, capsys):
    assert run_main(["mpc", "nocgym/Hexrotor-Window-v0", "--quiet", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "success 1/1" in text and "updates:" in text
    folder = tmp_path / "Hexrotor-Window-v0"
    for name in ("plans.png", "gains.png", "solve_times.png", "window_passes.png", "summary.json"):
        assert (folder / name).stat().st_size > 0
    with pytest.raises(SystemExit):
        run_main(["mpc", "nocgym/No-Such-v0", "--quiet"])
