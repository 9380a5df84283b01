"""FMUs read and checked without running them, and without Drake.

Any FMI 2.0 or 3.0 FMU archive, through fmpy's model-description reader;
nothing here instantiates or steps an FMU:

- :class:`FmuDescription` opens an archive and checks it (a zip, the model
  description parses, FMI 2.0/3.0, Co-Simulation, a binary for this
  platform, variables by name, causality, type and unit);
- :func:`fmu_parameters`, :func:`fmu_stiffness` read parameters from the model
  description; :func:`check_fmu_environment` validates a scenario's
  ``FmuEnvironment`` config against the FMU it names, with the checks of a run
  but nothing instantiated or stepped;
- the exceptions :class:`FmuError` and its subclasses.

Running an FMU (:class:`~hybrid_systems.environments.fmi_instance.FmuInstance`)
is :mod:`hybrid_systems.environments.fmi_instance`, which re-exports these
names. This module does not import pydrake.
"""

import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

from hybrid_systems.errors import ConfigError, HybridSystemsError, SimulationError
from xml.etree import ElementTree
from hybrid_systems.paths import FmuPathError, resolve_fmu_path

__all__ = [
    "FmuError",
    "FmuLoadError",
    "FmuVariableError",
    "FmuUnitError",
    "FmuStepError",
    "FmuStateError",
    "FmuParameterInfo",
    "FmuDescription",
    "PARAMETER_CAUSALITIES",
    "DEFAULT_STIFFNESS_PARAMETERS",
    "default_stiffness_parameters",
    "fmu_parameters",
    "fmu_stiffness",
    "check_fmu_environment",
    "fmu_path_problem",
    "import_fmpy",
]

_REAL_TYPES = {2: ("Real",), 3: ("Float64",)}
_INTEGER_TYPES = {"Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
                  "UInt64", "Enumeration"}


# --------------------------------------------------------------------------
# errors


class FmuError(HybridSystemsError, RuntimeError):
    """An FMU could not be loaded, configured or stepped.

    Attributes ``fmu`` (file or model name), ``variable``, ``call`` (the FMI
    function) and ``time_s`` are set when they apply.
    """

    def __init__(self, message, *, fmu=None, variable=None, call=None, time_s=None):
        self.fmu = fmu
        self.variable = variable
        self.call = call
        self.time_s = time_s
        parts = []
        if fmu is not None:
            parts.append(f"FMU {fmu}: ")
        if call is not None:
            parts.append(f"{call}: ")
        parts.append(message)
        if time_s is not None:
            parts.append(f" (at t = {time_s:.6g} s)")
        RuntimeError.__init__(self, "".join(parts))


class FmuLoadError(FmuError):
    """The file is missing or not an FMU, has no CoSimulation interface or no
    binary for this platform, or could not be instantiated."""


class FmuVariableError(FmuError):
    """A variable name is unknown or has the wrong causality or type."""


class FmuUnitError(FmuError):
    """A parameter's unit differs from the unit the model description declares."""


class FmuStepError(FmuError, SimulationError):
    """An FMI call returned an error status during the simulation; ``time_s``
    is the communication point at which it failed."""


class FmuStateError(FmuError):
    """The FMU state that belongs to a Context cannot be restored."""


# --------------------------------------------------------------------------
# checking without running


def import_fmpy():
    """fmpy (with its ``fmi2`` and ``fmi3`` modules): the one import of it for this
    package's FMU code (fmi_description, fmi_instance)."""
    # lazy: fmpy takes 0.13-0.25 s to import; a scenario without an FMU never needs it
    import fmpy
    return fmpy


def _binary_folder(fmi_major):
    fmpy = import_fmpy()
    return fmpy.platform if fmi_major == 2 else fmpy.platform_tuple


def _variable_unit(variable):
    if variable.unit:
        return variable.unit
    if variable.declaredType is not None and variable.declaredType.unit:
        return variable.declaredType.unit
    return ""


#: Causalities of the variables :func:`fmu_parameters` reports.
PARAMETER_CAUSALITIES = ("parameter", "calculatedParameter", "structuralParameter")


@dataclass(frozen=True)
class FmuParameterInfo:
    """A parameter as the FMU's model description declares it.

    ``start`` is a float for numeric types (None without a start value),
    ``unit`` the variable's unit or its declared type's ("" for none).
    """

    name: str
    start: object
    unit: str
    causality: str
    variability: str
    description: str
    type: str = "Real"


def _start_value(variable):
    start = variable.start
    if start is None:
        return None
    if variable.type in ("Boolean",):
        return start if isinstance(start, bool) else str(start).strip().lower() in ("true", "1")
    if variable.type in ("String", "Binary", "Clock"):
        return start
    try:
        return float(start)
    except (TypeError, ValueError):  # an array start value: leave it as written
        return start


class FmuDescription:
    """The model description of an FMU archive, checked; nothing is instantiated.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` archive.

    Raises
    ------
    FmuLoadError
        The file is missing or not a zip archive, its modelDescription.xml
        does not parse, or its FMI version is not 2.0 or 3.0.

    :meth:`check_runnable` adds the checks a run needs (Co-Simulation, a
    binary for this platform); :meth:`real_variable` and
    :meth:`check_parameters` check names, causalities, types and units.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.name = self.path.name
        if not self.path.exists():
            raise FmuLoadError(f"file not found: {self.path}", fmu=self.name)
        if not self.path.is_file() or not zipfile.is_zipfile(self.path):
            raise FmuLoadError(f"{self.path} is not an FMU (not a zip archive)", fmu=self.name)

        try:
            with zipfile.ZipFile(self.path) as archive:
                root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        except KeyError:
            raise FmuLoadError("the archive has no modelDescription.xml", fmu=self.name) from None
        except (ElementTree.ParseError, zipfile.BadZipFile, OSError) as exc:
            raise FmuLoadError(f"cannot read modelDescription.xml: {exc}", fmu=self.name) from exc
        declared = root.get("fmiVersion") or ""
        if not declared.startswith(("2.", "3.")):
            raise FmuLoadError(f"FMI version {declared!r} is not supported; expected 2.0 or 3.0",
                               fmu=self.name)
        try:
            md = import_fmpy().read_model_description(str(self.path), validate=False)
        except Exception as exc:  # fmpy raises plain Exceptions for malformed files
            raise FmuLoadError(f"cannot read modelDescription.xml: {exc}", fmu=self.name) from exc
        self.model_description = md
        version = md.fmiVersion or ""
        if version.startswith("2."):
            self.fmi_major = 2
        elif version.startswith("3."):
            self.fmi_major = 3
        else:
            raise FmuLoadError(f"FMI version {version!r} is not supported; expected 2.0 or 3.0",
                               fmu=self.name)
        self.name = f"{self.path.name} ({md.modelName})"
        self.model_name = md.modelName
        self.variables = {v.name: v for v in md.modelVariables}
        cs = md.coSimulation
        self.model_identifier = cs.modelIdentifier if cs is not None else None
        self.can_get_and_set_state = bool(cs.canGetAndSetFMUstate) if cs is not None else False

    def check_runnable(self):
        """Raises FmuLoadError unless the FMU has a CoSimulation interface and a
        binary for this platform."""
        md = self.model_description
        if md.coSimulation is None:
            kinds = [k for k, v in (("ModelExchange", md.modelExchange),
                                    ("ScheduledExecution", getattr(md, "scheduledExecution", None)))
                     if v is not None]
            raise FmuLoadError(f"has no CoSimulation interface (it provides {kinds or 'none'}); "
                               "only Co-Simulation FMUs can be used", fmu=self.name)
        folder = _binary_folder(self.fmi_major)
        binary = (f"binaries/{folder}/{self.model_identifier}"
                  f"{import_fmpy().sharedLibraryExtension}")
        with zipfile.ZipFile(self.path) as archive:
            names = archive.namelist()
        if binary not in names:
            present = sorted({n.split("/")[1] for n in names
                              if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]})
            raise FmuLoadError(f"no binary for this platform: {binary} is missing "
                               f"(binaries for: {present or 'none'})", fmu=self.name)

    def names(self, causality):
        """Sorted names of the variables of one causality."""
        return sorted(v.name for v in self.model_description.modelVariables
                      if v.causality == causality)

    def real_variable(self, name, causality):
        """The scalar Real (FMI 3: Float64) variable ``name`` of this causality,
        else FmuVariableError listing the valid names."""
        variable = self.variables.get(name)
        if variable is None or variable.causality != causality:
            valid = self.names(causality)
            what = "unknown" if variable is None else f"has causality '{variable.causality}'"
            raise FmuVariableError(f"{causality} variable '{name}' {what}; the FMU's "
                                   f"{causality}s are {valid}", fmu=self.name, variable=name)
        if variable.type not in _REAL_TYPES[self.fmi_major]:
            raise FmuVariableError(f"variable '{name}' has type {variable.type}; expected "
                                   f"{_REAL_TYPES[self.fmi_major][0]}", fmu=self.name,
                                   variable=name)
        if variable.dimensions:
            raise FmuVariableError(f"variable '{name}' is an array; only scalars are supported",
                                   fmu=self.name, variable=name)
        return variable

    def parameter_problems(self, parameters):
        """Every problem of the parameter settings, as (index, kind, message) with
        kind "type", "unknown", "unit" or "value"; empty if all can be set."""
        valid = self.names("parameter")
        problems = []
        for i, p in enumerate(parameters):
            if not all(hasattr(p, a) for a in ("name", "value", "unit")):
                problems.append((i, "type", f"expected an FmuParameter (name, value, unit); "
                                            f"got {type(p).__name__}"))
                continue
            variable = self.variables.get(p.name)
            if variable is None or variable.causality != "parameter":
                what = ("unknown" if variable is None
                        else f"has causality '{variable.causality}'")
                problems.append((i, "unknown", f"parameter '{p.name}' {what}; valid "
                                               f"parameters: {valid}"))
                continue
            if variable.variability == "constant":
                problems.append((i, "unknown", f"parameter '{p.name}' is a constant and "
                                               f"cannot be set; valid parameters: {valid}"))
                continue
            declared = _variable_unit(variable)
            if p.unit and p.unit != declared:
                problems.append((i, "unit", f"'{p.name}' given in '{p.unit}' but declared in "
                                            f"'{declared or '(no unit)'}'"))
            try:
                value = float(p.value)
            except (TypeError, ValueError):
                problems.append((i, "value", f"parameter '{p.name}' needs a number; got "
                                             f"{p.value!r}"))
                continue
            if variable.type in _INTEGER_TYPES and (not math.isfinite(value)
                                                    or value != int(value)):
                problems.append((i, "value", f"parameter '{p.name}' is {variable.type}; got "
                                             f"{p.value!r}"))
            elif variable.type not in _SETTABLE_TYPES:
                problems.append((i, "value", f"parameter '{p.name}' has type {variable.type}, "
                                             f"which cannot be set from a number"))
        return problems

    def check_parameters(self, parameters):
        """The (variable, value) pairs to set; raises on the first kind of problem
        found (all unknown names together, then all unit mismatches)."""
        problems = self.parameter_problems(parameters)
        for i, kind, message in problems:
            if kind == "type":
                raise ConfigError(message, field=f"parameters[{i}]")
        unknown = [parameters[i].name for i, kind, _ in problems if kind == "unknown"]
        if unknown:
            raise FmuVariableError(f"unknown parameter(s) {unknown}; valid parameters: "
                                   f"{self.names('parameter')}", fmu=self.name,
                                   variable=unknown[0])
        units = [m for _, kind, m in problems if kind == "unit"]
        if units:
            raise FmuUnitError("unit mismatch: " + "; ".join(units), fmu=self.name,
                               variable=units[0].split("'")[1])
        for i, kind, message in problems:
            raise FmuVariableError(message, fmu=self.name, variable=parameters[i].name)
        return [(self.variables[p.name], float(p.value)) for p in parameters]

    def parameters(self):
        """{name: FmuParameterInfo} of every parameter, in model-description order."""
        return {v.name: FmuParameterInfo(name=v.name, start=_start_value(v),
                                         unit=_variable_unit(v), causality=v.causality,
                                         variability=v.variability or "",
                                         description=v.description or "", type=v.type)
                for v in self.model_description.modelVariables
                if v.causality in PARAMETER_CAUSALITIES}

    def unit_to_si(self, unit):
        """(factor, offset, base-unit exponents) of a unit from the model
        description's UnitDefinitions; None if it is not defined there."""
        for u in self.model_description.unitDefinitions or ():
            if u.name == unit:
                base = u.baseUnit
                if base is None:
                    return None
                exponents = {k: int(getattr(base, k) or 0)
                             for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")}
                return float(base.factor or 1.0), float(base.offset or 0.0), exponents
        return None


_SETTABLE_TYPES = {"Real", "Float64", "Float32", "Boolean"} | _INTEGER_TYPES


def fmu_parameters(path):
    """The parameters an FMU declares, read from its model description.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` archive (only its modelDescription.xml is read).

    Returns
    -------
    dict[str, FmuParameterInfo]
        By name, in model-description order: every variable of causality
        parameter, calculatedParameter or structuralParameter, with its start
        value, unit, causality, variability and description.

    Raises
    ------
    FmuLoadError
        The file is missing, not a zip, or its model description does not parse.
    """
    return FmuDescription(path).parameters()


#: Stiffness parameters of the project's own FMUs, combined in series by
#: :func:`fmu_stiffness` (by model name).
DEFAULT_STIFFNESS_PARAMETERS = {
    "GuidedSpring": ("spring_stiffness", "contact_stiffness"),
    "SpringDamperWall": ("stiffness",),
}

_STIFFNESS_EXPONENTS = {"kg": 1, "s": -2}  # N/m = kg s^-2


def default_stiffness_parameters(path):
    """The stiffness parameters of one of the project's own FMUs (its model name
    is in :data:`DEFAULT_STIFFNESS_PARAMETERS` and it has those parameters), or
    None for any other FMU."""
    description = FmuDescription(path)
    names = DEFAULT_STIFFNESS_PARAMETERS.get(description.model_name)
    if names is None or not set(names) <= set(description.parameters()):
        return None
    return names


def _stiffness_in_N_per_m(description, info, value):
    """``value`` of parameter ``info`` in N/m; FmuUnitError if its unit is no stiffness."""
    if info.unit in ("", "N/m"):
        return value
    si = description.unit_to_si(info.unit)
    if si is None:
        raise FmuUnitError(f"stiffness parameter '{info.name}' has unit '{info.unit}', which "
                           "is not N/m and has no base-unit definition in the model "
                           "description", fmu=description.name, variable=info.name)
    factor, offset, exponents = si
    expected = {k: _STIFFNESS_EXPONENTS.get(k, 0) for k in exponents}
    if exponents != expected or offset != 0.0:
        raise FmuUnitError(f"stiffness parameter '{info.name}' has unit '{info.unit}' (base "
                           f"units {({k: e for k, e in exponents.items() if e})}, offset "
                           f"{offset:g}); a stiffness is kg s^-2 (N/m)",
                           fmu=description.name, variable=info.name)
    return factor * value


def fmu_stiffness(path, parameter_names, overrides=None):
    """The stiffness of several named stiffness parameters of an FMU in series, N/m.

    ``1 / k = sum_i 1 / k_i`` (computed pairwise, ``k_1 k_2 / (k_1 + k_2)``),
    with ``k_i`` the value in ``overrides`` (a
    mapping name -> value in the parameter's declared unit, e.g. the
    scenario's ``FmuParameter`` values) or else the FMU's start value. Our
    GuidedSpring FMU: ``spring_stiffness`` in series with ``contact_stiffness``.
    Units: "N/m", no unit (taken as N/m), or any unit the model description
    defines as kg s^-2 with a factor (e.g. N/mm, factor 1000).

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` archive.
    parameter_names : sequence of str
        At least one parameter name.
    overrides : mapping of str to float, optional
        Values that replace start values; names that are not in
        ``parameter_names`` are ignored.

    Returns
    -------
    float
        The series stiffness in N/m (0 if one of them is 0, inf if all are inf).

    Raises
    ------
    FmuVariableError
        A name is not a parameter of the FMU (the message lists the FMU's
        parameters), or it has no start value and no override.
    FmuUnitError
        A parameter's unit is not a stiffness.
    ConfigError
        ``parameter_names`` is empty or a string, or a value is negative or NaN.
    """
    if isinstance(parameter_names, str) or not list(parameter_names):
        raise ConfigError("must list at least one stiffness parameter name",
                          field="stiffness_parameters", value=parameter_names)
    overrides = dict(overrides or {})
    description = FmuDescription(path)
    infos = description.parameters()
    stiffnesses = []
    for name in parameter_names:
        info = infos.get(name)
        if info is None:
            raise FmuVariableError(f"stiffness parameter '{name}' is not a parameter of the FMU; "
                                   f"its parameters are {list(infos)}", fmu=description.name,
                                   variable=name)
        value = overrides.get(name, info.start)
        if value is None:
            raise FmuVariableError(f"stiffness parameter '{name}' has no start value; give "
                                   "it a value", fmu=description.name, variable=name)
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"stiffness parameter '{name}' needs a number",
                              field="stiffness_parameters", value=value) from None
        if not value >= 0.0:
            raise ConfigError(f"stiffness parameter '{name}' must be >= 0",
                              field="stiffness_parameters", value=value)
        stiffnesses.append(_stiffness_in_N_per_m(description, info, value))
    # Pairwise k = k k_i / (k + k_i): exact for one spring, and for two the same
    # floating-point result as the hand formula (1/(1/k + 1/k_i) differs in the last bit).
    total = stiffnesses[0]
    for k in stiffnesses[1:]:
        if total == 0.0 or k == 0.0:
            return 0.0
        if math.isinf(k):
            continue
        total = k if math.isinf(total) else total * k / (total + k)
    return total


def check_fmu_environment(config, scenario_dir=None, *, fmu_path=None):
    """Problems of an ``FmuEnvironment`` config against the FMU it names, without
    running it.

    The checks of a run (:class:`~hybrid_systems.environments.fmi_instance.FmuInstance`
    and the ``FmuEnvironment``
    system): the file resolves (:func:`hybrid_systems.paths.resolve_fmu_path`;
    our own FMUs are built into the cache if needed), is a zip whose model
    description parses, FMI 2.0 or 3.0, Co-Simulation, a binary for this
    platform; ``position_input``, ``velocity_input`` (unless "") and
    ``force_output`` exist with that causality as scalar Real/Float64;
    every ``parameters`` entry names a settable parameter, in its declared
    unit when a unit is given; the ``stiffness_parameters`` (if the config has
    them and they are not None) are parameters with a stiffness unit. Nothing
    is instantiated or stepped.

    Parameters
    ----------
    config : hybrid_systems.config.FmuEnvironment
    scenario_dir : str or Path, optional
        Folder of the scenario file (relative FMU paths start there).
    fmu_path : Path, optional
        The file ``config.fmu_path`` already resolved to (the FMU kind resolves it
        once per command, for this check, the coupling verdict and resolution);
        None: resolved here.

    Returns
    -------
    list of (str, str)
        (dotted field path, message) pairs, e.g.
        ``("environment.parameters[1].unit", "'spring_stiffness' given in 'N/mm' ...")``;
        empty if the FMU fits the config.
    """
    prefix = "environment"
    path = fmu_path
    if path is None:
        try:
            path = resolve_fmu_path(config.fmu_path, scenario_dir)
        except FmuPathError as exc:
            return [fmu_path_problem(exc, prefix)]
    try:
        description = FmuDescription(path)
        description.check_runnable()
    except FmuLoadError as exc:
        return [(f"{prefix}.fmu_path", str(exc))]

    problems = _variable_problems(description, config, prefix)
    parameters = list(config.parameters or ())
    field_of_kind = {"type": "", "unknown": ".name", "unit": ".unit", "value": ".value"}
    for i, kind, message in description.parameter_problems(parameters):
        problems.append((f"{prefix}.parameters[{i}]{field_of_kind[kind]}",
                         f"FMU {description.name}: {message}"))
    stiffness = getattr(config, "stiffness_parameters", None)
    if stiffness is not None:
        problems.extend(_stiffness_parameter_problems(
            description, path, stiffness, parameters, f"{prefix}.stiffness_parameters"))
    return problems


def fmu_path_problem(exc, prefix="environment"):
    """(dotted field path, message) of a :class:`~hybrid_systems.paths.FmuPathError`:
    at ``<prefix>.fmu_path``, the message without its own field prefix."""
    text = str(exc)
    head = f"{prefix}.fmu_path: "
    return (f"{prefix}.fmu_path", text[len(head):] if text.startswith(head) else text)


def _variable_problems(description, config, prefix):
    """The config's position, velocity (unless "") and force variables that the FMU
    lacks with that causality as a scalar Real/Float64."""
    problems = []
    variables = [("position_input", config.position_input, "input")]
    if config.velocity_input:
        variables.append(("velocity_input", config.velocity_input, "input"))
    variables.append(("force_output", config.force_output, "output"))
    for field, name, causality in variables:
        try:
            description.real_variable(name, causality)
        except FmuVariableError as exc:
            problems.append((f"{prefix}.{field}", str(exc)))
    return problems


def _stiffness_parameter_problems(description, path, stiffness, parameters, field):
    """The ``stiffness_parameters`` that are no parameters of the FMU or have no stiffness
    unit; when all are, whether the FMU's stiffness can be read with the overrides."""
    infos = description.parameters()
    if isinstance(stiffness, str) or not list(stiffness):
        return [(field, f"must list at least one parameter name (got {stiffness!r})")]
    problems = []
    for i, name in enumerate(stiffness):
        info = infos.get(name)
        if info is None:
            problems.append((f"{field}[{i}]", f"FMU {description.name}: '{name}' is not "
                                              f"a parameter; its parameters are "
                                              f"{list(infos)}"))
            continue
        try:
            _stiffness_in_N_per_m(description, info, 1.0)
        except FmuUnitError as exc:
            problems.append((f"{field}[{i}]", str(exc)))
    if not problems:
        overrides = {p.name: p.value for p in parameters if hasattr(p, "name")}
        try:
            fmu_stiffness(path, list(stiffness), overrides)
        except (FmuError, ConfigError) as exc:
            problems.append((field, str(exc)))
    return problems
