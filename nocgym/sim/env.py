"""The MuJoCo robot env that every nocgym env subclasses.

One ``step(action)`` is, in order (DESIGN.md, "The env step"):

1. validate the action (wrong shape or NaN/inf raise; out of bounds is clipped and
   flagged in ``info["action_clipped"]``) and map it to physical units
   (``nocgym.sim.actions``: by default actions are normalized to [-1, 1] around the
   robot's nominal operating point; ``action_units="physical"`` takes the limits);
2. setpoint delay line;            \\
3. embedded low-level controller;   |  at physics rate, ``decimation`` times, in the
4. actuator model and saturation;   |  compiled loop of ``_hardware.cpp``
5. ``mj_step2``, ``mj_step1``;      |
6. sensor models;                   |
7. measurement delay line;         /
8. the task reads the delayed measurements into the observation, reward terms and
   termination (it never steps physics).

A subclass is a robot: it supplies the model, the actuation, the sensor channels of its
observation blocks (``observe_channels``), named state accessors and ``nominal_model()``.
It runs one ``nocgym.sim.task.Task``, which brings the observation blocks after the
robot's, the initial state, the reward terms, the failure rule and the metrics; the env
owns the observation buffer (``self._obs``), truncation at ``task.duration`` and the
outcome. The hardware comes from a profile (see ``nocgym.sim.profile``). Observations are
float32 vectors (``observation_space``), actions float32 boxes.

The last step of every episode (terminated or truncated) reports it the same way in
every env (``OUTCOME_SCHEMA``): ``info["is_success"]`` (bool), ``info["failure"]``
(``""`` on success, else the reason) and ``info["outcome"]``, a dict of the episode's
metrics (numbers, bools, strings, small dicts of them) that repeats ``is_success`` and
``failure`` and names the task's headline error: ``task_error`` (its value) and
``task_error_metric`` (which metric it is). Benchmarks read only ``outcome``.
"""

from __future__ import annotations

import ctypes
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from nocgym.sim import _hardware
from nocgym.sim.actions import ActionScaling
from nocgym.sim.checks import checked_init
from nocgym.sim.disturbances import ParameterRandomizer, WindState
from nocgym.sim.hardware import Delay, SensorModel
from nocgym.sim.layout import ObsLayout
from nocgym.sim.profile import HardwareProfile, Presets, load_presets
from nocgym.sim.task import Task

ACTION_MODES = ("torque", "position", "pd_ff")
# The keys every episode's outcome has, whatever the task (its metrics follow them).
OUTCOME_SCHEMA = ("is_success", "failure", "task_error", "task_error_metric")


@functools.cache
def _mujoco_library() -> ctypes.CDLL:
    """The MuJoCo shared library the bindings loaded (dlopen returns the same handle)."""
    folder = Path(mujoco.__file__).parent
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        found = sorted(folder.glob(pattern))
        if found:
            return ctypes.CDLL(str(found[0]))
    raise RuntimeError(f"no MuJoCo shared library found next to {mujoco.__file__}")


@functools.cache
def mj_stage_addresses() -> tuple[int, int]:
    """Addresses of ``mj_step1`` and ``mj_step2``."""
    lib = _mujoco_library()
    return tuple(ctypes.cast(f, ctypes.c_void_p).value for f in (lib.mj_step1, lib.mj_step2))


@functools.cache
def mju_user_error_address() -> int:
    """Address of MuJoCo's ``mju_user_error`` handler pointer, for the loop's error hook."""
    return ctypes.addressof(ctypes.c_void_p.in_dll(_mujoco_library(), "mju_user_error"))


@dataclass(frozen=True)
class Actuation:
    """One actuated input: the MuJoCo actuator, its joint and its embedded low-level PD.

    ``kp``/``kd`` are the gains of the joint PD that position modes run at physics rate,
    reading the sensors named ``position_sensor``/``velocity_sensor`` (as the robot's
    joint controller reads its encoders). ``square_output`` maps the actuator output y
    to ``output_gain * y |y|`` (rotor speed to thrust).
    """

    actuator: str
    joint: str | None = None
    kp: float = 0.0
    kd: float = 0.0
    position_sensor: str | None = None
    velocity_sensor: str | None = None
    square_output: bool = False
    output_gain: float = 1.0


class RobotEnv(gym.Env[np.ndarray, np.ndarray]):
    """Base of every nocgym env: MuJoCo at physics rate behind a hardware profile."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 50}
    robot: ClassVar[str]  # presets file: nocgym/envs/profiles/<robot>.toml
    episode_seconds: ClassVar[float] = 10.0  # how far ahead pushes are scheduled
    duration: float = math.inf  # s: the task's episode; the env truncates itself there
    # A subclass with other modes lists them here and maps them in _action_map.
    action_modes: ClassVar[tuple[str, ...]] = ACTION_MODES
    # Sensors that read the time integral of their MuJoCo sensor: an encoder's angle where
    # MuJoCo offers only the velocity (a wheel on a ball joint has no angle to read).
    integrated_sensors: ClassVar[frozenset[str]] = frozenset()
    obs_layout: ObsLayout
    task: Task

    def __init_subclass__(cls, **kwargs: Any) -> None:
        # Every env's constructor arguments pass the common checks (finite, bounded,
        # weights >= 0) before the env's own: one validation layer for every robot.
        super().__init_subclass__(**kwargs)
        init = cls.__dict__.get("__init__")
        if init is not None and not getattr(init, "__checked__", False):
            cls.__init__ = checked_init(init)

    def __init__(
        self,
        xml: str,
        *,
        physics_dt: float,
        control_dt: float,
        actuation: Sequence[Actuation],
        action_mode: str,
        action_low: np.ndarray,
        action_high: np.ndarray,
        profile: str | dict[str, Any] | HardwareProfile,
        task: Task,
        action_units: str = "normalized",
        action_nominal: np.ndarray | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str | int = -1,
    ) -> None:
        if not (physics_dt > 0 and control_dt > 0):
            raise ValueError("physics_dt and control_dt must be > 0 s")
        decimation = round(control_dt / physics_dt)
        if decimation < 1 or abs(decimation * physics_dt - control_dt) > 1e-9 * control_dt + 1e-12:
            raise ValueError(
                f"control_dt {control_dt} s must be a whole multiple of physics_dt {physics_dt} s"
            )
        if action_mode not in self.action_modes:
            raise ValueError(f"unknown action_mode {action_mode!r}; use one of {self.action_modes}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not supported; use 'rgb_array'")
        self.physics_dt = physics_dt
        self.decimation = decimation
        if not isinstance(task, Task):
            raise TypeError(f"task must be a nocgym.sim.task.Task, got {type(task).__name__}")
        self.task = task
        self.duration = task.duration
        self._bound_task: Task | None = None
        self._failure = ""
        self.metadata = {**self.metadata, "render_fps": round(1.0 / control_dt)}
        self.action_mode = action_mode
        self.render_mode = render_mode
        self.width, self.height, self.camera = width, height, camera

        self.model = mujoco.MjModel.from_xml_string(xml)
        self.model.opt.timestep = physics_dt
        if self.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            raise ValueError(
                "RK4 cannot be split into mj_step1/mj_step2; use Euler or implicitfast"
            )
        self.data = mujoco.MjData(self.model)
        warn = mujoco.mjtWarning
        self._blow_ups = [
            self.data.warning[w]
            for w in (warn.mjWARN_BADQACC, warn.mjWARN_BADQVEL, warn.mjWARN_BADQPOS)
        ]
        self._steps = 0
        self.presets: Presets = load_presets(self.robot)
        self.profile = self.presets.resolve(profile)
        self._actuation = tuple(actuation)

        self._channels, sensor_params = self._sensor_channels()
        actuator_params = self._actuator_params()
        self._action_low = np.asarray(action_low, dtype=np.float64)
        self._action_high = np.asarray(action_high, dtype=np.float64)
        self._set_action_scaling(action_units, action_nominal)
        # Any finite float32: nothing is clipped, and a non-finite value is outside.
        big = float(np.finfo(np.float32).max)
        self.observation_space = gym.spaces.Box(
            -big, big, shape=(self.obs_layout.size,), dtype=np.float32
        )
        self._obs = np.zeros(self.obs_layout.size)  # the robot's channels, then the task's
        self._step_limit: int | None = None  # a TimeLimit's, told by LimitAware

        na = len(self._actuation)
        self.measurement = np.zeros(len(sensor_params))
        self.applied = np.zeros((decimation, na))
        self.saturated = np.zeros(na, dtype=np.int64)
        self._base_wrench = np.zeros((self.model.nbody, 6))
        setpoint_max = self.profile.setpoint_delay.step_range(physics_dt, "setpoint delay")[1]
        d = self.data
        self._loop = _hardware.HardwareLoop(
            *mj_stage_addresses(),
            self.model._address,
            d._address,
            decimation,
            d.ctrl,
            d.qpos,
            d.qvel,
            d.actuator_velocity,
            d.sensordata,
            d.xfrc_applied,
            actuator_params,
            sensor_params,
            setpoint_max,
            self._base_wrench,
            self.measurement,
            self.applied,
            self.saturated,
        )
        self._loop.set_error_hook(mju_user_error_address())
        self._action_shape = self.action_space.shape
        self._action = np.zeros(self._action_shape)
        self._loop.set_action_map(
            self._action_map(), self._action_low.tolist(), self._action_high.tolist()
        )
        self._wind_on = bool(self.profile.wind)
        self._randomizer = ParameterRandomizer(self.model, self.profile.randomize)
        self._wind = WindState(
            self.profile.wind, [self._body_id(w.body) for w in self.profile.wind], control_dt
        )
        self._push_bodies = [self._body_id(p.body) for p in self.profile.pushes]
        self.randomized: dict[str, float] = {}
        self.pushes: list[tuple[float, float, str, np.ndarray]] = []  # (start, end, body, wrench)
        self._renderer: mujoco.Renderer | None = None

    # -- timing -------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period [s]: the time one ``step`` advances."""
        return self.physics_dt * self.decimation

    @property
    def time(self) -> float:
        """Simulated time since reset [s]."""
        return self._steps * self.physics_dt

    @property
    def steps(self) -> int:
        """Physics steps since reset."""
        return self._steps

    @property
    def next_time(self) -> float:
        """The time the control step under way ends at [s] (what ``before_physics`` plans for)."""
        return (self._steps + self.decimation) * self.physics_dt

    # -- the loop -----------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        mujoco.mj_resetData(self.model, self.data)
        task = self.task
        if self._bound_task is not task:
            if getattr(task, "env", self) is not self:
                raise ValueError(
                    f"task {task.name!r} already runs in another env: a task holds its "
                    "episode's state, so give each env its own"
                )
            task.bind(self)  # once the robot is whole: its accessors exist
            self._bound_task = task
        self._failure = ""
        self.randomized = self._randomizer.apply(rng)
        self._reset_task(rng, options or {})
        mujoco.mj_forward(self.model, self.data)

        prof, dt = self.profile, self.physics_dt
        act_delays = [
            prof.actuator(a.actuator).delay.draw(rng, dt, "actuator delay") for a in self._actuation
        ]
        sensor_delays: list[int] = []
        for i, ch in enumerate(self._channels):  # one draw per sensor (or frame)
            sensor_delays.append(
                ch.model.delay.draw(rng, dt, f"sensor {ch.sensor!r} delay")
                if ch.delay_from == i
                else sensor_delays[ch.delay_from]
            )
        bias = [ch.model.bias_init_std * rng.standard_normal() for ch in self._channels]
        self._base_wrench[:] = 0.0
        self._wind.reset(rng, self._base_wrench)
        command, output = self._initial_actuation()
        self._loop.reset(
            int(rng.integers(0, 2**63)),
            prof.setpoint_delay.draw(rng, dt, "setpoint delay"),
            act_delays,
            sensor_delays,
            bias,
            np.asarray(command, dtype=np.float64).ravel().tolist(),
            np.asarray(output, dtype=np.float64).tolist(),
        )
        self.pushes = []
        for body, pushes in zip(self._push_bodies, prof.pushes, strict=True):
            for start, end, wrench in pushes.schedule(rng, self.episode_seconds):
                self._loop.add_wrench_event(round(start / dt), round(end / dt), body, list(wrench))
                self.pushes.append((start, end, pushes.body, wrench))
        self.saturated[:] = 0
        self.applied[:] = output  # the actuators hold their initial outputs
        self._steps = 0
        return self._observation().astype(np.float32), {
            "true_state": self._true_state(),
            "randomized": dict(self.randomized),
        }

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self._action_shape:
            raise ValueError(
                f"action has shape {a.shape}, but {type(self).__name__} in action_mode "
                f"{self.action_mode!r} expects shape {self._action_shape}"
            )
        # Validation and clipping first: a refused action must not move the task on.
        beyond = False
        if self._scaling.normalized:
            # Few numpy calls on this per-step path; NaN fails "<= 1" and is refused below.
            if not np.abs(a).max(initial=0.0) <= 1.0:
                bad = np.flatnonzero(~np.isfinite(a))
                if bad.size:
                    i = int(bad[0])
                    raise ValueError(f"action contains NaN or inf at index {i} (value {a[i]})")
                beyond = True
                a = np.clip(a, -1.0, 1.0)
            a = self._scaling.to_physical(a)
            # Against rounding at +-1: the command stays within the limits.
            np.clip(a, self._action_low, self._action_high, out=a)
        action = self._action  # valid until the next step
        clipped = self._loop.set_action(a, action) or beyond
        self._before_physics()
        if self._wind_on:
            self._wind.step(self.np_random, self._base_wrench)
        saturated = self._loop.run()
        self._steps += self.decimation
        obs = self._observation()
        info = self._reward_terms(action)
        reward = float(sum(info.values()))
        info["time"] = self._steps * self.physics_dt
        info["action_clipped"] = clipped
        info["saturated_steps"] = saturated
        info["true_state"] = self._true_state()
        terminated = self._terminated()
        acc, vel, pos = self._blow_ups
        if acc.number or vel.number or pos.number:  # MuJoCo reset the state after a blow-up
            info["diverged"] = True
            terminated = True
        truncated = not terminated and (
            self._truncated()
            or (self._step_limit is not None and self._steps >= self._step_limit * self.decimation)
        )
        self._step_info(info, terminated, truncated)
        return obs.astype(np.float32), reward, terminated, truncated, info

    # -- actions ------------------------------------------------------------------------
    def _set_action_scaling(self, units: str, nominal: np.ndarray | None = None) -> None:
        """Sets ``action_scaling`` and ``action_space`` from the limits and ``nominal``.

        ``nominal=None``: zero where the limits straddle it, else their midpoint. A robot
        whose operating point needs its model (standing torques) calls this again once
        it has it.
        """
        low, high = self._action_low, self._action_high
        if nominal is None:
            nominal = np.where((low < 0) & (0 < high), 0.0, 0.5 * (low + high))
        # _scaling maps what step() receives onto the loop's command; action_scaling is
        # what a policy's action means (the same, but where the env reinterprets actions).
        self._scaling = ActionScaling(low, high, np.asarray(nominal, dtype=np.float64), units)
        self.action_scaling = self._scaling
        self.action_space = self._scaling.space()

    @property
    def action_units(self) -> str:
        """``"normalized"`` ([-1, 1] around the nominal point) or ``"physical"``."""
        return self.action_scaling.units

    def set_step_limit(self, steps: int | None) -> None:
        """Ends episodes after ``steps`` control steps as truncated, with their outcome.

        ``gym.make``'s TimeLimit cuts episodes without telling the env; the wrapper
        ``LimitAware`` passes its limit here so the last step still reports the episode.
        """
        if steps is not None and not (isinstance(steps, int) and steps >= 1):
            raise ValueError(f"step limit must be a whole number >= 1, got {steps!r}")
        self._step_limit = steps

    def set_command_lag(self, seconds: float) -> int:
        """Holds the previous command for ``seconds`` of the next ``step`` (compute time).

        A robot whose controller takes ``seconds`` to compute a command keeps sending the
        last one until it is ready. The new action then reaches the setpoint line at the
        first physics step that starts at or after ``seconds``, at the latest at the start
        of the next control step (the lag is capped at ``dt``). Applies to the next
        ``step`` only; returns the lag in physics steps.
        """
        if not (math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"command lag must be a finite time >= 0 s, got {seconds!r}")
        # A small tolerance so that a whole number of physics steps does not round up.
        lag = min(self.decimation, math.ceil(seconds / self.physics_dt - 1e-9))
        self._loop.set_command_lag(lag)
        return lag

    def _action_map(self) -> list[int]:
        """Where each action element goes in the (target, velocity target, feedforward) rows.

        ``torque``: feedforward of each actuator (the actuator input, whatever its unit);
        ``position``: PD targets; ``pd_ff``: PD targets, then feedforwards.
        """
        n = len(self._actuation)
        if self.action_mode == "torque":
            return [3 * i + 2 for i in range(n)]
        if self.action_mode == "position":
            return [3 * i for i in range(n)]
        if self.action_mode == "pd_ff":
            return [3 * i for i in range(n)] + [3 * i + 2 for i in range(n)]
        raise NotImplementedError(
            f"{type(self).__name__} must map action_mode {self.action_mode!r}"
        )

    # -- hooks: the robot's, and the task's through them -----------------------------------
    # The task's hooks reach it through these; a robot overrides one to add its own part
    # (robot-level failures, estimates, markers) and calls the base for the task's.
    def _reset_task(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        """Sets the initial state in ``self.data`` and draws the task (goals, schedules)."""
        self.task.reset(rng, options)

    def _initial_actuation(self) -> tuple[np.ndarray, np.ndarray]:
        """What the hardware was doing before t = 0, as (command rows, actuator outputs).

        The rows (position target, velocity target, feedforward) fill the setpoint delay
        line, the outputs the actuators' states. By default the joint PDs hold the initial
        pose and no force is applied; a hexrotor would start with its rotors at hover.
        """
        command = np.zeros((len(self._actuation), 3))
        for i, a in enumerate(self._actuation):
            if a.joint is not None and self.action_mode in ("position", "pd_ff"):
                j = self._id(mujoco.mjtObj.mjOBJ_JOINT, a.joint, "joint")
                command[i, 0] = self.data.qpos[self.model.jnt_qposadr[j]]
        return command, np.zeros(len(self._actuation))

    def _before_physics(self) -> None:
        """Per control step update before physics runs (e.g. moving targets)."""
        self.task.before_physics()

    def _observe_robot(self, obs: np.ndarray) -> None:
        """Writes the robot's blocks that no sensor channel fills (estimates, filters)."""

    def _observation(self) -> np.ndarray:
        """The observation buffer: channels (written by the loop), robot, then task blocks."""
        self._observe_robot(self._obs)
        self.task.observe(self._obs)
        return self._obs

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        """Signed reward terms named ``reward_*``; the reward is their sum, ``info`` has each.

        Returns a new dict every call: it becomes the step's ``info``.
        """
        return self.task.reward_terms(action)

    def _terminated(self) -> bool:
        self._failure = self.task.failure()
        return bool(self._failure)

    def _truncated(self) -> bool:
        """True when the task's ``duration`` is up (registration adds its step limit too)."""
        return self._steps * self.physics_dt >= self.duration - 1e-9

    def _step_info(self, info: dict[str, Any], terminated: bool, truncated: bool) -> None:
        """Adds task metrics to ``info``; on an episode's last step, its outcome."""
        self.task.step_info(info)
        if terminated or truncated:
            self._report_outcome(info, self._episode_outcome(terminated, info))

    def _episode_outcome(self, terminated: bool, info: dict[str, Any]) -> dict[str, Any]:
        """The task's metrics under the outcome schema, with the episode's failure.

        A diverged simulation fails as ``"diverged"``; a terminated episode with the
        task's failure; one that ran its course with the task's verdict on its metrics.
        """
        task = self.task
        metrics = task.metrics()
        if info.get("diverged"):
            failure = "diverged"
        elif terminated:
            failure = self._failure
        else:
            failure = task.verdict(metrics)
        return {
            "is_success": failure == "",
            "failure": failure,
            "task_error": metrics[task.task_error],
            "task_error_metric": task.task_error,
            **metrics,
        }

    @staticmethod
    def _report_outcome(info: dict[str, Any], outcome: dict[str, Any]) -> None:
        """Puts an episode's summary in ``info``: ``outcome`` and its verdict on top.

        ``outcome`` must hold the keys of ``OUTCOME_SCHEMA``, and ``failure`` is ``""``
        exactly on success.
        """
        missing = [k for k in OUTCOME_SCHEMA if k not in outcome]
        if missing:
            raise ValueError(f"outcome lacks {missing} of the schema {OUTCOME_SCHEMA}")
        success, failure = bool(outcome["is_success"]), str(outcome["failure"])
        if success != (failure == ""):
            raise ValueError(f"outcome is_success={success} contradicts failure={failure!r}")
        info["outcome"] = outcome
        info["is_success"], info["failure"] = success, failure

    def _before_render(self) -> None:
        """Places things that only matter on screen (cameras, markers) before a frame."""
        self.task.show()

    def _true_state(self) -> dict[str, Any]:
        """The simulator's state of the robot, then the task's (``info["true_state"]``)."""
        return {**self._robot_state(), **self.task.true_state()}

    def _robot_state(self) -> dict[str, Any]:
        raise NotImplementedError

    def nominal_model(self) -> Any:
        """The spec sheet a control engineer has: nominal parameters, never randomized ones."""
        raise NotImplementedError

    # -- measurements -------------------------------------------------------------------
    def observe_channels(self, obs: np.ndarray, blocks: dict[str, Sequence[str]]) -> None:
        """Has the loop copy sensor channels straight into ``obs`` after every step.

        ``blocks`` maps observation block names to the channels that fill them in order,
        e.g. ``{"gyro": ["gyro[0]", "gyro[1]", "gyro[2]"]}``.
        """
        if obs.dtype != np.float64 or not obs.flags.c_contiguous:
            raise ValueError("the observation buffer must be a C-contiguous float64 array")
        channels, slots = [], []
        for block, names in blocks.items():
            b = self.obs_layout[block]
            if len(names) != b.size:
                raise ValueError(
                    f"block {block!r} has {b.size} values, {len(names)} channels given"
                )
            channels += [self.channel(n) for n in names]
            slots += list(range(b.start, b.start + b.size))
        self._loop.set_observation_map(obs, channels, slots)

    def channel(self, name: str) -> int:
        """Index of a sensor channel (``name`` or ``name[i]``) in ``self.measurement``."""
        for i, ch in enumerate(self._channels):
            if ch.name == name:
                return i
        raise KeyError(
            f"no sensor channel {name!r}; channels are {[c.name for c in self._channels]}"
        )

    @property
    def actuator_work(self) -> np.ndarray:
        """Work of each actuator's output on its actuator since reset, |f v| integrated [J]."""
        return np.asarray(self._loop.actuator_work) * self.physics_dt

    @property
    def actuator_peak(self) -> np.ndarray:
        """Largest |output| of each actuator since reset [its unit: N, N m, rad/s]."""
        return np.asarray(self._loop.actuator_peak)

    @property
    def dropped_samples(self) -> dict[str, int]:
        """Samples lost to dropouts since reset, per channel."""
        return {ch.name: n for ch, n in zip(self._channels, self._loop.dropped, strict=True)}

    # -- rendering ----------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode='rgb_array'")
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        self._before_render()
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- construction helpers -----------------------------------------------------------
    def _id(self, kind: mujoco.mjtObj, name: str, what: str) -> int:
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            raise ValueError(f"no {what} named {name!r} in the {type(self).__name__} model")
        return i

    def _body_id(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_BODY, name, "body")

    def _sensor_channels(self) -> tuple[list[_Channel], list[_hardware.SensorParams]]:
        m, dt = self.model, self.physics_dt
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, s) for s in range(m.nsensor)]
        missing = sorted(self.integrated_sensors - set(names))
        if missing:
            raise ValueError(f"integrated_sensors {missing} are not sensors of the model")
        unknown = sorted(set(self.profile.sensors) - set(names))
        if unknown:
            raise ValueError(
                f"profile {self.profile.name!r} configures unknown sensor(s) "
                f"{unknown}; the model has {names}"
            )
        channels: list[_Channel] = []
        params = []
        first: dict[str, int] = {}
        for s, name in enumerate(names):
            model = self.profile.sensor(name)
            dim = int(m.sensor_dim[s])
            first[name] = len(channels)
            # The channel whose delay draw and lost samples this sensor shares.
            leader = first[name]
            if model.frame_with is not None:
                lead = model.frame_with
                if lead not in first or lead == name:
                    raise ValueError(
                        f"sensor {name!r}: frame_with {lead!r} must be a sensor "
                        f"defined before it in the model"
                    )
                lead_model = self.profile.sensor(lead)
                if model.rate != lead_model.rate:
                    raise ValueError(
                        f"sensor {name!r} shares a frame with {lead!r} but not "
                        f"its rate ({model.rate} vs {lead_model.rate} Hz)"
                    )
                if model.delay != Delay() or model.dropout:
                    raise ValueError(
                        f"sensor {name!r} takes its delay and dropout from "
                        f"{lead!r} (frame_with); do not set its own"
                    )
                model = replace(model, delay=lead_model.delay, dropout=lead_model.dropout)
                leader = first[lead]
            for j in range(dim):
                fd_of = -1
                if model.finite_difference is not None:
                    src = model.finite_difference
                    if src not in first or src == name:
                        raise ValueError(
                            f"sensor {name!r}: finite_difference source {src!r} must be a sensor "
                            f"defined before it in the model"
                        )
                    src_dim = int(m.sensor_dim[names.index(src)])
                    if src_dim != dim:
                        raise ValueError(
                            f"sensor {name!r} ({dim} values) cannot be the finite "
                            f"difference of {src!r} ({src_dim} values)"
                        )
                    fd_of = first[src] + j
                label = name if dim == 1 else f"{name}[{j}]"
                index = len(channels)
                channels.append(_Channel(label, name, model, leader))
                # All components of a sensor (or of one frame) lose a frame together.
                share = leader if leader != index else -1
                params.append(model.to_kernel(dt, int(m.sensor_adr[s]) + j, fd_of, share))
                params[-1].integrate = name in self.integrated_sensors
        return channels, params

    def _actuator_params(self) -> list[_hardware.ActuatorParams]:
        known = {a.actuator for a in self._actuation}
        unknown = sorted(set(self.profile.actuator_overrides) - known)
        if unknown:
            raise ValueError(
                f"profile {self.profile.name!r} configures unknown actuator(s) "
                f"{unknown}; the robot has {sorted(known)}"
            )
        out = []
        position_mode = self.action_mode in ("position", "pd_ff")
        for a in self._actuation:
            p = self.profile.actuator(a.actuator).to_kernel(self.physics_dt)
            p.ctrl_index = self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, a.actuator, "actuator")
            if a.joint is not None:
                j = self._id(mujoco.mjtObj.mjOBJ_JOINT, a.joint, "joint")
                p.qpos_index = int(self.model.jnt_qposadr[j])
                p.qvel_index = int(self.model.jnt_dofadr[j])
            if position_mode:
                if a.position_sensor is None or a.velocity_sensor is None:
                    raise ValueError(
                        f"actuator {a.actuator!r} has no sensors for the "
                        f"{self.action_mode!r} mode's joint PD"
                    )
                p.kp, p.kd = a.kp, a.kd
                p.pos_channel = self.channel(a.position_sensor)
                p.vel_channel = self.channel(a.velocity_sensor)
            p.square_output = a.square_output
            p.output_gain = a.output_gain
            out.append(p)
        return out


@dataclass(frozen=True)
class _Channel:
    name: str
    sensor: str
    model: SensorModel
    delay_from: int  # channel whose delay draw (and lost frames) this one shares


class LimitAware(gym.Wrapper):
    """Tells the env the step limit of the ``TimeLimit`` it sits in (registered by nocgym).

    The env then reports ``outcome``, ``is_success`` and ``failure`` on the step where
    the TimeLimit truncates, as on its own last step.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        limit, inner = None, env
        while isinstance(inner, gym.Wrapper):
            if isinstance(inner, gym.wrappers.TimeLimit):
                limit = inner._max_episode_steps
            inner = inner.env
        setter = getattr(env.unwrapped, "set_step_limit", None)
        if setter is not None:
            setter(limit)
