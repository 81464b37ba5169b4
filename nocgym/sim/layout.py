"""Named blocks of a flat observation vector, so RL uses the vector and MPC the names."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ObsBlock:
    """One named block of an observation: where it lies, its unit and its frame."""

    name: str
    start: int
    size: int
    unit: str
    frame: str = ""
    description: str = ""

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


class ObsLayout:
    """The ordered blocks of an env's observation vector.

    >>> layout = ObsLayout([("position", 1, "m"), ("velocity", 1, "m/s")])
    >>> layout.decode(np.array([0.1, -2.0]))["velocity"]
    array([-2.])
    """

    def __init__(self, blocks: list[tuple]) -> None:
        self._blocks: dict[str, ObsBlock] = {}
        start = 0
        for name, size, unit, *rest in blocks:
            if name in self._blocks:
                raise ValueError(f"observation block {name!r} appears twice")
            if size < 1:
                raise ValueError(f"observation block {name!r} must have size >= 1")
            self._blocks[name] = ObsBlock(name, start, size, unit, *rest)
            start += size
        self.size = start

    def __getitem__(self, name: str) -> ObsBlock:
        try:
            return self._blocks[name]
        except KeyError:
            raise KeyError(
                f"no observation block {name!r}; blocks are {list(self._blocks)}"
            ) from None

    def __iter__(self) -> Iterator[ObsBlock]:
        return iter(self._blocks.values())

    def __len__(self) -> int:
        return len(self._blocks)

    def names(self) -> list[str]:
        return list(self._blocks)

    def decode(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """Splits an observation (or a batch of them, last axis) into named blocks."""
        obs = np.asarray(obs)
        if obs.shape[-1] != self.size:
            raise ValueError(f"observation has {obs.shape[-1]} values, this layout has {self.size}")
        return {b.name: obs[..., b.slice] for b in self}

    def table(self) -> str:
        """A Markdown table of the blocks, for docs."""
        rows = ["| block | indices | unit | frame | description |", "|---|---|---|---|---|"]
        for b in self:
            idx = f"{b.start}" if b.size == 1 else f"{b.start}-{b.start + b.size - 1}"
            rows.append(f"| `{b.name}` | {idx} | {b.unit} | {b.frame} | {b.description} |")
        return "\n".join(rows)
