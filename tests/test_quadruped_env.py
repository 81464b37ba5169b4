"""HyQ and ANYmal envs: standing, collapsing, tasks, sensing and the hardware profiles."""

import math

import gymnasium as gym
import numpy as np
import pytest

import nocgym
from nocgym.analysis.quadruped_stability import free_shank_margin, stand
from nocgym.assets import quadrupeds
from nocgym.controllers.standing import StandingController
from nocgym.envs.quadruped import ANYmalEnv, HyQEnv
from nocgym.sim import _hardware

ROBOTS = [HyQEnv, ANYmalEnv]


def run(env, policy, seconds=None, **reset):
    obs, _ = env.reset(seed=0, **reset)
    steps = round((seconds or env.duration) / env.dt)
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    return obs, info


@pytest.mark.parametrize("robot", ["HyQ", "ANYmal"])
def test_the_reference_policy_stands_10_s_under_pushes_and_the_plank(robot):
    env = gym.make(f"nocgym/{robot}-Stand-v0", profile="nominal").unwrapped
    policy = StandingController.from_env(env)
    _, info = run(env, policy.act)
    assert info["time"] == pytest.approx(10.0)
    assert env.pushes, "the nominal Stand pushes the trunk"
    assert info["true_state"]["plank_height"] == pytest.approx(env.task.plank_height)
    outcome = info["outcome"]
    assert outcome["falls"] == 0 and info["is_success"], outcome
    assert outcome["max_orientation_error"] < 0.2
    assert 0 < outcome["torque_peak"] <= env.nominal_model().effort_limit
    assert outcome["energy"] > 0


@pytest.mark.parametrize("cls", ROBOTS)
def test_without_torque_the_robot_collapses(cls):
    env = cls(
        action_mode="torque", action_units="physical", profile="nominal", plank=False, pushes=False
    )
    _, info = run(env, lambda obs: np.zeros(12), seconds=3.0)
    assert info["time"] < 3.0 and info["failure"] == "fell"
    assert info["outcome"]["fall_cause"] in ("trunk_contact", "collapsed")
    assert info["true_state"]["base_position"][2] < 0.6 * env.standing_height


def test_the_plank_lifts_the_foot_it_rises_under():
    env = HyQEnv(action_units="physical", profile="ideal", pushes=False)
    env.reset(seed=3)
    start, foot, _ = env.task._plank_event
    geom = env._foot_geoms[foot]
    before = env.data.geom_xpos[geom, 2]
    policy = StandingController.from_env(env)
    obs = env._observation()
    for _ in range(round((start + 1.0) / env.dt)):
        obs, *_ = env.step(policy.act(obs))
    assert env.data.geom_xpos[geom, 2] - before == pytest.approx(env.task.plank_height, abs=0.01)
    others = [g for i, g in enumerate(env._foot_geoms) if i != foot]
    assert np.all(np.abs(env.data.geom_xpos[others, 2] - before) < 0.02)


def test_the_encoders_are_quantized_and_their_velocities_differenced():
    quantum = 2 * math.pi / 80000  # HyQ's nominal encoders
    env = HyQEnv(action_units="physical", profile="nominal")
    layout = env.obs_layout
    policy = StandingController.from_env(env)
    obs, _ = run(env, policy.act, seconds=0.5)
    counts = obs[layout["joint_position"].slice] / quantum
    # float32 observations: counts near 2e4 carry up to 2e-3 counts of rounding.
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6 + 2e-7 * np.abs(counts).max())
    # One physics step of a count difference: velocities come in steps of quantum / dt.
    steps = obs[layout["joint_velocity"].slice] / (quantum / env.physics_dt)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6 + 2e-7 * np.abs(steps).max())
    ideal = HyQEnv(action_units="physical", profile="ideal")
    obs, _ = run(ideal, StandingController.from_env(ideal).act, seconds=0.5)
    counts = obs[layout["joint_position"].slice] / quantum
    assert np.abs(counts - np.round(counts)).max() > 0.05


def test_a_longer_actuator_delay_shifts_the_torque_response():
    def first_change(delay):
        profile = {"extends": "nominal", "actuator": {"delay": delay}}
        env = HyQEnv(
            action_units="physical",
            profile=profile,
            action_mode="torque",
            pushes=False,
            plank=False,
        )
        env.reset(seed=0)
        hold = env._gravity_torque.copy()
        step = hold.copy()
        step[2] += 20.0
        env.step(step)
        applied = [env.applied[:, 2].copy()]
        for _ in range(3):
            env.step(step)
            applied.append(env.applied[:, 2].copy())
        moved = np.abs(np.concatenate(applied) - hold[2]) > 1e-3
        return int(np.argmax(moved))

    assert first_change(0.005) - first_change(0.001) == 4


def test_the_series_elastic_spring_deflects_under_load():
    env = ANYmalEnv(action_units="physical", profile="nominal")
    act = env.profile.actuator("LF_KFE")
    assert act.type == "series_elastic" and act.stiffness == pytest.approx(180.9)
    params = act.to_kernel(env.physics_dt)
    n = 400
    load = np.full(n, 20.0)  # N m held while the joint is moved by 0.01 rad at step 200
    q = np.where(np.arange(n) >= 200, 0.01, 0.0)
    y = _hardware.run_actuator(params, 0, load, q, np.zeros(n))
    assert y[199] == pytest.approx(20.0, abs=1e-3)
    # The motor has not moved yet: the spring's deflection, and so its torque, drops.
    assert y[200] - y[199] == pytest.approx(-act.stiffness * 0.01, rel=0.02)
    assert y[-1] == pytest.approx(20.0, abs=0.01)  # the motor loop restores the load
    # Standing, the knee springs carry the weight: the torque sensing reads the load.
    run(env, StandingController.from_env(env).act, seconds=1.0)
    torque = env._obs[env.obs_layout["joint_torque"].slice]
    # How the feet share the weight is not fixed (four feet), so only signs and sizes.
    assert np.array_equal(np.sign(torque), np.sign(env._gravity_torque))
    assert np.abs(torque[2::3]).min() > 15.0


@pytest.mark.parametrize("cls", ROBOTS)
def test_the_estimate_is_not_the_truth_but_close_to_it(cls):
    env = cls(profile="nominal", plank=False, pushes=False)
    layout = env.obs_layout
    obs, info = run(env, StandingController.from_env(env).act, seconds=2.0)
    est = obs[layout["base_position"].slice]
    true = np.array(info["true_state"]["base_position"])
    assert 0 < np.abs(est - true).max() < 0.05
    quat = obs[layout["base_quat"].slice]
    assert np.linalg.norm(quat) == pytest.approx(1.0) and quat[0] >= 0
    assert np.array_equal(obs[layout["contact"].slice], np.ones(4))


def test_the_tasks_put_their_inputs_in_the_observation():
    env = gym.make("nocgym/HyQ-Trot-v0").unwrapped
    layout = env.obs_layout
    obs, _ = env.reset(seed=0)
    assert np.array_equal(obs[layout["command"].slice], np.zeros(3))
    commands = set()
    for _ in range(round(10.0 / env.dt)):
        obs, *_ = env.step(np.array(env.facts.standing_pose))
        commands.add(tuple(obs[layout["command"].slice]))
    assert len(commands) >= 3
    assert np.linalg.norm(obs[layout["gait_clock"].slice]) == pytest.approx(1.0)

    env = gym.make("nocgym/ANYmal-SquatJump-v0").unwrapped
    layout = env.obs_layout
    obs, _ = env.reset(seed=0)
    assert obs[layout["jump_command"].slice] == pytest.approx([1.0, 1.0])
    for _ in range(round(1.5 / env.dt)):
        obs, *_ = env.step(np.array(env.facts.standing_pose))
    assert obs[layout["jump_command"].slice] == pytest.approx([1.0, 1.5], abs=1e-9)

    env = gym.make("nocgym/HyQ-WalkTo-v0").unwrapped
    obs, _ = env.reset(seed=0)
    assert obs[env.obs_layout["goal"].slice] == pytest.approx([2.0, 0.0, 0.0])


def test_standing_still_neither_trots_nor_jumps_nor_arrives():
    for env_id, failure in (
        ("nocgym/ANYmal-SquatJump-v0", "no_jump"),
        ("nocgym/HyQ-WalkTo-v0", "far_from_goal"),
    ):
        env = gym.make(env_id).unwrapped
        _, info = run(env, StandingController.from_env(env).act)
        assert info["failure"] == failure and info["outcome"]["falls"] == 0
    assert info["outcome"]["final_position_error"] == pytest.approx(2.0, abs=0.05)


def test_raised_gains_go_unstable_with_the_hydraulics_before_they_do_without():
    assert stand("nominal", 1.0, duration=1.5).stable
    assert stand("ideal", 4.8, duration=1.5).stable
    assert not stand("nominal", 4.8, duration=1.5).stable
    # Legs in the air (a swinging shank) have far less margin, as Paper VI's analysis says.
    assert free_shank_margin("nominal") == pytest.approx(1.96, abs=0.01)
    assert stand("nominal", 1.0, posture="air", duration=1.5).stable
    assert stand("ideal", 2.5, posture="air", duration=1.5).stable
    assert not stand("nominal", 2.5, posture="air", duration=1.5).stable
    # ANYmal's damping is chosen so that a leg in the air holds even in harsh.
    assert stand("harsh", 1.0, posture="air", robot=ANYmalEnv, duration=1.5).stable
    assert not stand("harsh", 2.0, posture="air", robot=ANYmalEnv, duration=1.5).stable


def test_bad_arguments_are_refused_with_the_reason():
    with pytest.raises(ValueError, match="unknown task 'gallop'"):
        HyQEnv(action_units="physical", task="gallop")
    with pytest.raises(ValueError, match="multiple of control_hz"):
        ANYmalEnv(action_units="physical", physics_hz=1000, control_hz=400)
    with pytest.raises(ValueError, match="joint_kp"):
        HyQEnv(action_units="physical", joint_kp=-1.0)
    with pytest.raises(ValueError, match="joint_offset"):
        HyQEnv(action_units="physical").reset(seed=0, options={"joint_offset": 2.0})


def test_the_spec_sheet_names_the_urdf_the_robot_was_built_from():
    spec = nocgym.ENVS["nocgym/ANYmal-Stand-v0"]
    env = gym.make("nocgym/ANYmal-Stand-v0").unwrapped
    model = env.nominal_model()
    assert spec.reference and model.urdf.endswith("anymal_c_simple_description/urdf/anymal.urdf")
    assert model.total_mass == pytest.approx(env.total_mass)
    assert model.actuator["type"] == "series_elastic"
    # The foot spheres' centres the solvers' model needs, from the URDF the robot was built of.
    for foot, centre in zip(model.foot_frames, model.foot_centres, strict=True):
        assert centre == tuple(quadrupeds.foot_centre("anymal", foot).tolist())
    assert model.physics_dt == pytest.approx(1 / 2000) and model.control_dt == pytest.approx(
        1 / 400
    )


def test_a_push_off_at_the_commanded_times_is_scored_as_jumps():
    env = gym.make(
        "nocgym/HyQ-SquatJump-v0", action_mode="pd_ff", action_units="physical"
    ).unwrapped
    layout = env.obs_layout
    policy = StandingController.from_env(env)

    def push_off(obs):
        action = policy.act(obs)
        if 0 < obs[layout["jump_command"].slice][1] <= 0.12:  # the last 0.12 s before take-off
            action[12:] *= 2.5  # the legs push 2.5 times the weight
        return np.clip(action, env.action_scaling.low, env.action_scaling.high)

    _, info = run(env, push_off)
    outcome = info["outcome"]
    assert info["is_success"], outcome
    assert len(outcome["apex_heights"]) == 5  # take-offs at 1, 3, 5, 7 and 9 s
    assert min(outcome["flight_times"]) > 0.05
    assert min(outcome["takeoff_velocities"]) > 0.5 and min(outcome["apex_heights"]) > 0.04
