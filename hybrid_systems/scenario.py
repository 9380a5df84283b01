"""The scenario: one dataclass tree, loaded from YAML and validated.

Loading follows Drake's hardware_sim: ``yaml_load_typed(schema=Scenario,
filename=..., child_name=name)``, then ``--scenario_text`` overrides applied on
top (``defaults=result``). Before that, the raw YAML is checked against the
schema so that an unknown key, a bad scalar or an unknown tag is reported with
its dotted path (``controller.damping_N_s_per_m[2]``) and every problem at
once; after it, the semantic pass (``hybrid_systems.validation``) checks
ranges and lengths, again with dotted paths. The raw YAML is read
with ``hybrid_systems.tagged_yaml`` (tags kept, YAML 1.2 numbers), the same
reader the sweep files use. Errors are ``ScenarioError`` (a ``ConfigError``,
so a ``ValueError``) naming the file and the scenario.
"""

import difflib
import typing
from pathlib import Path
from typing import Union

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from hybrid_systems import config as cfg
from hybrid_systems.errors import Problem, ScenarioError
from hybrid_systems.parts import kind_of
from hybrid_systems.robots import apply_robot_defaults
from hybrid_systems.scenario_file import read_raw as _read_raw
from hybrid_systems.tagged_yaml import Tagged, dump_tagged_yaml, schema_fields, type_name
from hybrid_systems.validation import validate_scenario

__all__ = [
    "load_scenario",
    "dump_scenario",
]

# ---------------------------------------------------------------------------
# Raw-YAML check against the schema (dotted paths for what yaml_load_typed
# reports without them)


def _check_union(args, node, path, problems):
    """A ``Union`` (or ``Optional``) field: None where allowed, the tag among the
    alternatives (with a hint), then the chosen alternative's fields."""
    non_none = [a for a in args if a is not type(None)]
    if node is None:
        if len(non_none) < len(args):
            return
        problems.append(Problem(path, "must not be empty (null)"))
        return
    if len(non_none) == 1:
        _check_raw(non_none[0], node, path, problems)
        return
    names = [type_name(a) for a in non_none]
    if isinstance(node, Tagged):
        matches = [a for a in non_none if type_name(a) == node.tag]
        if not matches:
            hint = difflib.get_close_matches(node.tag, names, n=1)
            extra = f" (did you mean !{hint[0]}?)" if hint else ""
            problems.append(Problem(
                path, f"unknown tag !{node.tag}{extra}; allowed: "
                + ", ".join(f"!{n}" for n in names)))
            return
        _check_raw(matches[0], dict(node), path, problems)
        return
    # Untagged: yaml_load_typed takes the first alternative.
    _check_raw(non_none[0], node, path, problems)


def _check_raw(schema, node, path, problems):
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin is Union:
        _check_union(args, node, path, problems)
        return
    if isinstance(node, Tagged):
        if schema_fields(schema) is None or type_name(schema) != node.tag:
            problems.append(Problem(path, f"tag !{node.tag} is not allowed here "
                                          f"(expected a {type_name(schema)})"))
            return
        node = dict(node)
    if origin in (list, typing.List):
        if not isinstance(node, list):
            problems.append(Problem(path, f"expected a list, got {node!r}"))
            return
        for i, item in enumerate(node):
            _check_raw(args[0], item, f"{path}[{i}]", problems)
        return
    if origin in (dict, typing.Dict):
        if not isinstance(node, dict):
            problems.append(Problem(path, f"expected a mapping, got {node!r}"))
            return
        for key, item in node.items():
            _check_raw(args[1], item, f"{path}.{key}", problems)
        return
    fields = schema_fields(schema)
    if fields is not None:
        if node is None:
            return
        if not isinstance(node, dict):
            problems.append(Problem(path, f"expected a mapping of {type_name(schema)} "
                                          f"fields, got {node!r}"))
            return
        for key, item in node.items():
            sub = f"{path}.{key}" if path else str(key)
            if key not in fields:
                hint = difflib.get_close_matches(str(key), list(fields), n=1)
                extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                problems.append(Problem(
                    sub, f"unknown key '{key}'{extra}; valid keys of "
                    f"{type_name(schema)}: {sorted(fields)}"))
                continue
            _check_raw(fields[key], item, sub, problems)
        return
    if schema is float:
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            problems.append(Problem(path, f"expected a number, got {node!r}"))
        return
    if schema is int:
        if isinstance(node, bool) or not isinstance(node, int):
            problems.append(Problem(path, f"expected an integer, got {node!r}"))
        return
    if schema is bool:
        if not isinstance(node, bool):
            problems.append(Problem(path, f"expected true or false, got {node!r}"))
        return
    if schema is str:
        if not isinstance(node, str):
            problems.append(Problem(path, f"expected a string, got {node!r}"))
        return


# ---------------------------------------------------------------------------
# Loading


def _keep_union_classes(schema, node, base):
    """``node`` (raw YAML) with the base's class tag on every untagged union mapping.

    ``{controller: {damping_N_s_per_m: [...]}}`` over a
    ``!ClassicalHybridController`` stays classical; an explicit tag still
    switches the class.
    """
    origin = typing.get_origin(schema)
    if origin is Union:
        alternatives = [a for a in typing.get_args(schema) if a is not type(None)]
        if len(alternatives) == 1:
            return _keep_union_classes(alternatives[0], node, base)
        if isinstance(node, Tagged):
            chosen = [a for a in alternatives if type_name(a) == node.tag]
            same = chosen and base is not None and type(base) is chosen[0]
            inner = _keep_union_classes(chosen[0], dict(node), base if same else None) \
                if chosen else dict(node)
            return Tagged(node.tag, inner)
        if isinstance(node, dict) and base is not None and type(base) in alternatives:
            return Tagged(type(base).__name__,
                           _keep_union_classes(type(base), node, base))
        return node
    fields = schema_fields(schema)
    if fields is not None and isinstance(node, dict) and not isinstance(node, Tagged):
        return {key: (_keep_union_classes(fields[key], value, getattr(base, key, None))
                      if key in fields else value) for key, value in node.items()}
    return node


def _apply_overrides(scenario, scenario_text, filename, scenario_name):
    """``scenario`` with the ``--scenario_text`` overrides applied.

    An untagged mapping for a swappable part keeps the base scenario's class
    (Drake's loader, and the raw check, would take the union's first
    alternative): it is tagged with the base's class first, then checked
    against that class and loaded over the base."""
    tagged = _keep_union_classes(cfg.Scenario, _read_raw(data=scenario_text), scenario)
    problems = []
    _check_raw(cfg.Scenario, tagged, "", problems)
    if problems:
        raise ScenarioError(filename=filename, scenario_name=scenario_name, problems=problems)
    try:
        return yaml_load_typed(schema=cfg.Scenario, data=dump_tagged_yaml(tagged),
                               defaults=scenario)
    except (RuntimeError, ValueError) as exc:
        raise ScenarioError(filename=filename, scenario_name=scenario_name,
                            problems=[Problem("", str(exc))]) from exc


def load_scenario(filename: "PathLike", scenario_name: "Optional[str]" = None, *,
                  scenario_text: "Optional[str]" = None, validate: "bool" = True,
                  allow_unstable_coupling: "bool" = False) -> "tuple[cfg.Scenario, str, Path]":
    """Loads one scenario of a YAML file (and applies ``scenario_text`` overrides).

    ``scenario_name`` may be omitted when the file holds exactly one scenario.
    ``allow_unstable_coupling``: an FMU environment's ``coupling_check`` is
    set to "warn" (the CLI's --allow-unstable-coupling). Raises ScenarioError
    listing every problem with its dotted path.
    """
    path = Path(filename)
    if not path.exists():
        raise ScenarioError(filename=filename, problems=[Problem("", "file not found")])
    raw = _read_raw(filename=path)
    if not isinstance(raw, dict) or not raw:
        raise ScenarioError(filename=filename, problems=[Problem(
            "", "a scenario file is a mapping from scenario names to scenarios; found none")])
    names = [str(k) for k in raw]
    sweeps = [n for n, v in raw.items() if isinstance(v, dict) and "base" in v
              and ("factors" in v or "overrides" in v)]
    if sweeps and (scenario_name is None or scenario_name in sweeps):
        raise ScenarioError(filename=filename, scenario_name=scenario_name, problems=[Problem(
            "", f"is a sweep file (its entries have 'base' and 'factors': {sweeps}), not a "
                f"scenario file: run it with `hybrid-sim sweep {filename} --sweep NAME` "
                f"(docs/sweeps.md), or one of its points with `hybrid-sim run` on its base "
                f"scenario")])
    if scenario_name is None:
        if len(names) != 1:
            raise ScenarioError(filename=filename, problems=[Problem(
                "", f"holds {len(names)} scenarios; choose one with --scenario: {names}")])
        scenario_name = names[0]
    if scenario_name not in raw:
        hint = difflib.get_close_matches(scenario_name, names, n=1)
        extra = f" (did you mean '{hint[0]}'?)" if hint else ""
        raise ScenarioError(filename=filename, problems=[Problem(
            "", f"no scenario named '{scenario_name}'{extra}; the file holds: {names}")])
    problems = []
    _check_raw(cfg.Scenario, raw[scenario_name], "", problems)
    if problems:
        raise ScenarioError(filename=filename, scenario_name=scenario_name, problems=problems)
    try:
        scenario = yaml_load_typed(schema=cfg.Scenario, filename=str(path),
                                   child_name=scenario_name)
    except (RuntimeError, ValueError) as exc:
        raise ScenarioError(filename=filename, scenario_name=scenario_name,
                            problems=[Problem("", str(exc))]) from exc
    if scenario_text:
        scenario = _apply_overrides(scenario, scenario_text, filename, scenario_name)
    apply_robot_defaults(scenario)
    if allow_unstable_coupling:
        kind_of(scenario.environment).relax_coupling_check(scenario.environment)
    if validate:
        problems = validate_scenario(scenario, scenario_dir=path.parent)
        if problems:
            raise ScenarioError(filename=filename, scenario_name=scenario_name,
                                problems=problems)
    scenario_dir = path.parent.resolve()
    return scenario, scenario_name, scenario_dir


def dump_scenario(scenario: "cfg.Scenario", name: "str") -> "str":
    """YAML text of a whole scenario (defaults filled in) under ``name``; loadable again."""
    return yaml_dump_typed(data=scenario, child_name=name)
