"""What an env module declares about each of its ids."""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Registration:
    """One env id: where its class is, its default episode length, kwargs and tags.

    The env truncates itself at its duration (``max_episode_steps`` control steps with
    the default kwargs); no TimeLimit wrapper is registered.

    Tags drive suites (``leaderboard`` ids are in the default benchmark). ``reference``
    is the ``module:Class`` of the env's classic reference controller: built as
    ``Class(env)``, it has ``reset()`` and ``act(obs) -> action``.
    """

    entry_point: str
    max_episode_steps: int
    kwargs: dict[str, Any] = field(default_factory=dict)
    tags: tuple[str, ...] = ()
    reference: str | None = None

    def reference_policy(self, env: Any) -> Any:
        """The reference controller for ``env`` (an instance of this id)."""
        if self.reference is None:
            raise ValueError("this env has no reference controller")
        module, name = self.reference.split(":")
        return getattr(importlib.import_module(module), name)(env)
