"""The room every robot stands in: the headlight, an optional gradient sky, a checkered
floor plane and one light, added to a dm_control ``mjcf`` model the same way by every
env's MJCF builder (the builders choose colours, sizes and the floor's contact)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from dm_control import mjcf

Colour = Sequence[float]

# The look of the ballbot's and the quadrupeds' rooms: a pale floor under a blue sky.
BRIGHT_ROOM: dict[str, Any] = {
    "checker": ([0.6, 0.62, 0.66], [0.45, 0.47, 0.52]),
    "checker_pixels": 512,
    "sky": ([0.55, 0.7, 0.85], [0.95, 0.97, 1.0]),
    "ambient": [0.35, 0.35, 0.35],
    "diffuse": [0.4, 0.4, 0.4],
}


def add_scene(
    root: mjcf.RootElement,
    *,
    floor_size: float,
    checker: tuple[Colour, Colour],
    light: dict[str, Any],
    ambient: Colour,
    diffuse: Colour | None = None,
    sky: tuple[Colour, Colour] | None = None,
    checker_pixels: int = 256,
    sky_pixels: int = 256,
    repeat: int = 8,
    **floor: Any,
) -> mjcf.Element:
    """Adds the scene to ``root`` and returns the floor geom (named ``floor``, a plane
    of half-side ``floor_size`` [m] with the ``checker`` colours repeated ``repeat``
    times). ``light`` is the light's attributes (name, pos, dir, ...); ``floor`` the
    floor geom's extra attributes (contact, friction)."""
    root.visual.headlight.ambient = list(ambient)
    if diffuse is not None:
        root.visual.headlight.diffuse = list(diffuse)

    def texture(name: str, kind: str, builtin: str, pixels: int, colours: tuple) -> None:
        rgb1, rgb2 = (list(c) for c in colours)
        root.asset.add(
            "texture", name=name, type=kind, builtin=builtin, width=pixels, height=pixels,
            rgb1=rgb1, rgb2=rgb2,
        )  # fmt: skip

    if sky is not None:
        texture("sky", "skybox", "gradient", sky_pixels, sky)
    texture("grid", "2d", "checker", checker_pixels, checker)
    root.asset.add("material", name="grid", texture="grid", texrepeat=[repeat, repeat])
    root.worldbody.add("light", **light)
    return root.worldbody.add(
        "geom",
        name="floor",
        type="plane",
        size=[floor_size, floor_size, 0.1],
        material="grid",
        **floor,
    )
