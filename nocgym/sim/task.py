"""Tasks: what an episode asks of a robot.

dm_control's split, in nocgym's terms. A robot env (a ``RobotEnv`` subclass) is the
robot: its MJCF, actuation, sensors, named state accessors and ``nominal_model()``. A
``Task`` is everything episodic: its observation blocks (after the robot's), the initial
state and the draws of an episode, the reward terms, the failure rule and the metrics.
``RobotEnv`` runs the loop, truncates at ``task.duration``, sums the reward terms and
reports every episode in one outcome schema (``nocgym.sim.env.OUTCOME_SCHEMA``).

A task runs in one env: the env binds it (``bind``) at its first reset, and the task
then reads and writes the robot through the env. A new task is one file with a ``Task``
subclass and one registration line that names it.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar

import numpy as np

from nocgym.sim.checks import checked_init

if TYPE_CHECKING:
    from nocgym.sim.env import RobotEnv

Env = TypeVar("Env", bound="RobotEnv")


class Task(Generic[Env]):
    """One task for one robot. Subclasses set ``name`` and ``task_error`` and fill the hooks.

    ``task_error`` names the metric of ``metrics()`` that the leaderboard ranks the task
    by (an error: lower is better, in the unit of its docstring).
    """

    name: ClassVar[str]
    task_error: ClassVar[str]
    duration: float = math.inf  # s: the env truncates the episode here
    # The task's observation blocks, appended to the robot's: (name, size, unit, frame, text).
    blocks: tuple[tuple, ...] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        # A task's constructor arguments pass the same checks as an env's.
        super().__init_subclass__(**kwargs)
        init = cls.__dict__.get("__init__")
        if init is not None and not getattr(init, "__checked__", False):
            cls.__init__ = checked_init(init)

    def bind(self, env: Env) -> None:
        """Called once by the env it runs in, after the robot is built."""
        self.env = env

    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        """Sets the initial state in ``env.data`` and draws the episode (goals, schedules)."""

    def before_physics(self) -> None:
        """Per control step update before physics runs (moving targets, schedules)."""

    def observe(self, obs: np.ndarray) -> None:
        """Writes the task's blocks into the observation buffer ``obs`` (float64)."""

    def reward_terms(self, action: np.ndarray) -> dict[str, float]:
        """Signed reward terms named ``reward_*``; the reward is their sum.

        Returns a new dict every call: it becomes the step's ``info``.
        """
        raise NotImplementedError

    def failure(self) -> str:
        """Why the episode must end now (``""`` while it may go on)."""
        return ""

    def step_info(self, info: dict[str, Any]) -> None:
        """Adds per-step task metrics to ``info``."""

    def metrics(self) -> dict[str, Any]:
        """The episode's metrics at its last step; holds ``task_error``'s metric."""
        raise NotImplementedError

    def verdict(self, metrics: dict[str, Any]) -> str:
        """The failure of an episode that ran its course: ``""`` on success."""
        return ""

    def show(self) -> None:
        """Places the task's markers (goals, targets) before a frame is rendered."""

    def true_state(self) -> dict[str, Any]:
        """The task's part of ``info["true_state"]`` (targets, goals)."""
        return {}


def resolve_task(task: str | Task, known: Mapping[str, str], options: dict[str, Any]) -> Task:
    """The task a robot env was given: a ``Task``, a name in ``known`` or a
    ``"module:Class"``, built with ``options`` (the env's keywords that are not its own)."""
    if isinstance(task, Task):
        if options:
            raise TypeError(
                f"options {sorted(options)} were given with a built task {task.name!r}; "
                "pass them to the task's constructor"
            )
        return task
    path = known.get(task, task) if isinstance(task, str) else None
    if path is None or ":" not in path:
        raise ValueError(
            f"unknown task {task!r}; this robot's tasks are {sorted(known)}, "
            "or give a 'module:Class' of a Task"
        )
    module, name = path.split(":", 1)
    cls = getattr(importlib.import_module(module), name, None)
    if not (isinstance(cls, type) and issubclass(cls, Task)):
        raise ValueError(f"task {path!r} is not a nocgym.sim.task.Task subclass")
    try:
        return cls(**options)
    except TypeError as e:
        if "keyword argument" not in str(e):
            raise
        # An unknown keyword: name the task it went to.
        raise TypeError(f"task {cls.name!r} ({path}) takes no such option: {e}") from e
