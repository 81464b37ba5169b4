"""MPCPolicy on the quadrupeds: the whole-body NMPC through contacts in the envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import nocgym
from nocgym.controllers.mpc import MPCPolicy
from nocgym.controllers.mpc.config import COSTS

QUADRUPED_ENVS = sorted(i for i in nocgym.ENVS if "HyQ" in i or "ANYmal" in i)


def run(env_id: str, seconds: float, seed: int = 0, **kwargs):
    env = gym.make(env_id, action_mode="pd_ff", duration=seconds, **kwargs)
    policy = MPCPolicy(env, cost={"solver": {"threads": 1}})
    obs, _ = env.reset(seed=seed)
    policy.reset()
    contacts, info, done = [], {}, False
    layout = env.unwrapped.obs_layout["contact"]
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        contacts.append(obs[layout.slice].copy())
        done = terminated or truncated
    env.close()
    return info["outcome"], policy, np.array(contacts)


@pytest.mark.parametrize("env_id", QUADRUPED_ENVS)
def test_every_quadruped_task_has_a_published_cost(env_id):
    env = gym.make(env_id, action_mode="pd_ff")
    policy = MPCPolicy(env)
    assert (COSTS / f"{policy.task.cost_name}.toml").exists()
    assert policy.task.model.nx == 36 and policy.horizon * policy.node_dt == pytest.approx(0.5)
    obs, _ = env.reset(seed=0)
    action = policy.act(obs)
    assert action.shape == (24,) and np.isfinite(action).all()
    spec = env.unwrapped.nominal_model()
    assert np.abs(action[12:]).max() <= spec.torque_limit + 1e-4
    env.close()


def test_hyq_stands_through_a_push_and_a_plank():
    # Seed 1: a 224 N push at 2 s, then the plank under LH from 2.5 s.
    outcome, policy, _ = run("nocgym/HyQ-Stand-v0", 4.5, seed=1)
    assert outcome["falls"] == 0 and outcome["max_orientation_error"] < 0.05
    assert policy.failures == 0 and policy.fallbacks == 0


def test_anymal_squat_jump_takes_off_at_the_commanded_velocity():
    outcome, _, _ = run("nocgym/ANYmal-SquatJump-v0", 1.6)
    assert outcome["falls"] == 0
    (takeoff,) = outcome["takeoff_velocities"]
    assert abs(takeoff - 1.0) < 0.15  # thesis: 0.1 m/s over the 1 m/s command
    assert outcome["flight_times"][0] > 0  # all four feet left the ground
    assert outcome["torque_peak"] < 40.0


def test_hyq_trots_in_place_on_diagonal_pairs():
    outcome, _, contacts = run("nocgym/HyQ-Trot-v0", 2.0, trot_command=(0, 0, 0))
    assert outcome["falls"] == 0 and outcome["max_orientation_error"] < np.radians(5)
    # No contact schedule is given: the diagonal pairs alternate on their own.
    lf, lh, rf, rh = contacts[50:].T.astype(bool)
    diagonal = ((lf & rh & ~lh & ~rf) | (lh & rf & ~lf & ~rh)).mean()
    assert diagonal > 0.3


def test_a_quadruped_cost_must_choose_its_terminal_cost():
    env = gym.make("nocgym/HyQ-Stand-v0", action_mode="pd_ff")
    with pytest.raises(ValueError, match="unknown cost key"):
        MPCPolicy(env, cost={"cost": {"Q_lqr": [1.0] * 36}})
    with pytest.raises(ValueError, match="contact"):
        MPCPolicy(env, cost={"contact": {"stiffness_sharpness": 0.0}})
    env.close()


def test_gnms_trotting_keeps_its_preparation_and_the_reference_moves_with_the_command():
    """A GNMS update on a trot keeps the linearization its previous step prepared (the
    plan it predicted for now is the plan it meets, the ground estimate aside), and the
    reference pose advances at the commanded speed whatever the update rate."""
    env = gym.make("nocgym/ANYmal-Trot-v0", action_mode="pd_ff", duration=0.5)
    command = env.unwrapped.obs_layout["command"].slice  # the joystick, held at 0.3 m/s
    policy = MPCPolicy(env, cost={"solver": {"threads": 1, "method": "gnms"}})
    prepares = []
    prepare = policy.ocp.prepare
    policy.ocp.prepare = lambda: prepares.append(1) or prepare()
    obs, _ = env.reset(seed=0)
    policy.reset()
    anchors = []
    for _ in range(120):
        obs[command] = (0.3, 0.0, 0.0)
        obs, *_ = env.step(policy.act(obs))
        anchors.append(policy.task._anchor[:2].copy())
    env.close()
    updates = len(policy.solves)
    assert updates == 60 and policy.failures == 0
    assert len(prepares) <= updates + 5  # one per update, a few where the window changes
    # 119 control steps of 2.5 ms at 0.3 m/s from the first plan's anchor.
    moved = float(np.linalg.norm(anchors[-1] - anchors[0]))
    assert moved == pytest.approx(0.3 * 119 * 0.0025, rel=1e-6)


def test_swing_apexes_follow_the_envs_clock_unless_the_cost_sets_another_frequency():
    """The env's gait clock runs at the robot's trot frequency: the apex costs follow it;
    a cost with its own ``gait_frequency`` times them by its own clock instead."""
    env = gym.make("nocgym/ANYmal-Trot-v0", action_mode="pd_ff", duration=0.5)
    obs, _ = env.reset(seed=0)
    clock = env.unwrapped.obs_layout["gait_clock"].slice
    apex_times = {}
    for frequency in (0.0, 2.5):
        policy = MPCPolicy(
            env, cost={"solver": {"threads": 1}, "task": {"gait_frequency": frequency}}
        )
        policy.reset()
        task, c = policy.task, policy.config["task"]
        task.state(obs)
        times = []
        for phase in (0.0, 1.0):  # two readings of the env's clock at the same time
            o = obs.copy()
            o[clock] = (np.sin(phase), np.cos(phase))
            times.append([w.time for w in task._swing_waypoints(o, 0.0, 0.5, np.zeros(72), c)])
        apex_times[frequency] = times
    env.close()
    follows, own = apex_times[0.0], apex_times[2.5]
    assert follows[0] != follows[1]  # moved by the env's clock
    assert own[0] == own[1] and len(own[0]) > 0  # its own clock: the reading does not matter


def test_without_the_drive_pd_the_targets_null_it_and_the_velocity_estimate_is_filtered():
    """``drive_pd = false``: the PD targets make the drive's PD add nothing at the
    measured joint state, so the torques sent are the MPC's; ``velocity_filter``
    low-passes the base velocity estimate the solver and its feedback see."""
    env = gym.make(
        "nocgym/ANYmal-Trot-v0", action_mode="pd_ff", action_units="physical", duration=0.1
    )
    spec = env.unwrapped.nominal_model()
    hardware = {"drive_pd": False, "velocity_filter": 0.02}
    policy = MPCPolicy(env, cost={"solver": {"threads": 1}, "hardware": hardware})
    base = MPCPolicy(env, cost={"solver": {"threads": 1}})
    v = env.unwrapped.obs_layout["base_linear_velocity"].slice
    obs, _ = env.reset(seed=0)
    policy.reset()
    base.reset()
    fed, seen = [], []
    for step in range(20):
        obs[v] += (0.1, 0.0, 0.0) if step % 2 else (-0.1, 0.0, 0.0)  # noise on the estimate
        fed.append(float(obs[v][0]))
        action = policy.act(obs)
        planned = base.act(obs)
        x = policy.task._last_state
        targets, torques = action[:12], action[12:]
        pd = spec.kp * (targets - x[6:18]) - spec.kd * x[24:]
        assert np.abs(pd).max() < 1e-3 * spec.kp  # float32 targets
        assert np.abs(torques).max() <= spec.torque_limit + 1e-4
        # The published cost sends the plan's joints: the drive's PD acts.
        assert np.abs(planned[:12] - targets).max() > 1e-4
        seen.append(float(x[18]))
        obs, *_ = env.step(action)
    env.close()
    # A first-order low-pass of 20 ms at 2.5 ms steps: the +-0.1 m/s alternation is cut
    # to about a tenth.
    expected = [fed[0]]
    for f in fed[1:]:
        expected.append(expected[-1] + 0.125 * (f - expected[-1]))
    assert seen == pytest.approx(expected, abs=1e-6)
    assert np.abs(np.diff(seen)).max() < 0.3 * np.abs(np.diff(fed)).min()
    with pytest.raises(ValueError, match=r"hardware\.velocity_filter"):
        MPCPolicy(env, cost={"hardware": {"velocity_filter": -0.01}})
