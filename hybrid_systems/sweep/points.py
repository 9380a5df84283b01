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
point, the field and the message of the validator. Points are made one at a
time (:class:`PointGrid` decodes point i from i; :class:`SweepPoints`
resolves it when asked): a sweep above :data:`MAX_POINTS` is validated on a
sample up front and point by point as it runs, and a dry run of any size
validates a sample only (docs/sweeps.md, "Large sweeps").
"""

import collections.abc
import copy
import difflib
import math
import re
import sys
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

import numpy as np
from tqdm import tqdm

from hybrid_systems.config import Scenario
from hybrid_systems.errors import ScenarioError
from hybrid_systems.scenario import dump_scenario, load_scenario
from hybrid_systems.sweep.results import code_version, content_hash, file_digest
from hybrid_systems.sweep.spec import (Axis, Pair, RandomDesign, SweepPointError,
                                       SweepSpecError, Tagged, Zip, dump_tagged_yaml,
                                       factor_paths, parse_path, read_tagged_yaml)
from hybrid_systems.tagged_yaml import schema_fields
from hybrid_systems.part_registry import kind_of

__all__ = [
    "FieldRef",
    "SweepPoint",
    "ResolvedSweep",
    "SweepPoints",
    "PointGrid",
    "MAX_POINTS",
    "sample_indices",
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
        # lazy: sweep.sampling loads scipy.stats (0.7-1.2 s), for sampled designs only
        from hybrid_systems.sweep.sampling import random_rows
        return [(row, {}) for row in random_rows(factor)]
    raise TypeError(f"unknown factor {factor!r}")


class PointGrid(collections.abc.Sequence):
    """The full factorial of the factors, point by point, without listing it.

    ``grid[i]`` is point i's (assignments, columns): ``assignments`` maps
    dotted paths to values, ``columns`` the result-table values (assignments
    plus pair ratios), in factor order. Point i is decoded from i in the
    mixed radix of the factors' sizes (the first factor varies slowest, as
    ``itertools.product``), so a grid of 10^6 points costs the memory of its
    factors, not of its points.
    """

    def __init__(self, factors):
        self._rows = [_factor_rows(f) for f in factors]
        self._sizes = [len(r) for r in self._rows]
        self._count = math.prod(self._sizes)

    def __len__(self):
        return self._count

    @property
    def sizes(self):
        """The number of rows of each factor, in factor order."""
        return tuple(self._sizes)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(self._count))]
        if index < 0:
            index += self._count
        if not 0 <= index < self._count:
            raise IndexError(f"point {index} of a grid of {self._count}")
        picks = []
        for size in reversed(self._sizes):
            index, k = divmod(index, size)
            picks.append(k)
        assignments, columns = {}, {}
        for rows, k in zip(self._rows, reversed(picks)):
            assign, extra = rows[k]
            assignments.update(assign)
            columns.update(assign)
            columns.update(extra)
        return assignments, columns

    def corners(self):
        """Indices of the grid's extremes: all first, all last, and each factor at its
        last row with the others at their first (a sample that sees every factor's ends)."""
        out = {0, self._count - 1}
        stride = self._count
        for size in self._sizes:
            stride //= size
            out.add((size - 1) * stride)
        return sorted(out)


def expand_factors(factors):
    """The full factorial of the factors (first varies slowest), as a list.

    Returns a list of (assignments, columns) (see :class:`PointGrid`, which
    gives the same points one at a time).
    """
    return list(PointGrid(factors))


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


class _Resolver:
    """Point values to a whole, validated scenario (what :class:`SweepPoints` calls)."""

    def __init__(self, spec, fixed, name, scenario_dir, refs, base_plain, version):
        self.spec, self.fixed, self.name = spec, fixed, name
        self.scenario_dir, self.refs, self.base_plain = scenario_dir, refs, base_plain
        self.version = version
        self.digests = {}
        # Lengths of list fields that are null in the base scenario, learnt from
        # the validator ("must have 7 entries") when a scalar was given for them.
        self.lengths = {}

    def __call__(self, index, assignments, columns):
        """(SweepPoint, None) or (None, [(index, field, message, value), ...])."""
        for attempt in range(2):
            tree = merge_overrides(self.fixed, override_tree(assignments, self.refs,
                                                             self.base_plain, self.lengths))
            text = dump_tagged_yaml(tree) if tree else ""
            try:
                scenario, _, _ = load_scenario(self.spec.base_file, self.name,
                                               scenario_text=text or None)
                error = None
                break
            except ScenarioError as exc:
                error = exc
                if attempt or not _learn_lengths(exc, assignments, self.refs, self.lengths):
                    break
        if error is not None:
            return None, [(index, problem.path, problem.message,
                           _value_for(problem.path, assignments)[1])
                          for problem in error.problems]
        resolved = dump_scenario(scenario, self.name)
        extra = ""
        found = kind_of(scenario.environment).environment_file(scenario.environment,
                                                                self.scenario_dir)
        if found is not None:
            if found not in self.digests:
                self.digests[found] = file_digest(found)
            extra = self.digests[found]
        return SweepPoint(index=index, values=columns, scenario_text=text,
                          resolved_text=resolved,
                          content_hash=content_hash(resolved, self.name, self.version,
                                                    extra)), None


def _point_error(sweep_name, bad):
    return SweepPointError(sweep_name=sweep_name, problems=[(i, f, m) for i, f, m, _ in bad],
                           values={(i, f): v for i, f, _, v in bad})


class SweepPoints(collections.abc.Sequence):
    """The points of a resolved sweep, each resolved and validated when first asked for.

    ``points[i]`` is a :class:`SweepPoint` (raises :class:`SweepPointError`
    for an invalid point). The points validated up front are kept
    (``resolve_sweep`` keeps every point of a sweep of at most
    :data:`MAX_POINTS`); a larger sweep keeps no resolved scenario, only each
    asked-for point's table values and content hash (:meth:`row`).
    """

    def __init__(self, grid, resolver, sweep_name):
        self._grid, self._resolver, self._sweep_name = grid, resolver, sweep_name
        self._kept = {}
        self._rows = {}

    def __len__(self):
        return len(self._grid)

    def resolve(self, index, *, keep=False):
        """(SweepPoint, None) or (None, problems) for point ``index``; never raises for a bad point."""
        if index < 0:
            index += len(self)
        point = self._kept.get(index)
        if point is not None:
            return point, None
        assignments, columns = self._grid[index]
        point, bad = self._resolver(index, assignments, columns)
        if point is not None:
            self._rows[index] = (point.values, point.content_hash)
            if keep:
                self._kept[index] = point
        return point, bad

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        point, bad = self.resolve(index)
        if point is None:
            raise _point_error(self._sweep_name, bad)
        return point

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def values(self, index):
        """Point ``index``'s table values (the varied fields), without resolving it."""
        return self._grid[index][1]

    def row(self, index):
        """(values, content_hash) of point ``index`` (resolved once, then remembered;
        content_hash None for an invalid point)."""
        if index not in self._rows:
            point, _ = self.resolve(index)
            if point is None:
                return self.values(index), None
        return self._rows[index]


@dataclass(frozen=True)
class ResolvedSweep:
    """A sweep whose points are resolved and valid (all of them, or a sample: ``validated``)."""

    spec: object
    scenario_name: str
    scenario_dir: Path
    code_version: str
    # A SweepPoints sequence (or any sequence of SweepPoint by index).
    points: object
    # Column names of the varied values, in factor order.
    value_columns: tuple
    # "all": every point was validated before anything runs; "sample": only
    # ``sample`` was (a dry run, or a sweep above MAX_POINTS run with
    # allow_large: the other points are validated as they run).
    validated: str = "all"
    sample: tuple = ()


#: A sweep of more points than this is refused unless allowed (``allow_large``,
#: ``hybrid-sim sweep --allow-large-sweep``): a full validation alone would take
#: about 0.02 s a point, and a mistyped range (num: 1000 on three axes) should not
#: start a 10^9-point run.
MAX_POINTS = 10_000
#: Points validated in a sample: the grid's corners (every factor at its ends)
#: and evenly spaced points, up to this many in all.
SAMPLE_POINTS = 24


def sample_indices(grid, count=SAMPLE_POINTS):
    """Point indices of a validation sample: the grid's corners and evenly spaced points."""
    picks = set(grid.corners()[:count])
    n = len(grid)
    spread = max(count - len(picks), 0)
    for k in range(spread):
        picks.add(round(k * (n - 1) / max(spread - 1, 1)))
    return tuple(sorted(picks))


def _prepare(spec, scenario_text):
    """The resolver of a sweep's points (base scenario and paths checked)."""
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
    return _Resolver(spec, fixed, name, scenario_dir, refs, base_plain, code_version())


def resolve_sweep(spec, *, scenario_text: "Optional[str]" = None, sample_only: "bool" = False,
                  allow_large: "bool" = False, max_points: "int" = MAX_POINTS,
                  progress: "bool" = False) -> "ResolvedSweep":
    """The points of ``spec``, resolved to whole scenarios and validated; runs nothing.

    ``scenario_text`` adds overrides on top of the sweep's ``overrides`` (as
    ``--scenario_text`` does for a run). Every point is validated (with a
    progress bar on stderr when ``progress``) unless ``sample_only`` (a dry
    run) or the sweep holds more than ``max_points`` points: then only a
    sample (:func:`sample_indices`) is, and the others are validated as they
    run; such a sweep is refused without ``allow_large`` (a dry run needs
    none). Raises SweepSpecError for a bad path, base scenario or size, and
    SweepPointError listing every bad point validated.
    """
    resolver = _prepare(spec, scenario_text)
    grid = PointGrid(spec.factors)
    count = len(grid)
    large = count > max_points
    if large and not (allow_large or sample_only):
        raise SweepSpecError(filename=spec.filename, sweep_name=spec.name, problems=[(
            "factors", f"{count:,} points exceed the limit of {max_points:,} a sweep runs "
                       f"without asking; check the sizes of the factors "
                       f"({' x '.join(str(s) for s in grid.sizes)}), see the count, a "
                       f"validated sample and the estimated time with --dry-run, and run it "
                       f"with --allow-large-sweep (its points are then validated as they run)")])
    points = SweepPoints(grid, resolver, spec.name)
    indices = sample_indices(grid) if (large or sample_only) else range(count)
    bad = []
    for index in tqdm(indices, desc=f"validating {spec.name}", unit="pt", file=sys.stderr,
                      disable=not progress or len(indices) < 50, dynamic_ncols=True):
        point, problems = points.resolve(index, keep=True)
        if point is None:
            bad.extend(problems)
    if bad:
        raise _point_error(spec.name, bad)
    value_columns = tuple(grid[0][1]) if count else ()
    validated = "sample" if (large or sample_only) else "all"
    return ResolvedSweep(spec=spec, scenario_name=resolver.name,
                         scenario_dir=Path(resolver.scenario_dir),
                         code_version=resolver.version, points=points,
                         value_columns=value_columns, validated=validated,
                         sample=tuple(indices) if validated == "sample" else ())
