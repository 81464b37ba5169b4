"""The one-DoF actuated joint of thesis Paper VI: a 0.7 kg body on a linear joint.

The body is driven by a force-controlled actuator whose closed-loop dynamics are
``P(s) = exp(-t_d s) w_n^2 / (s^2 + 2 zeta w_n s + w_n^2)``; an outer PD position loop
(kp = 400 N/m, kd = 20 N s/m, the reference policy ``JointPD``) closes around it.
Paper VI shows that such a loop, stable with any gain in an off-the-shelf simulator
(profile ``ideal``), loses stability at a finite gain once actuator dynamics and delay
are simulated; ``nocgym.analysis`` computes that gain margin and this env confirms it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from dm_control import mjcf

from nocgym.envs.registration import Registration
from nocgym.sim import Actuation, HardwareProfile, ObsLayout, RobotEnv
from nocgym.sim.rewards import tolerance
from nocgym.sim.scene import add_scene
from nocgym.specs import JointNominalModel

MASS = 0.7  # kg, Paper VI
FORCE_LIMIT = 150.0  # N; HyQ's joint torque limit, applied to this joint's command
TRAVEL = 0.5  # m either side of the origin before the episode ends
PHYSICS_HZ = 10_000
CONTROL_HZ = 1_000


def build_mjcf() -> str:
    """The MJCF of the joint: a rail, a slider on a slide joint, a force actuator."""
    root = mjcf.RootElement(model="joint")
    root.option.timestep = 1.0 / PHYSICS_HZ
    root.option.gravity = [0, 0, -9.81]
    root.option.integrator = "Euler"
    add_scene(
        root,
        floor_size=1,
        checker=([0.2, 0.3, 0.4], [0.1, 0.15, 0.2]),
        light={"name": "top", "pos": [0, 0, 2], "dir": [0, 0, -1]},
        ambient=[0.5, 0.5, 0.5],
        contype=0,
        conaffinity=0,
    )
    world = root.worldbody
    world.add(
        "geom",
        name="rail",
        type="capsule",
        fromto=[-TRAVEL, 0, 0.1, TRAVEL, 0, 0.1],
        size=[0.01],
        rgba=[0.6, 0.6, 0.6, 1],
        contype=0,
        conaffinity=0,
    )
    world.add("camera", name="side", pos=[0, -0.75, 0.3], xyaxes=[1, 0, 0, 0, 0.3, 1], fovy=40)
    slider = world.add("body", name="slider", pos=[0, 0, 0.1])
    slider.add("joint", name="slide", type="slide", axis=[1, 0, 0])
    slider.add(
        "geom",
        name="slider",
        type="box",
        size=[0.04, 0.04, 0.04],
        mass=MASS,
        rgba=[0.85, 0.4, 0.1, 1],
        contype=0,
        conaffinity=0,
    )
    target = world.add("body", name="target", mocap=True, pos=[0, 0, 0.1])
    target.add(
        "geom",
        name="target",
        type="box",
        size=[0.005, 0.06, 0.06],
        rgba=[0.1, 0.8, 0.2, 0.5],
        contype=0,
        conaffinity=0,
    )
    root.actuator.add("motor", name="force", joint="slide", gear=[1])
    root.sensor.add("jointpos", name="position", joint="slide")
    root.sensor.add("jointvel", name="velocity", joint="slide")
    root.sensor.add("actuatorfrc", name="force", actuator="force")
    return root.to_xml_string()


class JointEnv(RobotEnv):
    """Track position steps with a force-controlled linear joint (thesis Paper VI).

    ## Description
    A 0.7 kg slider on a horizontal rail is moved by one force actuator. Every
    ``step_interval`` seconds the target position jumps to a new value drawn from
    ``[-step_size, step_size]`` m; the slider should follow.

    ## Action space (``action_mode``)
    By default (``action_units="normalized"``) each element is in [-1, 1], linear on each
    side of zero force and the rail's centre (``a = 0``) up to the bounds below (``a = -1``,
    ``a = +1``); ``action_units="physical"`` takes the units and bounds below directly.

    | mode | shape | meaning | unit | bounds |
    |---|---|---|---|---|
    | ``torque`` (default) | (1,) | force command to the actuator | N | +-150 |
    | ``position`` | (1,) | target of the embedded PD at physics rate | m | +-0.5 |
    | ``pd_ff`` | (2,) | PD target, feedforward force | m, N | |

    ## Observation space
    | block | unit | description |
    |---|---|---|
    | ``position`` | m | measured slider position (encoder) |
    | ``velocity`` | m/s | measured velocity (finite-differenced encoder in ``nominal``) |
    | ``force`` | N | measured actuator force (load cell) |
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
    earns at most ``tracking_weight * dt``. The
    reward is positive while the slider is near its target: leaving the rail ends the
    episode and forfeits the rest, so failing never pays.

    ## Starting state
    At rest at x = 0; the first target is drawn at t = 0.

    ## Episode end and ``info``
    Terminates when ``|x| > 0.5 m`` (the slider leaves the rail) or the simulation
    diverges; truncated after 2 s (``duration``, also the registered step limit). The last
    step's ``info`` has ``is_success`` (every target was reached: the error at the end of
    each hold, just before the next jump, is below ``settle_tolerance``), ``failure``
    (``""``, ``"left_rail"``, ``"diverged"`` or ``"not_settled"``), ``tracking_rmse`` [m],
    ``worst_settle_error`` [m], ``max_force`` [N] and ``energy`` (actuator work |f v|
    integrated at physics rate) [J]; ``outcome`` holds the same keys in one dict.

    ## Timing
    Physics and hardware models at 10 kHz (0.1 ms resolution for delays), policy at
    1 kHz (``dt = 0.001``), the rate of HyQ's joint loops.

    ## Profiles
    ``ideal`` (no actuator model: the off-the-shelf simulator), ``nominal`` (HyQ-like:
    w_n 800 rad/s, zeta 0.45, 1 ms delay), ``starleth`` (w_n 110 rad/s, zeta 0.9, 5 ms
    delay, Paper VI's worst case), ``harsh`` (HyQ-like with 5 ms actuator delay, random
    setpoint delay, measurement delay, more noise, mass mismatch and pushes).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``profile`` | ``"nominal"`` | hardware preset name, table or ``HardwareProfile`` |
    | ``action_mode`` | ``"torque"`` | see above |
    | ``action_units`` | ``"normalized"`` | or ``"physical"`` (see the action space) |
    | ``pd_gains`` | ``(400, 20)`` | embedded PD gains of the position modes |
    | ``step_size`` | ``0.1`` | largest target magnitude [m] |
    | ``step_interval`` | ``0.5`` | time between target jumps [s] |
    | ``tracking_weight`` | ``1.0`` | weight of the tracking term |
    | ``effort_weight`` | ``0.01`` | weight of the effort term |
    | ``settle_tolerance`` | ``0.005`` | largest error at the end of a hold for success [m] |
    | ``render_mode`` | ``None`` | ``"rgb_array"`` for frames from camera ``side`` |
    """

    robot = "joint"
    duration = episode_seconds = 2.0

    def __init__(
        self,
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "torque",
        action_units: str = "normalized",
        pd_gains: tuple[float, float] = (400.0, 20.0),
        step_size: float = 0.1,
        step_interval: float = 0.5,
        tracking_weight: float = 1.0,
        effort_weight: float = 0.01,
        settle_tolerance: float = 0.005,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if not (0 < step_size < TRAVEL):
            raise ValueError(f"step_size must be in (0, {TRAVEL}) m, got {step_size!r}")
        if not step_interval >= 1.0 / CONTROL_HZ:
            raise ValueError(
                f"step_interval must be at least one control step ({1 / CONTROL_HZ} s), "
                f"got {step_interval!r}"
            )
        kp, kd = pd_gains
        self.step_size, self.step_interval = step_size, step_interval
        self.tracking_weight, self.effort_weight = tracking_weight, effort_weight
        self.settle_tolerance = settle_tolerance
        self.pd_gains = (float(kp), float(kd))
        self.obs_layout = ObsLayout(
            [
                ("position", 1, "m", "rail", "measured slider position"),
                ("velocity", 1, "m/s", "rail", "measured slider velocity"),
                ("force", 1, "N", "rail", "measured actuator force"),
                ("target", 1, "m", "rail", "target position"),
            ]
        )
        low, high = {
            "torque": ([-FORCE_LIMIT], [FORCE_LIMIT]),
            "position": ([-TRAVEL], [TRAVEL]),
            "pd_ff": ([-TRAVEL, -FORCE_LIMIT], [TRAVEL, FORCE_LIMIT]),
        }.get(action_mode, ([0.0], [0.0]))
        super().__init__(
            build_mjcf(),
            physics_dt=1.0 / PHYSICS_HZ,
            control_dt=1.0 / CONTROL_HZ,
            actuation=[
                Actuation(
                    "force",
                    joint="slide",
                    kp=kp,
                    kd=kd,
                    position_sensor="position",
                    velocity_sensor="velocity",
                )
            ],
            action_mode=action_mode,
            action_units=action_units,
            action_low=np.array(low),
            action_high=np.array(high),
            profile=profile,
            render_mode=render_mode,
            width=width,
            height=height,
            camera="side",
        )
        self._obs = np.zeros(4)
        self.observe_channels(self._obs, {n: [n] for n in ("position", "velocity", "force")})
        self._steps_per_target = max(1, round(step_interval / self.physics_dt))
        # Reward weights folded with their scales and dt, once.
        self._tracking_gain = tracking_weight * self.dt
        self._effort_gain = effort_weight / FORCE_LIMIT**2 * self.dt
        # Views into mjData, taken once: attribute access builds a new view each time.
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._force, self._mocap = self.data.actuator_force, self.data.mocap_pos

    # -- task ---------------------------------------------------------------------------
    def _reset_task(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        n = int(np.ceil(self.episode_seconds / self.step_interval)) + 1
        self.targets = rng.uniform(-self.step_size, self.step_size, size=n)
        if "targets" in options:  # a fixed schedule, for experiments
            targets = np.atleast_1d(np.asarray(options["targets"], dtype=np.float64))
            if targets.size == 0 or not np.all(np.abs(targets) < TRAVEL):
                raise ValueError(f"options['targets'] must be positions within +-{TRAVEL} m")
            self.targets = targets
        self._target = float(self.targets[0])
        self._mocap[0, 0] = self._target
        # The last hold is the one that starts before the episode ends.
        holds = math.ceil(self.episode_seconds / self.step_interval - 1e-9)
        self._interval, self._last_interval = 0, min(len(self.targets), holds) - 1
        self._settle_errors: list[float] = []
        self._sq_error = 0.0

    def _before_physics(self) -> None:
        # The target of the time this step ends at: the observation then shows the target
        # the step was scored against.
        k = min((self._steps + self.decimation) // self._steps_per_target, self._last_interval)
        if k != self._interval:  # a jump: the last hold is over, score where it ended
            self._settle_errors.append(abs(self._target - float(self._qpos[0])))
            self._interval = k
            self._target = float(self.targets[k])
            self._mocap[0, 0] = self._target

    def _observation(self) -> np.ndarray:
        self._obs[3] = self._target
        return self._obs.copy()

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        error = self._target - self._qpos.item(0)
        force = self.applied.item(-1)  # what the actuator delivered, in every mode
        self._sq_error += error * error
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

    def _terminated(self) -> bool:
        return abs(self._qpos.item(0)) > TRAVEL

    def _step_info(self, info: dict[str, Any], terminated: bool, truncated: bool) -> None:
        if not (terminated or truncated):
            return
        errors = [*self._settle_errors, abs(self._target - float(self._qpos[0]))]
        worst = max(errors)
        if info.get("diverged"):
            failure = "diverged"
        elif terminated:
            failure = "left_rail"
        else:
            failure = "" if worst < self.settle_tolerance else "not_settled"
        outcome = {
            "is_success": failure == "",
            "failure": failure,
            "tracking_rmse": math.sqrt(self._sq_error / max(1, self._steps // self.decimation)),
            "worst_settle_error": worst,
            "max_force": float(self.actuator_peak[0]),
            "energy": float(self.actuator_work[0]),
        }
        info.update(outcome)  # flat as well, as before outcome existed
        self._report_outcome(info, outcome)

    def _true_state(self) -> dict[str, Any]:
        return {
            "position": self._qpos.item(0),
            "velocity": self._qvel.item(0),
            "force": self._force.item(0),
            "target": self._target,
        }

    def nominal_model(self) -> JointNominalModel:
        act = self.profile.actuator("force")
        return JointNominalModel(
            mass=MASS,
            force_limit=FORCE_LIMIT,
            physics_dt=self.physics_dt,
            control_dt=self.dt,
            action_mode=self.action_mode,
            actuator={"type": act.type, "wn": act.wn, "zeta": act.zeta, "delay": act.delay.min},
            pd_gains=self.pd_gains,
        )


REGISTRATIONS = {
    "nocgym/Joint-v0": Registration(
        "nocgym.envs.joint:JointEnv",
        max_episode_steps=2000,
        tags=("leaderboard", "paper6"),
        reference="nocgym.controllers.pd:JointPD",
    ),
}
