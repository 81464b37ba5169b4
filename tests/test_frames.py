"""Frame strips: frames where things happen, each labelled with its time."""

import numpy as np
import pytest
from PIL import Image

from nocgym.cli import main
from nocgym.frames import frame_strip, pick_frames, strip_figure
from nocgym.video import Recording

JOINT = "nocgym/Joint-v0"


def test_frames_crowd_where_things_move_and_start_at_the_start():
    times = np.linspace(0.0, 10.0, 101)
    # nothing moves but between 4 and 5 s (a push)
    activity = np.clip(times - 4.0, 0.0, 1.0)
    picked = pick_frames(times, activity, 6)
    assert picked[0] == 0 and np.all(np.diff(picked) > 0) and len(picked) == 6
    inside = np.sum((times[picked] >= 4.0) & (times[picked] <= 5.0))
    assert inside >= 3  # a tenth of the time, half of the frames
    assert np.diff(times[picked]).min() >= 10.0 / (4 * 5) - 1e-9  # yet apart in time
    # with nothing moving, the middles of equal stretches of time
    even = pick_frames(times, np.zeros_like(times), 5)
    assert times[even] == pytest.approx([0.0, 1.25, 3.75, 6.25, 8.75], abs=0.06)
    # by time alone: a frame of the push in the first half, the middle of the quiet second
    t = times[pick_frames(times, activity, 3, motion_share=0.0)]
    assert t[0] == 0 and 4.0 < t[1] <= 5.0 and t[2] == pytest.approx(7.5, abs=0.06)
    # an episode that ended: its last moment is the last frame
    assert pick_frames(times, activity, 4, keep_last=True)[-1] == 100


def test_periodic_events_are_caught_in_the_act_not_between():
    times = np.linspace(0.0, 10.0, 201)
    # a jump (0.3 s of motion) at 1, 3, 5, 7 and 9 s, standing still between
    jumping = np.zeros_like(times)
    for start in (1.0, 3.0, 5.0, 7.0, 9.0):
        jumping[(times >= start) & (times < start + 0.3)] = 1.0
    activity = np.cumsum(jumping) * 0.05
    picked = pick_frames(times, activity, 6)
    mid_jump = [any(s <= t <= s + 0.35 for s in (1, 3, 5, 7, 9)) for t in times[picked[1:]]]
    assert all(mid_jump), times[picked]


def test_one_moment_is_not_shown_twice():
    times = np.linspace(0.0, 10.0, 201)
    # a single burst of motion at 5 s, the edge between two stretches of time
    activity = np.where(times >= 5.0, 1.0, 0.0) + 1e-3 * times
    t = times[pick_frames(times, activity, 3, motion_share=0.0)]
    assert 4.9 < t[1] <= 5.0 and t[2] >= t[1] + 2.5  # half a stretch later
    # a settling jolt right at the start: the next frame is not a copy of the first
    jolt = np.where(times > 0.0, 1.0, 0.0) + 1e-3 * times
    t = times[pick_frames(times, jolt, 6)]
    assert t[1] >= 10.0 / (4 * 5)


def test_every_index_once_even_when_everything_happens_at_once():
    times = np.linspace(0.0, 1.0, 8)
    activity = np.r_[0.0, np.full(7, 1.0)]  # all the motion in the first interval
    for keep_last in (False, True):
        picked = pick_frames(times, activity, 6, motion_share=1.0, keep_last=keep_last)
        assert len(set(picked)) == 6 and np.all(np.diff(picked) > 0)
        assert picked[0] == 0 and (picked[-1] == 7 or not keep_last)
    assert list(pick_frames(times[:3], activity[:3], 6)) == [0, 1, 2]
    assert list(pick_frames(times, activity, 1)) == [0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.zeros(3), np.zeros(2), 2), "times and activity"),
        ((np.zeros(0), np.zeros(0), 2), "times and activity"),
        ((np.zeros(3), np.zeros(3), 0), "count must be an int >= 1"),
    ],
)
def test_pick_frames_refuses_bad_input(args, message):
    with pytest.raises(ValueError, match=message):
        pick_frames(*args)
    with pytest.raises(ValueError, match=r"motion_share must be in \[0, 1\]"):
        pick_frames(np.zeros(3), np.zeros(3), 2, motion_share=1.5)


def test_the_grid_holds_every_frame_under_its_label(tmp_path):
    frames = [np.full((60, 80, 3), 40 * i, np.uint8) for i in range(5)]
    rec = Recording(JOINT, "mpc", np.array([0.0, 0.5, 1.0, 1.5, 2.0]), frames,
                    np.arange(5.0), ended=2.0)
    path = strip_figure(rec, tmp_path / "s.png", columns=3)
    image = np.asarray(Image.open(path).convert("RGB")).astype(int)
    # 3 columns of 80 px, 2 rows of 60 px frames + 24 px labels, 32 px of title
    assert image.shape == (32 + 2 * (60 + 24), 240, 3)
    assert (image[32 + 24 + 30, 80 + 40] == 40).all()  # frame 1, top row, middle column
    assert (image[32 + 84 + 24 + 30, 80 + 40] == 160).all()  # frame 4, bottom row
    assert (image[32 + 84 + 24 + 30, 200] == 255).all()  # no sixth frame: white
    label = image[32 + 2:32 + 22, 80:160]
    assert (label < 128).any()  # its time is written above each frame


def test_a_strip_of_an_episode_has_its_frames_spread_and_labelled(tmp_path):
    path = frame_strip(JOINT, tmp_path / "j.png", count=4, columns=2, seconds=1.2,
                       candidates=7, width=64, height=48)
    image = np.asarray(Image.open(path).convert("RGB"))
    assert image.shape == (32 + 2 * (48 + 24), 128, 3)
    cells = [image[32 + r * 72 + 24:32 + r * 72 + 72, c * 64:(c + 1) * 64]
             for r in range(2) for c in range(2)]
    assert all(cell.std() > 5 for cell in cells)  # rendered frames, not blanks
    assert not np.array_equal(cells[0], cells[3])


def test_explicit_times_and_the_command(tmp_path, capsys):
    out = tmp_path / "strip.png"
    assert main(["frames", JOINT, "--out", str(out), "--times", "0", "0.5",
                 "--size", "64x48", "--columns", "2", "--policy", "zero"]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert np.asarray(Image.open(out)).shape[:2] == (32 + 48 + 24, 128)
    assert main(["frames", JOINT, "--out", str(out), "--count", "0"]) == 2
    assert "count must be an int in [1, 24]" in capsys.readouterr().err
    assert main(["frames", "nocgym/Nope-v0", "--out", str(out)]) == 2
    assert "env_id must be a nocgym id" in capsys.readouterr().err
