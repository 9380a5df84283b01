"""FMI instances without Drake: run an FMU, step it, save and restore its state.

Any FMI 2.0 or 3.0 Co-Simulation FMU, through fmpy: :class:`FmuInstance`
instantiates and initializes it, and steps it through the raw FMI function
pointers with value references looked up once and preallocated ctypes arrays
(fmpy's convenience calls cost about twice as much per step); it saves,
restores and frees FMU state snapshots.

Reading and checking an FMU without running it (:class:`FmuDescription`,
:func:`fmu_parameters`, :func:`fmu_stiffness`, :func:`check_fmu_environment`,
the :class:`FmuError` family) is :mod:`hybrid_systems.environments.fmi_description`;
its public names are re-exported here. The Drake side (the ``FmuEnvironment``
LeafSystem) is :mod:`hybrid_systems.environments.fmu`, which re-exports these
names too. This module does not import pydrake.
"""

import contextlib
import ctypes
import shutil
import tempfile
from collections import deque
from pathlib import Path

from hybrid_systems.environments.fmi_description import (
    _INTEGER_TYPES, _REAL_TYPES, FmuDescription, FmuError, FmuLoadError, FmuStateError,
    FmuStepError, FmuVariableError, import_fmpy,
)
from hybrid_systems.errors import DimensionError

__all__ = [
    "FmuInstance",
]

_FMI_OK, _FMI_WARNING, _FMI_DISCARD, _FMI_ERROR, _FMI_FATAL = range(5)
_STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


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
        fmpy = import_fmpy()
        fmi2, fmi3 = fmpy.fmi2, fmpy.fmi3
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
