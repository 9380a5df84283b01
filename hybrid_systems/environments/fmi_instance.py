"""FMI instances without Drake: load and check an FMU, step it, save and restore its state.

Any FMI 2.0 or 3.0 Co-Simulation FMU, through fmpy:

- :class:`FmuDescription` opens an archive and checks it without running
  anything (a zip, the model description parses, FMI 2.0/3.0, Co-Simulation,
  a binary for this platform, variables by name, causality, type and unit);
- :class:`FmuInstance` instantiates and initializes it, and steps it through
  the raw FMI function pointers with value references looked up once and
  preallocated ctypes arrays (fmpy's convenience calls cost about twice as much
  per step); it saves, restores and frees FMU state snapshots;
- :func:`fmu_parameters`, :func:`fmu_stiffness` read parameters from the model
  description; :func:`check_fmu_environment` validates a scenario's
  ``FmuEnvironment`` config against the FMU it names, with the checks of a run
  but nothing instantiated or stepped;
- the exceptions :class:`FmuError` and its subclasses.

The Drake side (the ``FmuEnvironment`` LeafSystem) is
:mod:`hybrid_systems.environments.fmu`, which re-exports these names. This
module does not import pydrake.
"""

import contextlib
import ctypes
import math
import shutil
import tempfile
import zipfile
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from hybrid_systems.errors import ConfigError, DimensionError, HybridSystemsError, SimulationError

__all__ = [
    "FmuError",
    "FmuLoadError",
    "FmuVariableError",
    "FmuUnitError",
    "FmuStepError",
    "FmuStateError",
    "FmuParameterInfo",
    "FmuDescription",
    "FmuInstance",
    "DEFAULT_STIFFNESS_PARAMETERS",
    "default_stiffness_parameters",
    "fmu_parameters",
    "fmu_stiffness",
    "check_fmu_environment",
]

_FMI_OK, _FMI_WARNING, _FMI_DISCARD, _FMI_ERROR, _FMI_FATAL = range(5)
_STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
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


def _binary_folder(fmi_major):
    import fmpy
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
        from xml.etree import ElementTree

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
        from fmpy import read_model_description
        try:
            md = read_model_description(str(self.path), validate=False)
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
        import fmpy
        folder = _binary_folder(self.fmi_major)
        binary = f"binaries/{folder}/{self.model_identifier}{fmpy.sharedLibraryExtension}"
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


_SETTABLE_TYPES = {"Real", "Float64", "Float32", "Boolean"} | {
    "Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
    "Enumeration"}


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


def check_fmu_environment(config, scenario_dir=None):
    """Problems of an ``FmuEnvironment`` config against the FMU it names, without
    running it.

    The checks of a run (:class:`FmuInstance` and the ``FmuEnvironment``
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

    Returns
    -------
    list of (str, str)
        (dotted field path, message) pairs, e.g.
        ``("environment.parameters[1].unit", "'spring_stiffness' given in 'N/mm' ...")``;
        empty if the FMU fits the config.
    """
    from hybrid_systems.paths import FmuPathError, resolve_fmu_path

    prefix = "environment"
    problems = []
    try:
        path = resolve_fmu_path(config.fmu_path, scenario_dir)
    except FmuPathError as exc:
        text = str(exc)
        head = f"{prefix}.fmu_path: "
        return [(f"{prefix}.fmu_path", text[len(head):] if text.startswith(head) else text)]
    try:
        description = FmuDescription(path)
        description.check_runnable()
    except FmuLoadError as exc:
        return [(f"{prefix}.fmu_path", str(exc))]

    variables = [("position_input", config.position_input, "input")]
    if config.velocity_input:
        variables.append(("velocity_input", config.velocity_input, "input"))
    variables.append(("force_output", config.force_output, "output"))
    for field, name, causality in variables:
        try:
            description.real_variable(name, causality)
        except FmuVariableError as exc:
            problems.append((f"{prefix}.{field}", str(exc)))

    parameters = list(config.parameters or ())
    field_of_kind = {"type": "", "unknown": ".name", "unit": ".unit", "value": ".value"}
    for i, kind, message in description.parameter_problems(parameters):
        problems.append((f"{prefix}.parameters[{i}]{field_of_kind[kind]}",
                         f"FMU {description.name}: {message}"))

    stiffness = getattr(config, "stiffness_parameters", None)
    if stiffness is not None:
        field = f"{prefix}.stiffness_parameters"
        infos = description.parameters()
        if isinstance(stiffness, str) or not list(stiffness):
            problems.append((field, f"must list at least one parameter name (got {stiffness!r})"))
        else:
            found = True
            for i, name in enumerate(stiffness):
                info = infos.get(name)
                if info is None:
                    found = False
                    problems.append((f"{field}[{i}]", f"FMU {description.name}: '{name}' is not "
                                                      f"a parameter; its parameters are "
                                                      f"{list(infos)}"))
                    continue
                try:
                    _stiffness_in_N_per_m(description, info, 1.0)
                except FmuUnitError as exc:
                    found = False
                    problems.append((f"{field}[{i}]", str(exc)))
            if found:
                overrides = {p.name: p.value for p in parameters if hasattr(p, "name")}
                try:
                    fmu_stiffness(path, list(stiffness), overrides)
                except (FmuError, ConfigError) as exc:
                    problems.append((field, str(exc)))
    return problems


# --------------------------------------------------------------------------
# running


class FmuInstance:
    """One instantiated and initialized Co-Simulation FMU, stepped through raw calls.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` archive.
    parameters : sequence of FmuParameter
        Set by name before initialization; a non-empty ``unit`` must equal
        the variable's declared unit.
    inputs : sequence of str
        Real (FMI 3: Float64) inputs set by :meth:`step`, in this order.
    outputs : sequence of str or None
        Real outputs read after each step; None: all of them, in model
        description order.
    required_outputs : sequence of str
        Outputs that must exist (checked before anything is loaded).
    initial_inputs : sequence of float, optional
        Input values during initialization (default: the start values).
    start_time : float
        Communication point of initialization, s.
    instance_name : str, optional

    Notes
    -----
    ``fmpy``'s ``freeInstance`` also unloads the shared library, so an
    instance is never instantiated twice: re-initialization uses the FMI
    reset. :meth:`close` (idempotent; also the context manager's exit)
    frees every FMU state snapshot, the instance and the extracted files.
    """

    def __init__(self, path, *, parameters=(), inputs=(), outputs=None, required_outputs=(),
                 initial_inputs=None, start_time=0.0, instance_name=None):
        self._closed = True  # until instantiated: close() has nothing to do
        self._tmpdir = None
        self.path = Path(path)
        self.name = self.path.name
        description = FmuDescription(self.path)
        description.check_runnable()
        self.description = description
        self.model_description = description.model_description
        self.fmi_major = description.fmi_major
        self.name = description.name
        self.model_identifier = description.model_identifier
        self.can_get_and_set_state = description.can_get_and_set_state
        self._variables = description.variables
        self.input_names = tuple(inputs)
        self._input_vars = [self._real_variable(n, "input") for n in self.input_names]
        if outputs is None:
            self.output_names = tuple(
                v.name for v in self.model_description.modelVariables
                if v.causality == "output" and v.type in _REAL_TYPES[self.fmi_major])
        else:
            self.output_names = tuple(outputs)
        for name in required_outputs:
            self._real_variable(name, "output")
        self._output_vars = [self._real_variable(n, "output") for n in self.output_names]
        self._parameters = self._check_parameters(parameters)
        n_in, n_out = len(self._input_vars), len(self._output_vars)
        # Preallocated ctypes buffers of the raw calls.
        self._in_vr = (ctypes.c_uint32 * n_in)(*[v.valueReference for v in self._input_vars])
        self._out_vr = (ctypes.c_uint32 * n_out)(*[v.valueReference for v in self._output_vars])
        self.input_values = (ctypes.c_double * n_in)()
        self.output_values = (ctypes.c_double * n_out)()
        self._n_in, self._n_out = n_in, n_out
        if initial_inputs is None:
            initial_inputs = [float(v.start) if v.start is not None else 0.0
                              for v in self._input_vars]
        if len(initial_inputs) != n_in:
            raise DimensionError(f"initial_inputs must have {n_in} values "
                                 f"({list(self.input_names)}); got {len(initial_inputs)}")
        self._initial_inputs = [float(x) for x in initial_inputs]
        self.log_messages = deque(maxlen=50)
        self._states = []  # every FMU state handle we own (freed on close)
        self._instantiate(instance_name)
        try:
            self.initialize(start_time)
        except Exception:
            self.close()
            raise

    # ---- checks (FmuDescription's) ---------------------------------------

    def _real_variable(self, name, causality):
        return self.description.real_variable(name, causality)

    def _check_parameters(self, parameters):
        return self.description.check_parameters(parameters)

    # ---- instantiation --------------------------------------------------

    def _log(self, *args):
        # FMI 2: (env, instanceName, status, category, message);
        # FMI 3: (env, status, category, message).
        status, category, message = args[-3:]
        text = message.decode("utf-8", "replace") if message else ""
        label = _STATUS_NAMES[status] if 0 <= status < len(_STATUS_NAMES) else str(status)
        self.log_messages.append(f"[{label}] {text}")

    def _instantiate(self, instance_name):
        import fmpy
        from fmpy import fmi2, fmi3
        self._tmpdir = Path(tempfile.mkdtemp(prefix="hs_fmu_"))
        try:
            fmpy.extract(str(self.path), self._tmpdir)
        except Exception as exc:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            raise FmuLoadError(f"cannot extract the archive: {exc}", fmu=self.name) from exc
        md = self.model_description
        kwargs = dict(guid=md.guid if self.fmi_major == 2 else md.instantiationToken,
                      unzipDirectory=str(self._tmpdir), modelIdentifier=self.model_identifier,
                      instanceName=instance_name or "hybrid_systems_environment")
        try:
            if self.fmi_major == 2:
                self._fmu = fmi2.FMU2Slave(**kwargs)
                self._callbacks = fmi2.fmi2CallbackFunctions()
                self._callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(self._log)
                self._callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
                self._callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
                self._fmu.instantiate(callbacks=self._callbacks)
            else:
                self._fmu = fmi3.FMU3Slave(**kwargs)
                self._fmu.instantiate(logMessage=self._log)
        except Exception as exc:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            raise FmuLoadError(f"cannot instantiate: {exc} {list(self.log_messages)}",
                               fmu=self.name, call="instantiate") from exc
        self._closed = False
        f = self._fmu._functions
        self._component = ctypes.c_void_p(self._fmu.component)
        if self.fmi_major == 2:
            self._raw_set = f["fmi2SetReal"]
            self._raw_get = f["fmi2GetReal"]
            self._raw_do_step = f["fmi2DoStep"]
            self._raw_get_state = f.get("fmi2GetFMUstate")
            self._raw_set_state = f.get("fmi2SetFMUstate")
            self._raw_free_state = f.get("fmi2FreeFMUstate")
            self._raw_terminate = f["fmi2Terminate"]
            self._raw_reset = f["fmi2Reset"]
            self._call_names = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")
        else:
            self._raw_set = f["fmi3SetFloat64"]
            self._raw_get = f["fmi3GetFloat64"]
            self._raw_do_step = f["fmi3DoStep"]
            self._raw_get_state = f.get("fmi3GetFMUState")
            self._raw_set_state = f.get("fmi3SetFMUState")
            self._raw_free_state = f.get("fmi3FreeFMUState")
            self._raw_terminate = f["fmi3Terminate"]
            self._raw_reset = f["fmi3Reset"]
            self._call_names = ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64")
            self._event_needed = ctypes.c_bool()
            self._terminate = ctypes.c_bool()
            self._early_return = ctypes.c_bool()
            self._last_time = ctypes.c_double()
            self._do_step_refs = (ctypes.byref(self._event_needed), ctypes.byref(self._terminate),
                                  ctypes.byref(self._early_return), ctypes.byref(self._last_time))
        self._needs_reset = False

    def _fail(self, call, status, *, time_s=None, error=FmuStepError):
        recent = "; ".join(list(self.log_messages)[-3:])
        label = _STATUS_NAMES[status] if 0 <= status < len(_STATUS_NAMES) else str(status)
        raise error(f"returned {label}" + (f": {recent}" if recent else ""), fmu=self.name,
                    call=call, time_s=time_s)

    def _set_parameters_and_initialize(self, start_time):
        fmu = self._fmu
        try:
            if self.fmi_major == 2:
                fmu.setupExperiment(startTime=start_time)
            for variable, value in self._parameters:
                self._set_start_value(variable, value)
            if self._n_in:
                values = (ctypes.c_double * self._n_in)(*self._initial_inputs)
                extra = (self._n_in,) if self.fmi_major == 3 else ()
                status = self._raw_set(self._component, self._in_vr, self._n_in, values, *extra)
                if status > _FMI_WARNING:
                    self._fail(self._call_names[0], status, error=FmuLoadError)
            if self.fmi_major == 2:
                fmu.enterInitializationMode()
            else:
                fmu.enterInitializationMode(startTime=start_time)
            fmu.exitInitializationMode()
        except FmuError:
            raise
        except Exception as exc:  # fmpy's FMICallException
            recent = "; ".join(list(self.log_messages)[-3:])
            raise FmuLoadError(f"initialization failed: {exc}" + (f": {recent}" if recent else ""),
                               fmu=self.name, call="initialize") from exc

    def _set_start_value(self, variable, value):
        fmu, vr = self._fmu, [variable.valueReference]
        t = variable.type
        if t in ("Real", "Float64"):
            (fmu.setReal if self.fmi_major == 2 else fmu.setFloat64)(vr, [value])
        elif t == "Float32":
            fmu.setFloat32(vr, [value])
        elif t == "Boolean":
            fmu.setBoolean(vr, [bool(value)])
        elif t in _INTEGER_TYPES:
            if self.fmi_major == 2:
                fmu.setInteger(vr, [int(value)])
            else:
                setter = "setInt32" if t == "Enumeration" else "set" + t
                getattr(fmu, setter)(vr, [int(value)])
        else:
            raise FmuVariableError(f"parameter '{variable.name}' has type {t}, which cannot be "
                                   "set from a number", fmu=self.name, variable=variable.name)

    def initialize(self, start_time):
        """(Re)initializes at ``start_time``: FMI reset if needed, parameters,
        initial inputs, initialization mode; then reads the outputs."""
        self._check_open()
        if self._needs_reset:
            status = self._raw_reset(self._component)
            if status > _FMI_WARNING:
                self._fail("reset", status, error=FmuStateError)
        self._needs_reset = True
        self._set_parameters_and_initialize(float(start_time))
        self.time = float(start_time)
        self.failed = False
        self.read_outputs()

    # ---- the fast path ----------------------------------------------------

    def read_outputs(self):
        """Reads the outputs into ``output_values`` (use only right after a
        step or initialization: FMI 2 forbids get after set without a step)."""
        if self._n_out:
            if self.fmi_major == 2:
                status = self._raw_get(self._component, self._out_vr, self._n_out,
                                       self.output_values)
            else:
                status = self._raw_get(self._component, self._out_vr, self._n_out,
                                       self.output_values, self._n_out)
            if status > _FMI_WARNING:
                self.failed = True
                self._fail(self._call_names[2], status, time_s=self.time)
        return self.output_values

    def step(self, h):
        """Sets ``input_values``, advances from ``self.time`` by ``h``, reads
        the outputs into ``output_values``; raises FmuStepError on an error
        status (``time_s`` = the communication point of the failed step)."""
        c, t = self._component, self.time
        if self.fmi_major == 2:
            if self._n_in:
                status = self._raw_set(c, self._in_vr, self._n_in, self.input_values)
                if status > _FMI_WARNING:
                    self.failed = True
                    self._fail(self._call_names[0], status, time_s=t)
            status = self._raw_do_step(c, t, h, 0)
            if status > _FMI_WARNING:
                self.failed = True
                self._fail(self._call_names[1], status, time_s=t)
            if self._n_out:
                status = self._raw_get(c, self._out_vr, self._n_out, self.output_values)
                if status > _FMI_WARNING:
                    self.failed = True
                    self._fail(self._call_names[2], status, time_s=t)
        else:
            if self._n_in:
                status = self._raw_set(c, self._in_vr, self._n_in, self.input_values, self._n_in)
                if status > _FMI_WARNING:
                    self.failed = True
                    self._fail(self._call_names[0], status, time_s=t)
            status = self._raw_do_step(c, t, h, False, *self._do_step_refs)
            if status > _FMI_WARNING:
                self.failed = True
                self._fail(self._call_names[1], status, time_s=t)
            if self._terminate.value or self._early_return.value:
                self.failed = True
                raise FmuStepError("the FMU asked to terminate or returned early (at "
                                   f"{self._last_time.value:.6g} s)", fmu=self.name,
                                   call=self._call_names[1], time_s=t)
            if self._n_out:
                status = self._raw_get(c, self._out_vr, self._n_out, self.output_values,
                                       self._n_out)
                if status > _FMI_WARNING:
                    self.failed = True
                    self._fail(self._call_names[2], status, time_s=t)
        self.time = t + h
        return self.output_values

    # ---- FMU states -------------------------------------------------------

    def get_state(self, handle=None):
        """Snapshot of the FMU state. Pass a handle from an earlier call to
        overwrite it in place (FMI allows the FMU to reuse its memory)."""
        self._check_open()
        if not self.can_get_and_set_state or self._raw_get_state is None:
            raise FmuStateError("the FMU cannot get and set its state (canGetAndSetFMUstate "
                                "is false)", fmu=self.name, call="getFMUstate")
        new = handle is None
        if new:
            handle = ctypes.c_void_p()
        status = self._raw_get_state(self._component, ctypes.byref(handle))
        if status > _FMI_WARNING:
            self._fail("getFMUstate", status, time_s=self.time, error=FmuStateError)
        if new:
            self._states.append(handle)
        return handle

    def set_state(self, handle, time_s):
        """Restores a snapshot taken at ``time_s``."""
        self._check_open()
        status = self._raw_set_state(self._component, handle)
        if status > _FMI_WARNING:
            self._fail("setFMUstate", status, time_s=time_s, error=FmuStateError)
        self.time = float(time_s)
        self.failed = False

    def free_state(self, handle):
        """Frees a snapshot from :meth:`get_state`."""
        if handle in self._states:
            self._states.remove(handle)
            if not self._closed and handle.value:
                self._raw_free_state(self._component, ctypes.byref(handle))

    # ---- clean-up ---------------------------------------------------------

    def _check_open(self):
        if self._closed:
            raise FmuStateError("the FMU instance is closed", fmu=self.name)

    @property
    def closed(self):
        return self._closed

    def close(self):
        """Frees every FMU state, terminates and frees the instance (which
        unloads the library) and deletes the extracted files. Idempotent."""
        if self._closed:
            if self._tmpdir is not None:
                shutil.rmtree(self._tmpdir, ignore_errors=True)
                self._tmpdir = None
            return
        self._closed = True
        for handle in self._states:
            if handle.value:
                self._raw_free_state(self._component, ctypes.byref(handle))
        self._states = []
        # Clean-up must not raise: statuses are ignored (the FMU may be in
        # its error state, where terminate is not allowed).
        with contextlib.suppress(Exception):
            self._raw_terminate(self._component)
        with contextlib.suppress(Exception):
            self._fmu.freeInstance()
        shutil.rmtree(self._tmpdir, ignore_errors=True)
        self._tmpdir = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        with contextlib.suppress(Exception):
            self.close()
