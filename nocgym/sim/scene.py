"""The room every robot stands in: the headlight, an optional gradient sky, a checkered
floor plane and one light, added to a dm_control ``mjcf`` model the same way by every
env's MJCF builder (the builders choose colours, sizes and the floor's contact)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from dm_control import mjcf

Colour = Sequence[float]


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
    if sky is not None:
        root.asset.add(
            "texture",
            name="sky",
            type="skybox",
            builtin="gradient",
            width=sky_pixels,
            height=sky_pixels,
            rgb1=list(sky[0]),
            rgb2=list(sky[1]),
        )
    root.asset.add(
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        width=checker_pixels,
        height=checker_pixels,
        rgb1=list(checker[0]),
        rgb2=list(checker[1]),
    )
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
