"""The Firefly's attitude interface (``Autopilot``) as the policy's actuator."""

import gymnasium as gym
import numpy as np
import pytest

import nocgym  # noqa: F401
from nocgym.geometry import quat_to_euler
from nocgym.rl.wrappers import Observed

HOVER = "nocgym/Hexrotor-Hover-v0"


def fly(command, seconds, profile="ideal"):
    """Roll, pitch and yaw [rad] and height change [m] after holding ``command``."""
    env = Observed(gym.make(HOVER, profile=profile), "autopilot")
    env.reset(seed=0, options={"start_yaw": 0.0})
    u = env.unwrapped
    z0 = float(u.position[2])
    for _ in range(round(seconds * u.control_hz)):
        env.step(np.asarray(command, dtype=np.float32))
    return (*quat_to_euler(u.quat), float(u.position[2]) - z0)


def test_the_hover_command_holds_the_vehicle_level_and_at_its_height():
    roll, pitch, _, dz = fly([0, 0, 0, 0], 1.0)
    assert abs(roll) < 0.01 and abs(pitch) < 0.01 and abs(dz) < 0.02


@pytest.mark.parametrize("axis", [1, 2])
def test_a_roll_or_pitch_command_tilts_the_vehicle_to_it(axis):
    command = np.zeros(4)
    command[axis] = 0.5  # 0.3 rad
    angles = fly(command, 0.5)
    assert angles[axis - 1] == pytest.approx(0.3, abs=0.03)
    assert abs(angles[2 - axis]) < 0.03  # the other axis stays level


def test_the_yaw_rate_command_turns_the_heading_at_that_rate():
    # 0.5 rad/s; the yaw loop is slow (3 rad/s), so the rate is read once it has caught up
    turned = [fly([0, 0, 0, 0.25], t)[2] for t in (2.0, 3.0)]
    assert turned[0] > 0.5 and turned[1] - turned[0] == pytest.approx(0.5, abs=0.05)


def test_more_thrust_climbs_and_less_descends():
    assert fly([0.2, 0, 0, 0], 0.5)[3] > 0.05
    assert fly([-0.2, 0, 0, 0], 0.5)[3] < -0.05


def test_the_policy_commands_four_values_and_the_env_gets_six_rotor_speeds():
    env = Observed(gym.make(HOVER), "autopilot")
    assert env.action_space.shape == (4,) and env.unwrapped.action_space.shape == (6,)
    sent = []
    step = env.env.step
    env.env.step = lambda a: (sent.append(a), step(a))[1]
    env.reset(seed=0)
    env.step(np.zeros(4, np.float32))
    (a,) = sent
    assert a.shape == (6,) and np.all(np.isfinite(a)) and np.all(np.abs(a) < 0.2)
    spec = env.unwrapped.nominal_model()  # the command 0 asks for the vehicle's weight
    assert env.observer.action_scaling.nominal[0] == pytest.approx(spec.mass * spec.gravity)


@pytest.mark.parametrize("yaw", [0.0, 1.2, -2.5])
def test_the_target_features_are_in_the_heading_frame(yaw):
    """The same start relative to the target and its heading gives the same features,
    whichever way the target faces."""
    env = Observed(gym.make(HOVER, profile="ideal"), "autopilot")
    target = np.array([0.1, -0.2, 1.0])
    offset = np.array([0.3, 0.1, -0.05])  # start - target, in the target's heading frame
    c, s = np.cos(yaw), np.sin(yaw)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # heading -> world
    start = target + turn @ offset
    options = {"target_position": target, "target_yaw": yaw, "start_position": start}
    obs, _ = env.reset(seed=0, options={**options, "start_yaw": yaw + 0.1})
    error, velocity, sin_cos = obs[-8:-5], obs[-5:-2], obs[-2:]
    # The vehicle faces 0.1 rad left of the target: its frame turns the offset by -0.1.
    c, s = np.cos(0.1), np.sin(0.1)
    expected = [-(c * offset[0] + s * offset[1]), -(-s * offset[0] + c * offset[1]), -offset[2]]
    assert error == pytest.approx(expected, abs=2e-3)
    assert velocity == pytest.approx(np.zeros(3), abs=1e-3)
    assert sin_cos == pytest.approx([np.sin(-0.1), np.cos(-0.1)], abs=2e-3)
