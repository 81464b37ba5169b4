"""Position steps for the linear joint: the task of thesis Paper VI's experiment."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.joint.robot import FORCE_LIMIT, TRAVEL, JointEnv
from nocgym.sim.rewards import tolerance
from nocgym.sim.task import Task


class TrackSteps(Task[JointEnv]):
    """Track position steps with the slider.

    Every ``step_interval`` seconds the target position jumps to a new value drawn from
    ``[-step_size, step_size]`` m; the slider should follow. ``options["targets"]`` in
    ``reset`` fixes the schedule (for experiments).

    ## Observation
    | block | unit | description |
    |---|---|---|
    | ``target`` | m | target position of the task |

    ## Rewards (dense and bounded, for learning)
    ``reward = reward_tracking + reward_effort`` with ``reward_tracking =
    tracking_weight * (tolerance(e, settle_tolerance, step_size) + tolerance(e, 0,
    settle_tolerance)) / 2 * dt`` for the error ``e = target - x``, and ``reward_effort =
    -effort_weight * (force / 150 N)^2 * dt``, with ``x`` the true position and ``force``
    the force the actuator delivered. ``tolerance(e, bound, margin)``
    (``nocgym.sim.rewards``) is 1 for ``|e| <= bound`` and falls as a Gaussian to 0.1 one
    ``margin`` beyond it: the first term pulls from a whole step away, the second pays
    for the last millimetres (0.1 at the success tolerance, 1 on target). Every step
    earns at most ``tracking_weight * dt``. The reward is positive while the slider is
    near its target: leaving the rail ends the episode and forfeits the rest, so failing
    never pays.

    ## Starting state
    At rest at x = 0; the first target is drawn at t = 0.

    ## Episode end and outcome
    Truncated after 2 s (``duration``, also the registered step limit). Success: every
    target was reached (the error at the end of each hold, just before the next jump, is
    below ``settle_tolerance``), else ``failure="not_settled"``. The outcome has
    ``tracking_rmse`` [m] (the task error), ``worst_settle_error`` [m], ``max_force``
    [N] and ``energy`` (actuator work |f v| integrated at physics rate) [J].

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``step_size`` | ``0.1`` | largest target magnitude [m] |
    | ``step_interval`` | ``0.5`` | time between target jumps [s] |
    | ``tracking_weight`` | ``1.0`` | weight of the tracking term |
    | ``effort_weight`` | ``0.01`` | weight of the effort term |
    | ``settle_tolerance`` | ``0.005`` | largest error at the end of a hold for success [m] |
    """

    name = "steps"
    task_error = "tracking_rmse"
    duration = 2.0
    blocks = (("target", 1, "m", "rail", "target position"),)

    def __init__(
        self,
        step_size: float = 0.1,
        step_interval: float = 0.5,
        tracking_weight: float = 1.0,
        effort_weight: float = 0.01,
        settle_tolerance: float = 0.005,
    ) -> None:
        if not (0 < step_size < TRAVEL):
            raise ValueError(f"step_size must be in (0, {TRAVEL}) m, got {step_size!r}")
        if not step_interval > 0:
            raise ValueError(f"step_interval must be > 0 s, got {step_interval!r}")
        if not settle_tolerance > 0:  # also the margin of the fine tracking reward
            raise ValueError(f"settle_tolerance must be > 0 m, got {settle_tolerance!r}")
        self.step_size, self.step_interval = step_size, step_interval
        self.tracking_weight, self.effort_weight = tracking_weight, effort_weight
        self.settle_tolerance = settle_tolerance

    def bind(self, env: JointEnv) -> None:
        super().bind(env)
        if self.step_interval < env.dt:
            raise ValueError(
                f"step_interval must be at least one control step ({env.dt} s), "
                f"got {self.step_interval!r}"
            )
        self._slot = env.obs_layout["target"].start
        self._steps_per_target = max(1, round(self.step_interval / env.physics_dt))
        # Reward weights folded with their scales and dt, once.
        self._tracking_gain = self.tracking_weight * env.dt
        self._effort_gain = self.effort_weight / FORCE_LIMIT**2 * env.dt

    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        n = int(np.ceil(self.duration / self.step_interval)) + 1
        self.targets = rng.uniform(-self.step_size, self.step_size, size=n)
        if "targets" in options:  # a fixed schedule, for experiments
            targets = np.atleast_1d(np.asarray(options["targets"], dtype=np.float64))
            if targets.size == 0 or not np.all(np.abs(targets) < TRAVEL):
                raise ValueError(f"options['targets'] must be positions within +-{TRAVEL} m")
            self.targets = targets
        self._target = float(self.targets[0])
        self.env.show_target(self._target)
        # The last hold is the one that starts before the episode ends.
        holds = math.ceil(self.duration / self.step_interval - 1e-9)
        self._interval, self._last_interval = 0, min(len(self.targets), holds) - 1
        self._settle_errors: list[float] = []
        self._sq_error = 0.0
        self._scored = 0

    def before_physics(self) -> None:
        # The target of the time this step ends at: the observation then shows the target
        # the step was scored against.
        env = self.env
        k = min((env.steps + env.decimation) // self._steps_per_target, self._last_interval)
        if k != self._interval:  # a jump: the last hold is over, score where it ended
            self._settle_errors.append(abs(self._target - env.position))
            self._interval = k
            self._target = float(self.targets[k])
            env.show_target(self._target)

    def observe(self, obs: np.ndarray) -> None:
        obs[self._slot] = self._target

    def reward_terms(self, action: np.ndarray) -> dict[str, float]:
        error = self._target - self.env.position
        force = self.env.delivered_force
        self._sq_error += error * error
        self._scored += 1
        return {
            # A coarse term that pulls from a step away, a fine one that pays for the
            # last millimetres (success is judged at settle_tolerance).
            "reward_tracking": self._tracking_gain
            * 0.5
            * (
                tolerance(error, self.settle_tolerance, self.step_size)
                + tolerance(error, 0.0, self.settle_tolerance)
            ),
            "reward_effort": -self._effort_gain * force * force,
        }

    def metrics(self) -> dict[str, Any]:
        env = self.env
        errors = [*self._settle_errors, abs(self._target - env.position)]
        return {
            "tracking_rmse": math.sqrt(self._sq_error / max(1, self._scored)),
            "worst_settle_error": max(errors),
            "max_force": float(env.actuator_peak[0]),
            "energy": float(env.actuator_work[0]),
        }

    def verdict(self, metrics: dict[str, Any]) -> str:
        return "" if metrics["worst_settle_error"] < self.settle_tolerance else "not_settled"

    def true_state(self) -> dict[str, Any]:
        return {"target": self._target}
