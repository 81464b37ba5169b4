"""Paper VI in the env: the computed gain margin predicts where the simulated PD loop fails."""

import math

import numpy as np
import pytest

from nocgym.analysis import JointLoop, margins
from nocgym.analysis.gain_experiment import (
    classify,
    env_loop,
    loop_margins,
    predicted_margin,
    step_response,
)
from nocgym.analysis.sampled_loop import SampledJointLoop
from nocgym.envs.joint import JointEnv


def settles(profile: str, scale: float) -> bool:
    return classify(*step_response(profile, scale)).stable


@pytest.mark.parametrize("profile", ["nominal", "starleth", "ideal"])
def test_simulation_agrees_with_the_margin_on_both_sides(profile):
    gm = predicted_margin(profile)
    assert math.isfinite(gm)
    assert settles(profile, 0.9 * gm)
    assert not settles(profile, 1.1 * gm)


def test_pd_gains_x3_fail_only_with_the_slow_actuator():
    gm_starleth, gm_hyq = predicted_margin("starleth"), predicted_margin("nominal")
    assert gm_starleth < 3 < gm_hyq
    assert not settles("starleth", 3.0)
    assert settles("nominal", 3.0)
    # The bare simulator calls every one of those gains stable.
    for scale in (3.0, 1.1 * gm_starleth, 1.1 * gm_hyq):
        assert settles("ideal", scale), scale


def test_continuous_margin_is_infinite_without_actuator_but_sampling_limits_it():
    env = JointEnv(profile="ideal")
    sampled = env_loop(env)
    assert sampled.wn is None
    assert margins(JointLoop(mass=0.7)).gain_margin == math.inf
    assert 10 < loop_margins(sampled).gain_margin < math.inf


def test_sampled_loop_tends_to_the_continuous_one_as_steps_shrink():
    h = 1e-5
    sampled = SampledJointLoop(
        physics_dt=h, decimation=1, wn=800.0, zeta=0.45, input_delay=round(1e-3 / h)
    )
    # Sampling with a hold and an Euler step each add about half a step of delay.
    continuous = JointLoop(wn=800.0, zeta=0.45, delay=1e-3, extra_delay=h)
    assert loop_margins(sampled).gain_margin == pytest.approx(
        margins(continuous).gain_margin, rel=5e-3
    )


def test_sampled_loop_counts_delays_and_finite_differences():
    base = SampledJointLoop(wn=800.0, zeta=0.45, input_delay=10)
    gm = loop_margins(base).gain_margin
    assert loop_margins(SampledJointLoop(wn=800.0, zeta=0.45, input_delay=30)).gain_margin < gm
    lagged = SampledJointLoop(
        wn=800.0, zeta=0.45, input_delay=10, position_delay=10, velocity_delay=10
    )
    assert loop_margins(lagged).gain_margin < gm
    differenced = SampledJointLoop(wn=800.0, zeta=0.45, input_delay=10, finite_difference=True)
    assert loop_margins(differenced).gain_margin < gm


def test_classify_reads_decay_growth_and_limit_cycles():
    t = np.linspace(0, 1.5, 1500)
    assert classify(t, 1e-3 * np.exp(-5 * t) * np.sin(60 * t)).stable
    assert not classify(t, 1e-4 * np.exp(2 * t) * np.sin(60 * t)).stable
    assert not classify(t, 5e-3 * np.sin(60 * t)).stable  # sustained: not decaying
    assert classify(t, 1e-7 * np.sin(600 * t)).stable  # quantization-level chatter


def test_env_loop_refuses_actuators_it_does_not_model():
    env = JointEnv(
        profile={"actuator": {"type": "first_order", "tau_rise": 0.01, "tau_fall": 0.01}}
    )
    with pytest.raises(ValueError, match="second-order"):
        env_loop(env)
