"""Tests for the Paper VI joint-loop stability analysis (nocgym.analysis)."""

from __future__ import annotations

import math
from math import factorial

import numpy as np
import pytest
from scipy import signal

from nocgym.analysis import (
    JointLoop,
    gain_margin,
    margins,
    paper6_figures,
    paper6_presets,
    phase_margin,
    sensitivity_peak,
)
from nocgym.analysis.__main__ import main

HYQ = {"wn": 800.0, "zeta": 0.45}
STARLETH = {"wn": 110.0, "zeta": 0.9}

# (actuator, delay in s, gain margin, phase crossover in rad/s or None)
REFERENCE = [
    (HYQ, 1e-3, 16.47, 584.0),
    (HYQ, 5e-3, 7.94, None),
    (STARLETH, 1e-3, 3.93, None),
    (STARLETH, 5e-3, 2.402, 59.9),
]
PRESETS = [JointLoop(delay=delay, **act) for act, delay, _, _ in REFERENCE]
PRESET_IDS = ["hyq-1ms", "hyq-5ms", "starleth-1ms", "starleth-5ms"]


def _pade(tau: float, order: int) -> tuple[np.polynomial.Polynomial, np.polynomial.Polynomial]:
    """Numerator and denominator of the [order/order] Pade approximant of exp(-tau s)."""
    coef = [
        factorial(2 * order - k)
        * factorial(order)
        / (factorial(2 * order) * factorial(k) * factorial(order - k))
        for k in range(order + 1)
    ]
    num = np.polynomial.Polynomial([c * (-tau) ** k for k, c in enumerate(coef)])
    den = np.polynomial.Polynomial([c * tau**k for k, c in enumerate(coef)])
    return num, den


def _closed_loop_poles(loop: JointLoop, order: int = 8) -> np.ndarray:
    """Closed-loop poles with the delay replaced by a high-order Pade approximant.

    Written from the model equations, independent of the package's frequency responses.
    The Laplace variable is scaled by 100 rad/s to keep the polynomial well conditioned.
    """
    scale = 100.0
    poly = np.polynomial.Polynomial
    s = poly([0.0, scale])
    if loop.wn is None:
        act_num, act_den = poly([1.0]), poly([1.0])
    else:
        wn = loop.wn
        act_num = poly([wn**2])
        act_den = s**2 + 2 * loop.zeta * wn * s + wn**2
    # exp(-tau s) = exp(-(tau scale) sigma) with s = scale sigma.
    delay_num, delay_den = _pade(loop.total_delay * scale, order)
    char = loop.mass * s**2 * act_den * delay_den + (loop.kp + loop.kd * s) * act_num * delay_num
    return char.roots() * scale


@pytest.mark.parametrize(("act", "delay", "gm_ref", "w_ref"), REFERENCE, ids=PRESET_IDS)
def test_reference_gain_margins(act: dict, delay: float, gm_ref: float, w_ref: float | None):
    gm, w_pc = gain_margin(JointLoop(delay=delay, **act).open_loop)
    assert gm == pytest.approx(gm_ref, rel=0.01)
    if w_ref is not None:
        assert w_pc == pytest.approx(w_ref, rel=0.01)


def test_gain_margin_infinite_only_without_actuator_and_delay():
    gm, w_pc = gain_margin(JointLoop().open_loop)
    assert gm == math.inf
    assert math.isnan(w_pc)
    assert margins(JointLoop()).gain_margin == math.inf
    # Actuator dynamics alone, or a delay alone, make the margin finite.
    assert math.isfinite(gain_margin(JointLoop(**HYQ).open_loop)[0])
    assert math.isfinite(gain_margin(JointLoop(delay=1e-3).open_loop)[0])
    assert math.isfinite(gain_margin(JointLoop(extra_delay=0.5e-3).open_loop)[0])


def test_gain_margin_falls_with_actuator_bandwidth():
    wns = [1000.0, 800.0, 400.0, 200.0, 110.0, 50.0]
    gms = [gain_margin(JointLoop(wn=wn, zeta=0.7, delay=1e-3).open_loop)[0] for wn in wns]
    assert all(np.diff(gms) < 0), gms
    assert gms[-1] > 1.0  # still (barely) stable at 50 rad/s


@pytest.mark.parametrize("act", [HYQ, STARLETH, {}], ids=["hyq", "starleth", "ideal"])
def test_gain_margin_falls_with_delay(act: dict):
    delays = [0.0, 0.5e-3, 1e-3, 2e-3, 5e-3, 10e-3]
    gms = [gain_margin(JointLoop(delay=d, **act).open_loop)[0] for d in delays]
    assert all(np.diff(gms) < 0), gms


@pytest.mark.parametrize("loop", PRESETS, ids=PRESET_IDS)
def test_gain_margin_is_the_stability_boundary_pade_poles(loop: JointLoop):
    gm, w_pc = gain_margin(loop.open_loop)
    assert np.max(_closed_loop_poles(loop).real) < 0
    assert np.max(_closed_loop_poles(loop.with_gain_scale(0.99 * gm)).real) < 0
    unstable = _closed_loop_poles(loop.with_gain_scale(1.01 * gm))
    critical = unstable[np.argmax(unstable.real)]
    assert critical.real > 0
    assert abs(critical.imag) == pytest.approx(w_pc, rel=0.02)


@pytest.mark.parametrize("loop", PRESETS, ids=PRESET_IDS)
def test_gain_margin_is_the_stability_boundary_simulation(loop: JointLoop):
    gm, _ = gain_margin(loop.open_loop)
    t = np.linspace(0.0, 4.0, 4001)
    early, late = (t > 1.0) & (t < 2.0), (t > 3.0) & (t < 4.0)
    envelopes = {}
    for factor in (0.99, 1.01):
        err = np.abs(loop.with_gain_scale(factor * gm).position_step_response(t, max_step=2e-5) - 1)
        envelopes[factor] = err[late].max() / err[early].max()
    assert envelopes[0.99] < 1.0 < envelopes[1.01]


def test_with_gain_scale_scales_the_loop():
    loop = PRESETS[0]
    w = np.geomspace(1.0, 1e4, 50)
    scaled = loop.with_gain_scale(2.5)
    assert (scaled.kp, scaled.kd) == (2.5 * loop.kp, 2.5 * loop.kd)
    np.testing.assert_allclose(scaled.open_loop(w), 2.5 * loop.open_loop(w), rtol=1e-12)
    assert scaled.wn == loop.wn and scaled.delay == loop.delay


def test_delays_add_in_the_loop_but_not_in_the_actuator():
    w = np.geomspace(1.0, 1e4, 50)
    split = JointLoop(delay=1e-3, extra_delay=0.5e-3, **HYQ)
    merged = JointLoop(delay=1.5e-3, **HYQ)
    np.testing.assert_allclose(split.open_loop(w), merged.open_loop(w), rtol=1e-12)
    t = np.array([1.2e-3])
    assert split.actuator_step_response(t)[0] > 0.0
    assert merged.actuator_step_response(t)[0] == 0.0


@pytest.mark.parametrize("loop", [*PRESETS, JointLoop()], ids=[*PRESET_IDS, "none"])
def test_sensitivity_peak_of_presets(loop: JointLoop):
    ms, w_ms = sensitivity_peak(loop.open_loop)
    assert 1.0 < ms < 10.0
    assert 1.0 < w_ms < 100.0
    # Independent check on a dense grid around the peak.
    w = np.linspace(0.5 * w_ms, 2.0 * w_ms, 20001)
    dense = np.max(np.abs(1.0 / (1.0 + loop.open_loop(w))))
    assert ms == pytest.approx(dense, rel=1e-6)
    assert ms >= dense * (1 - 1e-12)


def test_sensitivity_peak_grows_as_actuator_slows():
    wns = [1000.0, 800.0, 400.0, 200.0, 110.0, 50.0]
    peaks = [sensitivity_peak(JointLoop(wn=wn, zeta=0.7, delay=1e-3).open_loop)[0] for wn in wns]
    assert all(np.diff(peaks) > 0), peaks
    assert peaks[0] > sensitivity_peak(JointLoop().open_loop)[0]
    assert sensitivity_peak(PRESETS[2].open_loop)[0] > sensitivity_peak(PRESETS[0].open_loop)[0]


def test_textbook_margins():
    # L = 1 / (s (s + 1)): |L| = 1 at w^2 = (sqrt(5) - 1) / 2, phase -90 - atan(w).
    w_gc = math.sqrt((math.sqrt(5.0) - 1.0) / 2.0)
    pm = 90.0 - math.degrees(math.atan(w_gc))
    loop = lambda w: 1.0 / (1j * w * (1j * w + 1.0))  # noqa: E731
    got_pm, got_dm, got_w = phase_margin(loop)
    assert got_pm == pytest.approx(pm, abs=1e-6)
    assert got_w == pytest.approx(w_gc, rel=1e-8)
    assert got_dm == pytest.approx(math.radians(pm) / w_gc, rel=1e-8)
    assert gain_margin(loop)[0] == math.inf
    # A pure delay leaves the crossover in place and uses up exactly its own length.
    delayed = lambda w: loop(w) * np.exp(-0.3j * w)  # noqa: E731
    assert phase_margin(delayed)[1] == pytest.approx(got_dm - 0.3, rel=1e-8)
    # L = 1 / (s + 1)^3: each pole contributes -60 deg at w = sqrt(3), |L| = 1/8 there.
    gm, w_pc = gain_margin(lambda w: 1.0 / (1j * w + 1.0) ** 3)
    assert gm == pytest.approx(8.0, rel=1e-9)
    assert w_pc == pytest.approx(math.sqrt(3.0), rel=1e-9)
    # No gain crossover at all.
    assert phase_margin(lambda w: 0.5 / (1j * w + 1.0))[0] == math.inf


def test_phase_margin_takes_the_crossover_closest_to_instability():
    # |L| = exp(-sin(ln w)) crosses 1 at w = 1, e^pi, e^(2 pi) inside [0.5, 1000]; the phase
    # margin is interpolated through 60, 5 and 170 deg there, so the delay margins are
    # 1.047 s, 3.8 ms and 5.5 ms: the middle one is the smallest.
    u_pts, pm_pts = [0.0, math.pi, 2 * math.pi], [60.0, 5.0, 170.0]
    pm_poly = np.polynomial.Polynomial.fit(u_pts, pm_pts, 2)

    def loop(w: np.ndarray) -> np.ndarray:
        u = np.log(w)
        phase = np.radians(pm_poly(u) - 180.0)
        return np.exp(-np.sin(u)) * np.exp(1j * phase)

    pm, dm, w_gc = phase_margin(loop, w_min=0.5, w_max=1000.0)
    assert w_gc == pytest.approx(math.exp(math.pi), rel=1e-8)
    assert pm == pytest.approx(5.0, abs=1e-6)
    assert dm == pytest.approx(math.radians(5.0) / math.exp(math.pi), rel=1e-6)


def test_margins_record_matches_functions():
    loop = PRESETS[3]
    m = margins(loop)
    assert (m.gain_margin, m.phase_crossover) == gain_margin(loop.open_loop)
    assert (m.phase_margin_deg, m.delay_margin_s, m.gain_crossover) == phase_margin(loop.open_loop)
    assert (m.sensitivity_peak, m.sensitivity_peak_freq) == sensitivity_peak(loop.open_loop)
    assert m.delay_margin_s > 0


def test_actuator_step_response():
    loop = JointLoop(delay=1e-3, **HYQ)
    t = np.linspace(0.0, 0.05, 5001)
    y = loop.actuator_step_response(t)
    assert np.all(y[t <= 1e-3] == 0.0)
    assert y[-1] == pytest.approx(1.0, abs=1e-6)
    zeta = HYQ["zeta"]
    overshoot = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2))
    assert y.max() - 1.0 == pytest.approx(overshoot, rel=1e-4)
    ideal = JointLoop(delay=2e-3).actuator_step_response(np.array([1.9e-3, 2e-3, 3e-3]))
    np.testing.assert_array_equal(ideal, [0.0, 1.0, 1.0])


def _reference_position_step(loop: JointLoop, t: np.ndarray) -> np.ndarray:
    """Closed-loop step response from transfer-function polynomials (Pade for the delay)."""
    pade_num, pade_den = _pade(loop.total_delay, 8)
    num_d, den_d = pade_num.coef[::-1], pade_den.coef[::-1]  # highest power first
    if loop.wn is None:
        act_num, act_den = [1.0], [1.0]
    else:
        act_num, act_den = [loop.wn**2], [1.0, 2 * loop.zeta * loop.wn, loop.wn**2]
    num = np.polymul(np.polymul([loop.kd, loop.kp], act_num), num_d)
    den = np.polymul(np.polymul([loop.mass, 0.0, 0.0], act_den), den_d)
    _, y = signal.step(signal.lti(num, np.polyadd(den, num)), T=t)
    return y


@pytest.mark.parametrize(
    ("loop", "tol"),
    [
        (JointLoop(), 1e-9),
        (JointLoop(wn=200.0, zeta=0.7), 1e-9),
        (PRESETS[0], 1e-5),
        (PRESETS[3], 1e-5),
    ],
    ids=["ideal", "wn200-no-delay", "hyq-1ms", "starleth-5ms"],
)
def test_position_step_response_matches_reference(loop: JointLoop, tol: float):
    t = np.linspace(0.0, 0.8, 1601)
    y = loop.position_step_response(t)
    np.testing.assert_allclose(y, _reference_position_step(loop, t), atol=tol)
    assert y[0] == 0.0
    assert abs(y[-1] - 1.0) < 0.05


def test_position_step_response_accepts_unsorted_times():
    loop = PRESETS[1]
    t = np.array([0.3, -0.1, 0.0, 0.05, 0.2])
    y = loop.position_step_response(t)
    expected = loop.position_step_response(np.sort(t))
    np.testing.assert_allclose(y, expected[np.argsort(np.argsort(t))], atol=1e-9)
    assert y[1] == 0.0 and y[2] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"mass": 0.0}, "mass"),
        ({"mass": -1.0}, "mass"),
        ({"mass": "heavy"}, "mass"),
        ({"kp": -1.0}, "kp"),
        ({"kd": -0.1}, "kd"),
        ({"kd": math.nan}, "kd"),
        ({"wn": 0.0}, "wn"),
        ({"wn": -100.0}, "wn"),
        ({"wn": math.inf}, "wn"),
        ({"zeta": 0.0}, "zeta"),
        ({"delay": -1e-3}, "delay"),
        ({"delay": math.inf}, "delay"),
        ({"extra_delay": -1e-4}, "extra_delay"),
        ({"extra_delay": math.nan}, "extra_delay"),
    ],
)
def test_invalid_parameters_name_the_field(kwargs: dict, field: str):
    with pytest.raises(ValueError, match=rf"^{field} "):
        JointLoop(**kwargs)


def test_invalid_arguments_raise():
    loop = JointLoop()
    with pytest.raises(ValueError, match=r"^k "):
        loop.with_gain_scale(-1.0)
    with pytest.raises(ValueError, match="w_min"):
        gain_margin(loop.open_loop, w_min=0.0)
    with pytest.raises(ValueError, match="w_max"):
        phase_margin(loop.open_loop, w_min=10.0, w_max=1.0)
    with pytest.raises(ValueError, match="max_step"):
        loop.position_step_response(np.linspace(0, 1, 10), max_step=0.0)
    with pytest.raises(ValueError, match=r"^t "):
        loop.position_step_response(np.array([0.0, math.nan]))


def test_presets_table_cli(capsys: pytest.CaptureFixture[str]):
    assert set(paper6_presets()) >= {"HyQ-like, 1 ms", "StarlETH-like, 5 ms"}
    assert main([]) == 0
    out = capsys.readouterr().out
    assert "HyQ-like, 1 ms" in out and "16.47" in out
    assert "inf" in out


def test_paper6_figures_write_pngs(tmp_path):
    paths = paper6_figures(tmp_path / "figs")
    names = sorted(p.name for p in paths)
    assert names == [
        "fig4_10_sensitivity.png",
        "fig4_8_step_responses.png",
        "fig4_9_margins.png",
    ]
    for path in paths:
        assert path.parent == tmp_path / "figs"
        size = path.stat().st_size
        assert 0 < size < 300_000
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
