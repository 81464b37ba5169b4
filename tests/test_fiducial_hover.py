"""Closed-loop hover on fiducials: the EKF feeding the cascade controller, no motion capture."""

import gymnasium as gym
import numpy as np

import nocgym  # noqa: F401  (registers the envs)
from nocgym.bench.policy import PolicySpec
from nocgym.estimation.policy import (
    FiducialCascade,
    FiducialMPC,
    mocap_layout,
)


def test_a_motion_capture_controller_gets_its_head_blocks_and_the_task_s():
    env = gym.make("nocgym/Hexrotor-FiducialHover-v0")
    names = mocap_layout(env.unwrapped.obs_layout).names()
    assert names[:4] == ["position", "quat", "gyro", "time"]
    assert "target_position" in names and "tag_corners" not in names and "accel" not in names
    spec = env.unwrapped.nominal_model()
    assert spec.control_dt == env.unwrapped.dt == 0.005
    assert spec.rig.tag_map[0][0].tolist() == [0.0, 0.0, 0.002]


def test_fiducial_hover_holds_position_within_10_cm_rms_in_nominal():
    env = gym.make("nocgym/Hexrotor-FiducialHover-v0", profile="nominal")
    policy = FiducialCascade.from_env(env)
    obs, _ = env.reset(seed=1)
    policy.reset()
    errors = []
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        est = policy.ekf.estimate()
        errors.append(np.linalg.norm(est["position"] - info["true_state"]["position"]))
        if terminated or truncated:
            break
    outcome = info["outcome"]
    assert outcome["is_success"], outcome["failure"]
    assert outcome["position_rms"] <= 0.10
    assert np.sqrt(np.mean(np.square(errors))) < 0.05  # the estimate, against the truth
    assert policy.ekf.n_tags >= 2


def test_the_composition_takes_the_mpc_policy_as_well():
    env = gym.make("nocgym/Hexrotor-FiducialHover-v0", duration=1.0)
    # as a suite's class row builds it
    spec = PolicySpec(name="mpc", kind="class", target="nocgym.estimation.policy:FiducialMPC")
    policy = spec.build(env, "nocgym/Hexrotor-FiducialHover-v0")
    assert isinstance(policy.controller, FiducialMPC)
    assert policy.controller.controller.resolve_every == 2
    obs, _ = env.reset(seed=0)
    policy.reset(0)
    while True:
        action = policy.act(obs)
        assert np.all(np.isfinite(action)) and action.shape == (6,)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert info["outcome"]["failure"] in ("", "tracking_error")
    assert info["outcome"]["position_rms"] < 0.1
    assert policy.stats()["solves"] > 0  # the MPC's own statistics reach the record


def test_behind_the_ekf_the_motion_capture_filter_takes_the_estimate_as_it_is():
    """A 5 cm correction of the estimate is no velocity: filtered again as if it were a
    1 mm motion-capture frame it was (and the MPC behind the EKF diverged on it)."""
    from nocgym.controllers.hexrotor import MocapEstimator

    env = gym.make("nocgym/Hexrotor-FiducialHover-v0")
    policy = FiducialCascade.from_env(env)
    view = policy.view_layout
    assert policy.controller.estimator.estimated
    obs = np.zeros(view.size)
    obs[view["quat"].slice] = [1.0, 0.0, 0.0, 0.0]
    obs[view["position"].slice] = [0.0, 0.0, 1.0]
    estimators = policy.controller.estimator, MocapEstimator(view, policy.spec)
    estimators[1].estimated = False  # the same frames, read as motion capture
    for e in estimators:
        e.start(obs)
    obs[view["position"].slice] = [0.05, 0.0, 1.0]  # the estimate corrected by 5 cm
    obs[view["velocity"].slice] = [0.01, 0.0, 0.0]
    (p, v), (_, v_mocap) = (e.update(obs) for e in estimators)
    np.testing.assert_allclose(p, [0.05, 0.0, 1.0])
    np.testing.assert_allclose(v, [0.01, 0.0, 0.0])
    assert v_mocap[0] > 0.3  # what the motion-capture filter made of the correction
