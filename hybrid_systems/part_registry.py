"""The one registry of part kinds, and the one lookup by config class.

``register(kind)`` records a kind under its config class and, for a class the
schema does not know yet, adds it to the slot's ``Union`` on the
:class:`~hybrid_systems.config.Scenario` dataclass, so that Drake's
``yaml_load_typed`` / ``yaml_dump_typed`` and the raw pre-check (which read
the field's type) accept its YAML tag. ``kind_of(config)`` is the one place
that maps a config object to what knows about it (by ``type(config)``: the
one type switch of the package).

This module imports no kind, and it is no submodule of the kinds' package:
the kinds register into it (importing :mod:`hybrid_systems.parts` registers
the built-in ones), and the systems the kinds build from (the velocity-loop
builders, the controller systems, ``force_rows``) look a config's kind up here
without importing the kinds, so no import runs in a circle
(tests/test_import_cycles.py, package ``__init__`` files and function bodies
included).
"""

import dataclasses
import typing
from typing import Optional, Union

from hybrid_systems import config as cfg
from hybrid_systems.errors import ConfigError
from hybrid_systems.tagged_yaml import type_name

__all__ = ["SLOTS", "register", "unregister", "kind_of", "kind_in_slot", "registered_kinds"]

#: The Scenario fields that hold swappable parts, and the nested one.
SLOTS = ("robot", "velocity_loop", "controller", "environment", "task", "controller.null_space")
#: Nested slots: their Union is declared on each controller class, so only the
#: schema's own classes may be registered there.
_NESTED = {"controller.null_space": (cfg.ControllerBase, "null_space")}

_KINDS = {}
#: Config classes ``register`` added to a slot's Union (the schema's own stay).
_ADDED = {}


def _scenario_field(slot):
    return next(f for f in dataclasses.fields(cfg.Scenario) if f.name == slot)


def _alternatives(schema):
    """(the Union's classes without None, whether None is allowed)."""
    if typing.get_origin(schema) is Union:
        args = typing.get_args(schema)
        return [a for a in args if a is not type(None)], type(None) in args
    return [schema], False


def _add_to_union(slot, config_class):
    """Puts ``config_class`` into the slot's Union (field type and annotation)."""
    if slot in _NESTED:
        owner, name = _NESTED[slot]
        if config_class not in _alternatives(typing.get_type_hints(owner)[name])[0]:
            raise ConfigError(f"{slot} kinds are the schema's own (got "
                              f"{config_class.__name__})", field=slot,
                              value=config_class.__name__)
        return
    field = _scenario_field(slot)
    alternatives, optional = _alternatives(field.type)
    if config_class in alternatives:
        return
    clash = [a for a in alternatives if type_name(a) == type_name(config_class)]
    if clash:
        raise ConfigError(f"a {slot} kind with the YAML tag !{type_name(config_class)} is "
                          f"already registered ({clash[0].__module__})", field=slot,
                          value=type_name(config_class))
    _set_union(field, tuple(alternatives) + (config_class,), optional)
    _ADDED[config_class] = slot


def _set_union(field, members, optional):
    schema = Union[members + ((type(None),) if optional else ())]
    field.type = schema
    cfg.Scenario.__annotations__[field.name] = schema


def register(kind):
    """Registers ``kind`` (a PartKind) for its ``config`` class; returns it.

    A config class outside the schema joins its slot's Union: the YAML tag
    ``!<class name>`` then loads, validates and dumps like a built-in one."""
    if kind.slot not in SLOTS:
        raise ConfigError(f"unknown part slot {kind.slot!r}", field="slot", value=kind.slot,
                          allowed=list(SLOTS))
    if not dataclasses.is_dataclass(kind.config):
        raise ConfigError(f"a part kind's config must be a dataclass (got {kind.config!r})",
                          field="config", value=repr(kind.config))
    known = _KINDS.get(kind.config)
    if known is not None and known is not kind:
        raise ConfigError(f"{kind.config.__name__} is already registered", field=kind.slot,
                          value=kind.config.__name__)
    _add_to_union(kind.slot, kind.config)
    _KINDS[kind.config] = kind
    return kind


def unregister(kind) -> None:
    """Removes a kind ``register`` added (and its class from the slot's Union);
    for tests and interactive sessions that register a kind for a while."""
    if _KINDS.get(kind.config) is not kind:
        raise ConfigError(f"{kind.config.__name__} is not registered as this kind",
                          field=kind.slot, value=kind.config.__name__)
    del _KINDS[kind.config]
    slot = _ADDED.pop(kind.config, None)
    if slot is not None:
        field = _scenario_field(slot)
        alternatives, optional = _alternatives(field.type)
        _set_union(field, tuple(a for a in alternatives if a is not kind.config), optional)


def kind_of(config):
    """The registered kind of a part's config object."""
    kind = _KINDS.get(type(config))
    if kind is None:
        raise ConfigError(f"no part kind is registered for {type(config).__name__} (importing "
                          "hybrid_systems.parts registers the built-in kinds)",
                          field="config", value=type(config).__name__,
                          allowed=sorted(k.name for k in _KINDS.values()))
    return kind


def kind_in_slot(config, slot, *, field, what, accepts=None):
    """The registered kind of ``config`` if it belongs to ``slot`` (and ``accepts`` it).

    Else a ConfigError at ``field``: "unknown <what>" with the slot's registered
    kinds as the choices, and, when the slot has none at all (a diagram built
    from the builders alone, before anything imported the kinds), the import
    that registers the built-in ones.
    """
    kind = _KINDS.get(type(config))
    if kind is not None and kind.slot == slot and (accepts is None or accepts(kind)):
        return kind
    allowed = [k.name for k in registered_kinds(slot) if accepts is None or accepts(k)]
    hint = "" if allowed else (" (no kind is registered in this slot: importing "
                               "hybrid_systems.parts registers the built-in kinds)")
    raise ConfigError(f"unknown {what}{hint}", field=field, value=type(config).__name__,
                      allowed=allowed)


def registered_kinds(slot: Optional[str] = None) -> list:
    """The registered kinds, of one slot or of all, in registration order."""
    return [k for k in _KINDS.values() if slot is None or k.slot == slot]
