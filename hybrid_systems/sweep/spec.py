"""The sweep file: what is varied, over which values, on which base scenario.

A sweep file maps sweep names to sweeps (like a scenario file maps names to
scenarios); docs/sweeps.md has the format with examples. One sweep::

    fig5_stiffness:
      description: Fig. 5 over the plate stiffness and the force damping
      base: {file: fig5_designed.yaml, scenario: fig5_designed}
      overrides: {duration_s: 1.5}        # applied to every point
      factors:                            # full factorial; the first varies slowest
      - path: environment.stiffness_N_per_m
        log_range: {start: 300, stop: 3000, num: 4}
      - path: controller.damping_N_s_per_m[2]
        values: [40, 80]

A factor is one of

- an **axis**: ``path`` and one of ``values`` (a list), ``linear_range`` or
  ``log_range`` (``{start, stop, num}``, both ends included);
- a **zip**: ``zip: [axis, axis, ...]``, axes of equal length varied together;
- a **pair**: ``pair: {paths: [A, B], value: SOURCE, ratio: SOURCE}``: A gets
  v and B gets v * ratio, over every (v, ratio) of the two sources (an
  estimate and the truth: the gain design uses A, the plant B);
- a **random** design: ``random: {method, seed, samples, axes}`` with
  ``method`` ``latin_hypercube`` (scipy.stats.qmc) or ``monte_carlo`` and
  each axis ``{path, uniform | log_uniform: {low, high} | normal: {mean, std}}``.

A SOURCE is ``{values: [...]}``, ``{linear_range: {...}}`` or
``{log_range: {...}}``. Paths are dotted paths from the scenario root as the
validator prints them (``controller.damping_N_s_per_m[2]``).

Parsing is plain PyYAML (the overrides may carry scenario tags such as
``!FmuEnvironment``, kept as :class:`Tagged`); every problem is reported at
once with its dotted path in the sweep file, as a :class:`SweepSpecError`.
"""

import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import yaml

from hybrid_systems.errors import ConfigError
from hybrid_systems.tagged_yaml import Tagged, dump_tagged_yaml
from hybrid_systems.tagged_yaml import read_tagged_yaml as _read_tagged

__all__ = [
    "SweepError",
    "SweepSpecError",
    "SweepPointError",
    "Tagged",
    "Axis",
    "Zip",
    "Pair",
    "RandomAxis",
    "RandomDesign",
    "Factor",
    "SweepSpec",
    "RANDOM_METHODS",
    "DISTRIBUTIONS",
    "load_sweep",
    "list_sweeps",
    "parse_sweep",
    "parse_path",
    "read_tagged_yaml",
    "dump_tagged_yaml",
]

#: Random design methods.
RANDOM_METHODS = ("latin_hypercube", "monte_carlo")
#: Distributions of a random axis and their parameters.
DISTRIBUTIONS = {"uniform": ("low", "high"), "log_uniform": ("low", "high"),
                 "normal": ("mean", "std")}
_SOURCE_KEYS = ("values", "linear_range", "log_range")
_SWEEP_KEYS = ("description", "base", "overrides", "factors")


# ---------------------------------------------------------------------------
# Errors


class SweepError(ConfigError):
    """A sweep cannot be run as given (bad file, folder, options)."""


class SweepSpecError(SweepError):
    """A sweep file is invalid; ``problems`` lists (dotted path, message) pairs."""

    def __init__(self, *, filename, sweep_name=None, problems):
        self.filename = str(filename) if filename is not None else None
        self.sweep_name = sweep_name
        self.problems = list(problems)
        where = self.filename or "<text>"
        if sweep_name:
            where += f" [sweep {sweep_name}]"
        n = len(self.problems)
        body = "\n".join(f"  {p or '<sweep>'}: {m}" for p, m in self.problems)
        ValueError.__init__(self, f"{where}: {n} problem{'s' if n != 1 else ''}\n{body}")
        first = self.problems[0] if self.problems else (None, None)
        self.field, self.value, self.allowed = first[0], None, None


class SweepPointError(SweepError):
    """Points of a sweep resolve to invalid scenarios (found before any run).

    ``problems`` lists (point index, dotted scenario field, message); ``field``
    and ``value`` are those of the first problem (``value`` when the field is
    one the sweep varies), ``index`` its point.
    """

    def __init__(self, *, sweep_name, problems, values=None, max_listed=20):
        self.sweep_name = sweep_name
        self.problems = list(problems)
        count_points = len({i for i, _, _ in self.problems})
        lines = [f"  point {i}: {f or '<scenario>'}: {m}"
                 for i, f, m in self.problems[:max_listed]]
        if len(self.problems) > max_listed:
            lines.append(f"  ... and {len(self.problems) - max_listed} more")
        ValueError.__init__(
            self, f"sweep {sweep_name}: {count_points} invalid point"
            f"{'s' if count_points != 1 else ''} (nothing was run)\n" + "\n".join(lines))
        self.index, self.field, _ = self.problems[0]
        self.value = (values or {}).get((self.index, self.field))
        self.allowed = None


# ---------------------------------------------------------------------------
# YAML with scenario tags


def read_tagged_yaml(text):
    """Parses sweep YAML keeping ``!Tag`` mappings as :class:`Tagged` (a tag must
    mark a mapping): :func:`hybrid_systems.tagged_yaml.read_tagged_yaml`, strict."""
    return _read_tagged(text, strict=True)


# ---------------------------------------------------------------------------
# Paths

_PATH_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*$")
_TOKEN_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def parse_path(path):
    """Tokens of a dotted path: ``"a.b[2].c"`` -> ``("a", "b", 2, "c")``.

    Raises ValueError for text that is not such a path.
    """
    if not isinstance(path, str) or not _PATH_RE.match(path):
        raise ValueError(f"not a dotted field path: {path!r} (e.g. "
                         f"'environment.stiffness_N_per_m', 'controller.damping_N_s_per_m[2]')")
    return tuple(int(i) if i else name for name, i in _TOKEN_RE.findall(path))


# ---------------------------------------------------------------------------
# The spec


@dataclass(frozen=True)
class Axis:
    """One varied field and its values (already expanded from a range)."""

    path: str
    values: tuple
    # Where in the sweep file it was defined (for messages).
    where: str = ""


@dataclass(frozen=True)
class Zip:
    """Axes of equal length varied together."""

    axes: tuple
    where: str = ""


@dataclass(frozen=True)
class Pair:
    """paths[0] gets v, paths[1] gets v * ratio, for every (v, ratio)."""

    paths: tuple
    values: tuple
    ratios: tuple
    where: str = ""

    @property
    def ratio_column(self):
        """Column name of the ratio in the results table."""
        return f"{self.paths[1]} / {self.paths[0]}"


@dataclass(frozen=True)
class RandomAxis:
    """A randomly drawn field: its distribution and the distribution's parameters."""

    path: str
    distribution: str
    parameters: tuple
    where: str = ""


@dataclass(frozen=True)
class RandomDesign:
    """``samples`` points from ``method`` over independent axes, reproducible by ``seed``."""

    method: str
    seed: int
    samples: int
    axes: tuple
    where: str = ""


Factor = Union[Axis, Zip, Pair, RandomDesign]


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep: base scenario, fixed overrides, factors (full factorial)."""

    name: str
    filename: Path
    base_file: Path
    base_scenario: Optional[str]
    description: str = ""
    # The fixed overrides as YAML text (scenario_text), or "".
    overrides_text: str = ""
    factors: tuple = ()
    # The sweep's mapping as read from the file (for sweep_resolved.yaml).
    raw: Any = field(default=None, compare=False, repr=False)

    @property
    def paths(self):
        """Every varied dotted path, in factor order."""
        return [p for f in self.factors for p in factor_paths(f)]


def factor_paths(factor):
    """The dotted paths a factor varies."""
    if isinstance(factor, Axis):
        return [factor.path]
    if isinstance(factor, Zip):
        return [a.path for a in factor.axes]
    if isinstance(factor, Pair):
        return list(factor.paths)
    return [a.path for a in factor.axes]


# ---------------------------------------------------------------------------
# Parsing


class _Problems(list):
    def add(self, path, message):
        self.append((path, message))


def _number(node, where, problems, *, positive=False):
    if isinstance(node, bool) or not isinstance(node, (int, float)) or not math.isfinite(node):
        problems.add(where, f"expected a finite number, got {node!r}")
        return None
    if positive and node <= 0:
        problems.add(where, f"must be > 0 (got {node!r})")
        return None
    return float(node)


def _tidy(v):
    """Floats of a range rounded to 12 significant digits (0.3, not 0.30000000000000004)."""
    return float(f"{v:.12g}")


def _range(node, where, problems, *, log):
    kind = "log_range" if log else "linear_range"
    if not isinstance(node, dict):
        problems.add(where, f"expected a mapping {{start, stop, num}}, got {node!r}")
        return None
    unknown = sorted(set(node) - {"start", "stop", "num"})
    for key in unknown:
        problems.add(f"{where}.{key}", f"unknown key; {kind} takes start, stop, num")
    missing = [k for k in ("start", "stop", "num") if k not in node]
    for key in missing:
        problems.add(f"{where}.{key}", "must be given")
    if unknown or missing:
        return None
    start = _number(node["start"], f"{where}.start", problems, positive=log)
    stop = _number(node["stop"], f"{where}.stop", problems, positive=log)
    num = node["num"]
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        problems.add(f"{where}.num", f"must be an integer >= 1 (got {num!r})")
        return None
    if start is None or stop is None:
        return None
    grid = np.geomspace(start, stop, num) if log else np.linspace(start, stop, num)
    return tuple(_tidy(v) for v in grid)


def _source(node, where, problems, *, what):
    """Values of a ``values`` / ``linear_range`` / ``log_range`` entry of mapping ``node``."""
    present = [k for k in _SOURCE_KEYS if k in node]
    if len(present) != 1:
        problems.add(where, f"{what} needs exactly one of {list(_SOURCE_KEYS)} "
                            f"(got {present or 'none'})")
        return None
    key = present[0]
    if key == "values":
        values = node["values"]
        if not isinstance(values, list) or not values:
            problems.add(f"{where}.values", f"expected a non-empty list, got {values!r}")
            return None
        for i, v in enumerate(values):
            if isinstance(v, dict):
                problems.add(f"{where}.values[{i}]", "a value is a number, a string, a "
                             "boolean or a list (whole sub-configurations are set through "
                             "`overrides` or separate sweeps)")
        return tuple(values)
    return _range(node[key], f"{where}.{key}", problems, log=key == "log_range")


def _check_keys(node, where, allowed, problems, what):
    for key in node:
        if key not in allowed:
            hint = difflib.get_close_matches(str(key), allowed, n=1)
            extra = f" (did you mean '{hint[0]}'?)" if hint else ""
            problems.add(f"{where}.{key}" if where else str(key),
                         f"unknown key{extra}; {what} takes: {list(allowed)}")


def _path(node, where, problems):
    try:
        parse_path(node)
    except ValueError as exc:
        problems.add(where, str(exc))
        return None
    return node


def _axis(node, where, problems):
    if not isinstance(node, dict):
        problems.add(where, f"expected an axis mapping {{path, values | linear_range | "
                            f"log_range}}, got {node!r}")
        return None
    _check_keys(node, where, ["path", *_SOURCE_KEYS], problems, "an axis")
    path = _path(node.get("path"), f"{where}.path", problems)
    values = _source(node, where, problems, what="an axis")
    if path is None or values is None:
        return None
    return Axis(path=path, values=values, where=where)


def _pair(node, where, problems):
    if not isinstance(node, dict):
        problems.add(where, f"expected a mapping {{paths, value, ratio}}, got {node!r}")
        return None
    _check_keys(node, where, ["paths", "value", "ratio"], problems, "a pair")
    paths = node.get("paths")
    if not isinstance(paths, list) or len(paths) != 2:
        problems.add(f"{where}.paths", f"expected two dotted paths [A, B] (A gets v, B gets "
                                       f"v * ratio), got {paths!r}")
        paths = None
    else:
        paths = [_path(p, f"{where}.paths[{i}]", problems) for i, p in enumerate(paths)]
    parts = {}
    for key in ("value", "ratio"):
        sub = node.get(key)
        if not isinstance(sub, dict):
            problems.add(f"{where}.{key}", f"expected a mapping with one of "
                                           f"{list(_SOURCE_KEYS)}, got {sub!r}")
            continue
        _check_keys(sub, f"{where}.{key}", list(_SOURCE_KEYS), problems, f"a pair's {key}")
        values = _source(sub, f"{where}.{key}", problems, what=f"a pair's {key}")
        if values is not None:
            for i, v in enumerate(values):
                _number(v, f"{where}.{key}.values[{i}]", problems)
            parts[key] = values
    if paths is None or None in paths or len(parts) != 2:
        return None
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in
           parts["value"] + parts["ratio"]):
        return None
    return Pair(paths=tuple(paths), values=parts["value"], ratios=parts["ratio"], where=where)


def _random(node, where, problems):
    if not isinstance(node, dict):
        problems.add(where, f"expected a mapping {{method, seed, samples, axes}}, got {node!r}")
        return None
    _check_keys(node, where, ["method", "seed", "samples", "axes"], problems, "a random design")
    method = node.get("method", "latin_hypercube")
    ok = True
    if method not in RANDOM_METHODS:
        problems.add(f"{where}.method", f"unknown method {method!r}; allowed: "
                                        f"{list(RANDOM_METHODS)}")
        ok = False
    seed = node.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        problems.add(f"{where}.seed", f"must be an integer >= 0 (a random design is "
                                      f"reproducible by its seed; got {seed!r})")
        ok = False
    samples = node.get("samples")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        problems.add(f"{where}.samples", f"must be an integer >= 1 (got {samples!r})")
        ok = False
    axes_node = node.get("axes")
    if not isinstance(axes_node, list) or not axes_node:
        problems.add(f"{where}.axes", f"expected a non-empty list of axes, got {axes_node!r}")
        return None
    axes = []
    for i, a in enumerate(axes_node):
        w = f"{where}.axes[{i}]"
        if not isinstance(a, dict):
            problems.add(w, f"expected {{path, uniform | log_uniform | normal}}, got {a!r}")
            ok = False
            continue
        _check_keys(a, w, ["path", *DISTRIBUTIONS], problems, "a random axis")
        path = _path(a.get("path"), f"{w}.path", problems)
        kinds = [k for k in DISTRIBUTIONS if k in a]
        if len(kinds) != 1:
            problems.add(w, f"a random axis needs exactly one of {list(DISTRIBUTIONS)} "
                            f"(got {kinds or 'none'})")
            ok = False
            continue
        kind = kinds[0]
        params_node = a[kind]
        names = DISTRIBUTIONS[kind]
        if not isinstance(params_node, dict) or set(params_node) != set(names):
            problems.add(f"{w}.{kind}", f"expected {{{', '.join(names)}}}, got {params_node!r}")
            ok = False
            continue
        params = [_number(params_node[n], f"{w}.{kind}.{n}", problems,
                          positive=(kind == "log_uniform" or n == "std")) for n in names]
        if None in params or path is None:
            ok = False
            continue
        if kind != "normal" and params[1] <= params[0]:
            problems.add(f"{w}.{kind}.high", f"must be > low = {params[0]:g} "
                                             f"(got {params[1]:g})")
            ok = False
            continue
        axes.append(RandomAxis(path=path, distribution=kind, parameters=tuple(params), where=w))
    if not ok:
        return None
    return RandomDesign(method=method, seed=seed, samples=samples, axes=tuple(axes), where=where)


def _factor(node, where, problems):
    if isinstance(node, dict) and "zip" in node:
        _check_keys(node, where, ["zip"], problems, "a zip factor")
        items = node["zip"]
        if not isinstance(items, list) or len(items) < 2:
            problems.add(f"{where}.zip", f"expected a list of at least two axes, got {items!r}")
            return None
        axes = [_axis(a, f"{where}.zip[{i}]", problems) for i, a in enumerate(items)]
        if None in axes:
            return None
        lengths = [len(a.values) for a in axes]
        if len(set(lengths)) != 1:
            problems.add(f"{where}.zip", "zipped axes need the same number of values (got "
                         + ", ".join(f"{a.path}: {n}" for a, n in zip(axes, lengths)) + ")")
            return None
        return Zip(axes=tuple(axes), where=where)
    if isinstance(node, dict) and "pair" in node:
        _check_keys(node, where, ["pair"], problems, "a pair factor")
        return _pair(node["pair"], f"{where}.pair", problems)
    if isinstance(node, dict) and "random" in node:
        _check_keys(node, where, ["random"], problems, "a random factor")
        return _random(node["random"], f"{where}.random", problems)
    return _axis(node, where, problems)


def _overlap(a, b):
    ta, tb = parse_path(a), parse_path(b)
    n = min(len(ta), len(tb))
    return ta[:n] == tb[:n]


def parse_sweep(name, node, *, filename):
    """A :class:`SweepSpec` from the mapping of one sweep; raises SweepSpecError."""
    filename = Path(filename)
    problems = _Problems()
    if not isinstance(node, dict):
        raise SweepSpecError(filename=filename, sweep_name=name, problems=[
            ("", f"a sweep is a mapping with keys {list(_SWEEP_KEYS)}, got {node!r}")])
    _check_keys(node, "", list(_SWEEP_KEYS), problems, "a sweep")
    description = node.get("description", "")
    if not isinstance(description, str):
        problems.add("description", f"expected a string, got {description!r}")
    base = node.get("base")
    base_file = base_scenario = None
    if not isinstance(base, dict) or "file" not in base:
        problems.add("base", f"expected {{file: SCENARIO_FILE, scenario: NAME}} (the file "
                             f"relative to the sweep file), got {base!r}")
    else:
        _check_keys(base, "base", ["file", "scenario"], problems, "base")
        if not isinstance(base["file"], str):
            problems.add("base.file", f"expected a file name, got {base['file']!r}")
        else:
            base_file = (filename.parent / base["file"]).resolve()
            if not base_file.is_file():
                problems.add("base.file", f"scenario file not found: {base['file']!r} "
                                          f"(looked in {filename.parent})")
        base_scenario = base.get("scenario")
        if base_scenario is not None and not isinstance(base_scenario, str):
            problems.add("base.scenario", f"expected a scenario name, got {base_scenario!r}")
    overrides = node.get("overrides")
    overrides_text = ""
    if overrides is not None:
        if not isinstance(overrides, dict):
            problems.add("overrides", f"expected a mapping of scenario fields (like "
                                      f"--scenario_text), got {overrides!r}")
        elif overrides:
            overrides_text = dump_tagged_yaml(overrides)
    factors_node = node.get("factors")
    factors = []
    if not isinstance(factors_node, list) or not factors_node:
        problems.add("factors", f"expected a non-empty list of factors, got {factors_node!r}")
    else:
        for i, f in enumerate(factors_node):
            factor = _factor(f, f"factors[{i}]", problems)
            if factor is not None:
                factors.append(factor)
    seen = []
    for factor in factors:
        for p in factor_paths(factor):
            for q, w in seen:
                if _overlap(p, q):
                    problems.add(factor.where, f"path {p!r} is varied twice (also by {w}: "
                                               f"{q!r})")
            seen.append((p, factor.where))
    if problems:
        raise SweepSpecError(filename=filename, sweep_name=name, problems=problems)
    return SweepSpec(name=name, filename=filename.resolve(), base_file=base_file,
                     base_scenario=base_scenario, description=description,
                     overrides_text=overrides_text, factors=tuple(factors), raw=node)


def _read_file(filename):
    path = Path(filename)
    if not path.is_file():
        raise SweepSpecError(filename=filename, problems=[("", "file not found")])
    try:
        raw = read_tagged_yaml(path.read_text())
    except yaml.YAMLError as exc:
        raise SweepSpecError(filename=filename, problems=[("", f"not valid YAML: {exc}")])
    if not isinstance(raw, dict) or not raw:
        raise SweepSpecError(filename=filename, problems=[(
            "", "a sweep file is a mapping from sweep names to sweeps; found none")])
    return raw


def list_sweeps(filename):
    """Names and descriptions of the sweeps of a file, in file order."""
    raw = _read_file(filename)
    return [(str(k), v.get("description", "") if isinstance(v, dict) else "")
            for k, v in raw.items()]


def load_sweep(filename: "PathLike", sweep_name: "Optional[str]" = None) -> "SweepSpec":
    """Loads one sweep of a sweep file (``sweep_name`` may be omitted for a single one)."""
    raw = _read_file(filename)
    names = [str(k) for k in raw]
    if sweep_name is None:
        if len(names) != 1:
            raise SweepSpecError(filename=filename, problems=[(
                "", f"holds {len(names)} sweeps; choose one with --sweep: {names}")])
        sweep_name = names[0]
    if sweep_name not in raw:
        hint = difflib.get_close_matches(sweep_name, names, n=1)
        extra = f" (did you mean '{hint[0]}'?)" if hint else ""
        raise SweepSpecError(filename=filename, problems=[(
            "", f"no sweep named '{sweep_name}'{extra}; the file holds: {names}")])
    return parse_sweep(sweep_name, raw[sweep_name], filename=filename)
