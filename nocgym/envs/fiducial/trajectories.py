"""Smooth random trajectories of the fiducial rig's camera through a tag layout.

A trajectory is a C2 cubic spline through knots of the camera position and of its
heading, pitch and roll (``camera_rotation``); ``random_trajectory`` draws one for a
layout, in the style the layout names (``table``, ``room``, ``loop``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from nocgym.envs.fiducial_tags import TagLayout


def camera_rotation(heading: float, pitch: float, roll: float) -> np.ndarray:
    """World<-camera rotation (x right, y down, z forward) of a camera whose optical axis
    points along ``heading`` [rad] and ``pitch`` [rad] below the horizon (beyond pi/2:
    looking down and back), turned by ``roll`` about its axis. Smooth in all three."""
    f = np.array([math.cos(heading), math.sin(heading), 0.0])
    right = np.array([math.sin(heading), -math.cos(heading), 0.0])
    down = np.array([0.0, 0.0, -1.0])
    cp, sp = math.cos(pitch), math.sin(pitch)
    z = cp * f + sp * down
    y = cp * down - sp * f
    cr, sr = math.cos(roll), math.sin(roll)
    return np.column_stack([cr * right + sr * y, -sr * right + cr * y, z])


def camera_rotations(heading: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """``camera_rotation`` for arrays of angles: (n, 3, 3)."""
    ch, sh = np.cos(heading), np.sin(heading)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    zero = np.zeros_like(ch)
    f = np.stack([ch, sh, zero], axis=-1)
    right = np.stack([sh, -ch, zero], axis=-1)
    down = np.stack([zero, zero, zero - 1.0], axis=-1)
    z = cp[:, None] * f + sp[:, None] * down
    y = cp[:, None] * down - sp[:, None] * f
    x_r = cr[:, None] * right + sr[:, None] * y
    y_r = -sr[:, None] * right + cr[:, None] * y
    return np.stack([x_r, y_r, z], axis=-1)


class RigTrajectory:
    """Smooth camera motion: a C2 cubic spline through knots of the camera position and
    of its heading, pitch and roll (``camera_rotation``), at rest at both ends."""

    def __init__(self, times: np.ndarray, positions: np.ndarray, angles: np.ndarray) -> None:
        self.spline = CubicSpline(
            np.asarray(times), np.hstack([positions, angles]), bc_type="clamped"
        )
        self.t_end = float(times[-1])

    def camera_poses(self, times: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Camera position and rotation world<-camera at each time (clamped to the end)."""
        values = self.spline(np.minimum(times, self.t_end))
        return [(v[:3], camera_rotation(v[3], v[4], v[5])) for v in values]

    def camera_pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.camera_poses(np.array([t]))[0]


def _aim(p: np.ndarray, look: np.ndarray, heading: float, flip: bool) -> tuple[float, float]:
    """Heading and pitch that point the camera at p from ``look``; with ``flip`` the
    heading nearest ``heading`` among the view's and its opposite (looking down and back)."""
    d = look - p
    horizontal = math.hypot(d[0], d[1])
    psi = math.atan2(d[1], d[0])
    pitch = math.atan2(-d[2], horizontal)
    psi += 2 * math.pi * round((heading - psi) / (2 * math.pi))  # unwrap
    if flip and abs(psi - heading) > math.pi / 2:
        psi += math.pi if psi < heading else -math.pi
        pitch = math.pi - pitch
    return psi, pitch


def random_trajectory(
    layout: TagLayout, duration: float, rng: np.random.Generator
) -> RigTrajectory:
    """A smooth random trajectory for ``layout``, with fast segments (motion blur).

    Segments last 1-2.2 s; one in five is fast (0.45-0.7 s). The first knot looks at the
    reference tag from rest.
    """
    if layout.style == "loop":
        return _loop_trajectory(layout, duration, rng)
    lo, hi = (np.array(v) for v in layout.volume)
    ref = np.array(layout.tag(layout.reference).position)
    centres = np.array([t.position for t in layout.tags])
    table = layout.style == "table"
    if table:
        start = np.array([ref[0] - 0.1, ref[1] - 0.25, lo[2] + 0.2])
    else:
        start = np.clip(ref + np.array([-0.4, 0.9, 1.3]), lo, hi)
    psi, pitch = _aim(start, ref, 0.0, False)
    times, positions, angles = [0.0], [start], [(psi, pitch, 0.0)]
    t, heading, roll = 0.0, psi, 0.0
    while t < duration + 2.0:
        fast = rng.random() < 0.2
        t += rng.uniform(0.45, 0.7) if fast else rng.uniform(1.0, 2.2)
        p = rng.uniform(lo, hi)
        if table:
            look = centres.mean(axis=0) + np.array([*rng.uniform(-0.3, 0.3, 2), 0.0])
        elif rng.random() < 0.55:  # at a tag
            look = centres[rng.integers(len(centres))] + rng.normal(0.0, 0.25, 3)
        else:  # anywhere on a wall or the floor
            half, height = layout.extras["half_room"], layout.extras["height"]
            u, w = rng.uniform(-half, half), rng.uniform(0.0, height * 0.8)
            look = [
                np.array([half, u, w]),
                np.array([-half, u, w]),
                np.array([u, half, w]),
                np.array([u, -half, w]),
                np.array([u, rng.uniform(-half, half), 0.0]),
            ][int(rng.integers(5))]
        look = np.asarray(look, dtype=float)
        look[2] = min(look[2], p[2] + 0.8 * np.linalg.norm(look[:2] - p[:2]))  # <= 39 deg up
        turn = 1.5 if fast else 0.6
        heading += rng.uniform(-turn, turn) if table else 0.0
        psi, pitch = _aim(p, look, heading if table else angles[-1][0], table)
        heading = psi if not table else heading
        roll = float(np.clip(roll + rng.uniform(-turn, turn) * 0.4, -0.5, 0.5))
        times.append(t)
        positions.append(p)
        angles.append((psi, pitch, roll))
    return RigTrajectory(np.array(times), np.array(positions), np.array(angles))


def _loop_path(s: float, ix: float, iy: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Point and outward normal of the corridor's centre line (a rounded rectangle at
    ``radius`` around the inner block), arc length s [m] from the south middle, counter-
    clockwise."""
    straight = (ix, 2 * iy, 2 * ix, 2 * iy, ix)  # south half, east, north, west, south half
    arc = math.pi / 2 * radius
    corners = ((ix, -iy), (ix, iy), (-ix, iy), (-ix, -iy))
    total = 2 * (2 * ix + 2 * iy) + 4 * arc
    s %= total
    starts = [
        (0.0, -iy - radius),
        (ix + radius, -iy),
        (ix, iy + radius),
        (-ix - radius, iy),
        (-ix, -iy - radius),
    ]
    dirs = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, 0.0)]
    normals = [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
    for k in range(5):
        if s <= straight[k] or k == 4:
            p = np.array(starts[k]) + s * np.array(dirs[k])
            return p, np.array(normals[k])
        s -= straight[k]
        if s <= arc:
            cx, cy = corners[k]
            a = -math.pi / 2 + k * math.pi / 2 + s / radius
            n = np.array([math.cos(a), math.sin(a)])
            return np.array([cx, cy]) + radius * n, n
        s -= arc
    raise AssertionError("unreachable")


def _loop_trajectory(layout: TagLayout, duration: float, rng: np.random.Generator) -> RigTrajectory:
    """Around the ring corridor, counter-clockwise, looking at the outer wall."""
    ix, iy = layout.extras["inner"]
    ox, _ = layout.extras["outer"]
    radius = (ox - ix) / 2
    times, positions, angles = [], [], []
    t, s, heading = 0.0, 0.0, -math.pi / 2
    while t < duration + 2.0:
        p2, n = _loop_path(s, ix, iy, radius)
        first = t == 0.0
        lateral = 0.0 if first else rng.uniform(-0.25, 0.25)
        p = np.array([*(p2 - lateral * n), 1.2 if first else rng.uniform(1.0, 1.5)])
        q2, m = _loop_path(s + (0.0 if first else rng.uniform(-0.3, 0.8)), ix, iy, radius)
        look = np.array([*(q2 + m * (radius + 0.2)), 1.2 if first else rng.uniform(0.9, 1.3)])
        psi, pitch = _aim(p, look, heading, False)
        heading = psi
        times.append(t)
        positions.append(p)
        angles.append((psi, pitch, 0.0 if first else rng.uniform(-0.25, 0.25)))
        fast = rng.random() < 0.15
        dt = rng.uniform(0.5, 0.7) if fast else rng.uniform(0.9, 1.4)
        s += dt * (0.8 if first else rng.uniform(0.55, 0.95))
        t += dt
    return RigTrajectory(np.array(times), np.array(positions), np.array(angles))
