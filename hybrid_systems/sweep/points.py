"""From a sweep spec to resolved, validated points.

Each point is a set of (dotted path, value) pairs. It is applied to the base
scenario as YAML overrides through ``load_scenario(..., scenario_text=...)``:
the nested override mapping is built from the paths, and

- a field inside a tagged union (``environment: !FmuEnvironment``) gets the
  base scenario's tag repeated, because Drake's loader reads an untagged
  mapping as the union's *first* alternative (``!GuidedSpring``) and would
  silently change the environment;
- an indexed path (``controller.damping_N_s_per_m[2]``,
  ``environment.parameters[6].value``) overrides the whole list: the base
  scenario's list with that entry replaced (an override replaces lists);
- a scalar given for a list field (``velocity_loop.time_constants_s: 0.05``)
  is repeated to the length of the base scenario's list (one entry when the
  base holds null there, e.g. ``gain_design.stiffness_estimate_N_per_m``).

Every point is resolved to a whole scenario (``dump_scenario``) and validated
before anything runs; a bad point raises :class:`SweepPointError` naming the
point, the field and the message of the validator.
"""

import copy
import difflib
import itertools
import math
import re
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

import numpy as np

from hybrid_systems.scenario import Scenario, ScenarioError, dump_scenario, load_scenario
from hybrid_systems.sweep.results import code_version, content_hash, file_digest
from hybrid_systems.sweep.spec import (Axis, Pair, RandomDesign, SweepPointError,
                                       SweepSpecError, Tagged, Zip, dump_tagged_yaml,
                                       factor_paths, parse_path, read_tagged_yaml)
from hybrid_systems.tagged_yaml import schema_fields

__all__ = [
    "FieldRef",
    "SweepPoint",
    "ResolvedSweep",
    "resolve_field",
    "expand_factors",
    "override_tree",
    "merge_overrides",
    "resolve_sweep",
]


@dataclass(frozen=True)
class FieldRef:
    """A dotted path checked against the base scenario.

    ``tags[i]`` is the tag to repeat at token i (a field whose type is a tagged
    union) or None; ``is_list`` says the leaf field holds a list;
    ``base_length`` is that list's length in the base scenario (None: null).
    """

    path: str
    tokens: tuple
    tags: tuple
    is_list: bool
    base_length: Optional[int]


@dataclass(frozen=True)
class SweepPoint:
    """One resolved point of a sweep."""

    index: int
    # Result-table columns of what the point varies: dotted path -> value
    # (a pair adds its ratio column).
    values: dict
    # The overrides of the point on the base scenario, YAML flow text
    # (usable as `hybrid-sim run BASE --scenario_text '...'`).
    scenario_text: str
    # The whole resolved scenario (dump_scenario), what a worker runs.
    resolved_text: str
    # Hash of resolved_text, the scenario name, the code version and the FMU file.
    content_hash: str


@dataclass(frozen=True)
class ResolvedSweep:
    """A sweep whose points are resolved and valid."""

    spec: object
    scenario_name: str
    scenario_dir: Path
    code_version: str
    points: tuple
    # Column names of the varied values, in factor order.
    value_columns: tuple


# ---------------------------------------------------------------------------
# Paths against the schema and the base scenario


def _unwrap(schema, value):
    """(schema, tag) of a field: Optional removed, a tagged union resolved by the value."""
    if typing.get_origin(schema) is Union:
        alternatives = [a for a in typing.get_args(schema) if a is not type(None)]
        if len(alternatives) == 1:
            return alternatives[0], None
        chosen = type(value) if value is not None else alternatives[0]
        return chosen, chosen.__name__
    return schema, None


def _is_list(schema):
    return typing.get_origin(schema) in (list, typing.List)


def resolve_field(base, path):
    """A :class:`FieldRef` for ``path`` in scenario ``base``; ValueError if it has none."""
    tokens = parse_path(path)
    schema, obj, tags = Scenario, base, []
    where = ""
    for tok in tokens:
        if isinstance(tok, str):
            fields = schema_fields(schema)
            if fields is None:
                raise ValueError(f"{where or '<scenario>'} is a value, not a configuration: "
                                 f"it has no field '{tok}'")
            if tok not in fields:
                hint = difflib.get_close_matches(tok, list(fields), n=1)
                extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                kind = getattr(schema, "__name__", str(schema))
                raise ValueError(f"unknown field '{tok}' at {where or '<scenario>'}{extra}; "
                                 f"valid fields of {kind}: {sorted(fields)}")
            value = getattr(obj, tok, None) if obj is not None else None
            schema, tag = _unwrap(fields[tok], value)
            obj = value
            tags.append(tag)
            where = f"{where}.{tok}" if where else tok
        else:
            if not _is_list(schema):
                raise ValueError(f"{where} is not a list; it cannot be indexed with [{tok}]")
            if obj is None:
                raise ValueError(f"{where} is null in the base scenario, so [{tok}] has no "
                                 f"entry to replace; vary the whole list ({where})")
            if tok >= len(obj):
                raise ValueError(f"index [{tok}] is out of range: {where} has {len(obj)} "
                                 f"entries in the base scenario")
            schema, tag = _unwrap(typing.get_args(schema)[0], obj[tok])
            obj = obj[tok]
            tags.append(tag)
            where = f"{where}[{tok}]"
    if schema_fields(schema) is not None:
        raise ValueError(f"{path} is a whole sub-configuration ({schema.__name__}); "
                         f"vary its fields (e.g. {path}.<field>) or set it in `overrides`")
    is_list = _is_list(schema)
    return FieldRef(path=path, tokens=tokens, tags=tuple(tags), is_list=is_list,
                    base_length=len(obj) if is_list and obj is not None else None)


# ---------------------------------------------------------------------------
# Factors to point values


def _unit_samples(design):
    d = len(design.axes)
    if design.method == "latin_hypercube":
        from scipy.stats import qmc
        return qmc.LatinHypercube(d=d, rng=design.seed).random(design.samples)
    u = np.random.default_rng(design.seed).random((design.samples, d))
    # random() is in [0, 1); keep the inverse CDFs finite.
    return np.clip(u, np.finfo(float).tiny, 1.0 - np.finfo(float).eps)


def _random_rows(design):
    from scipy.stats import norm
    u = _unit_samples(design)
    columns = []
    for j, axis in enumerate(design.axes):
        a, b = axis.parameters
        if axis.distribution == "uniform":
            x = a + u[:, j] * (b - a)
        elif axis.distribution == "log_uniform":
            x = np.exp(math.log(a) + u[:, j] * (math.log(b) - math.log(a)))
        else:
            x = norm.ppf(u[:, j], loc=a, scale=b)
        columns.append([float(v) for v in x])
    return [{axis.path: columns[j][k] for j, axis in enumerate(design.axes)}
            for k in range(design.samples)]


def _factor_rows(factor):
    """Per factor: a list of (assignments path -> value, extra table columns)."""
    if isinstance(factor, Axis):
        return [({factor.path: v}, {}) for v in factor.values]
    if isinstance(factor, Zip):
        return [({a.path: a.values[k] for a in factor.axes}, {})
                for k in range(len(factor.axes[0].values))]
    if isinstance(factor, Pair):
        a, b = factor.paths
        return [({a: v, b: float(f"{v * r:.12g}")}, {factor.ratio_column: r})
                for v in factor.values for r in factor.ratios]
    if isinstance(factor, RandomDesign):
        return [(row, {}) for row in _random_rows(factor)]
    raise TypeError(f"unknown factor {factor!r}")


def expand_factors(factors):
    """The full factorial of the factors (first varies slowest).

    Returns a list of (assignments, columns): ``assignments`` maps dotted
    paths to values, ``columns`` the result-table values (assignments plus
    pair ratios), in factor order.
    """
    rows = []
    for combo in itertools.product(*[_factor_rows(f) for f in factors]):
        assignments, columns = {}, {}
        for assign, extra in combo:
            assignments.update(assign)
            columns.update(assign)
            columns.update(extra)
        rows.append((assignments, columns))
    return rows


# ---------------------------------------------------------------------------
# Overrides


def _leaf_value(ref, value, lengths):
    if ref.is_list and not isinstance(value, list):
        return [value] * (ref.base_length or lengths.get(ref.path) or 1)
    return value


def _plain(value):
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def override_tree(assignments, refs, base_plain, lengths=None):
    """The nested override mapping of one point.

    ``refs`` maps paths to FieldRefs; ``base_plain`` is the base scenario as
    plain YAML data (its dump, tags as :class:`Tagged`), the source of whole
    lists for indexed paths; ``lengths`` gives list lengths for list fields
    that are null in the base scenario (default: one entry).
    """
    lengths = lengths or {}
    tree = {}
    for path, value in assignments.items():
        ref = refs[path]
        node, plain = tree, base_plain
        tokens = ref.tokens
        for i, tok in enumerate(tokens[:-1]):
            if isinstance(tok, str):
                plain_child = plain.get(tok) if isinstance(plain, dict) else None
                if tok not in node:
                    if isinstance(tokens[i + 1], int):
                        node[tok] = copy.deepcopy(plain_child)
                    else:
                        node[tok] = Tagged(ref.tags[i]) if ref.tags[i] else {}
                node = node[tok]
            else:
                plain_child = plain[tok] if isinstance(plain, list) else None
                node = node[tok]
            plain = plain_child
        node[tokens[-1]] = _leaf_value(ref, _plain(value), lengths)
    return tree


def merge_overrides(first, second):
    """Deep merge of two override trees; ``second`` wins, mappings merge, lists replace."""
    if isinstance(first, dict) and isinstance(second, dict):
        tag = getattr(second, "tag", None) or getattr(first, "tag", None)
        out = Tagged(tag) if tag else {}
        for key in list(first) + [k for k in second if k not in first]:
            if key in first and key in second:
                out[key] = merge_overrides(first[key], second[key])
            else:
                out[key] = copy.deepcopy(second[key] if key in second else first[key])
        return out
    return copy.deepcopy(second)


def _fixed_tree(spec, extra_text):
    tree = {}
    for text, where in ((spec.overrides_text, "overrides"), (extra_text, "--scenario_text")):
        if not text:
            continue
        try:
            parsed = read_tagged_yaml(text)
        except Exception as exc:  # a YAML error, reported with its place
            raise SweepSpecError(filename=spec.filename, sweep_name=spec.name,
                                 problems=[(where, f"not valid YAML: {exc}")]) from exc
        if parsed is None:
            continue
        if not isinstance(parsed, dict):
            raise SweepSpecError(filename=spec.filename, sweep_name=spec.name, problems=[
                (where, f"expected a mapping of scenario fields, got {parsed!r}")])
        tree = merge_overrides(tree, parsed)
    return tree


# ---------------------------------------------------------------------------
# Resolving


def _fmu_file(fmu_path, scenario_dir):
    """The FMU file a valid scenario runs (for its digest); None if not found."""
    try:
        from hybrid_systems.paths import resolve_fmu_path
    except ImportError:  # before hybrid_systems.paths existed
        from hybrid_systems.scenario import resolve_fmu_path
    try:
        return resolve_fmu_path(fmu_path, scenario_dir)
    except (OSError, ValueError):  # the validation reports a missing FMU
        return None


_LENGTH_RE = re.compile(r"must have (\d+) entries")


def _learn_lengths(error, assignments, refs, lengths):
    """Records the lengths the validator asks of scalar-filled null lists; True if any."""
    learnt = False
    for problem in error.problems:
        ref = refs.get(problem.path)
        match = _LENGTH_RE.search(problem.message)
        if (ref is not None and match and ref.is_list and ref.base_length is None
                and not isinstance(assignments.get(problem.path), list)
                and problem.path not in lengths):
            lengths[problem.path] = int(match.group(1))
            learnt = True
    return learnt


def _value_for(problem_path, assignments):
    """The varied value behind a validator problem (the path or a prefix of it)."""
    for path, value in assignments.items():
        if problem_path == path or problem_path.startswith((path + ".", path + "[")):
            return path, value
    return None, None


def resolve_sweep(spec, *, scenario_text: "Optional[str]" = None) -> "ResolvedSweep":
    """Every point of ``spec`` resolved to a whole, valid scenario.

    ``scenario_text`` adds overrides on top of the sweep's ``overrides`` (as
    ``--scenario_text`` does for a run). Raises SweepSpecError for a bad
    path or base scenario and SweepPointError listing every bad point; runs
    nothing.
    """
    fixed = _fixed_tree(spec, scenario_text)
    fixed_text = dump_tagged_yaml(fixed) if fixed else None
    try:
        base, name, scenario_dir = load_scenario(spec.base_file, spec.base_scenario,
                                                 scenario_text=fixed_text)
    except ScenarioError as exc:
        raise SweepSpecError(filename=spec.filename, sweep_name=spec.name, problems=[
            ("base", f"the base scenario with the sweep's overrides is invalid:\n    "
                     + str(exc).replace("\n", "\n    "))]) from exc
    base_plain = read_tagged_yaml(dump_scenario(base, name))[name]
    refs, problems = {}, []
    for factor in spec.factors:
        for path in factor_paths(factor):
            try:
                refs[path] = resolve_field(base, path)
            except ValueError as exc:
                problems.append((factor.where, f"{path}: {exc}"))
    if problems:
        raise SweepSpecError(filename=spec.filename, sweep_name=spec.name, problems=problems)
    version = code_version()
    digests = {}
    # Lengths of list fields that are null in the base scenario, learnt from
    # the validator ("must have 7 entries") when a scalar was given for them.
    lengths = {}
    points, bad, bad_values = [], [], {}
    for index, (assignments, columns) in enumerate(expand_factors(spec.factors)):
        for attempt in range(2):
            tree = merge_overrides(fixed, override_tree(assignments, refs, base_plain, lengths))
            text = dump_tagged_yaml(tree) if tree else ""
            try:
                scenario, _, _ = load_scenario(spec.base_file, name,
                                               scenario_text=text or None)
                error = None
                break
            except ScenarioError as exc:
                error = exc
                if attempt or not _learn_lengths(exc, assignments, refs, lengths):
                    break
        if error is not None:
            for problem in error.problems:
                bad.append((index, problem.path, problem.message))
                _, value = _value_for(problem.path, assignments)
                bad_values[(index, problem.path)] = value
            continue
        resolved = dump_scenario(scenario, name)
        extra = ""
        fmu = getattr(scenario.environment, "fmu_path", None)
        if fmu is not None:
            found = _fmu_file(fmu, scenario_dir)
            if found is not None:
                if found not in digests:
                    digests[found] = file_digest(found)
                extra = digests[found]
        points.append(SweepPoint(index=index, values=columns, scenario_text=text,
                                 resolved_text=resolved,
                                 content_hash=content_hash(resolved, name, version, extra)))
    if bad:
        raise SweepPointError(sweep_name=spec.name, problems=bad, values=bad_values)
    value_columns = tuple(points[0].values) if points else ()
    return ResolvedSweep(spec=spec, scenario_name=name, scenario_dir=Path(scenario_dir),
                         code_version=version, points=tuple(points),
                         value_columns=value_columns)
