"""The ballbot envs and their LQR: contract, seeding, physics, estimator, tasks, metrics."""

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import nocgym
from nocgym.controllers.ballbot import BallbotLQR, linearize_upright
from nocgym.envs.ballbot import (
    BALL_INERTIA,
    BALL_RADIUS,
    BODY_MASS,
    FALL_TILT,
    WHEEL_RADIUS,
    WHEEL_TORQUE_LIMIT,
    BallbotEnv,
    build_mjcf,
    wheel_geometry,
)

IDS = ("nocgym/Ballbot-Balance-v0", "nocgym/Ballbot-GoTo-v0", "nocgym/Ballbot-Joystick-v0")


def run(env, policy, seed, options=None):
    """One episode; returns the last info and the observations."""
    obs, _ = env.reset(seed=seed, options=options)
    if policy is not None:
        policy.reset()
    observations = [obs]
    while True:
        action = policy.act(obs) if policy is not None else np.zeros(3)
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        if terminated or truncated:
            return info, np.array(observations)


def true_attitude(quat):
    w, x, y, z = quat
    return np.array(
        [
            math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            math.asin(2 * (w * y - z * x)),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
        ]
    )


# -- contract ---------------------------------------------------------------------------
def test_registrations_follow_the_documented_durations():
    for env_id, seconds in zip(IDS, (20.0, 10.0, 30.0), strict=True):
        reg = nocgym.ENVS[env_id]
        env = gym.make(env_id)
        assert reg.max_episode_steps == round(seconds / 0.005)
        assert env.unwrapped.duration == seconds
        assert isinstance(reg.reference_policy(env), BallbotLQR)
        env.close()
    assert gym.make(IDS[1]).unwrapped.profile.pushes == ()  # GoTo is undisturbed
    assert gym.make(IDS[0]).unwrapped.profile.pushes != ()


def test_timing_and_action_space():
    env = BallbotEnv(action_units="physical")
    assert env.physics_dt == pytest.approx(1e-3)
    assert env.dt == pytest.approx(5e-3)
    assert env.decimation == 5
    np.testing.assert_array_equal(env.action_space.high, np.full(3, WHEEL_TORQUE_LIMIT))
    np.testing.assert_array_equal(env.action_space.low, np.full(3, -WHEEL_TORQUE_LIMIT))


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="unknown task"):
        BallbotEnv(action_units="physical", task="dance")
    with pytest.raises(ValueError, match="action_mode"):
        BallbotEnv(action_units="physical", action_mode="position")
    with pytest.raises(ValueError, match="duration"):
        BallbotEnv(action_units="physical", duration=-1.0)
    with pytest.raises(ValueError, match="unknown profile"):
        BallbotEnv(action_units="physical", profile="lunar")
    with pytest.raises(ValueError, match=r"unknown sensor.*gyroscope"):
        BallbotEnv(
            profile={"sensors": {"gyroscope": {"noise_density": 1e-3}}}, action_units="physical"
        )
    env = BallbotEnv(action_units="physical")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expects shape \(3,\)"):
        env.step(np.zeros(2))


# -- physics ----------------------------------------------------------------------------
def test_wheel_geometry_matches_the_documented_layout():
    normals, axes, torque_map = wheel_geometry()
    np.testing.assert_allclose(normals[:, 2], math.cos(math.radians(45)))
    azimuths = np.degrees(np.arctan2(normals[:, 1], normals[:, 0])) % 360
    np.testing.assert_allclose(azimuths, [0, 120, 240], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0)
    np.testing.assert_allclose(np.sum(axes * normals, axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(torque_map, BALL_RADIUS / WHEEL_RADIUS * axes.T)
    # The actuators apply exactly this map on the body-on-ball joint.
    m = BallbotEnv(action_units="physical").model
    np.testing.assert_allclose(m.actuator_gear[:, :3], torque_map.T)


@pytest.mark.parametrize("wheel", [0, 1, 2])
def test_wheel_torque_turns_the_ball_by_the_mapped_torque(wheel):
    """In free fall, wheel i's torque accelerates the ball by -(r_b / r_w) u_i tau / I."""
    m = mujoco.MjModel.from_xml_string(build_mjcf())
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    d.qpos[2] = 1.0  # off the floor: no contact
    tau = 2.0
    d.ctrl[wheel] = tau
    mujoco.mj_forward(m, d)
    _, axes, torque_map = wheel_geometry()
    # The joint is at the ball centre, so only the wheel torque turns the ball.
    expected = -(BALL_RADIUS / WHEEL_RADIUS) * axes[wheel] * tau / BALL_INERTIA
    np.testing.assert_allclose(d.qacc[3:6], expected, rtol=1e-9)
    np.testing.assert_allclose(d.qfrc_actuator[6:9], torque_map[:, wheel] * tau, rtol=1e-12)


def test_equal_wheel_torques_spin_the_body_counter_clockwise():
    m = mujoco.MjModel.from_xml_string(build_mjcf())
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    d.qpos[2] = 1.0
    d.ctrl[:] = 1.0
    mujoco.mj_forward(m, d)
    spin = d.qacc[6:9] + d.qacc[3:6]  # body angular acceleration, world = body frame
    assert spin[2] > 0 and abs(spin[0]) < 1e-9 and abs(spin[1]) < 1e-9


def test_ball_torque_rolls_the_ball_without_slip_and_wheel_speeds_follow():
    env = BallbotEnv(action_units="physical", profile="ideal", initial_tilt=0.0)
    env.reset(seed=0)
    _, _, torque_map = wheel_geometry()
    tau = -np.linalg.solve(torque_map, [0.0, 2.0, 0.0])  # ball torque about +y
    for _ in range(40):
        obs, _, _, _, info = env.step(tau)
    d = env.data
    vx, vy = info["true_state"]["ball_velocity"]
    w_ball = d.xmat[1].reshape(3, 3) @ d.qvel[3:6]
    assert vx > 0.05 and abs(vy) < 1e-6
    assert vx == pytest.approx(BALL_RADIUS * w_ball[1], rel=2e-3)  # rolling, no slip
    assert true_attitude(info["true_state"]["body_quat"])[1] < 0  # body leans back first
    # Encoders: wheel speeds = torque_map.T @ (w_body - w_ball) in the body frame.
    v_body, v_ball = np.zeros(6), np.zeros(6)
    mujoco.mj_objectVelocity(env.model, d, mujoco.mjtObj.mjOBJ_BODY, 2, v_body, 1)
    mujoco.mj_objectVelocity(env.model, d, mujoco.mjtObj.mjOBJ_BODY, 1, v_ball, 0)
    rel = v_body[:3] - d.xmat[2].reshape(3, 3).T @ v_ball[:3]
    np.testing.assert_allclose(env.obs_layout.decode(obs)["wheel_speed"], torque_map.T @ rel)


def test_without_torque_the_ballbot_falls_within_seconds():
    env = BallbotEnv(action_units="physical", profile="nominal")
    info, _ = run(env, None, seed=3)
    assert info["time"] < 3.0
    assert info["tilt"] > FALL_TILT
    assert info["outcome"]["falls"] == 1 and info["failure"] == "fell" and not info["is_success"]


def test_lqr_model_has_the_pendulum_modes_and_a_stable_closed_loop():
    env = BallbotEnv(action_units="physical")
    a, b = linearize_upright(env.nominal_model())
    assert a.shape == (15, 15) and b.shape == (15, 3)
    magnitudes = np.abs(np.linalg.eigvals(a))
    assert np.sum(magnitudes > 1 + 1e-4) == 2  # the body falls about x and about y
    assert np.abs(np.linalg.eigvals(BallbotLQR.from_env(env).closed_loop)).max() < 1.0


def test_reference_controller_balances_30_s_under_pushes():
    env = BallbotEnv(action_units="physical", task="balance", duration=30.0)
    info, _ = run(env, BallbotLQR.from_env(env), seed=11)
    assert len(env.pushes) >= 5
    assert all(20.0 <= np.linalg.norm(w[:3]) <= 60.0 for *_, w in env.pushes)
    outcome = info["outcome"]
    assert outcome["episode_time"] == pytest.approx(30.0)
    assert outcome["falls"] == 0 and info["is_success"]
    assert outcome["max_tilt"] < math.radians(10)


def test_reference_controller_balance_success_rate():
    """>= 90 % success; over 20 seeds (0-19) it is 100 % (see the report command)."""
    env = BallbotEnv(action_units="physical", task="balance")
    policy = BallbotLQR.from_env(env)
    wins = [run(env, policy, seed)[0]["is_success"] for seed in range(10)]
    assert np.mean(wins) >= 0.9


def test_reference_controller_reaches_goto_goals():
    env = BallbotEnv(action_units="physical", task="goto")
    policy = BallbotLQR.from_env(env)
    for seed in range(3):
        info, obs = run(env, policy, seed)
        assert info["is_success"], info
        assert info["outcome"]["final_position_error"] <= 0.1
        assert abs(info["outcome"]["final_yaw_error"]) <= 0.15
        goal = env.obs_layout.decode(obs[0])["goal"]
        assert 0.5 <= np.hypot(*goal[:2]) <= 1.5


def test_reference_controller_follows_the_joystick():
    env = BallbotEnv(action_units="physical", task="joystick")
    info, _ = run(env, BallbotLQR.from_env(env), seed=1)
    assert info["is_success"] and info["outcome"]["falls"] == 0
    assert info["outcome"]["tracking_rmse"] <= 0.4
    assert info["outcome"]["task_error"] == info["outcome"]["tracking_rmse"]


# -- estimator and observation -------------------------------------------------------------
def test_onboard_estimates_track_the_truth_while_driving():
    env = BallbotEnv(action_units="physical", task="goto", profile="nominal")
    policy = BallbotLQR.from_env(env)
    obs, _ = env.reset(seed=2)
    blocks = env.obs_layout.decode(obs)
    np.testing.assert_array_equal(blocks["ball_position"], 0.0)
    for _ in range(800):
        obs, _, _, _, info = env.step(policy.act(obs))
        blocks = env.obs_layout.decode(obs)
        truth = true_attitude(info["true_state"]["body_quat"])
        assert np.abs(blocks["attitude"][:2] - truth[:2]).max() < math.radians(2.0)
        assert abs(blocks["attitude"][2] - truth[2]) < 0.02
        position = np.array(info["true_state"]["ball_position"])
        assert np.abs(blocks["ball_position"] - position).max() < 0.02
    assert np.hypot(*position) > 0.4  # it did drive


def test_encoder_speeds_are_quantized_and_the_imu_is_noisy():
    env = BallbotEnv(action_units="physical", profile="nominal")
    policy = BallbotLQR.from_env(env)
    obs, _ = env.reset(seed=0)
    gyro_errors = []
    for _ in range(200):
        obs, *_ = env.step(policy.act(obs))
        blocks = env.obs_layout.decode(obs)
        # Differenced counts: whole encoder counts per 5 ms control period.
        counts = blocks["wheel_speed"] * 0.005 / (2 * np.pi / 53248)
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
        gyro_errors.append(blocks["gyro"] - env.data.sensordata[:3])
    assert 0 < np.std(gyro_errors) < 0.02
    ideal = BallbotEnv(action_units="physical", profile="ideal")
    obs, _ = ideal.reset(seed=0)
    obs, *_ = ideal.step(np.ones(3))
    np.testing.assert_array_equal(
        ideal.obs_layout.decode(obs)["gyro"], ideal.data.sensordata[:3].astype(np.float32)
    )


def test_layout_names_units_and_goal_blocks():
    env = BallbotEnv(action_units="physical", task="goto")
    layout = env.obs_layout
    assert layout.size == env.observation_space.shape[0] == 22
    assert all(block.unit and block.frame for block in layout)
    obs, _ = env.reset(seed=5, options={"goal": (0.7, -0.2, 1.0)})
    blocks = layout.decode(obs)
    np.testing.assert_array_equal(blocks["goal"], np.float32([0.7, -0.2, 1.0]))
    np.testing.assert_array_equal(blocks["goal_velocity"], 0.0)


def test_joystick_goal_ramps_and_steps_within_reach():
    env = BallbotEnv(action_units="physical", task="joystick")
    _, obs = run(env, BallbotLQR.from_env(env), seed=4)
    goal = env.obs_layout.decode(obs)["goal"]
    rate = env.obs_layout.decode(obs)["goal_velocity"]
    jumps = np.hypot(*np.diff(goal[:, :2], axis=0).T)
    assert np.any(jumps > 0.05)  # steps
    assert np.any(np.hypot(rate[:, 0], rate[:, 1]) > 0.1)  # ramps
    assert np.hypot(goal[:, 0], goal[:, 1]).max() < 2.0
    # Within a ramp the goal moves at its reported rate.
    steady = np.all(rate[1:] == rate[:-1], axis=1)
    ramp = steady & (jumps < 0.05) & (np.hypot(rate[1:, 0], rate[1:, 1]) > 0.1)
    assert ramp.sum() > 100
    # float32 goals: differences of positions near 1 m carry about 1e-7 m of rounding.
    np.testing.assert_allclose(
        jumps[ramp], np.hypot(*rate[1:][ramp, :2].T) * env.dt, rtol=1e-6, atol=3e-7
    )


# -- rewards, metrics, verdicts ------------------------------------------------------------
def test_reward_is_the_sum_of_its_terms():
    env = BallbotEnv(action_units="physical", task="goto")
    policy = BallbotLQR.from_env(env)
    obs, _ = env.reset(seed=3)
    for _ in range(100):
        obs, reward, _, _, info = env.step(policy.act(obs))
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert len(terms) == 5
        assert reward == pytest.approx(sum(terms.values()))
        assert terms["reward_alive"] == pytest.approx(env.dt)
        assert 0 < terms["reward_position"] <= env.dt  # bounded, paid for nearness
        assert all(v <= 0 for k, v in terms.items() if k not in ("reward_alive", "reward_position"))


def test_position_reward_falls_with_the_distance_to_the_goal():
    """The bounded position term: full on the goal, about half at the success radius (the
    fine term spent, the coarse one nearly whole), 0.1 x 1/2 two metres out."""
    env = BallbotEnv(action_units="physical", task="balance")
    env.reset(seed=0)
    rates = []
    for d in (0.0, env.task.goal_radius, 2.0):
        env.unwrapped._qpos[0] = d  # the ball's x, the goal at the origin
        rates.append(env._reward_terms(np.zeros(3))["reward_position"] / env.dt)
    assert rates[0] == pytest.approx(1.0)
    assert 0.5 < rates[1] < 0.6
    assert rates[2] == pytest.approx(0.05, abs=0.01)


def test_final_step_reports_the_episode():
    env = BallbotEnv(action_units="physical", task="balance", duration=2.0)
    info, _ = run(env, BallbotLQR.from_env(env), seed=0)
    for key in (
        "is_success",
        "failure",
        "falls",
        "tracking_rmse",
        "final_position_error",
        "final_yaw_error",
        "max_tilt",
        "energy",
        "episode_time",
    ):
        assert key in info["outcome"]
        # The episode's summary is in the outcome only; its verdict is also on top.
        assert (key in info) == (key in ("is_success", "failure")), key
    outcome = info["outcome"]
    assert info["is_success"] and info["failure"] == "" and outcome["falls"] == 0
    assert outcome["energy"] > 0 and outcome["episode_time"] == pytest.approx(2.0)
    assert outcome["task_error_metric"] == "tracking_rmse"
    # A GoTo the robot never gets to is a timeout.
    goto = BallbotEnv(action_units="physical", task="goto", duration=1.0)
    info, _ = run(goto, BallbotLQR.from_env(goto), seed=0, options={"goal": (1.5, 0.0, 0.0)})
    assert not info["is_success"] and info["failure"] == "timeout"
    # A balance goal the robot cannot get to in time: far from the goal.
    far = BallbotEnv(action_units="physical", task="balance", duration=1.0, pushes=False)
    info, _ = run(far, BallbotLQR.from_env(far), seed=0, options={"goal": (1.0, 0.0, 0.0)})
    assert not info["is_success"] and info["failure"] == "far_from_goal"
    assert info["outcome"]["falls"] == 0 and info["outcome"]["final_position_error"] > 0.2


def test_pushes_leave_the_end_of_the_episode_quiet_and_can_be_removed():
    env = BallbotEnv(action_units="physical", task="balance")
    env.reset(seed=0)
    assert env.pushes and max(start for start, *_ in env.pushes) < env.duration - 5.0
    env = BallbotEnv(action_units="physical", task="balance", pushes=False)
    env.reset(seed=0)
    assert env.pushes == []


def test_nominal_model_is_the_spec_sheet():
    env = BallbotEnv(action_units="physical", profile="harsh")
    spec = env.nominal_model()
    env.reset(seed=1)
    assert env.randomized["mass"] != 1.0
    assert env.nominal_model() == spec  # randomization does not leak
    assert spec.body_mass == BODY_MASS and spec.torque_limit == WHEEL_TORQUE_LIMIT
    assert spec.control_dt == pytest.approx(0.005) and spec.physics_dt == pytest.approx(0.001)
    np.testing.assert_allclose(np.array(spec.torque_map), wheel_geometry()[2])
    m = mujoco.MjModel.from_xml_string(spec.mjcf)
    body = m.body("body").id
    assert m.body_mass[body] == pytest.approx(spec.body_mass)
    np.testing.assert_allclose(m.body_ipos[body], [0, 0, spec.body_com_height])
    np.testing.assert_allclose(m.body_inertia[body], spec.body_inertia)
    assert spec.actuator["type"] == "first_order"


def test_rgb_array_rendering_shows_the_goal_and_pushes():
    env = BallbotEnv(
        task="goto", render_mode="rgb_array", width=160, height=120, action_units="physical"
    )
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 0
    goal_geoms = [env.model.geom(n).id for n in ("goal", "goal_heading", "goal_flag")]
    env.model.geom_rgba[goal_geoms, 3] = 0.0
    assert not np.array_equal(env.render(), frame)  # the goal marker is in view
    env.close()
    pushed = BallbotEnv(
        task="balance", render_mode="rgb_array", width=160, height=120, action_units="physical"
    )
    pushed.reset(seed=0)
    start = pushed.pushes[0][0]
    while pushed.time < start - 1e-9:
        pushed.step(np.zeros(3))
    pushed.step(np.zeros(3))  # a push is under way: its arrow is drawn
    with_arrow = pushed.render()
    pushed.model.geom_rgba[[pushed.model.geom(n).id for n in ("push", "push_head")], 3] = 0.0
    assert not np.array_equal(pushed.render(), with_arrow)  # same state, arrow hidden
    pushed.close()
