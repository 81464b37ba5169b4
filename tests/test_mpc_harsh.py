"""The MPC's hardware options: rotor lag states, disturbance estimate, delay prediction."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import nocgym
from nocgym.controllers import _nmpc
from nocgym.controllers.mpc import MPCPolicy
from nocgym.controllers.mpc.disturbance import (
    AccelerationObserver,
    CommandHistory,
    RotorLag,
    predict_over,
)

gym.register_envs(nocgym)


def _hexrotor():
    env = gym.make("nocgym/Hexrotor-Hover-v0", profile="nominal")
    spec = env.unwrapped.nominal_model()
    rigid = _nmpc.HexrotorModel(
        spec.mass, np.diag(spec.inertia), np.array(spec.allocation), spec.gravity
    )
    return env, spec, rigid


def test_lag_model_is_the_rigid_body_on_lagged_thrusts_with_exact_jacobians():
    env, _, rigid = _hexrotor()
    lag = _nmpc.ActuatorLagModelHexrotor(rigid, np.full(6, 0.035), np.full(6, 0.06))
    assert (lag.nx, lag.nu) == (18, 6)
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0, 0.3, 12), np.full(6, 2.5)])
    u = np.array([3.0, 2.0, 3.0, 2.0, 3.0, 2.0])
    xd = lag.flow(x, u)
    np.testing.assert_allclose(xd[:12], rigid.flow(x[:12], x[12:]))
    # Speeding up with the rise constant, slowing down with the fall one.
    np.testing.assert_allclose(xd[12:], np.where(u > 2.5, (u - 2.5) / 0.035, (u - 2.5) / 0.06))
    A, B = lag.jacobian(x, u)
    lag.finite_differences = True
    A_fd, B_fd = lag.jacobian(x, u)
    np.testing.assert_allclose(A, A_fd, atol=1e-5)
    np.testing.assert_allclose(B, B_fd, atol=1e-5)
    with pytest.raises(ValueError, match="time constants must be > 0"):
        _nmpc.ActuatorLagModelHexrotor(rigid, np.zeros(6), np.full(6, 0.06))
    with pytest.raises(ValueError, match="Hexrotor model"):
        _nmpc.ActuatorLagModelHexrotor(_nmpc.JointModel(1.0), np.ones(6), np.ones(6))
    env.close()


def test_biased_model_adds_its_bias_and_checks_it():
    env, _, rigid = _hexrotor()
    biased = _nmpc.BiasedModelHexrotor(rigid)
    x, u = np.zeros(12), np.full(6, 2.5)
    bias = np.zeros(12)
    bias[6:9] = [0.1, -0.2, -1.5]
    biased.bias = bias
    np.testing.assert_allclose(biased.flow(x, u), rigid.flow(x, u) + bias)
    np.testing.assert_allclose(biased.jacobian(x, u)[0], rigid.jacobian(x, u)[0])
    with pytest.raises(ValueError, match="bias must have 12 entries"):
        biased.bias = np.zeros(3)
    with pytest.raises(ValueError, match="NaN"):
        biased.bias = np.full(12, np.nan)
    env.close()


def test_rotor_lag_follows_the_first_order_step_response():
    lag = RotorLag(0.035, 0.06, 0.001, 0.01, 1.0)
    lag.reset(np.full(6, 500.0))
    cmd = np.array([600.0, 400.0, 600.0, 400.0, 600.0, 400.0])
    for _ in range(5):
        lag.step(cmd)
    t = 0.05
    up = 600 - 100 * math.exp(-t / 0.035)
    down = 400 + 100 * math.exp(-t / 0.06)
    np.testing.assert_allclose(lag.w, [up, down] * 3, rtol=1e-9)
    with pytest.raises(ValueError, match="tau_fall must be > 0"):
        RotorLag(0.03, 0.0, 0.001, 0.01, 1.0)


def test_acceleration_observer_converges_to_a_constant_force():
    dt, d = 0.01, np.array([0.3, -0.2, -1.4])
    obs = AccelerationObserver(3, dt, 0.5, 4.0)
    rng = np.random.default_rng(1)
    v = np.zeros(3)
    for _ in range(400):  # 4 s, eight time constants
        a_model = rng.normal(0, 1, 3)
        v = v + dt * (a_model + d)
        obs.update(v + rng.normal(0, 1e-4, 3), a_model)
    np.testing.assert_allclose(obs.d, d, atol=0.05)
    obs.reset()
    assert not obs.d.any()
    with pytest.raises(ValueError, match="disturbance_time must be > 0"):
        AccelerationObserver(3, dt, 0.0, 1.0)


def test_prediction_over_a_delay_uses_the_commands_in_flight():
    model = _nmpc.JointModel(2.0)
    hist = CommandHistory(2, np.zeros(1))
    hist.push(np.array([4.0]))
    hist.push(np.array([-2.0]))
    x = predict_over(model, np.zeros(2), hist.sent, 0.01, 0.015)
    # 10 ms at +2 m/s^2, then 5 ms at -1 m/s^2.
    v = 2 * 0.01 - 1 * 0.005
    p = 0.5 * 2 * 0.01**2 + 2 * 0.01 * 0.005 - 0.5 * 1 * 0.005**2
    np.testing.assert_allclose(x, [p, v], atol=1e-12)


def test_hardware_options_are_validated_with_their_names():
    env = gym.make("nocgym/Hexrotor-Hover-v0", profile="nominal")
    with pytest.raises(ValueError, match=r"hardware\.actuator_lag"):
        MPCPolicy(env, cost={"solver": {"integrator": "symplectic_euler"},
                             "hardware": {"actuator_lag": True}})
    with pytest.raises(ValueError, match=r"hardware.command_delay must be in \[0, 0.1\]"):
        MPCPolicy(env, cost={"hardware": {"command_delay": 0.5}})
    with pytest.raises(ValueError, match="disturbance_time must be > 0"):
        MPCPolicy(env, cost={"hardware": {"disturbance": True, "disturbance_time": 0.0}})
    env.close()


def _mean_height_error(policy, env, steps=250, seed=3):
    """Mean true height error [m] over the last 100 of ``steps`` control steps."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    target = obs[env.unwrapped.obs_layout["target_position"].slice][2]
    errs = []
    for k in range(steps):
        obs, _, term, _, info = env.step(policy.act(obs))
        assert not term
        if k >= steps - 100:
            errs.append(info["true_state"]["position"][2] - target)
    return float(np.mean(errs))


def test_the_disturbance_estimate_removes_a_payloads_height_offset():
    # 15 % heavier than the spec sheet, no wind: plain MPC sags, the published one holds.
    profile = {"extends": "nominal", "wind": [],
               "randomize": {"mass": [1.15, 1.15], "bodies": ["firefly"]}}
    env = gym.make("nocgym/Hexrotor-Hover-v0", profile=profile)
    plain = MPCPolicy(env, cost={"solver": {"integrator": "symplectic_euler"},
                                 "hardware": {"actuator_lag": False, "disturbance": False}})
    published = MPCPolicy(env)
    sag = _mean_height_error(plain, env)
    held = _mean_height_error(published, env)
    assert sag < -0.01
    assert abs(held) < 0.3 * abs(sag)
    assert published.task.observer.d[2] < -1.0  # about -g * 0.15 / 1.15
    env.close()


def test_a_rotor_lag_faster_than_the_nodes_resolve_is_left_out_of_the_prediction():
    # 2.5 ms rotors against 10 ms RK4 nodes: as lag states, the prediction diverged and
    # every hover crashed; left out, the thrusts act at once and the hover holds.
    fast = {"extends": "nominal", "actuator": {"tau_rise": 0.0025, "tau_fall": 0.0025}}
    env = gym.make("nocgym/Hexrotor-Hover-v0", profile=fast)
    policy = MPCPolicy(env)
    assert not policy.task.lag and policy.task.model.nx == 12
    assert abs(_mean_height_error(policy, env)) < 0.05
    env.close()
    nominal = gym.make("nocgym/Hexrotor-Hover-v0", profile="nominal")  # 25 ms: resolved
    assert MPCPolicy(nominal).task.model.nx == 18
    nominal.close()


def test_a_diverged_real_time_iteration_is_taken_again_from_the_initial_policy():
    # Ballbot-GoTo, harsh, seed 0: GNMS's full step planned through 2 rad of tilt, then
    # 220 rad; every backward sweep failed after it and the ballbot fell at 0.58 s.
    env = gym.make("nocgym/Ballbot-GoTo-v0", profile="harsh")
    policy = MPCPolicy(env, method="gnms")
    obs, _ = env.reset(seed=0)
    policy.reset()
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
    stats = policy.stats()
    assert truncated and not terminated, info
    assert stats["reinitializations"] >= 1 and stats["failures"] == 0
    costs = [s.cost for s in policy.solves if s.ok]
    rise = max(c / max(costs[:i]) for i, c in enumerate(costs) if i)
    assert rise <= 10.0  # no plan costing over ten times the costliest before it acted
    env.close()


def test_the_harsh_benchmark_refuses_an_env_it_does_not_run(capsys):
    from benchmarks.mpc_harsh import main

    with pytest.raises(SystemExit):
        main(["--robots", "anymal", "--envs", "nocgym/ANYmal-Stand-v0", "--out", "unused.json"])
    err = capsys.readouterr().err
    assert "nocgym/ANYmal-Stand-v0" in err and "nocgym/ANYmal-Trot-v0" in err
