"""Videos of episodes, headless, and the viewer command's two paths."""

import contextlib
import itertools
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from nocgym import video as vid
from nocgym.cli import main

JOINT = "nocgym/Joint-v0"
PPO_JOINT = Path(__file__).parents[1] / "leaderboards/policies/ppo/nominal/seed0/Joint-v0.zip"


def test_record_renders_at_the_asked_times_and_measures_motion():
    rec = vid.record(JOINT, [0.0, 0.3, 0.6, 0.6001], width=64, height=48)
    assert rec.times == pytest.approx([0.0, 0.3, 0.6])  # one frame per control step
    assert [f.shape for f in rec.frames] == [(48, 64, 3)] * 3
    assert rec.activity[0] == 0 and np.all(np.diff(rec.activity) > 0)  # the slider moves
    assert rec.ended is None and rec.policy == "reference"
    assert not np.array_equal(rec.frames[0], rec.frames[2])


def test_record_stops_at_the_episode_end_on_the_frame_of_that_moment():
    rec = vid.record(JOINT, [0.0, 1.0, 2.5, 3.0], width=64, height=48, policy="zero")
    assert rec.times == pytest.approx([0.0, 1.0, 2.0])  # the 2 s episode ends
    assert rec.ended == pytest.approx(2.0)
    assert rec.outcome is not None and "is_success" in rec.outcome


def test_gif_frames_carry_time_and_policy_and_play_at_the_rate(tmp_path):
    r = vid.video(JOINT, tmp_path / "j.gif", seconds=0.3, fps=10, width=96, height=72)
    assert (r.frames, r.seconds, r.ended) == (4, pytest.approx(0.3), None)
    gif = Image.open(r.path)
    assert (gif.n_frames, gif.size, gif.info["duration"]) == (4, (96, 72), 100)
    frames = []
    for i in range(gif.n_frames):
        gif.seek(i)
        frames.append(np.asarray(gif.convert("RGB")).astype(int))
    corner = [f[:14, :60] for f in frames]  # the caption: its time changes every frame
    assert all(np.abs(a - b).sum() > 0 for a, b in itertools.pairwise(corner))
    assert r.bytes == r.path.stat().st_size < 200_000


def test_gif_stores_only_what_changes_and_plays_back_every_frame(tmp_path):
    rng = np.random.default_rng(0)
    scene = rng.integers(0, 4, (48, 64, 3), dtype=np.uint8) * 60  # 64 colours, busy
    frames = []
    for i in range(20):  # a small square moves over a still, busy scene
        f = scene.copy()
        f[10:20, 2 * i:2 * i + 10] = 255
        frames.append(f)
    path = vid.write_video(frames, tmp_path / "m.gif", fps=20, colors=128)
    one = vid.write_video(frames[:1], tmp_path / "one.gif", fps=20, colors=128)
    assert path.stat().st_size < 5 * one.stat().st_size  # 20 frames for the price of 5
    gif = Image.open(path)
    for i in range(20):
        gif.seek(i)
        assert np.array_equal(np.asarray(gif.convert("RGB")), frames[i]), i


def test_captions_are_drawn_on_the_frame():
    frame = np.full((48, 64, 3), 200, np.uint8)
    out = vid.caption(frame, "t = 0.50 s")
    assert out.shape == frame.shape and (out[:12, :40] < 150).any()  # the dark box
    assert (out[20:] == 200).all()  # the rest untouched
    assert vid.format_time(1.2) == "t = 1.2 s" and vid.format_time(0.0) == "t = 0 s"
    assert vid.format_time(2.456) == "t = 2.46 s"


@pytest.mark.parametrize("suffix", [".mp4", ".webm"])
def test_mp4_and_webm_hold_every_frame(tmp_path, suffix):
    import cv2

    frames = [np.full((48, 64, 3), 20 * i, np.uint8) for i in range(5)]
    path = vid.write_video(frames, tmp_path / f"v{suffix}", fps=10)
    cap = cv2.VideoCapture(str(path))
    read = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        read.append(f)
    cap.release()
    assert len(read) == 5 and read[0].shape == (48, 64, 3)
    assert read[4].mean() == pytest.approx(80, abs=6)  # the frames, in order
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_mpc_and_a_policy_file_drive_the_video(tmp_path):
    rec = vid.record(JOINT, [0.0, 0.05], width=32, height=24, policy="mpc")
    assert rec.policy == "mpc" and len(rec.frames) == 2
    rec = vid.record(JOINT, [0.0, 0.05], width=32, height=24, policy=str(PPO_JOINT))
    assert rec.policy == "ppo (trained nominal, seed 0)" and len(rec.frames) == 2
    spec = vid.policy_spec("nocgym/HyQ-Trot-v0", "mpc")  # the quadruped NMPC's action mode
    assert spec.env_kwargs == {"action_mode": "pd_ff"}
    assert vid.policy_spec("nocgym/Hexrotor-Hover-v0", "mpc").env_kwargs == {}


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"seconds": 0.0}, "seconds must be in"),
        ({"seconds": 1e4}, "seconds must be in"),
        ({"fps": 0}, "fps must be in"),
        ({"fps": 61}, "fps must be in"),
        ({"fps": 2.5}, "fps must be an int"),
        ({"width": 65}, "width must be even"),
        ({"height": 8}, "height must be in"),
        ({"policy": "best"}, "policy must be 'reference', 'mpc', 'zero'"),
        ({"policy": "missing.zip"}, "policy file 'missing.zip' does not exist"),
    ],
)
def test_bad_arguments_are_refused_with_their_bound(tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=message):
        vid.video(JOINT, tmp_path / "v.gif", **{"seconds": 0.1, **kwargs})
    assert not (tmp_path / "v.gif").exists()


def test_bad_paths_ids_and_models_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"path must end in one of \.gif, \.mp4, \.webm"):
        vid.video(JOINT, tmp_path / "v.avi", seconds=0.1)
    with pytest.raises(ValueError, match="env_id must be a nocgym id"):
        vid.video("nocgym/Nope-v0", tmp_path / "v.gif", seconds=0.1)
    with pytest.raises(ValueError, match="MPCPolicy has no model"):
        vid.record("nocgym/Fiducial-Localization-v0", [0.0], policy="mpc")


def test_display_detection_reads_x11_and_wayland():
    assert not vid.display_available({})
    assert not vid.display_available({"DISPLAY": ""})
    assert vid.display_available({"DISPLAY": ":0"})
    assert vid.display_available({"WAYLAND_DISPLAY": "wayland-0"})


def test_view_without_a_display_writes_a_video_and_says_where(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = tmp_path / "view.gif"
    args = ["view", JOINT, "--seconds", "0.2", "--fps", "10", "--size", "64x48", "--quiet"]
    assert main([*args, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "no display" in captured.err and str(out) in captured.err
    assert captured.out.startswith(f"{out}: 3 frames")
    assert Image.open(out).n_frames == 3


class FakeViewer:
    """What ``launch_passive`` returns, for a window that closes after ``syncs`` frames."""

    def __init__(self, model, data, syncs):
        import mujoco

        self.model, self.data, self.left = model, data, syncs
        self.times, self.cam = [], mujoco.MjvCamera()

    def is_running(self):
        return self.left > 0

    def lock(self):
        return contextlib.nullcontext()

    def sync(self):
        self.times.append(self.data.time)
        self.left -= 1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_view_with_a_display_steps_the_env_in_the_viewer(monkeypatch, capsys):
    import mujoco
    import mujoco.viewer

    opened = []

    def launch(model, data):
        opened.append(FakeViewer(model, data, syncs=30))
        return opened[-1]

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch)
    assert main(["view", JOINT, "--speed", "100"]) == 0  # until the window closes
    (viewer,) = opened
    assert len(viewer.times) == 30  # the window updated at 60 Hz of simulated time
    assert np.diff(viewer.times) == pytest.approx(np.full(29, 0.017), abs=1e-6)  # 1 ms steps
    side = mujoco.mj_name2id(viewer.model, mujoco.mjtObj.mjOBJ_CAMERA, "side")
    assert (viewer.cam.type, viewer.cam.fixedcamid) == (mujoco.mjtCamera.mjCAMERA_FIXED, side)
    assert "1 episode(s) shown" in capsys.readouterr().out
    # an episode that ends starts the next one (2 s episodes: 2.5 s are two)
    monkeypatch.setattr(mujoco.viewer, "launch_passive", lambda m, d: FakeViewer(m, d, 10**6))
    assert vid.view_interactive(JOINT, seconds=2.5, speed=100.0) == 2


def test_view_refuses_bad_input_before_opening_a_window(monkeypatch, capsys):
    import mujoco.viewer

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", lambda *a: pytest.fail("opened"))
    assert main(["view", JOINT, "--policy", "best"]) == 2
    assert "policy must be" in capsys.readouterr().err
    assert main(["view", "nocgym/Nope-v0"]) == 2


def test_video_command(tmp_path, capsys):
    out = tmp_path / "v.gif"
    assert main(["video", JOINT, "--seconds", "0.1", "--fps", "10", "--size", "64x48",
                 "--out", str(out), "--quiet"]) == 0
    assert Image.open(out).n_frames == 2
    assert main(["video", JOINT, "--out", str(tmp_path / "v.avi"), "--quiet"]) == 2
    assert "path must end in" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["video", JOINT, "--size", "64"])


def test_the_readme_pictures_of_an_env(tmp_path, monkeypatch):
    kwargs = {"seconds": 0.2, "fps": 10, "strip_seconds": 0.6, "strip_candidates": 3,
              "max_bytes": 1, "cache": tmp_path / "cache", "log": lambda line: None}
    rows = vid.docs_pictures(tmp_path, [JOINT], **kwargs)
    files = [Path(r["file"]).name for r in rows]
    assert files == ["Joint-v0-reference.gif", "Joint-v0-mpc.gif", "Joint-v0.png",
                     "Joint-v0-ppo.gif", "Joint-v0-ppo-ideal.gif"]  # the shipped PPO runs
    gif = Image.open(tmp_path / "Joint-v0-mpc.gif")
    # larger than max_bytes at 10 fps: every other frame at 5 fps
    assert (rows[1]["fps"], gif.n_frames, gif.info["duration"]) == (5, 2, 200)
    strip = np.asarray(Image.open(tmp_path / "Joint-v0.png"))
    assert strip.shape[:2] == (32 + 2 * (240 + 24), 3 * 320)  # 6 of the 3 + 3 frames
    assert sum(r["bytes"] for r in rows) == sum(f.stat().st_size for f in tmp_path.glob("*.*"))
    # redrawn from the kept recordings: the same pictures, no episode run
    first = {f.name: f.read_bytes() for f in tmp_path.glob("*.*")}
    monkeypatch.setattr(vid, "record", lambda *a, **k: pytest.fail("ran an episode"))
    vid.docs_pictures(tmp_path, [JOINT], **kwargs)
    assert {f.name: f.read_bytes() for f in tmp_path.glob("*.*")} == first
