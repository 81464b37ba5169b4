"""What nocgym registers: every env id, its class, episode length, kwargs and tags.

This module imports nothing heavy, so that ``import nocgym`` registers every id without
loading MuJoCo's model builders, pinocchio or OpenCV: an env's module is imported by
``gym.make`` (through the ``module:Class`` entry point), not before.

``max_episode_steps`` is each env's default duration at its control rate (the env also
truncates itself at its own ``duration``); ``tests/test_packaging.py`` checks that every
entry matches its env module.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Registration:
    """One env id: where its class is, its default episode length, kwargs and tags.

    The env truncates itself at its duration (``max_episode_steps`` control steps with
    the default kwargs), and ``gym.make`` adds a ``TimeLimit`` of ``max_episode_steps``
    (``env.spec.max_episode_steps``). With a longer ``duration``, pass
    ``max_episode_steps`` to ``gym.make`` too (or ``-1`` for no ``TimeLimit``).

    Tags drive suites (``leaderboard`` ids are in the default benchmark). ``reference``
    is the ``module:Class`` of the env's classic reference controller: built as
    ``Class.from_env(env)``, it has ``reset()`` and ``act(obs) -> action``.
    """

    entry_point: str
    max_episode_steps: int
    kwargs: dict[str, Any] = field(default_factory=dict)
    tags: tuple[str, ...] = ()
    reference: str | None = None

    def __post_init__(self) -> None:
        if ":" not in self.entry_point:
            raise ValueError(f"entry_point must be 'module:Class', got {self.entry_point!r}")
        steps = self.max_episode_steps
        if not (isinstance(steps, int) and steps >= 1):
            raise ValueError(f"max_episode_steps must be an int >= 1, got {steps!r}")

    def reference_policy(self, env: Any) -> Any:
        """The reference controller for ``env`` (an instance of this id)."""
        if self.reference is None:
            raise ValueError("this env has no reference controller")
        module, name = self.reference.split(":")
        return getattr(importlib.import_module(module), name).from_env(env)


_PD = "nocgym.controllers.pd:JointPD"
_LQR = "nocgym.controllers.ballbot:BallbotLQR"
_CASCADE = "nocgym.controllers.hexrotor:HexrotorCascade"
_STANDING = "nocgym.controllers.standing:StandingController"


def _ballbot(
    task: str,
    steps: int,
    tags: tuple[str, ...] = ("leaderboard", "paper1", "ballbot"),
    **kwargs: Any,
) -> Registration:
    return Registration(
        "nocgym.envs.ballbot:BallbotEnv",
        max_episode_steps=steps,
        kwargs={"task": task, **kwargs},
        tags=tags,
        reference=_LQR,
    )


def _hexrotor(task: str, steps: int) -> Registration:
    return Registration(
        "nocgym.envs.hexrotor:HexrotorEnv",
        max_episode_steps=steps,
        kwargs={"task": task},
        tags=("leaderboard", "paper1", "hexrotor"),
        reference=_CASCADE,
    )


def _quadruped(robot: str, task: str, steps: int, paper: str) -> Registration:
    cls = {"hyq": "HyQEnv", "anymal": "ANYmalEnv"}[robot]
    return Registration(
        f"nocgym.envs.quadruped:{cls}",
        max_episode_steps=steps,
        kwargs={"task": task},
        tags=("leaderboard", "quadruped", robot, paper),
        reference=_STANDING,
    )


# Episode lengths in control steps: duration [s] x control rate [Hz] of each env module.
ENVS: Mapping[str, Registration] = {
    "nocgym/Joint-v0": Registration(
        "nocgym.envs.joint:JointEnv",
        max_episode_steps=2000,  # 2 s at 1 kHz
        tags=("leaderboard", "paper6"),
        reference=_PD,
    ),
    # 20, 10 and 30 s at 200 Hz
    "nocgym/Ballbot-Balance-v0": _ballbot("balance", 4000),
    "nocgym/Ballbot-GoTo-v0": _ballbot("goto", 2000, pushes=False),
    "nocgym/Ballbot-Joystick-v0": _ballbot("joystick", 6000),
    "nocgym/Ballbot-FigureEight-v0": _ballbot(
        "nocgym.envs.ballbot.figure_eight:FigureEight", 6000, ("paper1", "ballbot")
    ),  # 30 s: not ranked
    # 10, 4, 3.5 and 4 s at 100 Hz
    "nocgym/Hexrotor-Hover-v0": _hexrotor("hover", 1000),
    "nocgym/Hexrotor-GoTo-v0": _hexrotor("goto", 400),
    "nocgym/Hexrotor-Window-v0": _hexrotor("window", 350),
    "nocgym/Hexrotor-TwoWindow-v0": _hexrotor("two_window", 400),
    # stand, squat jump, walk-to 10 s, trot 20 s; HyQ at 250 Hz, ANYmal at 400 Hz
    "nocgym/HyQ-Stand-v0": _quadruped("hyq", "stand", 2500, "paper4"),
    "nocgym/HyQ-Trot-v0": _quadruped("hyq", "trot", 5000, "paper4"),
    "nocgym/HyQ-SquatJump-v0": _quadruped("hyq", "squat_jump", 2500, "paper2"),
    "nocgym/HyQ-WalkTo-v0": _quadruped("hyq", "walk_to", 2500, "paper2"),
    "nocgym/ANYmal-Stand-v0": _quadruped("anymal", "stand", 4000, "paper4"),
    "nocgym/ANYmal-Trot-v0": _quadruped("anymal", "trot", 8000, "paper4"),
    "nocgym/ANYmal-SquatJump-v0": _quadruped("anymal", "squat_jump", 4000, "paper4"),
    "nocgym/Fiducial-Localization-v0": Registration(
        "nocgym.envs.fiducial:FiducialLocalizationEnv",
        max_episode_steps=8000,  # the table layout's 40 s at 200 Hz
        tags=("leaderboard", "paper7", "fiducial"),
        reference="nocgym.estimation.policy:FiducialEKFPolicy",
    ),
    "nocgym/Hexrotor-FiducialHover-v0": Registration(
        "nocgym.envs.hexrotor_fiducial:HexrotorFiducialEnv",
        max_episode_steps=2000,  # 10 s at 200 Hz
        kwargs={"task": "hover"},
        tags=("leaderboard", "paper7", "hexrotor", "fiducial"),
        reference="nocgym.estimation.policy:FiducialCascade",
    ),
}
