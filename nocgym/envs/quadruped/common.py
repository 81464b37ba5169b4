"""What the quadruped tasks share: the start, the fall rule, the common reward terms and
metrics, the plank under one foot and the operator's joystick schedule."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.quadruped.robot import QuadrupedEnv
from nocgym.sim.task import Task

FALL_TILT = math.radians(50.0)  # beyond this roll/pitch the robot has fallen
FALL_HEIGHT = 0.5  # of the standing height: a base below it sits on its folded legs
INITIAL_OFFSET = 0.01  # rad, largest initial offset of each joint from the standing pose
PLANK_RISE = 0.2  # s the plank takes to rise to its height


def command_schedule(
    rng: np.random.Generator, duration: float, limits: tuple[float, float, float]
) -> tuple[list[float], list[tuple[float, float, float]]]:
    """Segment start times [s] and joystick commands (vx, vy, yaw rate) of an operator.

    Zero for the first 2 s (trot in place), then segments of 2-4 s, each a random command
    within ``limits`` or, one time in four, zero again.
    """
    starts, commands = [0.0], [(0.0, 0.0, 0.0)]
    t = 2.0
    while t < duration:
        starts.append(t)
        if rng.uniform() < 0.25:
            commands.append((0.0, 0.0, 0.0))
        else:
            commands.append(tuple(float(rng.uniform(-v, v)) for v in limits))
        t += float(rng.uniform(2.0, 4.0))
    return starts, commands


class QuadrupedTask(Task[QuadrupedEnv]):
    """The part every quadruped task shares (its documentation is in each task's).

    ## Rewards
    The reward is the sum of the ``reward_*`` terms in ``info``, each a rate per second
    of simulated time (times ``dt``), from the true state. Every task has

    - ``reward_alive = alive_weight`` while not fallen;
    - ``reward_orientation = -orientation_weight * tilt^2`` (roll/pitch from level, rad);
    - ``reward_effort = -effort_weight * mean((tau / torque_limit)^2)``;
    - ``reward_height = -height_weight * (z - z_stand)^2`` (not during a jump's flight),

    and its own terms.

    ## Starting state
    Standing pose with each joint offset by up to 0.01 rad (``reset`` option
    ``joint_offset``), feet on the ground, at rest; the actuators already deliver the
    gravity-compensating torques.

    ## Plank
    With ``plank=True`` (Stand's default) a plank (0.3 x 0.2 m) rises by
    ``plank_height`` (HyQ 5 cm, ANYmal 4 cm) in 0.2 s under a random foot at a random
    time in 2-6 s and stays there (the Paper IV experiment).

    ## Episode end and outcome
    Terminates on a fall (``failure="fell"``); truncated at ``duration``. Every step's
    ``info`` has ``orientation_error`` (tilt [rad]) and ``position_error`` [m]. The
    outcome has ``falls``, ``fall_cause`` (``"trunk_contact"``, ``"tilt"``,
    ``"collapsed"``), ``max_orientation_error`` [rad], ``rms_position_error`` [m],
    ``final_position_error`` [m], the task's metrics, ``torque_peak`` [N m] (largest
    applied |torque| of any joint), ``torque_peaks`` per joint, ``energy`` [J] (``int sum
    |tau dq| dt``) and ``episode_time`` [s].

    ## Common arguments
    | argument | default | meaning |
    |---|---|---|
    | ``duration`` | per task | episode length [s] |
    | ``plank`` | ``True`` for Stand | raise the plank under one foot |
    | ``plank_height`` | per robot | plank lift [m] |
    | ``alive_weight``, ``orientation_weight`` | 1, 5 | reward weights |
    | ``height_weight``, ``effort_weight`` | 10, 0.1 | reward weights |
    """

    task_error = "final_position_error"
    pushes = False  # whether the profile's pushes act (the Stand task's option)
    plank_default = False

    def __init__(
        self,
        duration: float | None = None,
        plank: bool | None = None,
        plank_height: float | None = None,
        alive_weight: float = 1.0,
        orientation_weight: float = 5.0,
        height_weight: float = 10.0,
        effort_weight: float = 0.1,
    ) -> None:
        if duration is not None:
            duration = float(duration)
            if not (math.isfinite(duration) and duration > 0):
                raise ValueError(f"duration must be > 0 s, got {duration!r}")
            self.duration = duration
        self.plank = self.plank_default if plank is None else bool(plank)
        if plank_height is not None and not 0 < plank_height <= 0.1:
            raise ValueError(f"plank_height must be in (0, 0.1] m, got {plank_height!r}")
        self._plank_height = plank_height
        self.weights: dict[str, float] = {}
        self._weigh(
            alive=alive_weight,
            orientation=orientation_weight,
            height=height_weight,
            effort=effort_weight,
        )

    def _weigh(self, **weights: float) -> None:
        """Adds a task's own reward weights, checked as the common ones."""
        for name, w in weights.items():
            if not (math.isfinite(w) and w >= 0):
                raise ValueError(f"{name}_weight must be finite and >= 0, got {w!r}")
        self.weights.update(weights)

    def bind(self, env: QuadrupedEnv) -> None:
        super().bind(env)
        f = env.facts
        self.plank_height = f.plank_height if self._plank_height is None else self._plank_height
        self._command_limits = f.trot_command
        self._slot = slice(env.obs_layout["contact"].start + 4, env.obs_layout.size)
        self._values: list[float] = []  # the task's observation blocks

    # -- episode --------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        env = self.env
        env.place_standing(rng, float(options.get("joint_offset", INITIAL_OFFSET)))
        self._plank_event: tuple[float, int, tuple[float, float]] | None = None
        if self.plank:
            start = float(rng.uniform(2.0, min(6.0, max(2.0, self.duration - 1.0))))
            foot = int(rng.integers(4))
            self._plank_event = (start, foot, (0.0, 0.0))
        self._plank_lift = -1.0  # current plank top height [m]; < 0: hidden
        self._start(options)
        # Every task draws the operator's schedule (Trot follows it): the random numbers
        # an episode draws after it are the same whatever the task.
        self._schedule = command_schedule(rng, self.duration, self._command_limits)
        self._sq_position = 0.0
        self._max_tilt = 0.0
        self._steps = 0
        self._fall_cause = ""
        self._fallen = False
        self._position_error = 0.0
        self._tilt = 0.0
        self._reset_episode()
        self._update_inputs(0.0)

    def _start(self, options: dict[str, Any]) -> None:
        """Reads the task's reset options (before the joystick schedule is drawn)."""

    def _reset_episode(self) -> None:
        """Clears the task's own episode state and metrics."""

    def _update_inputs(self, t: float) -> None:
        """Sets the task's observation values (``self._values``) as they stand at ``t``."""

    def before_physics(self) -> None:
        env = self.env
        self._update_inputs(env.next_time)
        if self._plank_event is not None:
            self._move_plank(env.time)

    def _move_plank(self, t: float) -> None:
        start, foot, _ = self._plank_event
        if t < start:
            return
        if self._plank_lift < 0:  # place it under the foot, just below the floor
            self._plank_event = (start, foot, self.env.foot_xy(foot))
        _, _, (x, y) = self._plank_event
        # Rises through the floor in 0.2 s, lifting the foot on it.
        lift = self.plank_height * min(1.0, (t + self.env.dt - start) / PLANK_RISE)
        self._plank_lift = lift
        self.env.show_plank(x, y, lift)

    def observe(self, obs: np.ndarray) -> None:
        if self._values:
            obs[self._slot] = self._values

    # -- rewards, metrics, episode end ----------------------------------------------------
    def reward_terms(self, action: np.ndarray) -> dict[str, float]:
        env = self.env
        s = env.base_state()
        w, dt = self.weights, env.dt
        fallen = self._fell(s)
        terms = {
            "reward_alive": 0.0 if fallen else w["alive"] * dt,
            "reward_orientation": -w["orientation"] * s["tilt"] ** 2 * dt,
            "reward_effort": -w["effort"] * env.effort() * dt,
        }
        self._steps += 1
        self._max_tilt = max(self._max_tilt, s["tilt"])
        in_flight = self._task_terms(s, terms, env.time)
        height_err = s["z"] - env.standing_height - max(0.0, self._plank_lift) / 4
        terms["reward_height"] = 0.0 if in_flight else -w["height"] * height_err**2 * dt
        self._sq_position += self._position_error**2
        self._tilt = s["tilt"]
        self._fallen = fallen
        return terms

    def _task_terms(self, s: dict[str, float], terms: dict[str, float], t: float) -> bool:
        """Adds the task's reward terms for the true state ``s`` at time ``t``, sets
        ``self._position_error``; True while the robot is meant to be in flight."""
        raise NotImplementedError

    def _fell(self, s: dict[str, float]) -> bool:
        if self.env.trunk_touching():
            self._fall_cause = self._fall_cause or "trunk_contact"
            return True
        if s["tilt"] > FALL_TILT:
            self._fall_cause = self._fall_cause or "tilt"
            return True
        if s["z"] < FALL_HEIGHT * self.env.standing_height:
            self._fall_cause = self._fall_cause or "collapsed"
            return True
        return False

    def failure(self) -> str:
        return "fell" if self._fallen else ""

    def step_info(self, info: dict[str, Any]) -> None:
        info["orientation_error"] = self._tilt
        info["position_error"] = self._position_error

    def metrics(self) -> dict[str, Any]:
        env = self.env
        fell = self._fallen and not env.diverged
        out: dict[str, Any] = {
            "falls": int(fell),
            "fall_cause": self._fall_cause if fell else "",
            "max_orientation_error": self._max_tilt,
            "rms_position_error": math.sqrt(self._sq_position / max(1, self._steps)),
            "final_position_error": self._position_error,
        }
        self._task_metrics(out, max(1, self._steps))
        peaks = env.actuator_peak
        out.update(
            {
                "torque_peak": float(peaks.max()),
                "torque_peaks": dict(zip(env.joint_names, peaks.tolist(), strict=True)),
                "energy": float(env.actuator_work.sum()),
                "episode_time": env.time,
            }
        )
        return out

    def _task_metrics(self, out: dict[str, Any], steps: int) -> None:
        """Adds the task's own metrics to the outcome ``out`` (``steps`` scored, >= 1)."""

    def true_state(self) -> dict[str, Any]:
        return {"plank_height": max(0.0, self._plank_lift)}
