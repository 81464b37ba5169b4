"""Fly through a window of the wall, or through one of two whose target switches mid-flight."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from nocgym.envs.hexrotor.flight import FlightTask
from nocgym.envs.hexrotor.robot import HexrotorEnv
from nocgym.envs.hexrotor.room import HORIZONTAL_WINDOW, TILTED_WINDOW, WINDOWS, Window


class WindowPass(FlightTask):
    """Fly the Firefly hexrotor through a window in a wall (thesis Paper I, Fig. 3.6).

    The wall is the plane x = 0 (0.04 m thick, y in [-3.4, 1.0] m, 2 m high). The
    default window is the thesis's tilted one: 0.85 x 0.4 m, long side rolled by -30 deg
    about x, centred at (0, -1.87, 0.83) m, inside a 0.04 m frame; the vehicle (0.64 x
    0.2 m with its markers) fits only when rolled with it. ``window="left"`` takes the
    horizontal 1.0 x 0.6 m window of the two-window task instead. The vehicle starts
    1.6-2 m in front of the wall and should pass through the window at ``pass_time``.

    ## Observation (after the robot's blocks)
    | block | unit | frame | description |
    |---|---|---|---|
    | ``window_position`` | m | world | centre of the window |
    | ``window_quat`` | - | world<-window | orientation: long side along its y axis |
    | ``window_size`` | m | window | long and short side of the opening |
    | ``pass_time`` | s | | desired time of the pass (compare with ``time``) |

    ## Pass metrics
    When the vehicle's centre crosses the wall plane (interpolated between control
    steps), ``info["pass"]`` reports ``window`` (name, or ``None`` outside every
    opening), ``time``, ``time_error`` (to ``pass_time``) [s], ``position`` [m],
    ``offset`` (u, v) from the window centre along its long and short sides [m],
    ``offset_error`` (its norm) [m], ``roll`` (angle of the rotor plane in the wall
    plane, same convention as the window roll) and ``roll_error`` [rad], and ``speed``
    [m/s]; ``outcome["pass"]`` repeats it, ``outcome["target"]`` names the target.

    ## Rewards
    ``reward = reward_progress + reward_pass + reward_precision + reward_effort +
    reward_crash``: ``reward_progress = progress_weight (d_prev - d)`` with d the
    distance to the window centre until the pass; ``reward_pass = pass_bonus`` and
    ``reward_precision = precision_bonus exp(-((offset_error / 0.1)^2 + (roll_error /
    0.17)^2 + (time_error / 0.25)^2) / 2)`` on the step of a clean pass through the
    target window; effort and crash terms as in every flight task
    (``nocgym.envs.hexrotor.flight.FlightTask``).

    ## Starting state
    At rest, 1.6-2 m in front of the wall (x), within 0.3 m of the window centre in y,
    z in [0.6, 1.1] m, heading within 0.1 rad of +x. ``reset(options=...)`` accepts
    ``start_position`` and ``start_yaw``.

    ## Episode end and outcome
    Also ends with ``failure = "missed_window"`` when the vehicle crosses the wall plane
    outside the target window (through another window, or around the wall). ``duration``
    3.5 s. Success: a pass through the target window and no failure until the end;
    ``failure = "timeout"`` if the vehicle never crossed. The task error is
    ``position_rms``, the distance to the window centre over all steps. Rendered from
    camera ``window``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``window`` | ``"right"`` | ``"right"`` (tilted, thesis) or ``"left"`` (horizontal) |
    | ``windows`` | ``None`` | own ``Window`` tuple instead, the first one the target |
    | ``pass_time`` | ``2.0`` | desired time of the pass [s] |
    | ``duration`` | ``3.5`` | episode length [s] |
    | ``progress_weight`` | ``1.0`` | [1/m] |
    | ``pass_bonus``, ``precision_bonus`` | ``5.0``, ``5.0`` | |
    | ``effort_weight``, ``crash_penalty`` | ``0.05``, ``10.0`` | as in ``hover`` |
    """

    name = "window"
    camera = "window"
    blocks: tuple[tuple, ...] = (
        ("window_position", 3, "m", "world", "centre of the target window"),
        ("window_quat", 4, "-", "world<-window", "orientation of the target window"),
        ("window_size", 2, "m", "window", "long and short side of the opening"),
        ("pass_time", 1, "s", "", "desired time of the pass since the episode started"),
    )

    def __init__(
        self,
        window: str = "right",
        pass_time: float = 2.0,
        duration: float = 3.5,
        progress_weight: float = 1.0,
        pass_bonus: float = 5.0,
        precision_bonus: float = 5.0,
        effort_weight: float = 0.05,
        crash_penalty: float = 10.0,
        *,
        windows: Sequence[Window] | None = None,
    ) -> None:
        if windows is None:
            if window not in WINDOWS:
                raise ValueError(f"unknown window {window!r}; use one of {sorted(WINDOWS)}")
            windows = (WINDOWS[window],)
        if not 0 < pass_time < duration:
            raise ValueError(f"pass_time must lie in (0, duration = {duration}) s")
        super().__init__(duration, effort_weight, crash_penalty)
        self.pass_time = float(pass_time)
        self.progress_weight, self.pass_bonus = progress_weight, pass_bonus
        self.precision_bonus = precision_bonus
        self.windows = tuple(windows)  # the robot builds the wall with them
        self.target = self.windows[0]
        self._wall_x = self.target.centre[0]
        self.passed: dict[str, Any] = {}

    def bind(self, env: HexrotorEnv) -> None:
        super().bind(env)
        self._slots = [env.obs_layout[name].slice for name, *_ in self.blocks]

    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        self._set_target(self.target)
        self._fly_from(rng, self.target.centre[1], options)

    def _set_target(self, window: Window) -> None:
        self.target = window
        self.reference = np.array(window.centre)

    def _fly_from(self, rng: np.random.Generator, centre_y: float, options: dict[str, Any]) -> None:
        """Starts 1.6-2 m in front of the wall, within 0.3 m of ``centre_y``."""
        self.passed, self._new_pass, self._miss = {}, False, ""
        x = self._wall_x - rng.uniform(1.6, 2.0)
        start = np.array([x, centre_y + rng.uniform(-0.3, 0.3), rng.uniform(0.6, 1.1)])
        start = self.start(start, rng.uniform(-0.1, 0.1), options)
        # The vehicle's position after the reset (a free body sits where its joint says).
        self._prev_distance = math.dist(start, self.reference)

    def observe(self, obs: np.ndarray) -> None:
        w = self.target
        values = (w.centre, w.quat, w.size, self.pass_time)
        for s, value in zip(self._slots, values, strict=False):
            obs[s] = value

    def _cross(self) -> None:
        """Records the pass when the vehicle's centre crossed the wall plane this step."""
        env = self.env
        self._new_pass = False
        prev, p1 = env.previous_position, env.position
        x0, x1 = float(prev[0]), float(p1[0])
        if self.passed or not x0 < self._wall_x <= x1:
            return
        lam = (self._wall_x - x0) / (x1 - x0)
        p = prev + lam * (p1 - prev)
        n = env.previous_z + lam * (env.body_z - env.previous_z)
        roll = math.atan2(-float(n[1]), float(n[2]))  # rotor plane's line in the wall plane
        t = (env.steps - env.decimation * (1.0 - lam)) * env.physics_dt
        inside = next((w for w in self.windows if w.contains(p)), None)
        u, v = self.target.offset(p)
        self.passed = {
            "window": None if inside is None else inside.name,
            "time": t,
            "time_error": t - self.pass_time,
            "position": p.tolist(),
            "offset": (u, v),
            "offset_error": math.hypot(u, v),
            "roll": roll,
            "roll_error": (roll - self.target.roll + math.pi / 2) % math.pi - math.pi / 2,
            "speed": math.sqrt(float(env.velocity @ env.velocity)),
        }
        self._new_pass = True
        if inside is not self.target:
            self._miss = "missed_window"

    def reward_terms(self, action: np.ndarray) -> dict[str, float]:
        self._cross()
        d = self.track()  # to the window centre
        terms = {"reward_progress": 0.0, "reward_pass": 0.0, "reward_precision": 0.0}
        if not self.passed or self._new_pass:
            terms["reward_progress"] = self.progress_weight * (self._prev_distance - d)
        self._prev_distance = d
        if self._new_pass and not (self.env.crash or self._miss):
            r = self.passed
            z = (
                (r["offset_error"] / 0.1) ** 2
                + (r["roll_error"] / 0.17) ** 2
                + (r["time_error"] / 0.25) ** 2
            )
            terms["reward_pass"] = self.pass_bonus
            terms["reward_precision"] = self.precision_bonus * math.exp(-0.5 * z)
        return self.flight_terms(terms, action)

    def failure(self) -> str:
        return self._miss

    def step_info(self, info: dict[str, Any]) -> None:
        super().step_info(info)
        if self._new_pass:
            info["pass"] = dict(self.passed)

    def metrics(self) -> dict[str, Any]:
        return {**super().metrics(), "target": self.target.name, "pass": dict(self.passed)}

    def verdict(self, metrics: dict[str, Any]) -> str:
        return "" if self.passed else "timeout"


class TwoWindowPass(WindowPass):
    """Fly through one of two windows; the target switches mid-flight (thesis Fig. 3.5).

    The wall of the ``window`` task with two windows side by side: ``left``
    (horizontal, 1.0 x 0.6 m, centre (0, -0.47, 0.83) m) and ``right`` (the tilted 0.85 x
    0.4 m window at (0, -1.87, 0.83) m). A target window is drawn; at a random
    ``switch_time`` it becomes the other one, as in the thesis's replanning experiment.
    The target blocks of the observation always describe the active target.

    ## Observation (after the robot's blocks)
    Those of the ``window`` task (for the active target), then
    | block | unit | frame | description |
    |---|---|---|---|
    | ``target_index`` | - | | active target: 0 left, 1 right |

    ## Rewards, pass metrics, episode end
    As in the ``window`` task for the active target; crossing through the other
    window is ``failure = "missed_window"``. ``outcome`` adds ``switch_time`` and
    ``initial_target``. ``duration`` 4 s.

    ## Starting state
    At rest, 1.6-2 m in front of the wall, within 0.3 m (y) of the point between the
    windows. ``reset(options=...)`` also accepts ``target`` (``"left"``/``"right"`` or
    0/1, the initial target) and ``switch_time`` [s] (``math.inf``: no switch).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``pass_time`` | ``2.5`` | desired time of the pass [s] |
    | ``duration`` | ``4.0`` | episode length [s] |
    | ``switch_time`` | ``(0.5, 1.2)`` | range of the switch time [s] |
    | others | | as in the ``window`` task |
    """

    name = "two_window"
    blocks = (
        *WindowPass.blocks,
        ("target_index", 1, "-", "", "active target window: 0 left, 1 right"),
    )
    targets = (HORIZONTAL_WINDOW, TILTED_WINDOW)

    def __init__(
        self,
        pass_time: float = 2.5,
        duration: float = 4.0,
        switch_time: tuple[float, float] = (0.5, 1.2),
        progress_weight: float = 1.0,
        pass_bonus: float = 5.0,
        precision_bonus: float = 5.0,
        effort_weight: float = 0.05,
        crash_penalty: float = 10.0,
    ) -> None:
        if not 0 <= switch_time[0] <= switch_time[1]:
            raise ValueError(f"switch_time {switch_time!r} must be 0 <= min <= max")
        super().__init__(
            pass_time=pass_time,
            duration=duration,
            progress_weight=progress_weight,
            pass_bonus=pass_bonus,
            precision_bonus=precision_bonus,
            effort_weight=effort_weight,
            crash_penalty=crash_penalty,
            windows=self.targets,
        )
        self.switch_range = switch_time
        self.switch_time = math.inf
        self.initial_target = self._index = 0

    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        index = int(rng.integers(2))
        switch = rng.uniform(*self.switch_range)
        target = options.get("target", index)
        names = [w.name for w in self.targets]
        index = names.index(target) if isinstance(target, str) else int(target)
        self.switch_time = float(options.get("switch_time", switch))
        self.initial_target = index
        dt = self.env.physics_dt
        self._switch_step = round(self.switch_time / dt) if math.isfinite(self.switch_time) else -1
        self._select(index)
        self._fly_from(rng, (self.targets[0].centre[1] + self.targets[1].centre[1]) / 2, options)

    def _select(self, index: int) -> None:
        self._index = index
        self._set_target(self.targets[index])

    def before_physics(self) -> None:
        # Switch so that the observation at the switch time shows the new target.
        env = self.env
        if env.steps < self._switch_step <= env.steps + env.decimation:
            self._select(1 - self._index)
            self._prev_distance = math.dist(env.position, self.reference)

    def observe(self, obs: np.ndarray) -> None:
        super().observe(obs)
        obs[self._slots[-1]] = float(self._index)

    def metrics(self) -> dict[str, Any]:
        return {
            **super().metrics(),
            "initial_target": self.targets[self.initial_target].name,
            "switch_time": self.switch_time,
        }
