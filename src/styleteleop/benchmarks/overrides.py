"""``--set SECTION.FIELD=VALUE``: config overrides for the benches, parsed against the configs.

Sections: ``controller`` (`ControllerConfig`), ``controller.whole_body`` (`WholeBodyConfig`,
the whole-body law's), ``motion`` (`MotionConfig`), ``motion.stance``
(`StanceConfig`), ``motion.balance`` (`BalanceStrategyConfig`), ``motion.walker_legs``
(`WalkerLegsConfig`), ``processing``
(`ProcessingConfig`), ``processing.joint_filter`` and ``processing.position_filter`` (eq 8's
`OneEuroConfig`), ``processing.side_swap`` (`SideSwapConfig`), ``world`` (`WorldConfig`: the
ground, friction, time step; its ``gui`` is not settable here). A value is read by the field's
declared type: ``true``/``false`` for a bool, a number for an int or float (``inf`` allowed,
``nan`` not), ``none`` for an optional field, the text itself for a str (each config's own
validation then checks the choice). Two map-valued controller fields take one key per option:
``controller.pid.KIND=KP:KD`` (or ``KP:KI:KD``) sets one joint kind's PID gains (with KP:KD
its Ki, and every other kind's gains, stay those of the config the overrides are applied to)
and ``controller.max_damping_per_step_overrides.KEY=CAP`` one damping cap (``hip.twist``...).

Every option is checked when parsed, by building the default configs with it: a bad section,
field or value is an `InputError` naming the option and, for a name, listing the valid ones.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from styleteleop.control.controller import ControllerConfig
from styleteleop.control.pid import PidGains
from styleteleop.control.whole_body import WholeBodyConfig
from styleteleop.errors import InputError
from styleteleop.motion.balance import BalanceStrategyConfig
from styleteleop.motion.stage import MotionConfig
from styleteleop.motion.stance import StanceConfig
from styleteleop.motion.walker_legs import WalkerLegsConfig
from styleteleop.presets import METHODS, Method
from styleteleop.processing.one_euro import OneEuroConfig
from styleteleop.processing.side_swap import SideSwapConfig
from styleteleop.processing.stage import ProcessingConfig
from styleteleop.sim.world import WorldConfig
from styleteleop.teleop import TeleopConfig

OPTION = "--set"

# section name -> the config class it sets
SECTIONS: dict[str, type] = {
    "controller": ControllerConfig,
    "controller.whole_body": WholeBodyConfig,
    "motion": MotionConfig,
    "motion.stance": StanceConfig,
    "motion.balance": BalanceStrategyConfig,
    "motion.walker_legs": WalkerLegsConfig,
    "processing": ProcessingConfig,
    "processing.joint_filter": OneEuroConfig,
    "processing.position_filter": OneEuroConfig,
    "processing.side_swap": SideSwapConfig,
    "world": WorldConfig,
}
# Sections that are fields of another section's config: (parent section, field).
NESTED_SECTIONS: dict[str, tuple[str, str]] = {
    "controller.whole_body": ("controller", "whole_body"),
    "motion.stance": ("motion", "stance"),
    "motion.balance": ("motion", "balance"),
    "motion.walker_legs": ("motion", "walker_legs"),
    "processing.joint_filter": ("processing", "joint_filter"),
    "processing.position_filter": ("processing", "position_filter"),
    "processing.side_swap": ("processing", "side_swap"),
}
PID_KEY = "pid"  # controller.pid.KIND: ControllerConfig.pid_gains[KIND]
# Not settable as plain fields: nested configs (their own sections, or not offered), the PID
# gains (pid.KIND), the world's GUI, and the values several configs must agree on (set in
# one of them the others would not follow: gravity, the control rate).
NOT_FIELDS = frozenset(
    {
        "stance",
        "balance",
        "walker_legs",
        "whole_body",
        "pid_gains",
        "gui",
        "joint_map",
        "joint_filter",
        "position_filter",
        "floor_filter",
        "interpolation",
        "side_swap",
        "gravity_m_per_s2",
        "control_rate_hz",
    }
)
TRUE_WORDS = ("true", "yes", "on", "1")
FALSE_WORDS = ("false", "no", "off", "0")


# One override: (field, key, value); key is None for a plain field, else the entry of a
# map-valued field (the joint kind of pid_gains, whose value is (kp, ki or None, kd)).
Override = tuple[str, str | None, Any]


@dataclass(frozen=True)
class ConfigOverrides:
    """Parsed ``--set`` options: per section, the overrides in the order given (a later one
    on the same field wins); ``options`` the text as given, for the results."""

    by_section: Mapping[str, tuple[Override, ...]]
    options: tuple[str, ...] = ()

    def controller(self, base: ControllerConfig) -> ControllerConfig:
        """``base`` with the ``controller`` and ``controller.*`` overrides (PID gains not given
        kept from base)."""
        return self._with_nested("controller", base)

    def motion(self, base: MotionConfig) -> MotionConfig:
        """``base`` with the ``motion`` and ``motion.*`` overrides."""
        return self._with_nested("motion", base)

    def processing(self, base: ProcessingConfig) -> ProcessingConfig:
        """``base`` with the ``processing`` and ``processing.*`` overrides."""
        return self._with_nested("processing", base)

    def _with_nested(self, section: str, base: Any) -> Any:
        nested = {
            attribute: _replace(getattr(base, attribute), self.by_section[child])
            for child, (parent, attribute) in NESTED_SECTIONS.items()
            if parent == section and child in self.by_section
        }
        return dataclasses.replace(_replace(base, self.by_section.get(section, ())), **nested)

    def world(self, base: WorldConfig) -> WorldConfig:
        """``base`` with the ``world`` overrides."""
        return _replace(base, self.by_section.get("world", ()))

    def teleop(self, base: TeleopConfig) -> TeleopConfig:
        """``base`` with every override applied to its controller, motion, processing and
        world configs."""
        return dataclasses.replace(
            base,
            controller=self.controller(base.controller),
            motion=self.motion(base.motion),
            processing=self.processing(base.processing),
            world=self.world(base.world),
        )


NO_OVERRIDES = ConfigOverrides({})


def _settable_fields(section: str, config: Any) -> dict[str, Any]:
    """``SECTION.FIELD`` -> value for ``config``'s plain fields and its nested sections'."""
    fields = {
        f"{section}.{field.name}": getattr(config, field.name)
        for field in dataclasses.fields(config)
        if field.name not in NOT_FIELDS
    }
    for child, (parent, attribute) in NESTED_SECTIONS.items():
        if parent == section:
            fields |= _settable_fields(child, getattr(config, attribute))
    return fields


def _method_fields(method: Method) -> dict[str, Any]:
    return _settable_fields("controller", method.controller) | _settable_fields(
        "motion", method.motion
    )


def _option_value(value: Any) -> str:
    """A field's value as ``--set`` reads it back (`parse_overrides`)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "none"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return value
    raise TypeError(f"a preset's field value {value!r} has no --set form")


def presets_as_options() -> dict[str, tuple[str, ...]]:
    """Each preset (`presets.METHODS`) as ``--set`` options: every field in which the presets
    differ, at that preset's value, so that the options give its method whatever config they
    are applied to (tests/benchmarks/test_overrides.py)."""
    values = {preset: _method_fields(method()) for preset, method in METHODS.items()}
    first = next(iter(values.values()))
    differing = [key for key in first if len({repr(v[key]) for v in values.values()}) > 1]
    return {
        preset: tuple(f"{key}={_option_value(fields[key])}" for key in differing)
        for preset, fields in values.items()
    }


# ``--preset NAME``: applied before the command's own ``--set`` options (which therefore win).
PRESETS: dict[str, tuple[str, ...]] = presets_as_options()


def _replace(config: Any, overrides: Sequence[Override]) -> Any:
    """A frozen config with ``overrides``; map entries are merged into the config's map."""
    changes: dict[str, Any] = {}
    for name, key, value in overrides:
        if key is None:
            changes[name] = value
            continue
        entries = dict(changes.get(name, getattr(config, name)))
        if name == "pid_gains":
            kp, ki, kd = value
            value = PidGains(kp, entries[key].ki_nm_per_rad_s if ki is None else ki, kd)
        entries[key] = value
        changes[name] = entries
    return dataclasses.replace(config, **changes)


def parse_overrides(
    options: Sequence[str],
    option_name: str = OPTION,
    sections: Sequence[str] = tuple(SECTIONS),
    refused: Mapping[str, str] | None = None,
) -> ConfigOverrides:
    """Parse ``SECTION.FIELD=VALUE`` options (see the module docstring); only ``sections``
    are accepted (a bench without a motion stage takes ``("controller",)``); ``refused`` maps
    ``SECTION.FIELD`` to why a caller sets that field itself.

    Raises:
        InputError: naming ``option_name`` and the option: no ``=``, an unknown section or
            field (the valid ones listed), a section not accepted here, a refused field, a
            value of the wrong type, or one the config's own validation refuses.
    """
    for option in options:
        reason = (refused or {}).get(option.partition("=")[0].strip())
        if reason is not None:
            raise InputError(option_name, option, f"not settable here: {reason}")
    parsed = [_parse_one(option, option_name) for option in options]
    for option, (section, _) in zip(options, parsed, strict=True):
        if section not in sections:
            raise InputError(
                option_name, option, f"not used here: only {', '.join(sections)} overrides apply"
            )
    try:  # the configs' own checks on the whole set (two fields may depend on each other)
        _overrides(parsed).teleop(TeleopConfig())
    except (ValueError, TypeError) as error:
        # Name the culprit: an option without which the rest passes; else the whole set.
        for index, option in enumerate(options):
            try:
                _overrides(parsed[:index] + parsed[index + 1 :]).teleop(TeleopConfig())
            except (ValueError, TypeError):
                continue
            raise InputError(option_name, option, str(error)) from None
        raise InputError(option_name, " ".join(options), str(error)) from None
    return _overrides(parsed, tuple(options))


def _overrides(
    parsed: Sequence[tuple[str, Override]], options: tuple[str, ...] = ()
) -> ConfigOverrides:
    """The parsed (section, override) pairs grouped by section, in their order."""
    by_section: dict[str, list[Override]] = {}
    for section, override in parsed:
        by_section.setdefault(section, []).append(override)
    return ConfigOverrides({key: tuple(items) for key, items in by_section.items()}, options)


def _parse_one(option: str, option_name: str) -> tuple[str, Override]:
    """(section, override) of one option."""
    path, equals, text = option.partition("=")
    parts = path.strip().split(".")
    if not equals or not path.strip() or path.strip() in SECTIONS:
        raise InputError(
            option_name, option, f"expected SECTION.FIELD=VALUE, SECTION one of {_sections()}"
        )
    if parts[:2] == ["controller", PID_KEY]:
        return "controller", ("pid_gains", *_pid_gains(option, option_name, parts, text))
    for length in (2, 1):  # the longest section that matches: motion.stance before motion
        section = ".".join(parts[:length])
        if section in SECTIONS and len(parts) > length:
            return section, _field_value(option, option_name, section, parts[length:], text)
    raise InputError(option_name, option, f"unknown section {parts[0]!r}; valid: {_sections()}")


def _sections() -> str:
    return ", ".join(SECTIONS)


def _field_value(
    option: str, option_name: str, section: str, names: list[str], text: str
) -> Override:
    config_class = SECTIONS[section]
    hints = typing.get_type_hints(config_class)
    # Nested configs are sections of their own; the PID gains are set per kind (pid.KIND).
    settable = {f.name for f in dataclasses.fields(config_class)} - NOT_FIELDS
    name = names[0]
    if name in NOT_FIELDS and name in {f.name for f in dataclasses.fields(config_class)}:
        raise InputError(option_name, option, f"{section}.{name} is not settable here")
    if name not in settable:
        listed = [
            f"{field}.KEY" if _is_map_of(hints[field], float) else field
            for field in sorted(settable)
        ]
        listed += [f"{PID_KEY}.KIND"] if section == "controller" else []
        listed += [f"{s}.FIELD" for s in SECTIONS if s.startswith(section + ".")]
        raise InputError(
            option_name,
            option,
            f"unknown field {name!r} of {config_class.__name__}; valid: {', '.join(listed)}",
        )
    kind = hints[name]
    if _is_map_of(kind, float):
        if len(names) < 2:
            raise InputError(option_name, option, f"expected {section}.{name}.KEY=VALUE")
        # A key may hold dots itself ("hip.twist").
        return name, ".".join(names[1:]), _number(option, option_name, text, float)
    if len(names) != 1:
        raise InputError(option_name, option, f"{section}.{name} has no sub-fields")
    return name, None, _value_of_type(option, option_name, kind, text)


def _is_map_of(kind: Any, value_type: type) -> bool:
    return typing.get_origin(kind) in (Mapping, dict) and typing.get_args(kind)[1] is value_type


def _value_of_type(option: str, option_name: str, kind: Any, text: str) -> Any:
    """``text`` read as a value of the field type ``kind``."""
    text = text.strip()
    args = typing.get_args(kind)
    if typing.get_origin(kind) in (typing.Union, types.UnionType) and type(None) in args:
        if text.lower() == "none":
            return None
        (kind,) = (arg for arg in args if arg is not type(None))
    if kind is bool:
        if text.lower() in TRUE_WORDS:
            return True
        if text.lower() in FALSE_WORDS:
            return False
        raise InputError(option_name, option, f"expected true or false, got {text!r}")
    if kind in (int, float):
        return _number(option, option_name, text, kind)
    if kind is str:
        return text
    raise InputError(option_name, option, f"a field of type {kind} cannot be set here")


def _number(option: str, option_name: str, text: str, kind: type) -> float | int:
    try:
        value = kind(text)
    except ValueError:
        what = "an integer" if kind is int else "a number"
        raise InputError(option_name, option, f"expected {what}, got {text!r}") from None
    if isinstance(value, float) and math.isnan(value):
        raise InputError(option_name, option, "expected a number, got nan")
    return value


def _pid_gains(
    option: str, option_name: str, parts: list[str], text: str
) -> tuple[str, tuple[float, float | None, float]]:
    """controller.pid.KIND=KP:KD or KP:KI:KD -> (KIND, (kp, ki or None: the base's, kd))."""
    kinds = sorted(ControllerConfig().pid_gains)
    if len(parts) != 3 or parts[2] not in kinds:
        raise InputError(
            option_name,
            option,
            f"expected controller.pid.KIND=KP:KD (or KP:KI:KD), KIND one of {', '.join(kinds)}",
        )
    numbers = [_number(option, option_name, item, float) for item in text.split(":")]
    if len(numbers) == 2:
        return parts[2], (numbers[0], None, numbers[1])
    if len(numbers) == 3:
        return parts[2], (numbers[0], numbers[1], numbers[2])
    raise InputError(option_name, option, f"expected KP:KD or KP:KI:KD, got {text!r}")
