"""The Firefly hexrotor envs: contract, physics, sensors, task reports, reference control."""

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import nocgym
from nocgym.controllers.hexrotor import HexrotorCascade
from nocgym.envs.hexrotor import (
    ARM_LENGTH,
    HORIZONTAL_WINDOW,
    K_M,
    K_N,
    MASS,
    TILTED_WINDOW,
    HexrotorEnv,
)

IDS = sorted(  # the ids of the hexrotor module (the fiducial variant has its own tests)
    env_id
    for env_id, reg in nocgym.ENVS.items()
    if reg.entry_point.startswith("nocgym.envs.hexrotor:")
)
HOVER = math.sqrt(MASS * 9.81 / (6 * K_N))


def fly(env, policy, seed=0, options=None, steps=None):
    """Runs an episode; returns the observations and the infos of every step."""
    obs, info = env.reset(seed=seed, options=options)
    observations, infos = [obs], [info]
    for _ in range(steps or 10**6):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        observations.append(obs)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(observations), infos


def reference(env):
    ctrl = HexrotorCascade.from_env(env)
    return ctrl.act


def test_the_four_ids_are_registered_with_their_documented_durations():
    assert IDS == [
        "nocgym/Hexrotor-GoTo-v0",
        "nocgym/Hexrotor-Hover-v0",
        "nocgym/Hexrotor-TwoWindow-v0",
        "nocgym/Hexrotor-Window-v0",
    ]
    for env_id in IDS:
        env = gym.make(env_id)
        u = env.unwrapped
        assert nocgym.ENVS[env_id].max_episode_steps * u.dt == pytest.approx(u.episode_seconds)
        assert nocgym.ENVS[env_id].reference == "nocgym.controllers.hexrotor:HexrotorCascade"
        assert u.action_space.shape == (6,)
        np.testing.assert_array_equal(u.action_scaling.low, 0.0)
        np.testing.assert_array_equal(u.action_scaling.high, 838.0)
        assert (u.dt, u.physics_dt) == (pytest.approx(0.01), pytest.approx(0.001))


# -- physics ---------------------------------------------------------------------------------
def test_hover_speed_holds_the_vehicle_in_place():
    env = HexrotorEnv(action_units="physical", profile="ideal")
    _, info = env.reset(seed=0)
    start = info["true_state"]["position"]
    for _ in range(200):
        _, _, terminated, _, info = env.step(np.full(6, HOVER))
    assert not terminated
    assert np.linalg.norm(info["true_state"]["position"] - start) < 0.01
    assert np.abs(info["true_state"]["angular_velocity"]).max() < 1e-6


def _moment(delta_thrust):
    """Body moment of rotor thrust changes, from the Firefly's geometry and spins alone."""
    m = np.zeros(3)
    for i, df in enumerate(delta_thrust):
        a = math.radians(30 + 60 * i)
        spin = 1 if i % 2 == 0 else -1  # rotors 1, 3, 5 turn counter-clockwise
        r = ARM_LENGTH * np.array([math.cos(a), math.sin(a), 0.0])
        m += np.cross(r, [0.0, 0.0, df])
        m[2] -= spin * K_M * df  # the drag moment opposes the spin
    return m


@pytest.mark.parametrize(
    ("name", "signs", "axis", "sign"),
    [
        ("roll: left rotors up", [1, 1, 1, -1, -1, -1], 0, 1),
        ("pitch: rear rotors up", [-1, 0, 1, 1, 0, -1], 1, 1),
        ("yaw: counter-clockwise rotors up", [1, -1, 1, -1, 1, -1], 2, -1),
    ],
)
def test_unequal_rotor_speeds_turn_the_vehicle_as_the_geometry_says(name, signs, axis, sign):
    env = HexrotorEnv(action_units="physical", profile="ideal")
    env.reset(seed=0, options={"start_yaw": 0.0})
    speeds = HOVER + 15.0 * np.array(signs)
    t = 0.05
    for _ in range(round(t / env.dt)):
        _, _, _, _, info = env.step(speeds)
    w = info["true_state"]["angular_velocity"]
    expected = _moment(K_N * (speeds**2 - HOVER**2)) / env.nominal_model().inertia * t
    assert np.sign(expected[axis]) == sign and np.sign(w[axis]) == sign, name
    assert abs(w[axis]) > 5 * np.abs(np.delete(w, axis)).max(), name
    np.testing.assert_allclose(w, expected, rtol=0.02, atol=2e-3)


def test_the_allocation_is_the_wrench_mujoco_applies():
    env = HexrotorEnv(action_units="physical", profile="ideal")
    env.reset(seed=0, options={"start_yaw": 0.0})
    model = env.nominal_model()
    speeds = HOVER + np.array([30.0, -10.0, 5.0, 20.0, -25.0, 0.0])
    env.step(speeds)
    frc = env.data.qfrc_actuator  # free joint: world force, then body torque
    wrench = model.wrench(speeds)
    assert frc[2] == pytest.approx(wrench[0], rel=1e-3)  # nearly level after one step
    np.testing.assert_allclose(frc[3:6], wrench[1:], rtol=1e-9, atol=1e-12)
    # Six rotors, four wrench components: the pseudo-inverse gives some speeds that make it.
    np.testing.assert_allclose(model.wrench(model.rotor_speeds(wrench)), wrench, atol=1e-9)
    np.testing.assert_allclose(model.allocation @ model.allocation_pinv, np.eye(4), atol=1e-12)
    assert model.hover_speed == pytest.approx(HOVER)
    np.testing.assert_allclose(model.wrench(np.full(6, HOVER)), [MASS * 9.81, 0, 0, 0], atol=1e-9)


def test_nominal_model_matches_the_simulated_vehicle_not_its_randomization():
    env = HexrotorEnv(action_units="physical", profile="harsh")
    spec = env.nominal_model()
    body = env.model.body("firefly").id
    assert env.model.body_subtreemass[body] == pytest.approx(spec.mass)
    masses = set()
    for seed in range(3):
        env.reset(seed=seed)
        masses.add(round(float(env.model.body_subtreemass[body]), 9))
        assert env.nominal_model() == spec
    assert len(masses) == 3 and spec.mass == MASS
    nominal = HexrotorEnv(action_units="physical").nominal_model()
    assert (nominal.tau_rise, nominal.tau_fall) == (0.025, 0.025)
    assert nominal.mocap_latency == pytest.approx(0.015)
    assert (nominal.mocap_rate, nominal.gyro_rate, nominal.control_dt) == (100.0, 200.0, 0.01)
    # Composite inertia about the CoM, from MuJoCo's mass matrix at the body origin.
    env = HexrotorEnv(action_units="physical", profile="ideal")
    env.reset(seed=0, options={"start_yaw": 0.0})
    full = np.zeros((6, 6))
    mujoco.mj_fullM(env.model, env.data, full)
    c = env.data.subtree_com[body] - env.data.xpos[body]
    about_com = full[3:, 3:] - MASS * (c @ c * np.eye(3) - np.outer(c, c))
    np.testing.assert_allclose(np.diag(about_com), spec.inertia, rtol=1e-9)


def test_episodes_start_in_hover_with_the_rotors_spun_up():
    env = HexrotorEnv(action_units="physical", profile="nominal")
    obs, info = env.reset(seed=1, options={"start_position": [0.2, -0.1, 1.2]})
    state = info["true_state"]
    np.testing.assert_allclose(state["rotor_speed"], HOVER, rtol=2e-3)
    np.testing.assert_allclose(state["position"], [0.2, -0.1, 1.2], atol=1e-12)
    np.testing.assert_array_equal(state["velocity"], 0.0)
    assert obs[env.obs_layout["time"].slice] == 0.0
    np.testing.assert_allclose(obs[env.obs_layout["position"].slice], state["position"], atol=6e-3)


# -- sensors ----------------------------------------------------------------------------------
def test_a_motion_capture_frame_is_delayed_and_lost_as_a_whole():
    frame = {"rate": 100.0, "delay": [0.01, 0.02], "dropout": 0.2}
    quat = {"rate": 100.0, "frame_with": "mocap_position"}
    profile = {"extends": "ideal", "sensors": {"mocap_position": frame, "mocap_quat": quat}}
    env = HexrotorEnv(action_units="physical", profile=profile)
    layout = env.obs_layout
    lags = set()
    for seed in range(4):
        rng = np.random.default_rng(seed)
        obs, infos = fly(env, lambda o, r=rng: HOVER + r.uniform(-40, 40, 6), seed, steps=80)
        truth = [i["true_state"] for i in infos]
        episode_lags = set()
        for k in range(1, len(obs)):
            p, q = obs[k][layout["position"].slice], obs[k][layout["quat"].slice]
            j = next(
                j for j in range(k, -1, -1) if np.array_equal(np.float32(truth[j]["position"]), p)
            )
            np.testing.assert_allclose(q, truth[j]["quat"], atol=1e-7)  # the same frame
            stale = np.array_equal(obs[k][:7], obs[k - 1][:7])
            if not stale:
                episode_lags.add(k - j)
        assert len(episode_lags) == 1  # one latency per episode
        lags |= episode_lags
        dropped = env.dropped_samples
        assert dropped["mocap_position[0]"] == dropped["mocap_quat[3]"] > 0
    assert lags <= {1, 2}  # control steps: 10-20 ms of latency on 100 Hz frames


def test_observed_quaternion_is_normalised_and_noisy():
    env = HexrotorEnv(action_units="physical", profile="nominal")
    obs, infos = fly(env, lambda o: np.full(6, HOVER), steps=100)
    q = obs[:, env.obs_layout["quat"].slice]
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    true_q = np.array([i["true_state"]["quat"] for i in infos])
    angle = 2 * np.arccos(np.clip(np.abs(np.sum(q[3:] * true_q[:-3], axis=1)), 0, 1))
    assert 0.002 < np.median(angle) < 0.03  # about 0.5 deg per axis


def test_mocap_sensors_must_share_their_frame_settings():
    with pytest.raises(ValueError, match="takes its delay and dropout from 'mocap_position'"):
        HexrotorEnv(
            action_units="physical",
            profile={"extends": "nominal", "sensors": {"mocap_quat": {"delay": 0.005}}},
        )
    with pytest.raises(ValueError, match="not its rate"):
        HexrotorEnv(
            action_units="physical",
            profile={"extends": "nominal", "sensors": {"mocap_quat": {"rate": 50.0}}},
        )


def test_observation_layout_has_units_and_task_blocks():
    for env_id in IDS:
        u = gym.make(env_id).unwrapped
        assert u.obs_layout.size == u.observation_space.shape[0]
        assert all(block.unit for block in u.obs_layout)
        assert u.obs_layout.names()[:4] == ["position", "quat", "gyro", "time"]
    u = gym.make("nocgym/Hexrotor-Window-v0").unwrapped
    obs, _ = u.reset(seed=0)
    blocks = u.obs_layout.decode(obs)
    np.testing.assert_allclose(blocks["window_position"], TILTED_WINDOW.centre)
    np.testing.assert_allclose(blocks["window_quat"], TILTED_WINDOW.quat)
    np.testing.assert_allclose(blocks["window_size"], [0.85, 0.4])
    assert blocks["pass_time"][0] == u.task.pass_time


# -- rewards and reports -----------------------------------------------------------------------
@pytest.mark.parametrize("env_id", IDS)
def test_reward_is_the_sum_of_its_terms(env_id):
    env = gym.make(env_id)
    ctrl = HexrotorCascade.from_env(env)
    obs, _ = env.reset(seed=0)
    energy = 0.0
    for _ in range(150):
        obs, reward, terminated, _, info = env.step(ctrl.act(obs))
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert len(terms) >= 3
        assert reward == pytest.approx(sum(terms))
        assert info["energy"] > energy  # rotor shaft work keeps adding up
        energy = info["energy"]
        if terminated:
            break


def test_the_env_truncates_itself_at_its_duration_with_a_summary():
    env = HexrotorEnv("window", action_units="physical", window="left")  # no TimeLimit wrapper
    ctrl = HexrotorCascade.from_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(349):
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
        assert not (terminated or truncated) and "outcome" not in info
    obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
    assert truncated and not terminated and info["time"] == pytest.approx(3.5)
    assert info["is_success"] and info["outcome"]["duration"] == pytest.approx(3.5)
    assert info["outcome"]["position_rms"] > 0 and info["outcome"]["energy"] > 300


def test_zero_thrust_falls_and_reports_the_crash():
    env = gym.make("nocgym/Hexrotor-Hover-v0", action_units="physical")
    _, infos = fly(env, lambda o: np.zeros(6))
    last = infos[-1]
    assert last["failure"] == "crash:floor" and last["contact"] == "floor"
    assert not last["is_success"] and last["reward_crash"] == -10.0
    assert last["outcome"]["collisions"] == 1
    assert all("failure" not in i for i in infos[:-1])


def test_flying_into_the_wall_is_a_wall_collision():
    env = gym.make("nocgym/Hexrotor-Window-v0")
    ctrl = HexrotorCascade.from_env(env)
    aim = env.unwrapped.obs_layout["window_position"].slice

    def into_the_wall(obs):
        told = obs.copy()
        told[aim] = [0.0, -3.0, 0.83]  # a point of the wall, right of the window
        return ctrl.act(told)

    _, infos = fly(env, into_the_wall)
    last = infos[-1]
    assert last["failure"] == "collision:wall" and last["contact"] == "wall"
    assert not last["is_success"] and last["outcome"]["pass"] == {}
    assert abs(last["true_state"]["position"][0]) < 0.4  # at the wall


def test_a_level_pass_hits_the_tilted_frame():
    env = gym.make("nocgym/Hexrotor-Window-v0")
    level = HexrotorCascade.from_env(env, roll_through=False)
    for seed in (0, 1):
        _, infos = fly(env, level.act, seed)
        assert infos[-1]["failure"] == "collision:frame"
        assert infos[-1]["contact"] == "frame" and infos[-1]["outcome"]["pass"] == {}


def test_the_reference_rolls_through_the_tilted_window():
    env = gym.make("nocgym/Hexrotor-Window-v0")
    for seed in (0, 1):
        _, infos = fly(env, reference(env), seed)
        out = infos[-1]["outcome"]
        assert out["is_success"], out["failure"]
        p = out["pass"]
        assert p["window"] == "right" and p["roll"] == pytest.approx(math.radians(-30), abs=0.1)
        assert p["offset_error"] < 0.12 and abs(p["time_error"]) < 0.05


def test_a_pass_reports_position_roll_and_time_errors():
    env = gym.make("nocgym/Hexrotor-Window-v0", window="left")
    _, infos = fly(env, reference(env), seed=2)
    passes = [i["pass"] for i in infos if "pass" in i]
    assert len(passes) == 1
    (p,) = passes
    last = infos[-1]
    assert last["is_success"] and last["failure"] == "" and last["outcome"]["pass"] == p
    assert p["window"] == "left"
    assert p["position"][0] == pytest.approx(0.0)
    u, v = HORIZONTAL_WINDOW.offset(p["position"])
    assert p["offset"] == pytest.approx((u, v)) and p["offset_error"] < 0.08
    assert abs(p["time_error"]) < 0.1 and abs(p["roll_error"]) < 0.1
    assert p["time"] == pytest.approx(env.unwrapped.task.pass_time + p["time_error"])
    assert last["reward_crash"] == 0.0
    step = next(i for i in infos if "pass" in i)
    assert step["reward_pass"] == 5.0 and 0 < step["reward_precision"] <= 5.0


def test_two_windows_switch_the_target_and_the_reference_replans():
    env = gym.make("nocgym/Hexrotor-TwoWindow-v0")
    layout = env.unwrapped.obs_layout
    obs, infos = fly(env, reference(env), options={"target": "right", "switch_time": 0.8})
    index = obs[:, layout["target_index"].start]
    times = obs[:, layout["time"].start]
    assert set(index[times < 0.8 - 1e-9]) == {1.0} and set(index[times > 0.8 - 1e-9]) == {0.0}
    np.testing.assert_allclose(obs[-1, layout["window_position"].slice], HORIZONTAL_WINDOW.centre)
    last = infos[-1]
    assert last["is_success"], last["failure"]
    out = last["outcome"]
    assert (out["initial_target"], out["target"], out["switch_time"]) == ("right", "left", 0.8)
    assert out["pass"]["window"] == "left"


def test_passing_the_other_window_is_a_miss():
    env = gym.make("nocgym/Hexrotor-TwoWindow-v0")
    ctrl = HexrotorCascade.from_env(env)
    aim = env.unwrapped.obs_layout["window_position"].slice

    def wrong_window(obs):
        told = obs.copy()
        told[aim] = HORIZONTAL_WINDOW.centre
        return ctrl.act(told)

    _, infos = fly(env, wrong_window, options={"target": "right", "switch_time": math.inf})
    last = infos[-1]
    assert last["failure"] == "missed_window" and last["pass"]["window"] == "left"


def test_goto_reports_the_waypoint_errors_at_its_time():
    env = gym.make("nocgym/Hexrotor-GoTo-v0")
    obs, infos = fly(env, reference(env))
    layout = env.unwrapped.obs_layout
    t_w = obs[0, layout["waypoint_time"].start]
    (k,) = [k for k, i in enumerate(infos) if "waypoint" in i]
    assert infos[k]["time"] == pytest.approx(t_w)
    assert infos[-1]["outcome"]["waypoint"] == infos[k]["waypoint"]
    assert infos[k]["waypoint"]["position_error"] < 0.1
    assert infos[-1]["is_success"]


# -- reference controller ------------------------------------------------------------------------
def test_reference_holds_a_hover_within_5_cm_rms_in_nominal():
    env = gym.make("nocgym/Hexrotor-Hover-v0", profile="nominal")
    for seed in (0, 1, 2):
        _, infos = fly(env, reference(env), seed)
        assert infos[-1]["is_success"] and len(infos) == 1001
        target = env.unwrapped.task.target_position
        err = [np.linalg.norm(i["true_state"]["position"] - target) for i in infos[1:]]
        assert math.sqrt(np.mean(np.square(err))) < 0.05


def test_reference_copes_with_the_harsh_profile():
    env = gym.make("nocgym/Hexrotor-Hover-v0", profile="harsh")
    _, infos = fly(env, reference(env), seed=0)
    assert infos[-1]["failure"] in ("", "tracking_error")
    assert infos[-1]["outcome"]["position_rms"] < 0.15


# -- model and rendering -------------------------------------------------------------------------
@pytest.mark.parametrize("window", [TILTED_WINDOW, HORIZONTAL_WINDOW])
def test_the_opening_is_free_and_the_frame_and_wall_surround_it(window):
    env = gym.make("nocgym/Hexrotor-TwoWindow-v0").unwrapped
    env.reset(seed=0)
    m, d = env.model, env.data
    u, v = window.axes
    half = np.array(window.size) / 2

    def hit(a, b):
        point = np.array(window.centre) + a * u + b * v + [-1.0, 0, 0]
        geom = np.zeros(1, dtype=np.int32)
        mujoco.mj_ray(m, d, point, np.array([1.0, 0, 0]), None, 1, -1, geom)
        return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, geom[0]) if geom[0] >= 0 else ""

    for a in np.linspace(-0.98, 0.98, 9) * half[0]:
        for b in np.linspace(-0.98, 0.98, 7) * half[1]:
            assert hit(a, b) == ""
    for a, b in [(0, half[1] + 0.02), (half[0] + 0.02, 0), (0, -half[1] - 0.02)]:
        assert hit(a, b).startswith(f"frame_{window.name}")
    for a in np.linspace(-1, 1, 9) * (half[0] + 0.3):
        for b in (-1, 1):
            assert hit(a, b * (half[1] + 0.25)).startswith("wall_")
    for a in (-1, 1):
        assert hit(a * (half[0] + 0.3), 0.0).startswith("wall_")


def test_rgb_array_rendering_shows_the_window():
    env = gym.make("nocgym/Hexrotor-Window-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    orange = (r > 180) & (g > 80) & (g < 170) & (b < 80)  # the window frame
    assert orange.sum() > 50
