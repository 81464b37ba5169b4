"""The Firefly's flight room: its bounds, and the wall with the windows the tasks fly through.

The wall is the plane x = 0; vehicles start at x < 0 and fly towards +x. A task that
needs the wall names its windows (``Task.windows``); the robot's MJCF builder turns them
into the boxes of ``wall_boxes``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nocgym.geometry import euler_to_matrix, euler_to_quat

ARENA = ((-4.0, 4.0), (-4.0, 4.0), (0.0, 3.5))  # m, leaving it ends the episode
WALL_Y = (-3.4, 1.0)  # m, extent of the wall along y
WALL_HEIGHT = 2.0  # m
WALL_THICKNESS = 0.04  # m
FRAME_WIDTH = 0.04  # m, window frame bars around each opening
FRAME_DEPTH = 0.06  # m, along x

# What a geom of the room is, by the first word of its name: the contacts that end a flight.
FLOOR, WALL, FRAME = 1, 2, 3
CONTACT_NAMES = ("", "floor", "wall", "frame")
FAILURE_OF_CONTACT = {FLOOR: "crash:floor", WALL: "collision:wall", FRAME: "collision:frame"}


@dataclass(frozen=True)
class Window:
    """A rectangular opening in the wall plane ``x = centre[0]``.

    ``roll`` [rad] turns the long side about the world x axis, from the world y axis
    towards z; ``size`` is (long side, short side) [m].
    """

    name: str
    centre: tuple[float, float, float]
    roll: float
    size: tuple[float, float]

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors of the long (u) and short (v) sides in the world frame."""
        r = euler_to_matrix(self.roll, 0.0, 0.0)
        return r[:, 1], r[:, 2]

    @property
    def quat(self) -> np.ndarray:
        """Orientation (w, x, y, z): the rotation about x by ``roll``."""
        return euler_to_quat(self.roll, 0.0, 0.0)

    def offset(self, point: np.ndarray) -> tuple[float, float]:
        """(u, v) [m] of a point of the wall plane from the centre, along the window sides."""
        u, v = self.axes
        d = np.asarray(point) - self.centre
        return float(d @ u), float(d @ v)

    def contains(self, point: np.ndarray) -> bool:
        u, v = self.offset(point)
        return abs(u) <= self.size[0] / 2 and abs(v) <= self.size[1] / 2


# Thesis Paper I, "Results of Hexacopter Experiments": the tilted window (centre and roll
# as measured there) and the horizontal one beside it, to its left seen from the start.
TILTED_WINDOW = Window("right", (0.0, -1.87, 0.83), math.radians(-30.0), (0.85, 0.4))
HORIZONTAL_WINDOW = Window("left", (0.0, -0.47, 0.83), 0.0, (1.0, 0.6))
WINDOWS = {w.name: w for w in (TILTED_WINDOW, HORIZONTAL_WINDOW)}

Box = tuple[str, list[float], list[float], list[float], int]  # name, centre, half sizes, quat, kind


def wall_boxes(windows: Sequence[Window]) -> list[Box]:
    """The boxes that make the wall and the window frames (none without windows).

    Axis-aligned wall boxes leave a hole around each window frame's bounding box; for a
    tilted window, boxes along the frame's outer edges fill the triangles between the
    frame and that hole; four bars make the frame.
    """
    if not windows:
        return []
    out: list[Box] = []
    hx, fw = WALL_THICKNESS / 2, FRAME_WIDTH
    holes = []
    for w in sorted(windows, key=lambda w: w.centre[1]):
        q = list(w.quat)
        (ls, ss), lo, so = w.size, w.size[0] + 2 * fw, w.size[1] + 2 * fw  # opening, outer frame

        def along(cu: float, cv: float, w: Window = w) -> list[float]:
            u, v = w.axes
            return list(np.array(w.centre) + cu * u + cv * v)

        corners = np.array([along(a * lo / 2, b * so / 2) for a in (-1, 1) for b in (-1, 1)])
        ys, zs = corners[:, 1], corners[:, 2]
        holes.append((float(ys.min()), float(ys.max()), float(zs.min()), float(zs.max())))
        bars = {
            "top": (0.0, (ss + fw) / 2, lo / 2, fw / 2),
            "bottom": (0.0, -(ss + fw) / 2, lo / 2, fw / 2),
            "left": (-(ls + fw) / 2, 0.0, fw / 2, ss / 2),
            "right": ((ls + fw) / 2, 0.0, fw / 2, ss / 2),
        }
        for side, (cu, cv, hu, hv) in bars.items():
            out.append(
                (f"frame_{w.name}_{side}", along(cu, cv), [FRAME_DEPTH / 2, hu, hv], q, FRAME)
            )
        if w.roll % (math.pi / 2):
            sc = abs(math.sin(w.roll) * math.cos(w.roll))
            tl, ts = lo * sc + 0.02, so * sc + 0.02  # heights of the triangles, with overlap
            fills = {
                "top": (0.0, (so + tl) / 2, lo / 2, tl / 2),
                "bottom": (0.0, -(so + tl) / 2, lo / 2, tl / 2),
                "left": (-(lo + ts) / 2, 0.0, ts / 2, so / 2),
                "right": ((lo + ts) / 2, 0.0, ts / 2, so / 2),
            }
            for side, (cu, cv, hu, hv) in fills.items():
                out.append((f"wall_{w.name}_fill_{side}", along(cu, cv), [hx, hu, hv], q, WALL))

    def wall(name: str, y: tuple[float, float], z: tuple[float, float]) -> Box:
        centre = [0.0, (y[0] + y[1]) / 2, (z[0] + z[1]) / 2]
        return name, centre, [hx, (y[1] - y[0]) / 2, (z[1] - z[0]) / 2], [1.0, 0, 0, 0], WALL

    y = WALL_Y[0]
    for k, (y0, y1, z0, z1) in enumerate(holes):
        if y0 <= y or y1 >= WALL_Y[1] or z0 <= 0 or z1 >= WALL_HEIGHT:
            raise ValueError("windows must lie inside the wall and must not overlap along y")
        out.append(wall(f"wall_{k}_side", (y, y0), (0.0, WALL_HEIGHT)))
        out.append(wall(f"wall_{k}_below", (y0, y1), (0.0, z0)))
        out.append(wall(f"wall_{k}_above", (y0, y1), (z1, WALL_HEIGHT)))
        y = y1
    out.append(wall("wall_end", (y, WALL_Y[1]), (0.0, WALL_HEIGHT)))
    return out
