"""Typed exceptions of the project.

Each subclasses a built-in so callers can catch it broadly (``ValueError``,
``FileNotFoundError``, ``RuntimeError``); messages carry the bad value and
what was expected.
"""

from dataclasses import dataclass

__all__ = [
    "HybridSystemsError",
    "Problem",
    "ScenarioError",
    "ConfigError",
    "DimensionError",
    "ModelFileError",
    "ModelFileNotFoundError",
    "SimulationError",
    "BuildOrderError",
]


class HybridSystemsError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(HybridSystemsError, ValueError):
    """A configuration value is out of range, of the wrong kind or unknown.

    ``field`` is the dotted path of the offending field when known.
    """

    def __init__(self, message, *, field=None, value=None, allowed=None):
        self.field = field
        self.value = value
        self.allowed = allowed
        parts = []
        if field:
            parts.append(f"{field}: ")
        parts.append(message)
        if value is not None and "got" not in message:
            parts.append(f" (got {value!r})")
        if allowed is not None:
            parts.append(f"; allowed: {allowed}")
        super().__init__("".join(parts))


class DimensionError(HybridSystemsError, ValueError):
    """An array has the wrong shape; the message names it and the expected shape."""


class ModelFileError(HybridSystemsError, ValueError):
    """A model file is malformed or does not describe the expected robot."""


class ModelFileNotFoundError(ModelFileError, FileNotFoundError):
    """A model file does not exist (a ModelFileError and a FileNotFoundError)."""


class SimulationError(HybridSystemsError, RuntimeError):
    """A simulation stopped before its end; ``time_s`` says when."""

    def __init__(self, message, *, time_s=None):
        self.time_s = time_s
        super().__init__(message if time_s is None else f"{message} (at t = {time_s:.6g} s)")


class BuildOrderError(HybridSystemsError, RuntimeError):
    """A builder call came in the wrong order relative to another one.

    The message names the call that must come first, e.g. "ConfigureArmServos
    must be called before plant.Finalize()". ``required_first`` holds that
    call's name.
    """

    def __init__(self, message, *, required_first=None):
        self.required_first = required_first
        super().__init__(message)


@dataclass
class Problem:
    """One thing wrong with a scenario, at a dotted field path."""

    path: str
    message: str

    def __str__(self):
        return f"{self.path or '<scenario>'}: {self.message}"


class ScenarioError(ConfigError):
    """A scenario file could not be loaded or is invalid.

    ``problems`` lists every problem found, each with its dotted path.
    """

    def __init__(self, *, filename=None, scenario_name=None, problems):
        self.filename = str(filename) if filename is not None else None
        self.scenario_name = scenario_name
        self.problems = list(problems)
        where = self.filename or "<text>"
        if scenario_name:
            where += f" [scenario {scenario_name}]"
        count = len(self.problems)
        head = f"{where}: {count} problem{'s' if count != 1 else ''}"
        body = "\n".join(f"  {p}" for p in self.problems)
        first = self.problems[0] if self.problems else None
        ValueError.__init__(self, f"{head}\n{body}")
        self.field = first.path if first else None
        self.value = None
        self.allowed = None
