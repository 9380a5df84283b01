"""Field rules with dotted paths: the checker every part's ``validate`` hook writes to.

``FieldChecker`` collects :class:`~hybrid_systems.errors.Problem` s (every
problem at once, never the first only). ``checker.at("environment")`` is the
same checker with a path prefix: a part kind names its own fields
(``c.number("stiffness_N_per_m", ...)``) and the problem reads
``environment.stiffness_N_per_m``.
"""

import difflib
import math

import numpy as np

from hybrid_systems.errors import Problem

__all__ = ["FieldChecker"]


class FieldChecker:
    """Collects problems; one method per kind of rule (number, vector, choice, unit vector)."""

    def __init__(self, problems=None, prefix=""):
        self.problems = [] if problems is None else problems
        self.prefix = prefix

    def at(self, prefix: str) -> "FieldChecker":
        """The same problem list, with ``prefix.`` put before every path."""
        return FieldChecker(self.problems, self._path(prefix))

    def root(self) -> "FieldChecker":
        """The same problem list, paths from the scenario's root."""
        return FieldChecker(self.problems, "")

    def _path(self, path):
        if not self.prefix:
            return path
        if not path:
            return self.prefix
        return f"{self.prefix}{'' if path.startswith('[') else '.'}{path}"

    def add(self, path, message):
        self.problems.append(Problem(self._path(path), message))

    def number(self, path, value, *, low=None, high=None, low_open=False, high_open=False,
               allow_none=False):
        if value is None:
            if not allow_none:
                self.add(path, "must be given")
            return
        if not math.isfinite(value):
            self.add(path, f"must be finite (got {value!r})")
            return
        if low is not None and (value < low or (low_open and value == low)):
            self.add(path, f"must be {'>' if low_open else '>='} {low:g} (got {value!r})")
        if high is not None and (value > high or (high_open and value == high)):
            self.add(path, f"must be {'<' if high_open else '<='} {high:g} (got {value!r})")

    def vector(self, path, values, *, length=None, allow_none=False, **kw):
        if values is None:
            if not allow_none:
                self.add(path, "must be given")
            return
        if length is not None and len(values) != length:
            self.add(path, f"must have {length} entries (got {len(values)}: {list(values)!r})")
        for i, v in enumerate(values):
            self.number(f"{path}[{i}]", v, **kw)

    def choice(self, path, value, allowed):
        if value not in allowed:
            hint = difflib.get_close_matches(str(value), list(allowed), n=1)
            extra = f" (did you mean '{hint[0]}'?)" if hint else ""
            self.add(path, f"unknown value {value!r}{extra}; allowed: {list(allowed)}")

    def unit_vector(self, path, values):
        self.vector(path, values, length=3)
        if len(values) == 3 and all(math.isfinite(v) for v in values):
            if np.linalg.norm(values) < 1e-9:
                self.add(path, f"must be a non-zero direction (got {list(values)!r})")
