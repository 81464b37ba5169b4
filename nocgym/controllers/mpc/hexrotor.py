"""The ``MPCPolicy`` adapter of the Firefly hexrotor tasks (thesis Paper I)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.controllers import _nmpc
from nocgym.controllers.hexrotor import MocapEstimator, task_of
from nocgym.controllers.mpc.adapter import Plan
from nocgym.controllers.mpc.disturbance import (
    AccelerationObserver,
    CommandHistory,
    RotorLag,
    predict_over,
)
from nocgym.controllers.ocp import Waypoint
from nocgym.geometry import matrix_to_euler, quat_to_euler, quat_yaw, wrap_angle
from nocgym.sim.layout import ObsLayout
from nocgym.specs import HexrotorNominalModel

# The largest integration step / lag time constant at which the rotor states enter the
# prediction, per integrator: inside the explicit integrators' stability limits.
_RESOLVED_LAG = {"rk4": 2.5, "euler": 1.5}


class HexrotorTask:
    """Firefly tasks: Hover, GoTo, Window and TwoWindow (thesis Paper I).

    State ``[p, roll, pitch, yaw, v, w]`` (world position and velocity, Z-Y-X angles,
    body rates), inputs the six rotor thrusts [N] (eq. 3.7); the action is the rotor
    speed ``sqrt(f / k_n)``. The state comes from ``MocapEstimator`` and the gyro.

    What the MPC knows, from ``nominal_model()`` and the cost file's ``[hardware]``
    table: the nominal mass, inertia and rotor allocation; the rotor speed lag
    (``tau_rise``, ``tau_fall``) and the motion-capture latency (the middle of its range:
    the estimator predicts over it). With ``actuator_lag`` the rotor thrusts that act are
    six more states (``ActuatorLagModel``, a first-order thrust lag with the mean of the
    rise and fall constants), the estimator tracks them open loop from the commands at
    the physics rate (with both constants), and is fed those thrusts instead of the
    commanded ones. That is only where the integration step resolves the lag (at most
    ``_RESOLVED_LAG`` times its constant): a faster lag is left out of the prediction,
    whose explicit integrator its states would make diverge. With ``disturbance``
    an ``AccelerationObserver`` estimates a constant world-frame acceleration from the
    velocity prediction error, and the model adds it (``BiasedModelHexrotor``). With
    ``command_delay`` > 0 the start state is carried over that many seconds with the
    commands in flight.
    What it does not know: the true mass and inertia (a payload: seen only as the
    disturbance), the wind, each episode's own latency and command delay within their
    ranges, lost frames (seen as repeats) and the lag acting on speed, not thrust.
    """

    angles = (5,)
    feedback = True

    def __init__(self, layout: ObsLayout, spec: HexrotorNominalModel) -> None:
        self.kind = task_of(layout)
        if self.kind is None:
            raise ValueError(f"no hexrotor MPC task reads the blocks {layout.names()}")
        self.cost_name = f"hexrotor-{self.kind}"
        self.spec = spec
        self._rigid = _nmpc.HexrotorModel(
            spec.mass, np.diag(spec.inertia), np.array(spec.allocation), spec.gravity
        )
        self.model = self._rigid
        self.nominal_input = np.full(6, spec.mass * spec.gravity / 6)
        self.input_limits = (np.zeros(6), np.full(6, spec.k_n * spec.speed_limits[1] ** 2))
        self.estimator = MocapEstimator(layout, spec)
        self.slices = {b.name: b.slice for b in layout}
        self._task_slice = slice(layout["time"].start + 1, layout.size)
        self.configure({})

    def configure(self, config: dict[str, Any]) -> None:
        """The prediction model and the hardware compensation of the cost file's
        ``[hardware]`` table (none without it)."""
        hw, spec = config.get("hardware", {}), self.spec
        solver = config.get("solver", {})
        integrator = solver.get("integrator", "")
        tau = 0.5 * (spec.tau_rise + spec.tau_fall)
        step = float(solver.get("dt", spec.control_dt)) / int(solver.get("substeps", 1))
        self.lag = (
            bool(hw.get("actuator_lag", False))
            and spec.tau_rise > 0
            and spec.tau_fall > 0
            # A lag much faster than the integration step is not resolved by the nodes,
            # and its states would make the explicit integrator diverge (RK4 is stable for
            # step / tau < 2.79, Euler for < 2): the thrusts then act at once.
            and step / tau <= _RESOLVED_LAG.get(integrator, 0.0)
        )
        if bool(hw.get("actuator_lag", False)) and integrator == "symplectic_euler":
            raise ValueError(
                "hardware.actuator_lag: the rotor states need solver.integrator 'rk4' or 'euler'"
            )
        self.command_delay = float(hw.get("command_delay", 0.0))
        if not 0.0 <= self.command_delay <= 0.1:
            raise ValueError(
                f"hardware.command_delay must be in [0, 0.1] s, got {self.command_delay}"
            )
        self.observer = None
        model = self._rigid
        self._biased = None
        if hw.get("disturbance", False):
            self.observer = AccelerationObserver(
                3, spec.control_dt, float(hw["disturbance_time"]), float(hw["disturbance_limit"])
            )
            self._biased = model = _nmpc.BiasedModelHexrotor(model)
        if self.lag:
            # One time constant in the prediction, the mean of rise and fall: a smooth lag
            # that iLQR converges on in two or three iterations, where switching between
            # the two constants took it to its iteration cap. The estimator's rotor
            # tracker keeps both.
            taus = np.full(6, tau)
            model = _nmpc.ActuatorLagModelHexrotor(model, taus, taus)
        self.model = model
        self.rotors = (
            RotorLag(spec.tau_rise, spec.tau_fall, spec.physics_dt, spec.control_dt, spec.k_n)
            if self.lag or (self.observer is not None and spec.tau_rise > 0 and spec.tau_fall > 0)
            else None
        )
        self._history = CommandHistory(
            math.ceil(self.command_delay / spec.control_dt - 1e-9), self.nominal_input
        )

    def reset(self) -> None:
        self._started = False
        self._task: np.ndarray | None = None
        self._t_last = -math.inf
        self._a_model: np.ndarray | None = None  # acceleration over the last step, no bias
        if self.observer is not None:
            self.observer.reset()
            self._biased.bias = np.zeros(12)
        if self.rotors is not None:  # the env starts its rotors at hover speed
            self.rotors.reset(np.full(6, self.spec.hover_speed))
        self._history.reset(self.nominal_input)

    def _pad(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """A 12-state vector with the rotor thrusts ``u`` appended when they are states."""
        return np.concatenate([x, u]) if self.lag else x

    def _waypoint(self, x, weight, time, spread) -> Waypoint:
        w = np.asarray(weight, float)
        return Waypoint(
            self._pad(x, self.nominal_input), np.pad(w, (0, 6)) if self.lag else w, time, spread
        )

    def skip(self) -> None:
        """A control step without a (valid) measurement: the last one again, which the
        estimator takes for a lost frame (it predicts, with the last gyro)."""
        if self._started:
            self.state(self._obs)

    def state(self, obs: np.ndarray) -> tuple[np.ndarray, float]:
        s = self.slices
        t = float(obs[s["time"]][0])
        if not self._started or t < self._t_last:
            self.estimator.start(obs)
            self._yaw = matrix_to_euler(self.estimator.R)[2]
            self._yaw0 = self._yaw
            self._started = True
        self._t_last = t
        self._obs = np.array(obs)
        p, v = self.estimator.update(obs)
        roll, pitch, yaw = matrix_to_euler(self.estimator.R)
        self._yaw = wrap_angle(yaw, self._yaw)
        x = np.concatenate([p, [roll, pitch, self._yaw], v, obs[s["gyro"]]])
        if self.observer is not None:
            bias = np.zeros(12)
            bias[6:9] = self.observer.update(v, self._a_model)
            self._biased.bias = bias
        if self.lag:
            x = np.concatenate([x, self.rotors.thrust()])
        if self._history.steps:
            x = predict_over(
                self.model, x, self._history.sent, self.spec.control_dt, self.command_delay
            )
        return x, t

    def replan(self, obs: np.ndarray) -> bool:
        return self._task is not None and not np.array_equal(obs[self._task_slice], self._task)

    def plan(
        self, obs: np.ndarray, t: float, horizon: int, dt: float, config: dict[str, Any]
    ) -> Plan:
        s, c = self.slices, config["task"]
        task = obs[self._task_slice]
        new_goal = self._task is not None and not np.array_equal(task, self._task)
        self._task = task.copy()
        u0 = self.nominal_input
        if self.kind == "hover":
            yaw = wrap_angle(quat_yaw(obs[s["target_quat"]]), self._yaw)
            goal = self._pad(_state(obs[s["target_position"]], (0.0, 0.0, yaw)), u0)
            return Plan(goal, u0, goal, u0, [], new_goal)
        if self.kind == "goto":
            q = obs[s["waypoint_quat"]]
            roll, pitch, yaw = quat_to_euler(q)
            yaw = wrap_angle(yaw, self._yaw)
            p, v = obs[s["waypoint_position"]], obs[s["waypoint_velocity"]]
            wp = _state(p, (roll, pitch, yaw), v, obs[s["waypoint_angular_velocity"]])
            goal = self._pad(_state(p + v * c["brake_time"], (0.0, 0.0, yaw)), u0)
            tw = float(obs[s["waypoint_time"]][0]) - t
            wps = [self._waypoint(wp, c["waypoint_weight"], tw, c["spread"])]
            return Plan(goal, u0, goal, u0, wps if tw > -0.2 else [], new_goal)
        # window / two-window: 13-DoF waypoints before and behind the opening (Paper I).
        # Rolled with the window, thrust cancels only gravity's part along the window's
        # short side; the rest, g sin(roll) along the long side, bends the path. The
        # waypoints lie on that parabola so that its middle is the window centre.
        centre = obs[s["window_position"]]
        qw, qx = obs[s["window_quat"]][:2]
        roll = 2 * math.atan2(qx, qw)
        speed, offset = c["speed"], c["offset"]
        short = np.array([0.0, -math.sin(roll), math.cos(roll)])
        accel = self.spec.gravity * (short[2] * short - np.array([0.0, 0.0, 1.0]))
        t_pass = float(obs[s["pass_time"]][0]) - t
        h = offset / speed
        ahead = np.array([speed, 0.0, 0.0])
        yaw = self._yaw0
        wps = []
        for side in (-1.0, 1.0):
            p = centre + side * ahead * h + 0.5 * accel * h * h
            x = _state(p, (roll, 0.0, yaw), ahead + side * accel * h)
            tw = t_pass + side * h
            if tw > -0.1:
                wps.append(self._waypoint(x, c["waypoint_weight"], tw, c["spread"]))
        goal = self._pad(_state(centre + np.array([c["after"], 0.0, 0.0]), (0.0, 0.0, yaw)), u0)
        return Plan(goal, u0, goal, u0, wps, new_goal)

    def command(self, u: np.ndarray) -> None:
        self._history.push(u)
        if self.rotors is None:
            acting = u
        else:  # the thrusts that act over the next step, behind the command
            acting = self.rotors.step(self.action(u).astype(np.float64))
        g = np.array([0.0, 0.0, self.spec.gravity])
        self._a_model = self.estimator.R[:, 2] * (float(np.sum(acting)) / self.spec.mass) - g
        # The estimator predicts over the latency with the disturbance too: without it, its
        # velocity is biased by a constant force (and the MPC holds an offset).
        d = None if self.observer is None else self.observer.d
        self.estimator.command(acting if self.lag else u, d)

    def action(self, u: np.ndarray, planned: np.ndarray | None = None) -> np.ndarray:
        lo, hi = self.spec.speed_limits
        return np.clip(np.sqrt(np.maximum(u, 0.0) / self.spec.k_n), lo, hi).astype(np.float32)


def _state(p, angles, v=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0)) -> np.ndarray:
    return np.concatenate([np.asarray(p, float), angles, v, w]).astype(np.float64)
