"""Paper VI's "PD gains x3" experiment: analysis predicts, simulation confirms.

For a joint env with a given hardware profile, ``env_loop`` builds the linear loop the
env actually closes (its actuator model, its delays, its sampling), so its margins
predict the gain factor at which the PD loop loses stability.
``step_response`` runs the reference PD with scaled gains in the env and ``classify``
reads stability off the simulated error: a decaying error settles, a growing or
non-decaying oscillation does not. ``critical_scale`` bisects the factor at which the
simulated loop turns unstable, to compare with the predicted gain margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from nocgym.analysis.margins import Margins, margins
from nocgym.analysis.sampled_loop import SampledJointLoop
from nocgym.controllers.pd import JointPD
from nocgym.envs.joint import JointEnv

STEP = 0.002  # m: small enough that the stable loops stay clear of force saturation
DURATION = 1.5  # s


def env_loop(env: JointEnv, kp: float = 400.0, kd: float = 20.0) -> SampledJointLoop:
    """The linear loop the env closes around the PD policy, sampled as the env samples.

    Delays drawn per episode are taken at their maximum. A sensor sampled every P
    physics steps and delayed by d shows, at a control instant, the sample taken
    ceil(d / P) * P steps earlier; that is the delay the loop sees.
    """
    prof, h = env.profile, env.physics_dt
    act = prof.actuator("force")
    if act.type not in ("ideal", "second_order"):
        raise ValueError(f"the joint loop analysis models second-order actuators, not {act.type}")

    def worst(delay) -> int:
        return delay.step_range(h, "delay")[1]

    def seen(sensor) -> int:
        period = sensor.period(h)
        return math.ceil(worst(sensor.delay) / period) * period

    pos, vel = prof.sensor("position"), prof.sensor("velocity")
    fd = vel.finite_difference is not None
    if fd and pos.period(h) != env.decimation:
        raise ValueError(
            "the loop analysis needs the differenced position sampled once per control step"
        )
    return SampledJointLoop(
        mass=env.nominal_model().mass,
        kp=kp,
        kd=kd,
        physics_dt=h,
        decimation=env.decimation,
        wn=act.wn if act.type == "second_order" else None,
        zeta=act.zeta,
        input_delay=worst(prof.setpoint_delay) + worst(act.delay),
        position_delay=seen(pos),
        velocity_delay=seen(vel),
        finite_difference=fd,
    )


def loop_margins(loop: SampledJointLoop) -> Margins:
    """Margins of a sampled loop: the frequency search stops below Nyquist, where the
    response of a real discrete system is real; a negative value there is a phase
    crossover too (the one sampling alone leaves without actuator dynamics)."""
    # The sampled response is smooth below Nyquist: a coarser grid plus root refinement
    # finds the same crossings as the default grid in a tenth of the time.
    m = margins(loop, w_max=0.999 * loop.nyquist, points_per_decade=300)
    at_nyquist = complex(loop.open_loop(np.array([loop.nyquist]))[0])
    if at_nyquist.real < 0 and 1 / abs(at_nyquist) < m.gain_margin:
        m = replace(m, gain_margin=1 / abs(at_nyquist), phase_crossover=loop.nyquist)
    return m


def step_response(
    profile: str, scale: float, *, step: float = STEP, duration: float = DURATION, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and true position error [m] of the scaled PD after a target step at t=0."""
    env = JointEnv(profile=profile, step_interval=duration + 1.0)
    obs, _ = env.reset(seed=seed, options={"targets": [step]})
    policy = JointPD.from_env(env, scale=scale)
    n = round(duration / env.dt)
    t, err = np.empty(n), np.empty(n)
    for k in range(n):
        obs, _, terminated, _, info = env.step(policy.act(obs))
        t[k] = info["time"]
        err[k] = step - info["true_state"]["position"]
        if terminated:  # left the rail: as unstable as it gets
            t, err = t[: k + 1], err[: k + 1]
            break
    env.close()
    return t, err


@dataclass(frozen=True)
class Verdict:
    """Stability read off a simulated error signal."""

    stable: bool
    early_amplitude: float  # m, largest |error| in the middle third
    late_amplitude: float  # m, largest |error| in the last third
    growth_rate: float  # 1/s, log envelope growth between the two


DECAY_RATE = 0.1  # 1/s: an envelope that shrinks slower than this counts as sustained


def classify(t: np.ndarray, err: np.ndarray, step: float = STEP) -> Verdict:
    """Stable when the error has settled into 2 % of the step or its envelope decays.

    The envelopes are the largest |error| in the middle and in the last third of the run;
    a sustained oscillation (a limit cycle at the force limit) or a growing one is unstable.
    """
    if t[-1] < DURATION * 0.99:  # terminated early
        return Verdict(False, math.inf, math.inf, math.inf)
    third = len(t) // 3
    early = float(np.max(np.abs(err[third : 2 * third])))
    late = float(np.max(np.abs(err[2 * third :])))
    span = t[2 * third] - t[third]
    growth = math.log(max(late, 1e-12) / max(early, 1e-12)) / span
    stable = bool(late < 0.02 * step or growth < -DECAY_RATE)
    return Verdict(stable, early, late, float(growth))


def critical_scale(profile: str, low: float, high: float, iterations: int = 10) -> float:
    """Bisects the PD gain factor at which the simulated loop stops settling."""
    if not classify(*step_response(profile, low)).stable:
        raise ValueError(f"{profile}: the loop is already unstable at the lower factor {low}")
    if classify(*step_response(profile, high)).stable:
        raise ValueError(f"{profile}: the loop is still stable at the upper factor {high}")
    for _ in range(iterations):
        mid = math.sqrt(low * high)
        if classify(*step_response(profile, mid)).stable:
            low = mid
        else:
            high = mid
    return math.sqrt(low * high)


def predicted_margin(profile: str) -> float:
    """Gain margin of the PD loop the env closes with this profile, from the analysis."""
    env = JointEnv(profile=profile)
    try:
        return loop_margins(env_loop(env)).gain_margin
    finally:
        env.close()


@dataclass(frozen=True)
class ProfileResult:
    """Predicted and simulated stability limits of the PD loop under one profile."""

    profile: str
    predicted_margin: float  # gain factor, from the analysis of env_loop
    simulated_margin: float  # gain factor at which the simulated loop stops settling
    below_settles: bool  # 0.9 x predicted margin settles in simulation
    above_settles: bool  # 1.1 x predicted margin settles in simulation
    x3_settles: bool  # the "hardware-tuned gains x3" settle in simulation

    @property
    def agrees(self) -> bool:
        return self.below_settles and not self.above_settles


def run_experiment(
    profiles: tuple[str, ...] = ("nominal", "starleth", "ideal"), progress: bool = True
) -> list[ProfileResult]:
    """Predicts and measures the stability limit of the PD loop for each profile.

    The bisection brackets the predicted margin by a factor 1.5 either way; the ``ideal``
    profile has no actuator dynamics, so only the 1 kHz sampling limits it.
    """
    from tqdm import tqdm

    results = []
    for profile in tqdm(profiles, desc="PD gains x3", unit="profile", disable=not progress):
        gm = predicted_margin(profile)
        results.append(
            ProfileResult(
                profile=profile,
                predicted_margin=gm,
                simulated_margin=critical_scale(profile, gm / 1.5, gm * 1.5),
                below_settles=classify(*step_response(profile, 0.9 * gm)).stable,
                above_settles=classify(*step_response(profile, 1.1 * gm)).stable,
                x3_settles=classify(*step_response(profile, 3.0)).stable,
            )
        )
    return results


def plot_x3(path: str, profiles: tuple[str, ...] = ("ideal", "nominal", "starleth")) -> str:
    """Position responses with the hardware-tuned PD gains and with them x3, per profile."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.0 * len(profiles), 3.6))
    axes = fig.subplots(1, len(profiles), sharey=True)
    for ax, profile in zip(np.atleast_1d(axes), profiles, strict=True):
        gm = predicted_margin(profile)
        for scale, style in ((1.0, "-"), (3.0, "--")):
            t, err = step_response(profile, scale, step=0.01, duration=1.0)
            ax.plot(t, (0.01 - err) * 1e3, style, label=f"PD gains x{scale:g}")
        ax.axhline(10.0, color="0.6", lw=0.8)
        ax.set_title(f"profile {profile!r}: predicted margin x{gm:.3g}")
        ax.set_xlabel("time [s]")
        ax.set_ylim(-5, 25)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("position [mm] (10 mm step)")
    np.atleast_1d(axes)[0].legend(loc="lower right")
    fig.suptitle(
        "PD gains x3 (Paper VI): stable without an actuator model and with the "
        "HyQ-like one, unstable with the StarlETH-like one"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    return path
