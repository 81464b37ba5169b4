"""Hardware profiles: one named set of actuator, delay, sensor and disturbance models.

Each robot ships its presets in a TOML file (``nocgym/envs/profiles/<robot>.toml``) with
at least ``ideal`` (everything off: the off-the-shelf simulator of Paper VI), ``nominal``
(published parameters) and ``harsh`` (worst cases). A preset may ``extends`` another and
override parts of it. Users pass a preset name, a table of the same shape, or a
``HardwareProfile``.

Table layout (every key optional)::

    [nominal]
    description = "..."
    extends = "ideal"
    setpoint_delay = 0.0          # s, or [min, max] drawn per episode
    [nominal.actuator]            # every actuator (see ActuatorModel)
    [nominal.actuators.<name>]    # one actuator, over [nominal.actuator]
    [nominal.sensors.<name>]      # one MuJoCo sensor, all its components (see SensorModel)
    [[nominal.pushes]]            # random pushes (see Pushes)
    [[nominal.wind]]              # wind on a body (see Wind)
    [nominal.randomize]           # parameter randomization (see Randomization)
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

from nocgym.sim.disturbances import Pushes, Randomization, Wind
from nocgym.sim.hardware import ActuatorModel, Delay, SensorModel, dataclass_from_dict

PROFILE_KEYS = (
    "description",
    "extends",
    "setpoint_delay",
    "actuator",
    "actuators",
    "sensors",
    "pushes",
    "wind",
    "randomize",
)


@dataclass(frozen=True)
class HardwareProfile:
    """The hardware a simulated robot has: what the env inserts between policy and physics."""

    name: str
    description: str = ""
    setpoint_delay: Delay = field(default_factory=Delay)
    actuator_default: ActuatorModel = field(default_factory=ActuatorModel)
    actuator_overrides: dict[str, ActuatorModel] = field(default_factory=dict)
    sensors: dict[str, SensorModel] = field(default_factory=dict)
    pushes: tuple[Pushes, ...] = ()
    wind: tuple[Wind, ...] = ()
    randomize: Randomization = field(default_factory=Randomization)

    def actuator(self, name: str) -> ActuatorModel:
        return self.actuator_overrides.get(name, self.actuator_default)

    def sensor(self, name: str) -> SensorModel:
        return self.sensors.get(name, SensorModel())

    @classmethod
    def from_table(cls, name: str, table: dict[str, Any]) -> HardwareProfile:
        """Builds a profile from a resolved table (no ``extends``), naming bad keys."""
        where = f"profile {name!r}"
        unknown = sorted(set(table) - set(PROFILE_KEYS))
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown}; known keys are {PROFILE_KEYS}")
        default_table = table.get("actuator", {})
        default = dataclass_from_dict(ActuatorModel, default_table, f"{where}.actuator")
        overrides = {
            key: dataclass_from_dict(
                ActuatorModel, {**default_table, **sub}, f"{where}.actuators.{key}"
            )
            for key, sub in _table(table, "actuators", where).items()
        }
        sensors = {
            key: dataclass_from_dict(SensorModel, sub, f"{where}.sensors.{key}")
            for key, sub in _table(table, "sensors", where).items()
        }
        pushes = tuple(
            dataclass_from_dict(Pushes, p, f"{where}.pushes[{i}]")
            for i, p in enumerate(_list(table, "pushes", where))
        )
        wind = tuple(
            dataclass_from_dict(Wind, w, f"{where}.wind[{i}]")
            for i, w in enumerate(_list(table, "wind", where))
        )
        randomize = dataclass_from_dict(
            Randomization, table.get("randomize", {}), f"{where}.randomize"
        )
        return cls(
            name=name,
            description=str(table.get("description", "")),
            setpoint_delay=Delay.parse(table.get("setpoint_delay", 0.0), f"{where}.setpoint_delay"),
            actuator_default=default,
            actuator_overrides=overrides,
            sensors=sensors,
            pushes=pushes,
            wind=wind,
            randomize=randomize,
        )


def _table(table: dict[str, Any], key: str, where: str) -> dict[str, Any]:
    value = table.get(key, {})
    if not isinstance(value, dict):
        raise ValueError(f"{where}.{key} must be a table, got {value!r}")
    return value


def _list(table: dict[str, Any], key: str, where: str) -> list[Any]:
    value = table.get(key, [])
    if isinstance(value, dict):
        value = [value]
    if not isinstance(value, list):
        raise ValueError(f"{where}.{key} must be a list of tables, got {value!r}")
    return value


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def resolve_tables(tables: dict[str, dict[str, Any]], source: str) -> dict[str, HardwareProfile]:
    """Resolves ``extends`` chains and builds every profile of one robot."""
    resolved: dict[str, dict[str, Any]] = {}

    def resolve(name: str, chain: tuple[str, ...]) -> dict[str, Any]:
        if name in resolved:
            return resolved[name]
        if name not in tables:
            raise ValueError(f"{source}: profile {chain[-1]!r} extends unknown profile {name!r}")
        if name in chain:
            raise ValueError(f"{source}: profiles extend each other in a cycle: {(*chain, name)}")
        table = dict(tables[name])
        parent = table.pop("extends", None)
        if parent is not None:
            table = _merge(resolve(parent, (*chain, name)), table)
        resolved[name] = table
        return table

    return {name: HardwareProfile.from_table(name, resolve(name, ())) for name in tables}


@dataclass(frozen=True)
class Presets:
    """The profiles shipped for one robot, and the raw tables custom profiles extend."""

    robot: str
    tables: dict[str, dict[str, Any]]
    profiles: dict[str, HardwareProfile]

    def resolve(self, profile: str | dict[str, Any] | HardwareProfile) -> HardwareProfile:
        """Turns what a user passed as ``profile=`` into a HardwareProfile."""
        if isinstance(profile, HardwareProfile):
            return profile
        if isinstance(profile, str):
            if profile not in self.profiles:
                raise ValueError(
                    f"unknown profile {profile!r} for {self.robot}; "
                    f"choose one of {sorted(self.profiles)} or pass a table"
                )
            return self.profiles[profile]
        if isinstance(profile, dict):
            tables = {**self.tables, "custom": profile}
            return resolve_tables(tables, f"custom {self.robot} profile")["custom"]
        raise TypeError(
            f"profile must be a preset name, a table or a HardwareProfile, not {profile!r}"
        )


def load_presets(robot: str) -> Presets:
    """The presets shipped for ``robot`` (file ``nocgym/envs/profiles/<robot>.toml``)."""
    text = resources.files("nocgym.envs").joinpath("profiles", f"{robot}.toml").read_text()
    tables = tomllib.loads(text)
    return Presets(robot, tables, resolve_tables(tables, f"{robot}.toml"))
