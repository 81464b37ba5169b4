"""Bad parameters fail at construction with a ValueError that names them and their bound.

Each case once hung ``reset()``, overflowed, or gave NaN rewards and inf observations.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import nocgym  # noqa: F401  (registers the ids)
from nocgym.envs.joint import JointEnv
from nocgym.sim import checks

PUSH = {"body": "slider", "force": 1.0}
CASES = [
    # (constructor kwargs of the joint env, words the error must contain)
    ({"profile": {"pushes": [{**PUSH, "interval": 1e-6}]}}, "pushes interval"),
    ({"profile": {"pushes": [{**PUSH, "force": math.inf}]}}, "pushes force"),
    ({"profile": {"pushes": [{**PUSH, "duration": math.nan}]}}, "pushes duration"),
    ({"tracking_weight": math.nan}, "tracking_weight"),
    ({"effort_weight": math.inf}, "effort_weight"),
    ({"effort_weight": -1.0}, "effort_weight"),
    ({"pd_gains": (math.nan, 1.0)}, "pd_gains"),
    ({"profile": {"actuator": {"type": "second_order", "wn": 100.0, "zeta": math.inf}}}, "zeta"),
    ({"profile": {"actuator": {"type": "second_order", "wn": 1e200}}}, "actuator wn"),
    ({"profile": {"sensors": {"position": {"quantum": 1e-320}}}}, "sensor quantum"),
    ({"profile": {"sensors": {"position": {"rate": 1e-6}}}}, "sensor rate"),
    ({"profile": {"sensors": {"position": {"counts_per_unit": 2e-311}}}}, "counts_per_unit"),
    ({"profile": {"sensors": {"force": {"adc_range": 2.2e-308}}}}, "adc_range"),
    ({"profile": {"sensors": {"position": {"noise_std": math.inf}}}}, "sensor noise_std"),
    ({"profile": {"setpoint_delay": 1e5}}, "delay"),
    ({"profile": {"setpoint_delay": [0.0, math.nan]}}, "delay"),
    ({"profile": {"randomize": {"mass": math.inf}}}, "randomize mass"),
    ({"profile": {"randomize": {"mass": [0.5, 1e9]}}}, "randomize mass"),
    ({"profile": {"wind": [{"body": "slider", "mean": [math.nan, 0, 0]}]}}, "wind mean"),
    ({"profile": {"wind": [{"body": "slider", "gust_time": math.inf}]}}, "wind gust_time"),
]


@pytest.mark.parametrize(("kwargs", "words"), CASES, ids=[c[1] for c in CASES])
def test_bad_joint_parameters_are_refused_by_name(kwargs, words):
    with pytest.raises(ValueError, match=words):
        JointEnv(**kwargs)


@pytest.mark.parametrize(
    ("env_id", "kwargs", "words"),
    [
        ("nocgym/Hexrotor-Hover-v0", {"start_offset": math.nan}, "start_offset"),
        ("nocgym/Hexrotor-Hover-v0", {"position_weight": math.inf}, "position_weight"),
        ("nocgym/Ballbot-Balance-v0", {"tilt_weight": math.nan}, "tilt_weight"),
        ("nocgym/HyQ-Stand-v0", {"joint_kp": math.inf}, "joint_kp"),
        ("nocgym/HyQ-Stand-v0", {"trot_command": (math.nan, 0.0, 0.0)}, "trot_command"),
        ("nocgym/Hexrotor-GoTo-v0", {"tolerance": (0.1, math.inf, 0.3)}, "tolerance"),
        # the margins of the fine reward terms: zero would divide by zero at the first step
        ("nocgym/Hexrotor-Hover-v0", {"success_rms": 0.0}, "success_rms must be > 0"),
        ("nocgym/Joint-v0", {"settle_tolerance": 0.0}, "settle_tolerance must be > 0"),
    ],
)
def test_every_env_checks_its_arguments(env_id, kwargs, words):
    with pytest.raises(ValueError, match=words):
        gym.make(env_id, **kwargs)


def test_the_error_names_the_bound():
    with pytest.raises(ValueError, match=r"pushes interval \[s\] must be in \[0.01, 10000\]"):
        JointEnv(profile={"pushes": [{**PUSH, "interval": [1e-6, 1.0]}]})
    with pytest.raises(ValueError, match=r"JointEnv: tracking_weight must be in \[0, 1e\+06\]"):
        JointEnv(tracking_weight=-2.0)


def test_accepted_extremes_stay_finite():
    """The bounds are where the env still works: the extremes give finite answers."""
    env = JointEnv(
        profile={
            "actuator": {"type": "second_order", "wn": checks.MAX_BANDWIDTH, "zeta": 100.0},
            "sensors": {"position": {"quantum": 1e-9, "rate": 1000.0}},
            "pushes": [{**PUSH, "force": 1e5, "interval": checks.MIN_PUSH_INTERVAL}],
            "setpoint_delay": checks.MAX_DELAY,
        },
        tracking_weight=1e6,
    )
    env.reset(seed=0)
    for _ in range(50):
        obs, reward, *_ = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)


def test_good_defaults_pass_and_the_real_helper_refuses_non_numbers():
    for env_id in ("nocgym/Joint-v0", "nocgym/Hexrotor-Window-v0", "nocgym/Ballbot-GoTo-v0"):
        gym.make(env_id).close()
    with pytest.raises(ValueError, match="must be a number"):
        checks.real("1.0", "x")
    with pytest.raises(ValueError, match="must be a number"):
        checks.real(True, "x")
    assert checks.positive(math.inf, "limit", allow_inf=True) == math.inf
