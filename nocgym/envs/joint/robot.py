"""The robot of thesis Paper VI: a 0.7 kg body on a force-driven linear joint.

The body is driven by a force-controlled actuator whose closed-loop dynamics are
``P(s) = exp(-t_d s) w_n^2 / (s^2 + 2 zeta w_n s + w_n^2)``; an outer PD position loop
(kp = 400 N/m, kd = 20 N s/m, the reference policy ``JointPD``) closes around it.
Paper VI shows that such a loop, stable with any gain in an off-the-shelf simulator
(profile ``ideal``), loses stability at a finite gain once actuator dynamics and delay
are simulated; ``nocgym.analysis`` computes that gain margin and this env confirms it.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from dm_control import mjcf

from nocgym.sim import Actuation, HardwareProfile, ObsLayout, RobotEnv
from nocgym.sim.scene import add_scene
from nocgym.sim.task import Task, resolve_task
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
    """A force-controlled linear joint (thesis Paper VI) and the task it runs.

    ## Description
    A 0.7 kg slider on a horizontal rail is moved by one force actuator. The task
    (``task``, by default ``"steps"``: ``nocgym.envs.joint.steps.TrackSteps``) says what
    it should do; its own documentation follows this one.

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
    The robot's blocks, then the task's:

    | block | unit | description |
    |---|---|---|
    | ``position`` | m | measured slider position (encoder) |
    | ``velocity`` | m/s | measured velocity (finite-differenced encoder in ``nominal``) |
    | ``force`` | N | measured actuator force (load cell) |

    ## Episode end
    Terminates when ``|x| > 0.5 m`` (the slider leaves the rail, ``failure="left_rail"``)
    or the simulation diverges, whatever the task.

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
    | ``task`` | ``"steps"`` | a name of ``TASKS``, a ``"module:Class"`` or a ``Task`` |
    | ``profile`` | ``"nominal"`` | hardware preset name, table or ``HardwareProfile`` |
    | ``action_mode`` | ``"torque"`` | see above |
    | ``action_units`` | ``"normalized"`` | or ``"physical"`` (see the action space) |
    | ``pd_gains`` | ``(400, 20)`` | embedded PD gains of the position modes |
    | ``render_mode`` | ``None`` | ``"rgb_array"`` for frames from camera ``side`` |
    | other keywords | | the task's (see its documentation) |
    """

    robot = "joint"
    TASKS: ClassVar[dict[str, str]] = {"steps": "nocgym.envs.joint.steps:TrackSteps"}
    blocks = (
        ("position", 1, "m", "rail", "measured slider position"),
        ("velocity", 1, "m/s", "rail", "measured slider velocity"),
        ("force", 1, "N", "rail", "measured actuator force"),
    )

    def __init__(
        self,
        task: str | Task = "steps",
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "torque",
        action_units: str = "normalized",
        pd_gains: tuple[float, float] = (400.0, 20.0),
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        **task_options: Any,
    ) -> None:
        task = resolve_task(task, self.TASKS, task_options)
        self.episode_seconds = task.duration
        kp, kd = pd_gains
        self.pd_gains = (float(kp), float(kd))
        self.obs_layout = ObsLayout([*self.blocks, *task.blocks])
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
            task=task,
            render_mode=render_mode,
            width=width,
            height=height,
            camera="side",
        )
        self.observe_channels(self._obs, {n: [n] for n in ("position", "velocity", "force")})
        # Views into mjData, taken once: attribute access builds a new view each time.
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._force, self._mocap = self.data.actuator_force, self.data.mocap_pos

    # -- named state ----------------------------------------------------------------------
    @property
    def position(self) -> float:
        """True slider position [m]."""
        return self._qpos.item(0)

    @property
    def delivered_force(self) -> float:
        """The force the actuator delivered over the last physics step [N], in every mode."""
        return self.applied.item(-1)

    def show_target(self, x: float) -> None:
        """Moves the target marker to ``x`` [m]."""
        self._mocap[0, 0] = x

    def _terminated(self) -> bool:
        if abs(self._qpos.item(0)) > TRAVEL:
            self._failure = "left_rail"
            return True
        return super()._terminated()

    def _robot_state(self) -> dict[str, Any]:
        return {
            "position": self._qpos.item(0),
            "velocity": self._qvel.item(0),
            "force": self._force.item(0),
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
