"""The wrappers the baselines train with, for nocgym and for rl-zoo3 alike: actions in
[-1, 1] (``UnitActions``), where a policy needs rates an observation history
(``History``), and where a controller would estimate the state first, the same onboard
estimate appended to the observation (``Observed``, with an observer of ``OBSERVERS``)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from nocgym.geometry import matrix_to_euler, quat_yaw


def unit_box(space: gym.Space) -> bool:
    """Whether ``space`` is a ``Box`` with bounds -1 and 1 in every element."""
    return (
        isinstance(space, gym.spaces.Box)
        and bool(np.all(space.low == -1.0))
        and bool(np.all(space.high == 1.0))
    )


class UnitActions(gym.ActionWrapper):
    """Actions in ``[-1, 1]`` for any bounded ``Box`` env.

    nocgym envs act in ``[-1, 1]`` around their nominal operating point by default, and
    then this wrapper passes actions through unchanged. An env whose action space has
    other bounds (``action_units="physical"``, or an env of another package) gets
    ``RescaleAction``'s linear map of ``[-1, 1]`` onto its bounds. rl-zoo3's
    hyperparameter files name it as their ``env_wrapper``.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.action_space
        if not isinstance(space, gym.spaces.Box):
            raise ValueError(f"UnitActions needs a Box action space, got {space}")
        if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
            raise ValueError("UnitActions needs finite action bounds")
        self.identity = unit_box(space)
        self.low = np.asarray(space.low, dtype=np.float64)
        self.high = np.asarray(space.high, dtype=np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=space.shape, dtype=np.float32)

    def action(self, action: np.ndarray) -> np.ndarray:
        if self.identity:
            return action
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        u = self.low + (a + 1.0) * 0.5 * (self.high - self.low)
        return u.astype(self.env.action_space.dtype)


class ObservationHistory:
    """The last ``n`` observations, oldest first, as one flat float32 vector.

    An episode's first observation fills every slot: the history of a robot that starts
    at rest. A memoryless policy on it sees rates (a hexrotor's velocity from motion
    capture) that its single observation lacks.
    """

    def __init__(self, n: int, size: int) -> None:
        if not (isinstance(n, int) and n >= 1):
            raise ValueError(f"an observation history holds n >= 1 observations, got {n!r}")
        self.n = n
        self._buf = np.zeros((n, size), dtype=np.float32)

    def start(self, obs: np.ndarray) -> np.ndarray:
        self._buf[:] = obs
        return self._buf.ravel().copy()

    def push(self, obs: np.ndarray) -> np.ndarray:
        self._buf[:-1] = self._buf[1:]
        self._buf[-1] = obs
        return self._buf.ravel().copy()


class History(gym.Wrapper):
    """Observations of the last ``n`` steps in one vector (``ObservationHistory``).

    The baselines train with it where ``frame_stack`` > 1 in their hyperparameters; a
    policy file's sidecar names ``frame_stack``, and ``nocgym.rl.artifact`` keeps the
    same history when the policy acts.
    """

    def __init__(self, env: gym.Env, n: int) -> None:
        super().__init__(env)
        space = env.observation_space
        if not (isinstance(space, gym.spaces.Box) and len(space.shape) == 1):
            raise ValueError(f"History needs a flat Box observation space, got {space}")
        self.history = ObservationHistory(n, space.shape[0])
        self.observation_space = gym.spaces.Box(
            np.tile(space.low, n), np.tile(space.high, n), dtype=np.float32
        )

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self.history.start(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self.history.push(obs), reward, terminated, truncated, info


class ActionRepeat(gym.Wrapper):
    """Holds each action for ``n`` steps of the env: one step of this wrapper is ``n`` of
    the env's (fewer where the episode ends), with their rewards summed and the last
    observation and info. A policy that decides at a fraction of the control rate sees
    consequences ``n`` times fewer decisions away."""

    def __init__(self, env: gym.Env, n: int) -> None:
        super().__init__(env)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"ActionRepeat needs n >= 1 steps, got {n!r}")
        self.n = n

    def step(self, action):
        total = 0.0
        for _ in range(self.n):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += float(reward)
            if terminated or truncated:
                break
        return obs, total, terminated, truncated, info


class MocapObserver:
    """What the Firefly's controllers estimate from late, noisy, lossy motion capture.

    The cascade and the MPC act on ``MocapEstimator``'s latency-compensated position,
    velocity and attitude, not on the frames; a learned policy gets the same estimate,
    from the same observations and the nominal model: position (3), velocity (3, the
    frames hold none), attitude as a rotation matrix (9, row-major) and the last command
    sent (the rotors lag their commands), normalized around hover whatever the env's
    action units. ``start`` and ``observe`` give these features
    for the episode's first and later observations, ``sent`` reports each action.
    """

    def __init__(self, env: gym.Env) -> None:
        from nocgym.controllers.hexrotor import MocapEstimator
        from nocgym.sim.actions import ActionScaling

        u = env.unwrapped
        names = {b.name for b in getattr(u, "obs_layout", ())}
        if not {"position", "quat", "gyro"} <= names or not hasattr(u, "action_scaling"):
            raise ValueError(
                f"the mocap observer needs a motion-capture hexrotor env (position, quat and "
                f"gyro blocks); {u.spec.id if u.spec else type(u).__name__} has {sorted(names)}"
            )
        layout, spec = u.obs_layout, u.nominal_model()
        self._make = lambda: MocapEstimator(layout, spec)
        self._gyro_slice, self._quat_slice = layout["gyro"].slice, layout["quat"].slice
        sc = self._scaling = u.action_scaling
        self._unit = ActionScaling(sc.low, sc.high, sc.nominal, "normalized")
        self._k_n = spec.k_n
        self.size = 15 + sc.low.size

    def start(self, obs: np.ndarray) -> np.ndarray:
        self._estimator = self._make()
        self._estimator.start(np.asarray(obs, dtype=np.float64))
        self._last = np.zeros(self._scaling.low.size)
        return self.observe(obs)

    def observe(self, obs: np.ndarray) -> np.ndarray:
        p, v = self._estimator.update(np.asarray(obs, dtype=np.float64))
        return np.concatenate([p, v, self._estimator.R.ravel(), self._last]).astype(np.float32)

    def sent(self, action: np.ndarray) -> None:
        """The action just sent to the env, in the env's units."""
        w = self._scaling.to_physical(action)
        self._estimator.command(self._k_n * w * w)
        self._last = self._unit.to_env(w)


class AutopilotObserver(MocapObserver):
    """The motion-capture estimate, and the vehicle's autopilot in place of its rotors.

    The policy sees ``MocapObserver``'s features and commands what the Firefly's onboard
    autopilot takes (``nocgym.controllers.hexrotor.Autopilot``): collective thrust, roll,
    pitch and yaw rate, each in ``[-1, 1]`` around hover (``action_scaling``). The
    autopilot holds that attitude with the cascade's attitude loop on the estimated
    attitude and the gyro, and ``command`` returns the rotor speeds it sends, in the
    env's units. Where white noise on six rotor speeds at 100 Hz tips the vehicle over
    in about 2 s, exploration noise on an attitude command only moves it.

    Roll and pitch tilt the vehicle in its heading frame, so where the env has a target
    pose (``target_position``, ``target_quat``: Hover) the observer adds it in that
    frame: the estimated position error and velocity turned by minus the estimated yaw
    (x, y; z as it is) and sin and cos of the yaw error, 8 features. On world-frame
    errors a policy must learn a map that turns with the heading: one that had flown 2.4M
    steps on them answered a 1 m/s drift with a 0.02 rad tilt and left the room within
    5-7 s.
    """

    def __init__(self, env: gym.Env) -> None:
        from nocgym.controllers.hexrotor import Autopilot

        super().__init__(env)
        self.autopilot = Autopilot(env.unwrapped.nominal_model())
        self.action_scaling = self.autopilot.scaling
        self.commands = len(Autopilot.COMMANDS)
        layout = env.unwrapped.obs_layout
        self._target = None
        if {"target_position", "target_quat"} <= {b.name for b in layout}:
            self._target = layout["target_position"].slice, layout["target_quat"].slice
            self.size += 8

    def start(self, obs: np.ndarray) -> np.ndarray:
        features = super().start(obs)
        self._gyro = np.asarray(obs[self._gyro_slice], dtype=np.float64)
        self.autopilot.start(quat_yaw(obs[self._quat_slice]))
        return features

    def observe(self, obs: np.ndarray) -> np.ndarray:
        self._gyro = np.asarray(obs[self._gyro_slice], dtype=np.float64)
        features = super().observe(obs)
        if self._target is None:
            return features
        yaw = matrix_to_euler(self._estimator.R)[2]
        c, n = math.cos(yaw), math.sin(yaw)
        turn = np.array([[c, n, 0.0], [-n, c, 0.0], [0.0, 0.0, 1.0]])  # world -> heading
        position, quat = (np.asarray(obs[i], dtype=np.float64) for i in self._target)
        error = quat_yaw(quat) - yaw
        heading = np.concatenate(
            [
                turn @ (position - features[0:3]),
                turn @ features[3:6],
                [math.sin(error), math.cos(error)],
            ]
        )
        return np.concatenate([features, heading.astype(np.float32)])

    def command(self, action: np.ndarray) -> np.ndarray:
        """The env action (rotor speeds in its units) for an autopilot ``action``."""
        w = self.autopilot.rotor_speeds(action, self._estimator.R, self._gyro)
        return self._scaling.to_env(w).astype(np.float32)


class HeadingObserver:
    """The ballbot's goal error and velocities in its heading frame.

    The ballbot turns about its vertical as it balances, and its wheels push in its body
    frame: a policy on world-frame errors must learn a map that turns with the yaw (and
    wraps at +-pi). This observer rotates the goal error, the ball velocity and the goal
    velocity (``ball_position``, ``ball_velocity``, ``goal``, ``goal_velocity``) by minus
    the estimated yaw (``attitude``) and adds sin and cos of the yaw error: 8 features,
    from this step's observation alone.
    """

    size = 8

    def __init__(self, env: gym.Env) -> None:
        u = env.unwrapped
        s = {b.name: b.slice for b in getattr(u, "obs_layout", ())}
        need = ("attitude", "ball_position", "ball_velocity", "goal", "goal_velocity")
        if not set(need) <= set(s):
            raise ValueError(
                f"the heading observer needs a ballbot env ({', '.join(need)} blocks); "
                f"{u.spec.id if u.spec else type(u).__name__} has {sorted(s)}"
            )
        self._s = s

    def start(self, obs: np.ndarray) -> np.ndarray:
        return self.observe(obs)

    def observe(self, obs: np.ndarray) -> np.ndarray:
        s, o = self._s, np.asarray(obs, dtype=np.float64)
        yaw = o[s["attitude"]][2]
        goal, rate = o[s["goal"]], o[s["goal_velocity"]]
        c, n = np.cos(yaw), np.sin(yaw)
        turn = np.array([[c, n], [-n, c]])  # world -> heading frame
        error = goal[2] - yaw
        return np.concatenate(
            [
                turn @ (goal[:2] - o[s["ball_position"]]),
                turn @ o[s["ball_velocity"]],
                turn @ rate[:2],
                [np.sin(error), np.cos(error)],
            ]
        ).astype(np.float32)

    def sent(self, action: np.ndarray) -> None:
        """Nothing to hear: the features come from the observation alone."""


OBSERVERS = {"mocap": MocapObserver, "autopilot": AutopilotObserver, "heading": HeadingObserver}


def make_observer(name: str, env: gym.Env) -> MocapObserver | HeadingObserver:
    if name not in OBSERVERS:
        raise ValueError(f"unknown observer {name!r}; known: {sorted(OBSERVERS)}")
    return OBSERVERS[name](env)


class Observed(gym.Wrapper):
    """The env's observation followed by an observer's estimate (``OBSERVERS[observer]``).

    The baselines train with it where ``observer`` is set in their hyperparameters; a
    policy file's sidecar names the observer, and ``nocgym.rl.artifact`` runs it when
    the policy acts. Actions reach the env unchanged (the observer only hears of them),
    unless the observer flies the robot itself (``autopilot``): then the actions are its
    commands, in ``[-1, 1]``, and it sends the env what they ask for.
    """

    def __init__(self, env: gym.Env, observer: str) -> None:
        super().__init__(env)
        space = env.observation_space
        if not (isinstance(space, gym.spaces.Box) and len(space.shape) == 1):
            raise ValueError(f"Observed needs a flat Box observation space, got {space}")
        self.observer = make_observer(observer, env)
        inf = np.full(self.observer.size, np.inf, dtype=np.float32)
        self.observation_space = gym.spaces.Box(
            np.concatenate([space.low, -inf]), np.concatenate([space.high, inf]), dtype=np.float32
        )
        self._command = getattr(self.observer, "command", None)
        if self._command is not None:
            self.action_space = gym.spaces.Box(-1.0, 1.0, (self.observer.commands,), np.float32)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return np.concatenate([obs, self.observer.start(obs)]), info

    def step(self, action):
        if self._command is not None:
            action = self._command(action)
        self.observer.sent(action)
        obs, reward, terminated, truncated, info = self.env.step(action)
        obs = np.concatenate([obs, self.observer.observe(obs)])
        return obs, reward, terminated, truncated, info
