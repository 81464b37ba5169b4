"""Each hardware model does what its docstring claims, run through the compiled code."""

import math

import numpy as np
import pytest
from nocgym.sim._hardware import run_actuator, run_sensors

from nocgym.sim import ActuatorModel, Delay, SensorModel

DT = 1e-4


def actuate(model: ActuatorModel, u, q=None, qd=None, delay: int | None = None):
    u = np.asarray(u, dtype=float)
    q = np.zeros_like(u) if q is None else np.asarray(q, dtype=float)
    qd = np.zeros_like(u) if qd is None else np.asarray(qd, dtype=float)
    if delay is None:
        delay = model.delay.step_range(DT, "delay")[0]
    return run_actuator(model.to_kernel(DT), delay, u, q, qd)


def sense(models, truth, *, seed=0, sources=None, fd_of=None, delays=None, bias=None):
    truth = np.asarray(truth, dtype=float)
    if truth.ndim == 1:
        truth = truth[:, None]
    n = len(models)
    sources = sources or [0] * n
    fd_of = fd_of or [-1] * n
    params = [m.to_kernel(DT, s, f) for m, s, f in zip(models, sources, fd_of, strict=True)]
    return run_sensors(params, delays or [0] * n, bias or [0.0] * n, seed, truth)


def second_order_step(t, wn, zeta):
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta**2) * np.sin(wd * t + phi)


@pytest.mark.parametrize(("wn", "zeta"), [(800.0, 0.45), (110.0, 0.9), (300.0, 0.2)])
def test_second_order_step_matches_analytic_response(wn, zeta):
    n = 4000
    y = actuate(ActuatorModel("second_order", wn=wn, zeta=zeta), np.ones(n))
    t = DT * np.arange(1, n + 1)  # output after each step's update
    np.testing.assert_allclose(y, second_order_step(t, wn, zeta), atol=1e-9)
    overshoot = y.max() - 1
    assert overshoot == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-3)
    # Rise time 10-90 %, against the analytic curve on a fine grid.
    fine = np.linspace(0, n * DT, 200_001)
    yf = second_order_step(fine, wn, zeta)
    rise = fine[np.argmax(yf >= 0.9)] - fine[np.argmax(yf >= 0.1)]
    sim_rise = DT * (np.argmax(y >= 0.9) - np.argmax(y >= 0.1))
    assert sim_rise == pytest.approx(rise, abs=1.5 * DT)
    assert y[-1] == pytest.approx(1.0, abs=1e-3)


def test_pure_delay_shifts_by_exactly_the_delay():
    rng = np.random.default_rng(1)
    u = rng.standard_normal(3000)
    base = ActuatorModel("second_order", wn=800.0, zeta=0.45)
    delayed = ActuatorModel("second_order", wn=800.0, zeta=0.45, delay=Delay(0.0013))
    y0, y1 = actuate(base, u), actuate(delayed, u)
    d = 13
    np.testing.assert_array_equal(y1[d:], y0[:-d])
    np.testing.assert_array_equal(y1[:d], 0.0)
    ideal = actuate(ActuatorModel(delay=Delay(0.0005)), u)
    np.testing.assert_array_equal(ideal[5:], u[:-5])


def test_first_order_lag_has_separate_rise_and_fall():
    model = ActuatorModel("first_order", tau_rise=0.01, tau_fall=0.04)
    n = 2000
    u = np.r_[np.ones(n), np.zeros(n)]
    y = actuate(model, u)
    t = DT * np.arange(1, n + 1)
    np.testing.assert_allclose(y[:n], 1 - np.exp(-t / 0.01), atol=1e-12)
    np.testing.assert_allclose(y[n:], y[n - 1] * np.exp(-t / 0.04), atol=1e-12)


def test_series_elastic_actuator_tracks_torque_through_the_spring():
    sea = ActuatorModel("series_elastic", wn=200.0, zeta=0.8, stiffness=180.9)
    n = 3000
    # Joint held: the spring torque follows the motor loop's second-order response.
    y = actuate(sea, 10 * np.ones(n))
    t = DT * np.arange(1, n + 1)
    np.testing.assert_allclose(y, 10 * second_order_step(t, 200.0, 0.8), atol=1e-8)
    # Joint moving at constant speed: the motor loop (type 1) lags the ramp by
    # 2 zeta / wn * speed, which the spring turns into a torque deficit.
    q = 0.5 * t
    y = actuate(sea, 10 * np.ones(n), q=q, qd=0.5 * np.ones(n))
    # Tolerance: the spring deflection over one physics step of joint motion.
    assert y[-1] == pytest.approx(10.0 - 180.9 * 2 * 0.8 / 200.0 * 0.5, abs=180.9 * 0.5 * DT)


def test_saturation_and_torque_speed_line():
    # Isaac-Lab-style DC motor: 120 N m stall, 80 N m limit, 7.5 rad/s.
    model = ActuatorModel(effort_limit=80.0, saturation_effort=120.0, velocity_limit=7.5)
    u = np.array([200.0, -200.0, 200.0, -200.0, 200.0, 200.0])
    qd = np.array([0.0, 0.0, 3.75, 3.75, 7.5, -7.5])
    y = actuate(model, u, qd=qd)
    # At half the speed limit the driving direction keeps 60 N m, the braking one 80.
    np.testing.assert_allclose(y, [80.0, -80.0, 60.0, -80.0, 0.0, 80.0])
    clamp = actuate(ActuatorModel(lower=0.0, upper=838.0), np.array([-5.0, 900.0, 10.0]))
    np.testing.assert_allclose(clamp, [0.0, 838.0, 10.0])


def test_white_noise_follows_the_density():
    density = 4e-3  # m/s^2/sqrt(Hz), an IMU accelerometer
    rate = 200.0
    y = sense([SensorModel(noise_density=density, rate=rate)], np.zeros(400_000))
    samples = y[::50, 0]  # one value per 200 Hz sample
    assert samples.std() == pytest.approx(density * math.sqrt(rate), rel=0.03)
    assert abs(samples.mean()) < 4 * density * math.sqrt(rate) / math.sqrt(samples.size)


def test_bias_random_walk_variance_grows_linearly_at_the_density():
    sigma_b = 3e-3  # m/s^3/sqrt(Hz)
    channels = 1500
    model = SensorModel(bias_density=sigma_b, rate=1000.0)
    y = sense([model] * channels, np.zeros(20_001))
    for t in (0.5, 1.0, 2.0):
        k = round(t / DT)
        var = y[k].var()
        assert var == pytest.approx(sigma_b**2 * t, rel=0.12), t
    ratio = y[20_000].var() / y[5_000].var()
    assert ratio == pytest.approx(4.0, rel=0.15)


def test_quantization_bins():
    q = 1e-3
    centers = np.arange(-5, 6) * q
    truth = np.concatenate([centers - 0.49 * q, centers, centers + 0.49 * q])
    y = sense([SensorModel(quantum=q)], truth)[:, 0]
    np.testing.assert_allclose(y, np.tile(centers, 3), atol=1e-15)
    adc = SensorModel(adc_bits=12, adc_range=400.0)
    assert adc.resolution == pytest.approx(400.0 / 4096)
    enc = SensorModel(counts_per_unit=4096 / (2 * math.pi))
    y = sense([enc], np.array([0.0, 0.7 * enc.resolution, 2.2 * enc.resolution]))[:, 0]
    np.testing.assert_allclose(y, [0.0, enc.resolution, 2 * enc.resolution])


def test_sample_rate_holds_values_between_samples():
    truth = np.arange(100, dtype=float)
    y = sense([SensorModel(rate=1000.0)], truth)[:, 0]  # every 10 physics steps
    np.testing.assert_array_equal(y, np.repeat(truth[::10], 10))


def test_measurement_delay_shifts_by_exactly_the_delay():
    truth = np.random.default_rng(0).standard_normal(500)
    y = sense([SensorModel(delay=Delay(0.0, 0.002))], truth, delays=[7])[:, 0]
    np.testing.assert_array_equal(y[7:], truth[:-7])
    np.testing.assert_array_equal(y[:7], truth[0])


def test_finite_difference_velocity():
    v = 0.37
    t = DT * np.arange(1000)
    pos = SensorModel(rate=1000.0)
    vel = SensorModel(rate=1000.0, finite_difference="position")
    y = sense([pos, vel], v * t, fd_of=[-1, 0])
    assert y[0, 1] == 0.0  # no history at reset
    np.testing.assert_allclose(y[10:, 1], v, rtol=1e-9)
    # With an encoder's quantization the difference moves in steps of quantum / period.
    enc = SensorModel(rate=1000.0, quantum=1e-6)
    y = sense([enc, vel], v * t, fd_of=[-1, 0])
    steps = np.unique(np.round(y[10:, 1] / (1e-6 / 1e-3), 6))
    np.testing.assert_allclose(steps, np.round(steps))


def test_dropout_holds_the_last_value_at_the_stated_rate():
    truth = np.arange(200_000, dtype=float)
    y = sense([SensorModel(dropout=0.2)], truth, seed=3)[:, 0]
    held = np.mean(y[1:] == y[:-1])
    assert held == pytest.approx(0.2, abs=0.01)
    assert np.all(np.diff(y) >= 0)  # a lost sample keeps the previous, older value


def test_finite_difference_skips_dropped_source_samples():
    v = 2.0
    t = DT * np.arange(5000)
    pos = SensorModel(dropout=0.3)
    vel = SensorModel(finite_difference="position")
    y = sense([pos, vel], v * t, fd_of=[-1, 0], seed=5)
    np.testing.assert_allclose(y[100:, 1], v, rtol=1e-9)


def test_same_seed_same_noise_other_seed_other_noise():
    model = SensorModel(noise_std=1.0, bias_density=0.1)
    a = sense([model], np.zeros(1000), seed=11)
    b = sense([model], np.zeros(1000), seed=11)
    c = sense([model], np.zeros(1000), seed=12)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_ideal_models_change_nothing():
    u = np.random.default_rng(2).standard_normal(1000)
    np.testing.assert_array_equal(actuate(ActuatorModel(), u), u)
    np.testing.assert_array_equal(sense([SensorModel()], u)[:, 0], u)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"type": "magic"}, "unknown"),
        ({"type": "second_order"}, "wn"),
        ({"type": "first_order", "tau_rise": 0.01}, "tau_fall"),
        ({"type": "series_elastic", "wn": 100.0}, "stiffness"),
        ({"effort_limit": -1.0}, "effort_limit"),
        ({"lower": 5.0, "upper": 1.0}, "lower"),
    ],
)
def test_bad_actuator_settings_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ActuatorModel(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"noise_std": -1.0}, "noise_std"),
        ({"dropout": 1.0}, "dropout"),
        ({"rate": 0.0}, "rate"),
        ({"adc_bits": 12}, "adc_range"),
        ({"quantum": 1e-3, "counts_per_unit": 100.0}, "one of"),
    ],
)
def test_bad_sensor_settings_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SensorModel(**kwargs)


def test_negative_or_unrepresentable_delays_are_refused():
    with pytest.raises(ValueError, match="delay min"):
        Delay(-0.001)
    with pytest.raises(ValueError, match="below delay min"):
        Delay(0.002, 0.001)
    with pytest.raises(ValueError, match="whole number of physics steps"):
        ActuatorModel(delay=Delay(0.00015)).to_kernel(1e-4)
    with pytest.raises(ValueError, match="does not divide"):
        SensorModel(rate=300.0).period(1e-4)


def test_components_of_one_sensor_drop_together():
    truth = np.stack([np.arange(5000.0), -np.arange(5000.0)], axis=1)
    lead = SensorModel(dropout=0.25)
    params = [lead.to_kernel(DT, 0, -1), lead.to_kernel(DT, 1, -1, dropout_with=0)]
    y = run_sensors(params, [0, 0], [0.0, 0.0], 9, truth)
    held = y[1:] == y[:-1]
    np.testing.assert_array_equal(held[:, 0], held[:, 1])
    assert held[:, 0].mean() == pytest.approx(0.25, abs=0.03)


def test_integrating_channel_counts_an_encoder_angle():
    speed = 2.0  # 0.2 counts per step: never on a rounding boundary
    params = SensorModel(counts_per_unit=1000.0).to_kernel(DT, 0, -1)
    params.integrate = True
    y = run_sensors([params], [0], [0.0], 0, np.full((1000, 1), speed))[:, 0]
    k = np.arange(1000)
    np.testing.assert_allclose(y, np.round(speed * DT * k * 1000) / 1000, atol=1e-12)
