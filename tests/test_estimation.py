"""The Paper VII EKF: derivatives, the structured algebra, bad input, and the accuracy
the thesis reports, on the localization env."""

import copy
import logging

import numpy as np
import pytest

from nocgym.envs.fiducial import FiducialLocalizationEnv
from nocgym.estimation import EKFConfig, FiducialEKF, FiducialEKFPolicy, VisionOnlyPolicy
from nocgym.estimation.ekf import NA, _Transition
from nocgym.estimation.metrics import run_localization, summary, trajectory_errors
from nocgym.geometry import skew, so3_exp, so3_log

K = np.array([[457.3, 0.0, 375.5], [0.0, 457.3, 239.5], [0.0, 0.0, 1.0]])
R_BV = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def random_filter(rng, n_tags=3, structured=True):
    e = FiducialEKF(
        K, 752, 480, 0.16, np.array([0.05, -0.04, 0.0]), R_BV, 0,
        EKFConfig(structured=structured),
    )  # fmt: skip
    e.initialize(np.array([0.3, -0.2, 9.7]))
    e.r, e.v = rng.normal(size=3), rng.normal(size=3)
    e.R = so3_exp(rng.normal(size=3))
    e.bf, e.bw = rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.1
    e.rv, e.Rv = rng.normal(size=3) * 0.1, so3_exp(rng.normal(size=3) * 0.1) @ e.Rv
    e.tag_ids = list(range(n_tags))
    e.tag_r = np.add(rng.normal(scale=0.2, size=(n_tags, 3)), [0.0, 0.0, 1.5])
    e.tag_R = so3_exp(rng.normal(scale=0.3, size=(n_tags, 3)))
    a = rng.normal(size=(e.dim, e.dim)) * 0.01
    e.P = a @ a.T + np.eye(e.dim) * 1e-4
    return e


def perturbed(e, dx):
    """The filter's mean moved by an error-state vector (the injection's convention)."""
    e = copy.deepcopy(e)
    e.r, e.v, e.R = e.r + dx[0:3], e.v + dx[3:6], e.R @ so3_exp(dx[6:9])
    e.bf, e.bw, e.rv = e.bf + dx[9:12], e.bw + dx[12:15], e.rv + dx[15:18]
    e.Rv = e.Rv @ so3_exp(dx[18:21])
    d = dx[NA:].reshape(-1, 6)
    e.tag_r, e.tag_R = e.tag_r + d[:, :3], e.tag_R @ so3_exp(d[:, 3:])
    return e


def difference(a, b):
    parts = [b.r - a.r, b.v - a.v, so3_log(a.R.T @ b.R), b.bf - a.bf, b.bw - a.bw]
    parts += [b.rv - a.rv, so3_log(a.Rv.T @ b.Rv)]
    for i in range(a.n_tags):
        parts += [b.tag_r[i] - a.tag_r[i], so3_log(a.tag_R[i].T @ b.tag_R[i])]
    return np.concatenate(parts)


@pytest.mark.parametrize("n_tags", [0, 1, 4])
def test_the_prediction_jacobian_matches_finite_differences(n_tags):
    rng = np.random.default_rng(n_tags)
    e = random_filter(rng, n_tags)
    f, w, dt, h = np.add(rng.normal(size=3), [0, 0, 9.8]), rng.normal(size=3), 1e-3, 1e-6
    base = copy.deepcopy(e)
    base.predict(f, w, dt)
    numeric = np.zeros((e.dim, e.dim))
    for j in range(e.dim):
        dx = np.zeros(e.dim)
        dx[j] = h
        plus, minus = perturbed(e, dx), perturbed(e, -dx)
        plus.predict(f, w, dt)
        minus.predict(f, w, dt)
        numeric[:, j] = (difference(base, plus) - difference(base, minus)) / (2 * h)
    _, F, Ft, w_v = base._jacobians()
    D = np.eye(6)
    D[0:3, 0:3] -= skew(w_v[0]) * dt
    D[3:6, 3:6] = D[0:3, 0:3]
    phi = _Transition(np.eye(NA) + F[0] * dt, Ft[0] * dt, D).apply(np.eye(e.dim))
    # Phi = I + F dt is first order: the match is to O(dt^2) of a change of O(dt).
    assert np.abs(phi - numeric).max() < 20 * dt * dt
    assert np.abs(numeric - np.eye(e.dim)).max() > 100 * dt * dt


def test_the_corner_jacobian_matches_finite_differences():
    e = random_filter(np.random.default_rng(7), 3)
    for k in range(3):
        _, H, _ = e._predicted(k)
        numeric = np.zeros((8, 6))
        for j in range(6):
            dx = np.zeros(e.dim)
            dx[NA + 6 * k + j] = 1e-6
            hp = perturbed(e, dx)._predicted(k)[0]
            hm = perturbed(e, -dx)._predicted(k)[0]
            numeric[:, j] = (hp - hm) / 2e-6
        np.testing.assert_allclose(H, numeric, rtol=1e-5, atol=1e-4)


def test_the_structured_update_equals_filterpys_dense_update():
    rng = np.random.default_rng(3)
    a = random_filter(rng, 5, structured=True)
    b = copy.deepcopy(a)
    b.config = EKFConfig(structured=False)
    for f in (a, b):
        f.predict(np.array([0.1, 0.2, 9.8]), np.array([0.3, -0.1, 0.2]), 0.005)
    dets = []
    for k in (0, 2, 3):
        h, _, _ = a._predicted(k)
        dets.append((k, h.reshape(4, 2) + rng.normal(scale=0.5, size=(4, 2))))
    ra, rb = a.update(dets), b.update(dets)
    assert ra["updated"] == rb["updated"] == [0, 2, 3]
    np.testing.assert_allclose(a.P, b.P, atol=1e-12)
    np.testing.assert_allclose(a.tag_r, b.tag_r, atol=1e-12)
    np.testing.assert_allclose(a.v, b.v, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(a.P) > 0)


def test_the_batched_covariance_propagation_equals_the_per_sample_one_without_noise():
    rng = np.random.default_rng(4)
    e = random_filter(rng, 3)
    e._W[:], e._W_tag[:] = 0.0, 0.0
    ref = copy.deepcopy(e)
    samples = [(np.add(rng.normal(size=3), [0, 0, 9.8]), rng.normal(size=3)) for _ in range(10)]
    for f, w in samples:
        e.predict(f, w, 0.005)
        ref.predict(f, w, 0.005)
        ref.flush()  # one sample at a time
    e.flush()
    np.testing.assert_allclose(e.P, ref.P, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    ("detection", "reason"),
    [
        ((0, np.full((4, 2), np.nan)), "nan"),
        ((9999, None), "unknown_id"),
        ((2.5, None), "unknown_id"),
        ((-1, None), "unknown_id"),
        ((0, "outside"), "outside_image"),
        ((0, "twisted"), "degenerate"),
        ((0, "twice"), "duplicate_id"),
    ],
)
def test_bad_detections_are_refused_with_a_counted_logged_reason(detection, reason, caplog):
    e = random_filter(np.random.default_rng(5), 3)
    good = e._predicted(0)[0].reshape(4, 2)
    tag_id, corners = detection
    extra = []
    if corners is None:
        corners = good
    elif isinstance(corners, str):
        corners = {
            "outside": np.add(good, [800.0, 0.0]),
            "twisted": good[[0, 2, 1, 3]],
            "twice": good,
        }[corners]
        if detection[1] == "twice":
            extra = [(0, good)]
    before = copy.deepcopy(e)
    with caplog.at_level(logging.WARNING, logger="nocgym.estimation"):
        report = e.update([*extra, (tag_id, corners)])
    assert e.rejected[reason] == 1
    assert (tag_id, reason) in report["refused"]
    assert reason in caplog.text
    assert np.all(np.isfinite(e.P)) and np.all(np.isfinite(e.tag_r))
    if not extra:
        np.testing.assert_array_equal(e.tag_r, before.tag_r)


def test_nan_imu_samples_are_refused_and_the_estimate_stays_finite():
    e = random_filter(np.random.default_rng(6), 2)
    e.predict(np.array([np.nan, 0.0, 9.8]), np.array([0.0, np.inf, 0.0]), 0.005)
    assert e.rejected["imu_nan"] == 1
    est = e.estimate()
    assert all(np.all(np.isfinite(v)) for v in est.values())


@pytest.fixture(scope="module")
def table_run():
    env = FiducialLocalizationEnv(layout="table", duration=30.0)
    policy = FiducialEKFPolicy.from_env(env)
    rec = run_localization(env, policy, seed=1)
    return rec, policy.ekf


def test_table_tags_are_mapped_to_millimetres_and_tenths_of_a_degree(table_run):
    rec, ekf = table_run
    s = summary(rec, ekf)
    assert s["tags_mapped"] == 3
    assert s["tag_position_error_max"] <= 0.005
    assert s["tag_rotation_error_max_deg"] <= 0.5
    assert s["position_rms"] <= 0.03
    assert s["availability"] > 0.99


def test_the_filter_is_not_overconfident_in_its_corner_innovations(table_run):
    _, ekf = table_run
    nis = np.array(ekf.nis)
    assert len(nis) > 300
    # 8-D innovations with 0.5 px true noise and 1 px assumed: mean NIS about 8 / 4.
    assert 1.0 < nis.mean() < 8.0
    assert np.mean(nis > 26.1) < 0.01  # chi-square(8) 99.9 % point


@pytest.fixture(scope="module")
def sparse_runs():
    env = FiducialLocalizationEnv(layout="sparse", duration=40.0)
    ekf = FiducialEKFPolicy.from_env(env)
    a = run_localization(env, ekf, seed=1)
    b = run_localization(env, VisionOnlyPolicy.from_env(env), seed=1)
    return a, b, ekf.ekf


def test_sparse_ekf_keeps_an_estimate_through_every_gap_and_beats_vision_on_velocity(sparse_runs):
    ekf_rec, vision_rec, _ = sparse_runs
    s_ekf, s_vis = summary(ekf_rec), summary(vision_rec)
    assert s_ekf["gaps"] >= 5 and s_ekf["longest_gap"] > 1.0
    assert s_ekf["estimate_through_gaps"] == 1.0
    assert s_vis["estimate_through_gaps"] < 0.5  # vision alone has nothing in gaps
    assert s_vis["availability"] < 0.9
    same_steps = trajectory_errors(ekf_rec, vision_rec.valid)
    assert same_steps["velocity_rms"] * 3 <= s_vis["velocity_rms"]
    assert s_ekf["velocity_rms"] * 3 <= s_vis["velocity_rms"]
    assert s_ekf["position_rms"] < 0.1


def test_a_tag_that_keeps_failing_the_gate_restarts_from_its_pnp_pose():
    e = random_filter(np.random.default_rng(8), 2)
    e.config = EKFConfig(max_tag_outliers=3)
    truth = copy.deepcopy(e)
    e.tag_r[1] += [0.05, 0.0, 0.0]  # tag 1's state is 5 cm off: every frame fails the gate
    t1 = slice(NA + 6, NA + 12)
    e.P[t1, :], e.P[:, t1] = 0.0, 0.0
    e.P[t1, t1] = np.eye(6) * 1e-8  # and the filter is sure of it
    reports = []
    for _ in range(5):
        dets = [(i, truth._predicted(truth.tag_ids.index(i))[0].reshape(4, 2)) for i in (0, 1)]
        reports.append(e.update(dets))
    assert all((1, "outlier") in r["refused"] for r in reports[:3])
    assert e.rejected["tag_restarted"] == 1
    assert reports[3]["added"] == [1]  # the next frame takes it up again, from PnP
    assert e.tag_ids == [0, 1] and reports[4]["updated"] == [0, 1]
    np.testing.assert_allclose(e.tag_r[1], truth.tag_r[1], atol=1e-6)
