"""The joint env through the public Gymnasium interface: contract, seeding, hardware, errors."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import nocgym
from nocgym.envs.joint import MASS, JointEnv, build_mjcf


def rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return np.array(out)


def test_register_envs_namespace():
    gym.register_envs(nocgym)
    assert all(env_id.startswith("nocgym/") for env_id in nocgym.ENVS)
    env = gym.make("nocgym/Joint-v0", profile="starleth")
    assert env.unwrapped.profile.name == "starleth"
    assert nocgym.ENVS["nocgym/Joint-v0"].max_episode_steps == 2000


@pytest.mark.parametrize("profile", ["nominal", "harsh"])
def test_same_seed_same_episode_other_seed_other_episode(profile):
    actions = [np.array([np.sin(0.01 * k)]) * 20 for k in range(400)]
    env = JointEnv(action_units="physical", profile=profile)
    a = rollout(env, actions, seed=7)
    b = rollout(env, actions, seed=7)
    c = rollout(JointEnv(action_units="physical", profile=profile), actions, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_ideal_profile_is_bare_mujoco():
    """With everything off, the env is exactly mj_step with ctrl = action."""
    env = JointEnv(action_units="physical", profile="ideal")
    env.reset(seed=0)
    m = mujoco.MjModel.from_xml_string(build_mjcf())
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for _ in range(200):
        a = rng.uniform(-50, 50, size=1)
        obs, _, _, _, info = env.step(a)
        d.ctrl[:] = a
        mujoco.mj_step(m, d, nstep=env.decimation)
        assert info["true_state"]["position"] == d.qpos[0]
        # The observation is the float32 of the sensors: nothing else in between.
        truth = np.array([d.qpos[0], d.qvel[0], d.actuator_force[0]], dtype=np.float32)
        np.testing.assert_array_equal(obs[:3], truth)


def test_timing_is_exposed_and_checked():
    env = JointEnv(action_units="physical")
    assert env.dt == pytest.approx(1e-3)
    assert env.physics_dt == pytest.approx(1e-4)
    assert env.decimation == 10
    assert env.model.opt.timestep == pytest.approx(1e-4)


def test_reward_is_the_sum_of_its_terms():
    env = JointEnv(action_units="physical")
    env.reset(seed=3)
    for k in range(50):
        _, reward, _, _, info = env.step(np.array([30.0 * np.cos(0.1 * k)]))
        terms = [v for key, v in info.items() if key.startswith("reward_")]
        assert len(terms) == 2
        assert reward == pytest.approx(sum(terms))
        assert 0 < info["reward_tracking"] <= env.task.tracking_weight * env.dt  # bounded, dense
        assert info["reward_effort"] <= 0


def test_observation_layout_decodes_the_observation():
    env = JointEnv(action_units="physical", profile="ideal")
    obs, _ = env.reset(seed=0)
    layout = env.obs_layout
    assert layout.size == env.observation_space.shape[0]
    assert all(block.unit for block in layout)
    blocks = layout.decode(obs)
    assert blocks["target"][0] == np.float32(env.task.targets[0])
    assert blocks["position"][0] == 0.0


def test_out_of_bounds_actions_are_clipped_and_flagged():
    env = JointEnv(action_units="physical", profile="ideal")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1e4]))
    assert info["action_clipped"]
    assert env.applied[-1, 0] == 150.0
    _, _, _, _, info = env.step(np.array([10.0]))
    assert not info["action_clipped"]


def test_actuator_saturation_is_counted():
    env = JointEnv(action_units="physical", profile="nominal")
    env.reset(seed=0)
    saturated = sum(env.step(np.array([150.0]))[4]["saturated_steps"] for _ in range(20))
    assert saturated > 0  # the underdamped loop overshoots the 150 N limit


@pytest.mark.parametrize("bad", [np.array([np.nan]), np.array([np.inf]), [float("-inf")]])
def test_non_finite_actions_raise(bad):
    env = JointEnv(action_units="physical")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or inf at index 0"):
        env.step(bad)


@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros((1, 1)), 3.0])
def test_wrong_action_shapes_raise(bad):
    env = JointEnv(action_units="physical")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape .* expects shape \(1,\)"):
        env.step(bad)


def test_unknown_profile_raises_with_the_choices():
    with pytest.raises(ValueError, match=r"unknown profile 'lunar'.*harsh.*ideal.*nominal"):
        JointEnv(action_units="physical", profile="lunar")


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"actuator": {"type": "second_order", "wn": 800.0, "delay": -0.001}}, "delay min"),
        ({"setpoint_delay": -1.0}, "delay min"),
        ({"actuator": {"wm": 3.0}}, r"unknown key\(s\) \['wm'\]"),
        ({"sensors": {"positon": {"quantum": 1e-6}}}, "unknown sensor.*positon"),
        ({"actuators": {"motor": {}}}, "unknown actuator.*motor"),
        (
            {"extends": "nominal", "sensors": {"velocity": {"finite_difference": "force"}}},
            "defined before",
        ),
        ({"extends": "nowhere"}, "unknown profile 'nowhere'"),
        ({"colour": "red"}, r"unknown key\(s\) \['colour'\]"),
    ],
)
def test_bad_profile_tables_name_the_problem(table, message):
    with pytest.raises(ValueError, match=message):
        JointEnv(action_units="physical", profile=table)


def test_bad_target_schedules_raise():
    env = JointEnv(action_units="physical")
    with pytest.raises(ValueError, match="targets"):
        env.reset(seed=0, options={"targets": [0.1, 3.0]})
    with pytest.raises(ValueError, match="targets"):
        env.reset(seed=0, options={"targets": [np.nan]})


def test_bad_constructor_arguments_raise():
    with pytest.raises(ValueError, match="action_mode"):
        JointEnv(action_units="physical", action_mode="velocity")
    with pytest.raises(ValueError, match="render_mode"):
        JointEnv(action_units="physical", render_mode="human")
    with pytest.raises(ValueError, match="step_size"):
        JointEnv(action_units="physical", step_size=2.0)


def test_actuator_delay_in_the_env_shifts_the_force_by_whole_physics_steps():
    base = {"extends": "ideal", "actuator": {"type": "second_order", "wn": 800.0, "zeta": 0.45}}
    forces = []
    for delay in (0.0, 0.0013):
        env = JointEnv(
            action_units="physical",
            profile={**base, "actuator": {**base["actuator"], "delay": delay}},
        )
        env.reset(seed=0)
        forces.append(
            np.concatenate(
                [env.step(np.array([20.0]))[4] and env.applied[:, 0].copy() for _ in range(10)]
            )
        )
    np.testing.assert_array_equal(forces[1][13:], forces[0][:-13])
    np.testing.assert_array_equal(forces[1][:13], 0.0)


def test_setpoint_delay_is_drawn_per_episode_in_its_range():
    env = JointEnv(action_units="physical", profile={"setpoint_delay": [0.0, 0.0005]})
    seen = set()
    for seed in range(12):
        env.reset(seed=seed)
        env.step(np.array([10.0]))
        seen.add(int(np.argmax(env.applied[:, 0] > 0)))
    assert seen == {0, 1, 2, 3, 4, 5}


def test_position_mode_runs_the_embedded_pd():
    env = JointEnv(action_units="physical", profile="nominal", action_mode="position")
    env.reset(seed=0)
    for _ in range(600):
        _, _, _, _, info = env.step(np.array([0.05]))
    assert info["true_state"]["position"] == pytest.approx(0.05, abs=2e-4)
    pd_ff = JointEnv(action_units="physical", profile="ideal", action_mode="pd_ff")
    assert pd_ff.action_space.shape == (2,)


def test_series_elastic_actuator_drives_the_joint():
    table = {"actuator": {"type": "series_elastic", "wn": 300.0, "zeta": 0.9, "stiffness": 2000.0}}
    env = JointEnv(action_units="physical", profile=table, action_mode="position")
    env.reset(seed=0)
    for _ in range(1000):
        _, _, _, _, info = env.step(np.array([0.03]))
    assert info["true_state"]["position"] == pytest.approx(0.03, abs=5e-4)


def test_pushes_deliver_their_impulse():
    table = {
        "pushes": [
            {
                "body": "slider",
                "force": 14.0,
                "duration": 0.05,
                "start": 0.1,
                "interval": 10.0,
                "direction": "x",
            }
        ]
    }
    env = JointEnv(action_units="physical", profile=table)
    env.reset(seed=4)
    ((start, end, body, wrench),) = env.pushes
    assert (start, end, body) == (0.1, pytest.approx(0.15), "slider")
    for _ in range(300):
        _, _, _, _, info = env.step(np.zeros(1))
    assert info["true_state"]["velocity"] == pytest.approx(wrench[0] * 0.05 / MASS, rel=1e-9)
    assert abs(wrench[0]) == 14.0


def test_wind_pushes_with_its_mean_force():
    env = JointEnv(
        profile={"wind": [{"body": "slider", "mean": [2.1, 0.0, 0.0]}]}, action_units="physical"
    )
    env.reset(seed=0)
    for _ in range(100):
        _, _, _, _, info = env.step(np.zeros(1))
    assert info["true_state"]["velocity"] == pytest.approx(2.1 / MASS * 0.1, rel=1e-9)
    gusty = JointEnv(
        action_units="physical",
        profile={"wind": [{"body": "slider", "gust_std": 3.0, "gust_time": 0.2}]},
    )
    v = rollout(gusty, [np.zeros(1)] * 200, seed=1)[:, 1]
    assert np.abs(v).max() > 0


def test_randomization_changes_the_simulated_robot_only():
    env = JointEnv(action_units="physical", profile="harsh")
    nominal = env.nominal_model()
    masses = set()
    for seed in range(5):
        _, info = env.reset(seed=seed)
        scale = info["randomized"]["mass"]
        assert 0.9 <= scale <= 1.1
        body = env.model.body("slider").id
        assert env.model.body_mass[body] == pytest.approx(MASS * scale)
        masses.add(round(scale, 9))
    assert len(masses) == 5
    assert env.nominal_model() == nominal and nominal.mass == MASS
    ideal = JointEnv(action_units="physical", profile="ideal")
    ideal.reset(seed=0)
    assert ideal.model.body_mass[ideal.model.body("slider").id] == MASS


def test_noise_and_quantization_reach_the_observation():
    env = JointEnv(action_units="physical", profile="harsh")
    obs, _ = env.reset(seed=0)
    positions = []
    for _ in range(200):
        obs, _, _, _, info = env.step(np.zeros(1))
        positions.append(obs[0] - info["true_state"]["position"])
    positions = np.array(positions)
    assert 0 < np.std(positions) < 2e-5
    nominal = JointEnv(action_units="physical", profile="nominal")
    obs, _ = nominal.reset(seed=0)
    for _ in range(30):
        obs, *_ = nominal.step(np.array([5.0]))
    assert obs[0] == pytest.approx(round(obs[0] / 1e-6) * 1e-6, abs=1e-15)


def test_rgb_array_rendering():
    env = gym.make("nocgym/Joint-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    first = env.render()
    for _ in range(200):
        env.step(np.array([20.0]))
    frame = env.render()
    env.close()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 0 and not np.array_equal(first, frame)


def test_pushes_stop_when_told():
    from nocgym.sim import Pushes

    pushes = Pushes(body="slider", force=5.0, interval=(0.1, 0.2), start=0.1, stop=1.0)
    schedule = pushes.schedule(np.random.default_rng(0), horizon=10.0)
    assert schedule and all(start < 1.0 for start, _, _ in schedule)
    with pytest.raises(ValueError, match="stop"):
        Pushes(body="slider", start=2.0, stop=1.0)


def test_torque_speed_line_reads_the_actuator_velocity():
    table = {"actuator": {"effort_limit": 100.0, "velocity_limit": 2.0}}
    env = JointEnv(action_units="physical", profile=table)
    env.reset(seed=0)
    for _ in range(20):
        _, _, _, _, info = env.step(np.array([100.0]))
    v = info["true_state"]["velocity"]
    assert 0 < v < 2.0
    assert env.applied[-1, 0] == pytest.approx(100.0 * (1 - v / 2.0), rel=0.05)


def test_episode_summary_scores_every_hold():
    env = gym.make("nocgym/Joint-v0", profile="nominal")
    policy = nocgym.ENVS["nocgym/Joint-v0"].reference_policy(env)
    obs, _ = env.reset(seed=0)
    for step in range(2000):
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        assert truncated == (step == 1999) and not terminated
    assert info["is_success"] and info["failure"] == ""
    out = info["outcome"]
    assert 0 < out["worst_settle_error"] < 0.005 and 0 < out["tracking_rmse"] < 0.05
    assert out["task_error_metric"] == "tracking_rmse"
    assert out["task_error"] == out["tracking_rmse"]
    assert 0 < out["max_force"] <= 150.0 and out["energy"] > 0
    unstable = JointEnv(action_units="physical", profile="starleth")
    from nocgym.controllers import JointPD

    pd_x3 = JointPD.from_env(unstable, scale=3.0)
    obs, _ = unstable.reset(seed=0)
    while True:
        obs, _, terminated, truncated, info = unstable.step(pd_x3.act(obs))
        if terminated or truncated:
            break
    assert not info["is_success"] and info["failure"] in ("not_settled", "left_rail")


def test_actuator_work_and_peak_are_accounted_at_physics_rate():
    env = JointEnv(action_units="physical", profile="ideal")
    env.reset(seed=0)
    force = 7.0
    for _ in range(100):
        _, _, _, _, info = env.step(np.array([force]))
    x = info["true_state"]["position"]
    # W = F dx from rest; the power uses the speed at the start of each of the 1000 steps.
    assert env.actuator_work[0] == pytest.approx(force * x, rel=3e-3)
    assert env.actuator_peak[0] == force
    env.reset(seed=0)
    assert env.actuator_work[0] == 0.0 and env.actuator_peak[0] == 0.0
