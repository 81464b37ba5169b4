"""The fiducial localization env: detection model, layouts, observation slots, rewards."""

import math

import gymnasium as gym
import numpy as np
import pytest

import nocgym  # noqa: F401  (registers the envs)
from nocgym.envs.fiducial import CAMERA_PRESETS, FiducialLocalizationEnv
from nocgym.envs.fiducial_tags import LAYOUTS, CameraModel, Occluder, Tag, TagLayout, look_quat
from nocgym.tags import decode_detections


def run_frames(env, seed, steps):
    obs, _ = env.reset(seed=seed)
    out = [decode_detections(env.obs_layout, obs)]
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(11))
        out.append(decode_detections(env.obs_layout, obs))
    return out


def same(a, b):
    return len(a) == len(b) and all(
        len(x) == len(y)
        and all(i == j and np.array_equal(p, q) for (i, p), (j, q) in zip(x, y, strict=True))
        for x, y in zip(a, b, strict=True)
    )


def test_detections_reproduce_exactly_with_the_seed():
    env = FiducialLocalizationEnv(layout="sparse", profile="harsh")
    a, b, c = run_frames(env, 5, 300), run_frames(env, 5, 300), run_frames(env, 6, 300)
    assert sum(len(f) for f in a) > 10
    assert same(a, b)
    assert not same(a, c)


def test_the_layouts_match_the_papers_datasets():
    assert len(LAYOUTS["table"].tags) == 3
    normals = {tuple(np.round(t.rotation[:, 2], 6)) for t in LAYOUTS["table"].tags}
    assert normals == {(0.0, 0.0, 1.0)}  # flat on the table, one orientation
    assert len(LAYOUTS["sparse"].tags) == 4
    assert 28 <= len(LAYOUTS["loop"].tags) <= 32


def test_sparse_layout_often_has_no_tag_in_view_and_fast_motion_blurs():
    env = gym.make("nocgym/Fiducial-Localization-v0", layout="sparse", duration=30.0)
    env.reset(seed=0)
    reasons = []
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(11))
        if "frame_reason" in info:
            reasons.append((info["detections"], info["frame_reason"]))
        if terminated or truncated:
            break
    empty = np.mean([n == 0 for n, _ in reasons])
    assert 0.15 < empty < 0.6
    assert any(r == "blur" for _, r in reasons)
    assert info["outcome"]["frames_without_tags"] == pytest.approx(empty, abs=0.01)


def one_tag_layout(position, normal, occluders=()):
    tag = Tag(0, tuple(position), tuple(look_quat(np.array(normal), np.array([0.0, 1.0, 0.0]))))
    return TagLayout(
        "test", (tag,), 0, tuple(occluders), ((-0.1, -0.1, 0.9), (0.1, 0.1, 1.1)), "table"
    )


def detector_at(layout, camera=None):
    env = FiducialLocalizationEnv(
        layout=layout, profile="ideal", camera=camera or CAMERA_PRESETS["ideal"]
    )
    env.reset(seed=0)
    return env


def look_down():
    return np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # z_c = -z


def test_a_tag_in_view_projects_through_the_pinhole_exactly():
    env = detector_at(one_tag_layout((0.05, -0.03, 0.0), (0, 0, 1)))
    det = env._model_detector
    p_c, r_wc = np.array([0.0, 0.0, 1.0]), look_down()
    seen = det.visible(env.data, p_c, r_wc)
    assert [i for i, _ in seen] == [0]
    corners = env.layout.tags[0].corners_world()
    local = (corners - p_c) @ r_wc
    cam = env.camera_model
    expected = np.column_stack(
        [
            cam.focal * local[:, 0] / local[:, 2] + cam.cx,
            cam.focal * local[:, 1] / local[:, 2] + cam.cy,
        ]
    )
    np.testing.assert_allclose(seen[0][1], expected, atol=1e-9)
    # Top-left, top-right, bottom-right, bottom-left: clockwise on screen.
    u, v = seen[0][1][:, 0], seen[0][1][:, 1]
    assert u[1] > u[0] and v[3] > v[0]


@pytest.mark.parametrize(
    "case",
    ["behind", "outside_fov", "too_small", "grazing", "occluded"],
)
def test_the_camera_misses_tags_it_cannot_see(case):
    layout = one_tag_layout((0.0, 0.0, 0.0), (0, 0, 1))
    p_c, r_wc = np.array([0.0, 0.0, 1.0]), look_down()
    if case == "behind":
        r_wc = r_wc @ np.diag([1.0, -1.0, -1.0])  # looking up
    elif case == "outside_fov":
        p_c = np.array([1.5, 0.0, 1.0])
    elif case == "too_small":
        p_c = np.array([0.0, 0.0, 8.0])
    elif case == "grazing":
        layout = one_tag_layout((0.0, 0.0, 0.0), (1.0, 0.0, 0.1))
    elif case == "occluded":
        layout = one_tag_layout(
            (0.0, 0.0, 0.0), (0, 0, 1), [Occluder("plate", (0.0, 0.0, 0.5), (0.3, 0.3, 0.01))]
        )
    camera = CameraModel(pixel_noise=0.0, blur_rate=math.inf, max_view_angle=75.0)
    env = detector_at(layout, camera)
    assert env._model_detector.visible(env.data, p_c, r_wc) == []


def test_blur_above_the_rate_threshold_and_lost_frames_leave_a_frame_empty():
    layout = one_tag_layout((0.0, 0.0, 0.0), (0, 0, 1))
    env = detector_at(layout, CameraModel(pixel_noise=0.5, blur_rate=2.0))
    det, rng = env._model_detector, np.random.default_rng(0)
    p_c, r_wc = np.array([0.0, 0.0, 1.0]), look_down()
    dets, why = det.detect(env.data, p_c, r_wc, 1.9, rng)
    assert len(dets) == 1 and why == ""
    assert 0.1 < np.std(dets[0][1] - det.visible(env.data, p_c, r_wc)[0][1]) < 1.5
    assert det.detect(env.data, p_c, r_wc, 2.1, rng) == ([], "blur")
    env = detector_at(layout, CameraModel(frame_dropout=0.5))
    reasons = [env._model_detector.detect(env.data, p_c, r_wc, 0.0, rng)[1] for _ in range(200)]
    assert 60 < reasons.count("lost") < 140


def test_observation_slots_hold_one_frame_and_are_empty_between_frames():
    env = gym.make("nocgym/Fiducial-Localization-v0").unwrapped
    obs, _ = env.reset(seed=2)
    b = env.obs_layout.decode(obs)
    assert b["frame_new"][0] == 1.0
    n = int(b["tag_count"][0])
    assert n == int(b["tag_valid"].sum()) and n >= 1
    assert np.all(b["tag_id"][n:] == -1)
    dets = decode_detections(env.obs_layout, obs)
    assert [i for i, _ in dets] == sorted(i for i, _ in dets)
    for k in range(1, 12):
        obs, *_ = env.step(np.zeros(11))
        b = env.obs_layout.decode(obs)
        assert b["frame_new"][0] == (1.0 if k == 10 else 0.0)
        if k != 10:
            assert b["tag_valid"].sum() == 0 and b["tag_count"][0] == 0


def test_more_tags_than_slots_keeps_the_largest():
    env = FiducialLocalizationEnv(layout="table", max_tags=1, profile="ideal")
    obs, _ = env.reset(seed=2)

    def area(px):
        x, y = px[:, 0], px[:, 1]
        return abs(x @ np.roll(y, -1) - y @ np.roll(x, -1))

    checked = 0
    for _ in range(2000):
        obs, *_ = env.step(np.zeros(11))
        if env.obs_layout.decode(obs)["frame_new"][0] < 1:
            continue
        d = env.data
        full = env._model_detector.visible(
            d, d.site_xpos[env._cam_site], d.site_xmat[env._cam_site].reshape(3, 3)
        )
        kept = decode_detections(env.obs_layout, obs)
        assert len(kept) == min(1, len(full))
        if len(full) > 1:
            assert kept[0][0] == max(full, key=lambda f: area(f[1]))[0]
            checked += 1
    assert checked > 10


def test_reward_is_the_negative_error_of_the_estimate():
    env = gym.make(
        "nocgym/Fiducial-Localization-v0", profile="ideal", action_units="physical"
    ).unwrapped
    _, info = env.reset(seed=0)
    t = info["true_state"]
    truth = np.concatenate([t["position"], t["quat"], t["velocity"], [1.0]])
    _, r0, *_ = env.step(truth)  # the estimate is one step late: a tiny error
    off = truth.copy()
    off[0] += 0.1
    _, r1, _, _, info = env.step(off)
    assert r0 <= 0 and abs(r0) < 1e-3
    assert info["position_error"] == pytest.approx(0.1, abs=0.01)
    assert r1 == pytest.approx(-env.task.weights[0] * info["position_error"] * env.dt, rel=0.2)
    none = np.zeros(11)
    _, r2, _, _, info = env.step(none)
    assert r2 == pytest.approx(-env.task.missing_penalty * env.dt) and not info["estimate_valid"]


def test_the_rendered_camera_and_the_detector_model_agree():
    env = FiducialLocalizationEnv(layout="table", profile="ideal", detector="rendered")
    obs, _ = env.reset(seed=2)
    rendered = dict(decode_detections(env.obs_layout, obs))
    d = env.data
    model = dict(
        env._model_detector.visible(
            d, d.site_xpos[env._cam_site], d.site_xmat[env._cam_site].reshape(3, 3)
        )
    )
    env.close()
    assert rendered and set(rendered) <= set(model)
    for i, px in rendered.items():
        assert np.abs(px - model[i]).max() < 1.5, i
