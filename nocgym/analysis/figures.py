"""Figures 4.8-4.10 of Paper VI: step responses, margins and sensitivity of the joint loop.

Figures are drawn on ``matplotlib.figure.Figure`` objects and written with the Agg
renderer, so no display and no global pyplot state are involved.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from nocgym.analysis.joint_loop import JointLoop
from nocgym.analysis.margins import gain_margin, margins

__all__ = ["paper6_figures"]

DPI = 150
FIGSIZE = (11.0, 4.2)
# Actuator sweep of Figs. 4.9 and 4.10: one damping ratio for all natural frequencies and
# the "ideal" 1 ms delay of the paper.
SWEEP_ZETA = 0.7
SWEEP_DELAY = 1e-3
SWEEP_WN = np.geomspace(50.0, 1000.0, 60)
# Natural frequencies drawn as individual curves. The sweep reaches down to 50 rad/s, but at
# zeta = 0.7 and 1 ms delay that loop is on the verge of instability (GM ~ 1.0) and would
# only show an undamped oscillation, so the curves start at 70 rad/s.
CURVE_WN = (70.0, 110.0, 200.0, 400.0, 800.0)
HYQ = {"wn": 800.0, "zeta": 0.45}
STARLETH = {"wn": 110.0, "zeta": 0.9}
DELAYS = np.linspace(0.0, 10e-3, 41)


def _label_wn(wn: float) -> str:
    return rf"$\omega_n$ = {wn:g} rad/s"


def _finish(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


def _colors(n: int) -> list[tuple[float, float, float, float]]:
    cmap = colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.85, n)]


def _fig4_8(base: JointLoop, path: Path) -> Path:
    """Actuator force and closed-loop position step responses."""
    fig = Figure(figsize=FIGSIZE)
    ax_f, ax_x = fig.subplots(1, 2)
    t_f = np.linspace(0.0, 0.1, 1001)
    t_x = np.linspace(0.0, 0.6, 1201)
    ideal = JointLoop(mass=base.mass, kp=base.kp, kd=base.kd)
    ax_f.plot(
        t_f * 1e3, ideal.actuator_step_response(t_f), "r--", lw=1.5, label="no actuator model"
    )
    ax_x.plot(t_x, ideal.position_step_response(t_x), "r--", lw=1.5, label="no actuator model")
    for wn, color in zip(CURVE_WN, _colors(len(CURVE_WN)), strict=True):
        loop = JointLoop(
            mass=base.mass, kp=base.kp, kd=base.kd, wn=wn, zeta=SWEEP_ZETA, delay=SWEEP_DELAY
        )
        ax_f.plot(t_f * 1e3, loop.actuator_step_response(t_f), color=color, label=_label_wn(wn))
        ax_x.plot(t_x, loop.position_step_response(t_x), color=color, label=_label_wn(wn))
    ax_f.set(
        xlabel="time [ms]",
        ylabel="actuator force / commanded force [-]",
        title=f"Actuator step response ($\\zeta$ = {SWEEP_ZETA:g}, {SWEEP_DELAY * 1e3:g} ms delay)",
    )
    ax_x.set(
        xlabel="time [s]",
        ylabel="position / desired position [-]",
        title=f"Position step response (m = {base.mass:g} kg, "
        f"$k_p$ = {base.kp:g}, $k_d$ = {base.kd:g})",
    )
    for ax in (ax_f, ax_x):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    return _finish(fig, path)


def _stable(gm: float, dm: float) -> bool:
    # Margins only describe a stable loop; GM <= 1 or a negative delay margin means unstable.
    return gm > 1.0 and dm > 0.0


def _sweep(base: JointLoop) -> dict[str, np.ndarray]:
    """Margins over the actuator natural-frequency sweep, NaN where the loop is unstable."""
    keys = ("gm", "dm", "ms", "w_ms")
    out = {k: np.full(SWEEP_WN.shape, np.nan) for k in keys}
    for i, wn in enumerate(SWEEP_WN):
        loop = JointLoop(
            mass=base.mass, kp=base.kp, kd=base.kd, wn=float(wn), zeta=SWEEP_ZETA, delay=SWEEP_DELAY
        )
        m = margins(loop)
        if _stable(m.gain_margin, m.delay_margin_s):
            out["gm"][i], out["dm"][i] = m.gain_margin, m.delay_margin_s
            out["ms"][i], out["w_ms"][i] = m.sensitivity_peak, m.sensitivity_peak_freq
    return out


def _fig4_9(base: JointLoop, sweep: dict[str, np.ndarray], path: Path) -> Path:
    """Gain and delay margin against actuator bandwidth, and gain margin against delay."""
    fig = Figure(figsize=FIGSIZE)
    ax_gm, ax_delay = fig.subplots(1, 2)
    ideal = margins(JointLoop(mass=base.mass, kp=base.kp, kd=base.kd))
    ideal_delayed = margins(JointLoop(mass=base.mass, kp=base.kp, kd=base.kd, delay=SWEEP_DELAY))

    ax_gm.semilogx(SWEEP_WN, sweep["gm"], "b-", lw=2, label="gain margin, actuator model")
    ax_gm.set(
        xlabel=r"actuator natural frequency $\omega_n$ [rad/s]",
        ylabel="gain margin [-]",
        yscale="log",
    )
    ax_dm = ax_gm.twinx()
    ax_dm.semilogx(
        SWEEP_WN, sweep["dm"] * 1e3, color="tab:orange", lw=2, label="delay margin, actuator model"
    )
    ax_dm.axhline(
        ideal.delay_margin_s * 1e3,
        color="r",
        ls="--",
        label="delay margin, no actuator, no delay (GM = $\\infty$)",
    )
    ax_dm.axhline(
        ideal_delayed.delay_margin_s * 1e3,
        color="tab:orange",
        ls=":",
        label=f"delay margin, no actuator, {SWEEP_DELAY * 1e3:g} ms delay",
    )
    ax_dm.set_ylabel("delay margin [ms]")
    ax_dm.set_ylim(bottom=0.0)
    handles = ax_gm.get_legend_handles_labels()
    handles2 = ax_dm.get_legend_handles_labels()
    ax_gm.legend(handles[0] + handles2[0], handles[1] + handles2[1], fontsize=7, loc="lower right")
    ax_gm.set_title(
        f"Margins vs actuator bandwidth ($\\zeta$ = {SWEEP_ZETA:g}, "
        f"{SWEEP_DELAY * 1e3:g} ms delay);\nwithout actuator model GM = $\\infty$",
        fontsize=10,
    )
    ax_gm.grid(True, which="both", alpha=0.3)

    cases = [
        (f"HyQ-like ($\\omega_n$ = {HYQ['wn']:g} rad/s, $\\zeta$ = {HYQ['zeta']:g})", HYQ, "b"),
        (
            f"StarlETH-like ($\\omega_n$ = {STARLETH['wn']:g} rad/s, "
            f"$\\zeta$ = {STARLETH['zeta']:g})",
            STARLETH,
            "g",
        ),
        ("no actuator model (delay only)", {}, "r"),
    ]
    for label, params, color in cases:
        gms = np.array(
            [
                gain_margin(
                    JointLoop(
                        mass=base.mass, kp=base.kp, kd=base.kd, delay=float(d), **params
                    ).open_loop
                )[0]
                for d in DELAYS
            ]
        )
        # Infinite margins (no actuator, no delay) cannot be drawn.
        gms[~np.isfinite(gms)] = np.nan
        ls = "--" if not params else "-"
        ax_delay.plot(DELAYS * 1e3, gms, color=color, ls=ls, lw=2, label=label)
    ax_delay.axhline(1.0, color="k", lw=1, label="GM = 1 (stability limit)")
    ax_delay.set(
        xlabel="actuator delay $t_d$ [ms]",
        ylabel="gain margin [-]",
        yscale="log",
        title="Gain margin vs actuator delay\n(no actuator, no delay: GM = $\\infty$)",
    )
    ax_delay.title.set_fontsize(10)
    ax_delay.grid(True, which="both", alpha=0.3)
    ax_delay.legend(fontsize=7, loc="upper right")
    return _finish(fig, path)


def _fig4_10(base: JointLoop, sweep: dict[str, np.ndarray], path: Path) -> Path:
    """Sensitivity magnitude for several actuators and the sensitivity peak over bandwidth."""
    fig = Figure(figsize=FIGSIZE)
    ax_s, ax_ms = fig.subplots(1, 2)
    w = np.geomspace(1.0, 1e4, 3000)
    ideal = JointLoop(mass=base.mass, kp=base.kp, kd=base.kd)
    for wn, color in zip(CURVE_WN, _colors(len(CURVE_WN)), strict=True):
        loop = JointLoop(
            mass=base.mass, kp=base.kp, kd=base.kd, wn=wn, zeta=SWEEP_ZETA, delay=SWEEP_DELAY
        )
        ax_s.semilogx(
            w, 20 * np.log10(np.abs(loop.sensitivity(w))), color=color, label=_label_wn(wn)
        )
    ax_s.semilogx(
        w,
        20 * np.log10(np.abs(ideal.sensitivity(w))),
        "r--",
        lw=1.5,
        label="no actuator model, no delay",
    )
    ax_s.axhline(0.0, color="k", lw=0.8)
    ax_s.set(
        xlabel=r"frequency $\omega$ [rad/s]",
        ylabel=r"$|S(j\omega)|$ [dB]",
        title=f"Sensitivity $S = 1/(1+L)$ ($\\zeta$ = {SWEEP_ZETA:g}, "
        f"{SWEEP_DELAY * 1e3:g} ms delay)",
    )
    ax_s.grid(True, which="both", alpha=0.3)
    ax_s.legend(fontsize=8, loc="lower right")

    ideal_m = margins(ideal)
    ax_ms.semilogx(SWEEP_WN, sweep["ms"], "b-", lw=2, label="$M_s$, actuator model")
    ax_ms.axhline(
        ideal_m.sensitivity_peak,
        color="r",
        ls="--",
        label=f"$M_s$, no actuator model ({ideal_m.sensitivity_peak:.3f})",
    )
    ax_ms.set(
        xlabel=r"actuator natural frequency $\omega_n$ [rad/s]",
        ylabel="nominal sensitivity peak $M_s$ [-]",
        yscale="log",
    )
    ax_w = ax_ms.twinx()
    ax_w.semilogx(
        SWEEP_WN, sweep["w_ms"], color="tab:gray", ls=":", lw=2, label="frequency of the peak"
    )
    ax_w.set_ylabel("peak frequency [rad/s]")
    ax_w.set_ylim(0.0, 1.2 * float(np.nanmax(sweep["w_ms"], initial=1.0)))
    h1, l1 = ax_ms.get_legend_handles_labels()
    h2, l2 = ax_w.get_legend_handles_labels()
    ax_ms.legend(h1 + h2, l1 + l2, fontsize=8, loc="center right")
    ax_ms.set_title(
        f"Sensitivity peak vs actuator bandwidth ($\\zeta$ = {SWEEP_ZETA:g}, "
        f"{SWEEP_DELAY * 1e3:g} ms delay)",
        fontsize=10,
    )
    ax_ms.grid(True, which="both", alpha=0.3)
    return _finish(fig, path)


def paper6_figures(
    out_dir: str | Path, *, mass: float = 0.7, kp: float = 400.0, kd: float = 20.0
) -> list[Path]:
    """Write Figs. 4.8-4.10 of Paper VI as PNG files into out_dir and return their paths."""
    base = JointLoop(mass=mass, kp=kp, kd=kd)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sweep = _sweep(base)
    if not np.any(np.isfinite(sweep["gm"])):
        raise ValueError(
            f"the loop with mass={mass}, kp={kp}, kd={kd} is unstable for every actuator "
            "of the sweep; there are no margins to plot"
        )
    return [
        _fig4_8(base, out / "fig4_8_step_responses.png"),
        _fig4_9(base, sweep, out / "fig4_9_margins.png"),
        _fig4_10(base, sweep, out / "fig4_10_sensitivity.png"),
    ]
