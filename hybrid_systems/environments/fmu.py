"""Environments as FMUs: any FMI 2.0 or 3.0 Co-Simulation FMU, in a Drake diagram.

Two layers:

- :class:`FmuInstance` loads and checks an FMU with fmpy (model description,
  CoSimulation interface, binary for this platform, variable names, units),
  instantiates and initializes it, and steps it through the raw FMI function
  pointers with value references looked up once and preallocated ctypes
  arrays (fmpy's convenience calls cost about twice as much per step).
- :class:`FmuEnvironment`, a LeafSystem that maps the TCP's motion along an
  axis to the FMU's inputs and its force output to an
  ``ExternallyAppliedSpatialForce`` on the tool body at the TCP.

Coupling (explicit co-simulation, see docs/environments.md): at each
communication point ``t_k`` the TCP position and velocity of the plant at
``t_k`` are set, the FMU advances to ``t_k + h``, and the force it returns
(its output at ``t_k + h``) is held in state and applied by the plant over
``[t_k + h, t_k + 2h)``: the sampled plant's step is an unrestricted update
too, and Drake computes simultaneous updates from the same context, so the
plant's step at ``t_k`` applies the force of the previous communication step.

The FMU's internal state lives OUTSIDE the Drake Context, in the FMU
instance; see :class:`FmuEnvironment` for how it is tied to contexts.
"""

import contextlib
import ctypes
import shutil
import tempfile
import zipfile
from collections import deque
from pathlib import Path

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem

from hybrid_systems.arm import TCP_FRAME_NAME
from hybrid_systems.config import FmuEnvironment as FmuEnvironmentConfig
from hybrid_systems.config import FmuParameter
from hybrid_systems.errors import ConfigError, DimensionError, HybridSystemsError, SimulationError

__all__ = [
    "FmuError",
    "FmuLoadError",
    "FmuVariableError",
    "FmuUnitError",
    "FmuStepError",
    "FmuStateError",
    "FmuInstance",
    "FmuEnvironment",
    "TcpPointKinematics",
    "AddFmuEnvironment",
    "resolve_fmu_path",
    "REPO_ROOT",
]

#: The repository root (holds ``fmus/``).
REPO_ROOT = Path(__file__).resolve().parents[2]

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
# loading


def resolve_fmu_path(fmu_path, scenario_dir=None):
    """The FMU file a config names.

    An absolute path is taken as is. A relative one is looked up in the
    scenario's folder, then the repository root, then the repository's
    ``fmus/`` folder. The project's own FMUs (``fmus/<Model>_fmi<2|3>.fmu``)
    are (re)built on demand with ``hybrid_systems.fmu_build.ensure_fmus``.
    Returns a Path (which may not exist: the loader reports that).
    """
    path = Path(fmu_path)
    if path.is_absolute():
        candidates = [path]
    else:
        candidates = []
        if scenario_dir is not None:
            candidates.append(Path(scenario_dir) / path)
        candidates += [REPO_ROOT / path, REPO_ROOT / "fmus" / path]
    own_dir = (REPO_ROOT / "fmus").resolve()
    for candidate in candidates:
        if candidate.resolve().parent == own_dir and _is_own_fmu(candidate.name):
            from hybrid_systems.fmu_build import ensure_fmus
            ensure_fmus()
        if candidate.is_file():
            return candidate
    return candidates[0]


def _is_own_fmu(file_name):
    try:
        from hybrid_systems.fmu_build import FMI_VERSIONS, MODELS
    except ImportError:
        return False
    return any(file_name == f"{model}_fmi{version}.fmu"
               for model in MODELS for version in FMI_VERSIONS)


def _binary_folder(fmi_major):
    import fmpy
    return fmpy.platform if fmi_major == 2 else fmpy.platform_tuple


def _variable_unit(variable):
    if variable.unit:
        return variable.unit
    if variable.declaredType is not None and variable.declaredType.unit:
        return variable.declaredType.unit
    return ""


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
        self._check_archive()
        self._read_description()
        self._variables = {v.name: v for v in self.model_description.modelVariables}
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

    # ---- checks ---------------------------------------------------------

    def _check_archive(self):
        if not self.path.exists():
            raise FmuLoadError(f"file not found: {self.path}", fmu=self.name)
        if not self.path.is_file() or not zipfile.is_zipfile(self.path):
            raise FmuLoadError(f"{self.path} is not an FMU (not a zip archive)", fmu=self.name)

    def _read_description(self):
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
        if md.coSimulation is None:
            kinds = [k for k, v in (("ModelExchange", md.modelExchange),
                                    ("ScheduledExecution", getattr(md, "scheduledExecution", None)))
                     if v is not None]
            raise FmuLoadError(f"has no CoSimulation interface (it provides {kinds or 'none'}); "
                               "only Co-Simulation FMUs can be used", fmu=self.name)
        self.model_identifier = md.coSimulation.modelIdentifier
        self.can_get_and_set_state = bool(md.coSimulation.canGetAndSetFMUstate)
        folder = _binary_folder(self.fmi_major)
        import fmpy
        binary = f"binaries/{folder}/{self.model_identifier}{fmpy.sharedLibraryExtension}"
        with zipfile.ZipFile(self.path) as archive:
            names = archive.namelist()
        if binary not in names:
            present = sorted({n.split("/")[1] for n in names
                              if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]})
            raise FmuLoadError(f"no binary for this platform: {binary} is missing "
                               f"(binaries for: {present or 'none'})", fmu=self.name)

    def _real_variable(self, name, causality):
        variable = self._variables.get(name)
        if variable is None or variable.causality != causality:
            valid = sorted(v.name for v in self.model_description.modelVariables
                           if v.causality == causality)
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

    def _check_parameters(self, parameters):
        """Checks every parameter; reports all unknown names, then all unit problems."""
        valid = sorted(v.name for v in self.model_description.modelVariables
                       if v.causality == "parameter")
        unknown, units, checked = [], [], []
        for p in parameters:
            if not isinstance(p, FmuParameter):
                raise ConfigError("expected FmuParameter entries", field="parameters",
                                  value=type(p).__name__)
            variable = self._variables.get(p.name)
            if variable is None or variable.causality != "parameter":
                unknown.append(p.name)
                continue
            declared = _variable_unit(variable)
            if p.unit and p.unit != declared:
                units.append(f"'{p.name}' given in '{p.unit}' but declared in "
                             f"'{declared or '(no unit)'}'")
            if variable.variability == "constant":
                unknown.append(p.name)
                continue
            if variable.type in _INTEGER_TYPES and float(p.value) != int(p.value):
                raise FmuVariableError(f"parameter '{p.name}' is {variable.type}; got "
                                       f"{p.value!r}", fmu=self.name, variable=p.name)
            checked.append((variable, float(p.value)))
        if unknown:
            raise FmuVariableError(f"unknown parameter(s) {unknown}; valid parameters: {valid}",
                                   fmu=self.name, variable=unknown[0])
        if units:
            raise FmuUnitError("unit mismatch: " + "; ".join(units), fmu=self.name,
                               variable=units[0].split("'")[1])
        return checked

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


# --------------------------------------------------------------------------
# the LeafSystem


class _Snapshot:
    __slots__ = ("handle", "handle_ref", "time_s")

    def __init__(self, handle, time_s):
        self.handle = handle
        self.handle_ref = ctypes.byref(handle)  # for in-place fmiGetFMUstate
        self.time_s = time_s


class TcpPointKinematics:
    """Position and velocity in W of a frame's origin, from the plant's state vector.

    ``position_velocity(x)`` with ``x = [q; v]`` of the whole plant returns
    ``p_WT`` (3,) and ``v_WT = J_v(q) v`` (3,), ``J_v`` the translational
    Jacobian of the frame's origin w.r.t. v. It sets q in a scratch context
    of the plant that only ever holds kinematics (no state of any system
    lives there), so it is a pure function of ``x``.
    """

    def __init__(self, plant, frame):
        self._plant = plant
        self._frame = frame
        self._world = plant.world_frame()
        self._context = plant.CreateDefaultContext()
        self._nq = plant.num_positions()
        self._origin = np.zeros(3)

    def position_velocity(self, x):
        plant, ctx, nq = self._plant, self._context, self._nq
        plant.SetPositions(ctx, x[:nq])
        J_v = plant.CalcJacobianTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, self._frame, self._origin, self._world, self._world)
        # The pose reuses the position kinematics the Jacobian just cached.
        p_WT = self._frame.CalcPoseInWorld(ctx).translation()
        return p_WT, J_v @ x[nq:]


class FmuEnvironment(LeafSystem):
    """An environment FMU (FMI 2.0/3.0 Co-Simulation) acting on the tool at the TCP.

    .. pydrake_system::

        name: FmuEnvironment
        input_ports:
        - plant_state
        output_ports:
        - applied_spatial_force
        - F_contact_W
        - fmu_outputs

    Mapping (``a`` = ``config.axis``, unit; ``sigma`` = ``config.sign``;
    ``o`` = offset): with the TCP at ``p_WT`` moving at ``v_WT``, the FMU
    receives ``position = sigma (a . p_WT - o)`` and ``velocity =
    sigma a . v_WT``; its force output ``F`` (>= 0 when pushing back) is
    applied to the tool body at the TCP as ``f_W = -sigma F a`` (the
    environment pushes back). ``F_contact_W = +sigma F a`` is the force the
    tool exerts on the environment (docs/conventions.md). ``p_WT`` and
    ``v_WT = J_v v`` come from ``plant_state`` (the plant's [q; v]) through
    a kinematics-only scratch context of the plant (:class:`TcpPointKinematics`):
    two vector reads instead of the plant's lists of all body poses and
    velocities, which cost more than the FMU step. ``fmu_outputs``
    holds all Real outputs of the FMU (``output_names``), end of the last
    step. All three outputs are state outputs: no feedthrough, no algebraic
    loop, and the plant's per-step evaluation calls no Python.

    Coupling: a periodic unrestricted update at the communication step
    ``h`` (an integer multiple of the plant step) reads the TCP at ``t_k``,
    calls set-inputs / doStep(t_k, h) / get-outputs and holds the result,
    the FMU's output at ``t_k + h``; the plant's step at ``t_k``, computed
    from the same context, still applies the previous one, so this force acts
    over ``[t_k + h, t_k + 2h)`` (explicit co-simulation of Jacobi type: the
    force lags the tool by one communication step;
    tests/test_fmu_environment.py pins it).

    State model. The FMU's state lives OUTSIDE the Context, in the one FMU
    instance this system owns. To keep contexts honest, every update gives
    the resulting FMU state a new serial number, stores it in the Context's
    abstract state and, if the FMU supports it, keeps a snapshot
    (fmiGetFMUstate, reusing the memory of a ring of ``snapshot_history``
    handles). Before an update the Context's serial is compared with the
    instance's live one; on a mismatch (a reset, a copied or cloned context,
    a repeated update of the same context) the matching snapshot is
    restored. Serial 0 is the initialized state: a default context (or a
    Simulator reset to it) re-initializes the FMU at the context's time, so
    resets work even for FMUs that cannot save their state. Limits: a
    context whose serial is older than the ring (and not pinned with
    :meth:`PinState`) cannot be restored and raises FmuStateError; FMU
    parameters are fixed at construction (not Context parameters); only one
    instance per system, so contexts are advanced one at a time (no
    threads).

    Preconditions: the plant is finalized, discrete (time step > 0) and has
    the frame ``tcp_frame_name``; its kinematic parameters are the defaults
    (the scratch context's); ``applied_spatial_force`` is connected to
    the plant's ``applied_spatial_force`` input (see
    :func:`AddFmuEnvironment`). Call :meth:`close` (idempotent) or use the
    system as a context manager to free the FMU.
    """

    def __init__(self, *, plant, config, fmu_path, X_WT0=None, tcp_frame_name=TCP_FRAME_NAME,
                 snapshot_history=4):
        super().__init__()
        self._fmu = None
        if not isinstance(config, FmuEnvironmentConfig):
            raise ConfigError("expected an FmuEnvironment config", field="environment",
                              value=type(config).__name__)
        if not plant.is_finalized():
            raise ConfigError("the plant must be finalized", field="plant")
        plant_step = plant.time_step()
        if not plant_step > 0:
            raise ConfigError("the plant must be discrete (time_step > 0)",
                              field="plant.time_step", value=plant_step)
        h = plant_step if config.communication_step_s is None else config.communication_step_s
        ratio = h / plant_step
        if not (np.isfinite(h) and ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-6):
            raise ConfigError(f"must be an integer multiple (>= 1) of the plant step "
                              f"{plant_step:g} s", field="environment.communication_step_s",
                              value=h)
        self.communication_step_s = round(ratio) * plant_step
        axis = np.asarray(config.axis, float)
        if axis.shape != (3,):
            raise DimensionError(f"environment.axis must have shape (3,); got {axis.shape}")
        if not np.linalg.norm(axis) > 1e-9:
            raise ConfigError("must be a non-zero vector", field="environment.axis",
                              value=list(axis))
        self.axis_W = axis / np.linalg.norm(axis)
        if config.sign not in (1.0, -1.0):
            raise ConfigError("must be +1 or -1", field="environment.sign", value=config.sign)
        self.sign = float(config.sign)
        if config.offset_m is not None:
            self.offset_m = float(config.offset_m)
        else:
            if X_WT0 is None:
                raise ConfigError("offset_m is None, so X_WT0 (the initial TCP pose) is needed",
                                  field="environment.offset_m")
            self.offset_m = float(self.axis_W @ X_WT0.translation()) + float(config.gap_m)
        if not plant.HasFrameNamed(tcp_frame_name):
            raise ConfigError(f"the plant has no frame '{tcp_frame_name}'",
                              field="tcp_frame_name", value=tcp_frame_name)
        tcp = plant.GetFrameByName(tcp_frame_name)
        self._body_index = tcp.body().index()
        self.p_BT = np.asarray(tcp.GetFixedPoseInBodyFrame().translation(), float)
        self._p_BT_list = self.p_BT.tolist()
        self._axis_list = self.axis_W.tolist()
        self._F_tool = np.zeros(6)
        self._applied = ExternallyAppliedSpatialForce()
        self._applied.body_index = self._body_index
        self._applied.p_BoBq_B = self.p_BT
        if snapshot_history < 0 or int(snapshot_history) != snapshot_history:
            raise ConfigError("must be an integer >= 0", field="snapshot_history",
                              value=snapshot_history)

        inputs = [config.position_input] + ([config.velocity_input] if config.velocity_input else [])
        x0, v0 = 0.0, 0.0
        if X_WT0 is not None:
            x0 = self.sign * (float(self.axis_W @ X_WT0.translation()) - self.offset_m)
        initial = [x0, v0][:len(inputs)]
        self._fmu = FmuInstance(fmu_path, parameters=config.parameters, inputs=inputs,
                                required_outputs=[config.force_output],
                                initial_inputs=initial, start_time=0.0)
        fmu = self._fmu
        self.output_names = fmu.output_names
        self._force_index = self.output_names.index(config.force_output)
        self._has_velocity = bool(config.velocity_input)
        self.fmu_name = fmu.name

        # Serial 0 = the initialized FMU state (see the class docstring).
        self._snapshots = {}
        self._pinned = {0}
        self._ring = deque()
        self._ring_size = int(snapshot_history) if fmu.can_get_and_set_state else 0
        self._live_serial = 0
        self._next_serial = 1
        if fmu.can_get_and_set_state:
            self._snapshots[0] = _Snapshot(fmu.get_state(), fmu.time)
        initial_outputs = np.array(fmu.output_values[:], float)
        # A numpy view of the ctypes output buffer (no copy per step).
        self._output_view = np.ctypeslib.as_array(fmu.output_values)
        self._initial_outputs = initial_outputs

        self._kinematics = TcpPointKinematics(plant, tcp)
        self._state_port = self.DeclareVectorInputPort("plant_state",
                                                       plant.num_multibody_states())
        force0 = initial_outputs[self._force_index]
        self._outputs_index = self.DeclareDiscreteState(initial_outputs)
        self._force_W_index = self.DeclareDiscreteState(self.sign * force0 * self.axis_W)
        self._applied_index = self.DeclareAbstractState(
            AbstractValue.Make([self._applied_force(force0)]))
        # The serial is an integer kept in a float64 discrete state (exact up
        # to 2**53); a Python-object abstract value would be deep-copied.
        self._serial_index = self.DeclareDiscreteState(np.zeros(1))
        self.DeclareStateOutputPort("applied_spatial_force", self._applied_index)
        self.DeclareStateOutputPort("F_contact_W", self._force_W_index)
        self.DeclareStateOutputPort("fmu_outputs", self._outputs_index)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.communication_step_s, 0.0, self._update)

    # ---- the law ------------------------------------------------------------

    def point_coordinates(self, p_WT, v_WT):
        """FMU position and velocity of a TCP at ``p_WT`` moving at ``v_WT``
        (both in W): ``sigma (a . p_WT - o)``, ``sigma a . v_WT``."""
        ax, ay, az = self._axis_list
        along = ax * p_WT[0] + ay * p_WT[1] + az * p_WT[2]
        rate = ax * v_WT[0] + ay * v_WT[1] + az * v_WT[2]
        return self.sign * (along - self.offset_m), self.sign * rate

    def tool_coordinates(self, X_WB, V_WB):
        """FMU position and velocity of the TCP from the tool body's pose and
        spatial velocity: :meth:`point_coordinates` of ``p_WT = p_WB + R_WB
        p_BT`` and ``v_WT = v_WB + w_WB x (R_WB p_BT)`` (a second route to
        the same numbers as the update's Jacobian one; the tests compare them).

        Plain float arithmetic: numpy's small-array calls cost more than the
        FMU step here.
        """
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = \
            X_WB.GetAsMatrix34().tolist()
        bx, by, bz = self._p_BT_list
        # r = R_WB p_BT (the TCP offset in W)
        rx = r00 * bx + r01 * by + r02 * bz
        ry = r10 * bx + r11 * by + r12 * bz
        rz = r20 * bx + r21 * by + r22 * bz
        wx, wy, wz, vx, vy, vz = V_WB.get_coeffs().tolist()
        ax, ay, az = self._axis_list
        along = ax * (px + rx) + ay * (py + ry) + az * (pz + rz)
        rate = (ax * (vx + wy * rz - wz * ry) + ay * (vy + wz * rx - wx * rz)
                + az * (vz + wx * ry - wy * rx))
        return self.sign * (along - self.offset_m), self.sign * rate

    def _applied_force(self, force):
        """The ExternallyAppliedSpatialForce on the tool for FMU force ``force``
        (one object, updated in place; the state copies it)."""
        self._F_tool[3:] = (-self.sign * force) * self.axis_W
        self._applied.F_Bq_W = SpatialForce(self._F_tool)
        return self._applied

    # ---- state model --------------------------------------------------------

    def _make_live(self, serial, t):
        """Puts the FMU into the state of the context with this serial at time t."""
        fmu = self._fmu
        tol = 1e-9 + 1e-12 * abs(t)
        if serial == self._live_serial and not fmu.failed and abs(fmu.time - t) <= tol:
            return
        snapshot = self._snapshots.get(serial)
        if snapshot is not None and abs(snapshot.time_s - t) <= tol:
            fmu.set_state(snapshot.handle, snapshot.time_s)
        elif serial == 0:
            fmu.initialize(t)
            if 0 in self._snapshots:
                fmu.get_state(self._snapshots[0].handle)
                self._snapshots[0].time_s = t
        else:
            where = ("its snapshot was taken at "
                     f"{snapshot.time_s:.6g} s" if snapshot is not None else
                     "no snapshot of it is kept (older than the ring of "
                     f"{self._ring_size} snapshots and not pinned"
                     + ("" if fmu.can_get_and_set_state else
                        "; this FMU cannot save its state") + ")")
            raise FmuStateError(f"cannot restore FMU state #{serial} for a context at "
                                f"t = {t:.6g} s: {where}", fmu=self.fmu_name, time_s=t)
        self._live_serial = serial

    def _remember(self, serial):
        """Snapshots the live state as ``serial`` into the ring, reusing the
        memory of the oldest snapshot (FMI's in-place fmiGetFMUstate)."""
        ring = self._ring
        fmu = self._fmu
        if len(ring) >= self._ring_size:
            snapshot = self._snapshots.pop(ring.popleft())
            status = fmu._raw_get_state(fmu._component, snapshot.handle_ref)
            if status > _FMI_WARNING:
                fmu._fail("getFMUstate", status, time_s=fmu.time, error=FmuStateError)
            snapshot.time_s = fmu.time
        else:
            snapshot = _Snapshot(fmu.get_state(), fmu.time)
        self._snapshots[serial] = snapshot
        ring.append(serial)

    def _update(self, context, state):
        t = context.get_time()
        serial = int(context.get_discrete_state(self._serial_index).GetAtIndex(0))
        fmu = self._fmu
        # Fast path: this context owns the live FMU state (see _make_live).
        if not (serial == self._live_serial and not fmu.failed
                and abs(fmu.time - t) <= 1e-9 + 1e-12 * abs(t)):
            self._make_live(serial, t)
        p_WT, v_WT = self._kinematics.position_velocity(self._state_port.Eval(context))
        x, v = self.point_coordinates(p_WT.tolist(), v_WT.tolist())
        values = fmu.input_values
        values[0] = x
        if self._has_velocity:
            values[1] = v
        fmu.step(self.communication_step_s)
        outputs = self._output_view
        force = float(outputs[self._force_index])
        new_serial = self._next_serial
        self._next_serial = new_serial + 1
        self._live_serial = new_serial
        if self._ring_size:
            self._remember(new_serial)
        state.get_mutable_discrete_state(self._outputs_index).set_value(outputs)
        scale = self.sign * force
        ax, ay, az = self._axis_list
        state.get_mutable_discrete_state(self._force_W_index).set_value(
            [scale * ax, scale * ay, scale * az])
        previous = context.get_discrete_state(self._outputs_index).GetAtIndex(self._force_index)
        if force != previous:  # else the state (a copy of the context's) already holds it
            state.get_mutable_abstract_state(self._applied_index).set_value(
                [self._applied_force(force)])
        state.get_mutable_discrete_state(self._serial_index).SetAtIndex(0, new_serial)

    # ---- public helpers -----------------------------------------------------

    def PinState(self, context):
        """Keeps the FMU state of ``context`` until :meth:`UnpinState` or close,
        so a copy of this context can be advanced later (beyond the ring)."""
        serial = int(context.get_discrete_state(self._serial_index).GetAtIndex(0))
        if serial in self._pinned:
            return
        if serial in self._ring:
            self._ring.remove(serial)
        elif serial == self._live_serial:
            self._snapshots[serial] = _Snapshot(self._fmu.get_state(), self._fmu.time)
        else:
            raise FmuStateError(f"FMU state #{serial} is no longer kept", fmu=self.fmu_name,
                                time_s=context.get_time())
        self._pinned.add(serial)

    def UnpinState(self, context):
        """Releases a state pinned with :meth:`PinState` (frees its snapshot)."""
        serial = int(context.get_discrete_state(self._serial_index).GetAtIndex(0))
        if serial == 0 or serial not in self._pinned:
            return
        self._pinned.discard(serial)
        snapshot = self._snapshots.pop(serial, None)
        if snapshot is not None:
            self._fmu.free_state(snapshot.handle)

    @property
    def fmu(self):
        """The FmuInstance (for diagnostics and benchmarks)."""
        return self._fmu

    def close(self):
        """Frees the FMU (snapshots, instance, extracted files). Idempotent."""
        if self._fmu is not None:
            self._fmu.close()
            self._snapshots = {}
            self._ring.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def AddFmuEnvironment(*, builder, plant, config, X_WT0, scenario_dir=None,
                      tcp_frame_name=TCP_FRAME_NAME, name="fmu_environment"):
    """Adds an :class:`FmuEnvironment` and connects it to the plant by port name.

    ``plant_state`` comes from the plant's ``state`` output (the whole
    plant's [q; v]); ``applied_spatial_force`` drives the plant's
    input of that name (which must not be connected yet; to combine several
    external forces use an ``ExternallyAppliedSpatialForceMultiplexer``).
    ``config.fmu_path`` is resolved with :func:`resolve_fmu_path`.

    Returns the system (call its ``close()`` after the simulation).
    """
    if not isinstance(config, FmuEnvironmentConfig):
        raise ConfigError("expected an FmuEnvironment config", field="environment",
                          value=type(config).__name__)
    applied_input = plant.GetInputPort("applied_spatial_force")
    if builder.IsConnectedOrExported(applied_input):
        raise ConfigError("the plant's applied_spatial_force input is already connected; "
                          "combine the forces with an ExternallyAppliedSpatialForceMultiplexer",
                          field="environment")
    path = resolve_fmu_path(config.fmu_path, scenario_dir)
    env = FmuEnvironment(plant=plant, config=config, fmu_path=path, X_WT0=X_WT0,
                         tcp_frame_name=tcp_frame_name)
    try:
        builder.AddNamedSystem(name, env)
        builder.Connect(plant.get_state_output_port(), env.GetInputPort("plant_state"))
        builder.Connect(env.GetOutputPort("applied_spatial_force"), applied_input)
    except Exception:
        env.close()
        raise
    return env
