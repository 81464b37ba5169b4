"""MPCPolicy under bad input: observations of the wrong shape, non-finite or absurd
measurements mid-episode, cost files it could never solve, and the time of one call."""

from __future__ import annotations

import re
import time

import gymnasium as gym
import numpy as np
import pytest

from nocgym.controllers.mpc import MPCPolicy
from nocgym.controllers.mpc import config as mpc_config
from nocgym.controllers.ocp import OptimalControlProblem


def run(env, policy, seed=0, bad_steps=(), value=np.nan, block=None):
    """An episode with the observations of ``bad_steps`` spoiled (all entries, or the
    ``block`` of the layout) by ``value``; every action checked finite."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    layout = env.unwrapped.obs_layout
    done, info, step = False, {}, 0
    while not done:
        if step in bad_steps:
            obs = obs.copy()
            obs[layout[block].slice if block else slice(None)] = value
        action = policy.act(obs)
        assert action.shape == env.action_space.shape
        assert np.isfinite(action).all(), f"non-finite action at step {step}"
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
        step += 1
    return info["outcome"]


def later_solves_ok(policy, t_bad):
    """Every update after the one at ``t_bad`` converged to a valid plan."""
    later = [s for s in policy.solves if s.t > t_bad + 0.5 * policy.control_dt]
    bad = [(s.t, s.status) for s in later if not s.ok]
    assert later and not bad, bad[:3]
    return True


# -- observation shape ---------------------------------------------------------------------
@pytest.mark.parametrize("size", [0, 5, 200])
def test_an_observation_of_the_wrong_shape_is_refused_with_both_shapes(size):
    env = gym.make("nocgym/Ballbot-Balance-v0")
    policy = MPCPolicy(env)
    n = env.observation_space.shape[0]
    with pytest.raises(ValueError, match=re.escape(f"expected shape ({n},), got ({size},)")):
        policy.act(np.zeros(size, dtype=np.float32))
    with pytest.raises(ValueError, match=re.escape(f"expected shape ({n},), got (1, {n})")):
        policy.act(np.zeros((1, n), dtype=np.float32))
    with pytest.raises(ValueError, match="numbers"):
        policy.act(np.array(["a"] * n))
    obs, _ = env.reset(seed=0)
    assert np.isfinite(policy.act(obs)).all()  # a refusal leaves the policy usable


# -- one bad observation mid-episode -------------------------------------------------------
def test_hexrotor_hover_recovers_from_one_nan_observation():
    env = gym.make("nocgym/Hexrotor-Hover-v0", duration=2.0)
    policy = MPCPolicy(env)
    out = run(env, policy, bad_steps=(50,))
    assert out["is_success"], out
    assert policy.rejected == 1 and policy.failures == 1
    assert later_solves_ok(policy, 50 * env.unwrapped.dt)


def test_hexrotor_recovers_from_an_absurd_target_block():
    env = gym.make("nocgym/Hexrotor-Hover-v0", duration=1.5)
    policy = MPCPolicy(env)
    out = run(env, policy, bad_steps=(30, 31), value=1e30, block="target_position")
    assert out["is_success"], out
    assert policy.rejected == 2
    assert later_solves_ok(policy, 31 * env.unwrapped.dt)


def test_hyq_stand_recovers_from_one_nan_observation():
    env = gym.make("nocgym/HyQ-Stand-v0", action_mode="pd_ff", duration=0.6)
    policy = MPCPolicy(env, cost={"solver": {"threads": 1}})
    out = run(env, policy, bad_steps=(50,))
    assert out["falls"] == 0 and out["max_orientation_error"] < 0.05, out
    assert policy.rejected == 1 and policy.failures == 1  # step 50 was an update
    assert later_solves_ok(policy, 50 * env.unwrapped.dt)
    env.close()


@pytest.mark.parametrize("value", [np.nan, np.inf, -1e30, 2e6])
def test_ballbot_balance_recovers_from_one_bad_observation(value):
    env = gym.make("nocgym/Ballbot-Balance-v0", duration=2.0)
    policy = MPCPolicy(env)
    out = run(env, policy, bad_steps=(50,), value=value)
    assert out["is_success"], out
    assert policy.rejected == 1
    assert later_solves_ok(policy, 50 * env.unwrapped.dt)


def test_a_bad_first_observation_sends_the_nominal_input_then_recovers():
    for env_id, kwargs in [
        ("nocgym/Hexrotor-Hover-v0", {"duration": 1.0}),
        ("nocgym/Ballbot-Balance-v0", {"duration": 1.0}),
        ("nocgym/HyQ-Stand-v0", {"action_mode": "pd_ff", "duration": 0.1}),
    ]:
        env = gym.make(env_id, **kwargs)
        policy = MPCPolicy(env, cost={"solver": {"threads": 1}} if "HyQ" in env_id else None)
        out = run(env, policy, bad_steps=(0, 1))
        assert policy.rejected == 2, env_id
        assert later_solves_ok(policy, 1 * env.unwrapped.dt), env_id
        assert out.get("is_success", out.get("falls") == 0), (env_id, out)
        env.close()


def test_the_state_of_a_rejected_observation_is_the_plan_prediction():
    env = gym.make("nocgym/Ballbot-Balance-v0", duration=1.0)
    policy = MPCPolicy(env)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(policy.act(obs))
    plan, t_solve = policy.solution, policy._t_solve
    policy.act(np.full_like(obs, np.nan))
    t = policy.last_time
    assert t == pytest.approx(20 * env.unwrapped.dt)
    np.testing.assert_allclose(policy.last_state, plan.state(t - t_solve))


# -- costs it could never solve -----------------------------------------------------------
HOVER_BAD = [
    ({"cost": {"Q": [-1.0] + [1.0] * 11}}, "cost.Q", ">= 0"),
    ({"cost": {"Q": [np.nan] + [1.0] * 11}}, "cost.Q", "finite"),
    ({"cost": {"Q": [np.inf] + [1.0] * 11}}, "cost.Q", "finite"),
    ({"cost": {"Q": [1e300] + [1.0] * 11}}, "cost.Q", "<= 1e+09"),
    ({"cost": {"R": [0.0] * 6}}, "cost.R", "> 0"),
    ({"cost": {"R": [-1.0] * 6}}, "cost.R", "> 0"),
    ({"cost": {"R": [np.nan] * 6}}, "cost.R", "finite"),
    ({"cost": {"Q_lqr": [0.0] * 12}}, "cost.Q_lqr", "> 0"),
    ({"cost": {"Q_lqr": [np.inf] * 12}}, "cost.Q_lqr", "finite"),
    ({"solver": {"predict_lag": 1e9}}, "solver.predict_lag", "solver.horizon"),
    ({"solver": {"predict_lag": np.nan}}, "solver.predict_lag", "finite"),
    ({"solver": {"predict_lag": -0.1}}, "solver.predict_lag", ">= 0"),
    ({"solver": {"horizon": -1.0}}, "solver.horizon", "> 0"),
    ({"solver": {"horizon": 0.0}}, "solver.horizon", "> 0"),
    ({"solver": {"horizon": 0.004}}, "solver.horizon", "at least one solver.dt"),
    ({"solver": {"horizon": 1e9}}, "solver.horizon", "1000 nodes"),
    ({"solver": {"dt": 0.0}}, "solver.dt", ">= 1e-05"),
    ({"solver": {"dt": 1e-320}}, "solver.dt", ">= 1e-05"),
    ({"solver": {"dt": np.inf}}, "solver.dt", "finite"),
    ({"solver": {"tolerance": np.nan}}, "solver.tolerance", "finite"),
    ({"solver": {"tolerance": -1.0}}, "solver.tolerance", ">= 0"),
    ({"solver": {"max_iterations": 0}}, "solver.max_iterations", ">= 1"),
    ({"solver": {"max_iterations": 10**6}}, "solver.max_iterations", "<= 10"),
    ({"solver": {"max_iterations": 2.5}}, "solver.max_iterations", "whole number"),
    ({"solver": {"substeps": 0}}, "solver.substeps", ">= 1"),
    ({"solver": {"substeps": 1000}}, "solver.substeps", "<= 20"),
    ({"solver": {"substeps": 20, "horizon": 3.0}}, "solver.substeps", "2000 integrator steps"),
    ({"solver": {"resolve_every": 10**6}}, "solver.resolve_every", "solver.horizon"),
    ({"solver": {"method": "newton"}}, "solver.method", "'ilqr', 'gnms'"),
    ({"solver": {"dt": -0.01}}, "solver.dt", ">= 1e-05"),
]


@pytest.mark.parametrize(("cost", "key", "bound"), HOVER_BAD)
def test_costs_it_could_never_solve_are_refused_naming_key_and_bound(cost, key, bound):
    with pytest.raises(ValueError, match=re.escape(key)) as e:
        MPCPolicy("nocgym/Hexrotor-Hover-v0", cost=cost)
    assert bound in str(e.value)


@pytest.mark.parametrize(
    ("env_id", "cost", "key", "bound"),
    [
        ("nocgym/HyQ-Stand-v0", {"cost": {"H": [-1.0] * 36}}, "cost.H", ">= 0"),
        ("nocgym/HyQ-Stand-v0", {"cost": {"H": [np.nan] * 36}}, "cost.H", "finite"),
        ("nocgym/HyQ-Stand-v0", {"solver": {"threads": 0}}, "solver.threads", ">= 1"),
        ("nocgym/HyQ-Stand-v0", {"task": {"ground_filter": 0.0}}, "task.ground_filter", "> 0"),
        ("nocgym/HyQ-Stand-v0", {"task": {"torque_share": 2.0}}, "task.torque_share", "<= 1"),
        ("nocgym/HyQ-Trot-v0", {"task": {"apex_spread": -1.0}}, "task.apex_spread", "> 0"),
        ("nocgym/HyQ-Trot-v0", {"task": {"apex_weight": np.inf}}, "task.apex_weight", "finite"),
        ("nocgym/Hexrotor-Window-v0", {"task": {"speed": 0.0}}, "task.speed", "> 0"),
        ("nocgym/Hexrotor-GoTo-v0", {"task": {"spread": np.nan}}, "task.spread", "finite"),
    ],
)
def test_other_cost_keys_are_refused_naming_key_and_bound(env_id, cost, key, bound):
    env = gym.make(env_id, action_mode="pd_ff") if "HyQ" in env_id else gym.make(env_id)
    with pytest.raises(ValueError, match=re.escape(key)) as e:
        MPCPolicy(env, cost=cost)
    assert bound in str(e.value)
    env.close()


def test_a_method_override_is_validated_too():
    with pytest.raises(ValueError, match=re.escape("method 'newton'")):
        MPCPolicy("nocgym/Hexrotor-Hover-v0", method="newton")


def test_every_published_cost_file_is_within_the_bounds():
    for path in sorted(mpc_config.COSTS.glob("*.toml")):
        mpc_config.load_cost(path.stem)  # validated on load


def test_ocp_prediction_is_bounded_by_the_horizon():
    policy = MPCPolicy("nocgym/Hexrotor-Hover-v0")
    ocp: OptimalControlProblem = policy.ocp
    x = np.zeros(policy.task.model.nx)  # with the rotor lag states
    with pytest.raises(ValueError, match=r"duration.*\[0, 1\.5\]"):
        ocp.predict(x, 1e9)
    with pytest.raises(ValueError, match="duration"):
        ocp.predict(x, float("nan"))
    assert np.isfinite(ocp.predict(x, 1.5)).all()


# -- the time of one call -----------------------------------------------------------------
def worst_cost(policy_env: str) -> dict:
    """The accepted parameters that make one update cost the most: the most nodes and
    integrator steps, every iteration run (zero tolerance), the longest prediction."""
    steps, nodes = mpc_config.MAX_STEPS, mpc_config.MAX_NODES
    del policy_env
    dt = 0.01
    return {
        "solver": {
            "dt": dt,
            "horizon": nodes * dt,
            "substeps": steps // nodes,
            "max_iterations": mpc_config.MAX_ITERATIONS,
            "tolerance": 0.0,
            "predict_lag": nodes * dt,
        }
    }


@pytest.mark.parametrize("env_id", ["nocgym/Hexrotor-Hover-v0", "nocgym/Ballbot-Balance-v0"])
def test_act_with_the_worst_accepted_parameters_returns(env_id):
    # A hang check, not a performance target: the bound is generous.
    env = gym.make(env_id)
    policy = MPCPolicy(env, cost=worst_cost(env_id))
    obs, _ = env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(2 * policy.resolve_every):  # the first update and a warm-started one
        action = policy.act(obs)
        obs, *_ = env.step(action)
    assert time.perf_counter() - start < 60.0
    assert np.isfinite(action).all()
    assert all(s.iterations <= mpc_config.MAX_ITERATIONS for s in policy.solves)
