"""The whole experiment as an SSP package, and running it in DNV's libcosim.

``hybrid-sim export-ssp FILE --scenario NAME --out X.ssp`` writes a System
Structure and Parameterization (SSP 1.0) archive that runs without Drake and
without Python in the loop (docs/fmus.md, "The experiment as an SSP")::

    X.ssp
      SystemStructure.ssd            the system: four components, their connections
      resources/arm.fmu              VelocityControlledArm (eq. 6, the chain, the wrench)
      resources/controller.fmu       HybridController<n> (the hybrid law and contact switch)
      resources/reference.fmu        CartesianApproach (the reference pose)
      resources/environment.fmu      the scenario's environment FMU (ours or a vendor's)
      resources/<component>.ssv      each component's parameters (SSP parameter values)

Every parameter is the resolved scenario's: the controller's come from the
Python controller the Drake station builds (``control.fmu_controller.controller_parameters``:
designed D, K_P, rows, switch, the chain read from the plant), the arm's from
``arm_fmu.arm_fmu_parameters``, the reference's from the station's initial TCP
pose, the environment's from the scenario (a native ``GuidedSpring`` becomes
our GuidedSpring FMU with the same physics).

Timing. The master's base step is the plant step h (1 ms); the arm, the
reference and the controller step at h (the controller samples on multiples
of Ts and holds in between), the environment at its communication step.
libcosim's fixed-step algorithm is of Jacobi type: the outputs at the end of
a step reach the inputs of the next one, so every connection is one step
late. In the project's Drake loop the controller's sample acts on the plant
step right after the state it read; through the co-simulation the loop arm
-> controller -> arm would be one step longer. The arm FMU's ``output_lead``
(its outputs one internal step ahead under the held command) cancels that
step: libcosim then gives the Drake run's joint positions to 3e-7 rad and its
Fig. 5 force to 0.1 N in the impact transient, 7e-5 N after 1 s (docs/fmus.md,
benchmarks/bench_ssp_libcosim.py). Drake logs a discrete state after its
update at t (the value held over [t, t + h)); with the lead, libcosim's
sample at t - h is Drake's at t.

:func:`run_ssp_libcosim` runs a package in libcosim (libcosimpy, a test
dependency) and returns the observed outputs.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
from fmpy import read_model_description

from hybrid_systems import config as cfg
from hybrid_systems.errors import ConfigError, HybridSystemsError
from hybrid_systems.fmu_build import ensure_fmu, ensure_controller_fmu
from hybrid_systems.arm_fmu import arm_fmu_parameters
from hybrid_systems.control.fmu_controller import (controller_parameters, desired_wrench_of_switch,
                                                   require_fmu_controller)
from hybrid_systems.parts.kinds import EnvironmentKind
from hybrid_systems.parts import kind_of, registered_kinds
from hybrid_systems.control.switch_reference import pose_vector_from_transform
from hybrid_systems.robots import num_joints
from hybrid_systems.scenario import load_scenario
from hybrid_systems.station import MakeHybridStation

__all__ = ["SspComponent", "SspSystem", "SspError", "ssp_system", "write_ssp", "export_ssp",
           "run_ssp_libcosim", "drake_comparison_observables", "compare_with_drake",
           "SSD_NAME", "WRENCH_SUFFIXES"]

SSD_NAME = "SystemStructure.ssd"
WRENCH_SUFFIXES = ("tx", "ty", "tz", "fx", "fy", "fz")
_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
       "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
       "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
       "osp": "https://opensimulationplatform.com/SSP/OSPAnnotations"}


class SspError(HybridSystemsError, RuntimeError):
    """An SSP package cannot be written or run (names the file and what failed)."""


@dataclass
class SspComponent:
    """One FMU of the system."""

    name: str
    fmu: Path
    # Parameter (and constant input) values bound through the component's SSV file.
    parameters: dict = field(default_factory=dict)
    # Communication step of this component, s.
    step_s: float = 1e-3


@dataclass
class SspSystem:
    """Components, connections (start element, connector, end element, connector), timing."""

    name: str
    components: list
    connections: list
    base_step_s: float
    duration_s: float
    description: str = ""


def _connections(n: int, environment: cfg.FmuEnvironment | None) -> list:
    pose = [f"pose_desired_{a}" for a in ("qw", "qx", "qy", "qz", "x", "y", "z")]
    twist = [f"twist_desired_{a}" for a in ("wx", "wy", "wz", "vx", "vy", "vz")]
    out = [("reference", c, "controller", c) for c in pose + twist]
    for i in range(1, n + 1):
        out += [("arm", f"q_{i}", "controller", f"q_{i}"), ("arm", f"qd_{i}", "controller", f"qd_{i}"),
                ("controller", f"qdot_cmd_{i}", "arm", f"qdot_cmd_{i}")]
    out += [("arm", f"wrench_tcp_{a}", "controller", f"wrench_measured_{a}") for a in WRENCH_SUFFIXES]
    position, velocity, force = (("tool_position", "tool_velocity", "contact_force")
                                 if environment is None else
                                 (environment.position_input, environment.velocity_input,
                                  environment.force_output))
    out.append(("arm", "tool_position", "environment", position))
    if velocity:
        out.append(("arm", "tool_velocity", "environment", velocity))
    out.append(("environment", force, "arm", "contact_force"))
    return out


def _environment_component(scenario: cfg.Scenario, scenario_dir, fmi_version: int,
                           plant_step_s: float) -> tuple[SspComponent, cfg.FmuEnvironment | None]:
    """The environment as an FMU component, its kind's ``cosimulation_fmu`` of the resolved
    scenario: the scenario's FMU (its absolute path), or our GuidedSpring FMU with the
    native guided spring's physics."""

    env = scenario.environment
    fmu = kind_of(env).cosimulation_fmu(env, fmi_version=fmi_version, plant_step_s=plant_step_s)
    if fmu is None:
        raise ConfigError("the SSP export maps an environment that is a co-simulation FMU",
                          field="environment", value=type(env).__name__,
                          allowed=[k.name for k in registered_kinds("environment")
                                   if type(k).cosimulation_fmu
                                   is not EnvironmentKind.cosimulation_fmu])
    path, parameters, step, mapped = fmu
    return SspComponent("environment", Path(path), parameters, step), mapped


def _controller_and_reference(station) -> tuple[dict, dict]:
    """The controller FMU's parameters (and its constant wrench_desired inputs) and the
    reference FMU's, from the station the Drake run would build."""
    scenario = station.resolved.scenario
    if scenario.task is not None:
        raise ConfigError("the SSP export has the reference approach, not an assembly task",
                          field="task", value=type(scenario.task).__name__, allowed=[None])
    controller = station.systems["controller"]
    params = controller_parameters(controller, switch_config=scenario.contact_switch)
    params.update({f"wrench_desired_{a}": float(v) for a, v in
                   zip(WRENCH_SUFFIXES, desired_wrench_of_switch(scenario.contact_switch))})
    ref = scenario.reference
    pose = pose_vector_from_transform(station.X_WT0)
    start = pose[4:] + np.asarray(ref.start_offset_m, float)
    reference = {f"orientation_q{c}": float(v) for c, v in zip("wxyz", pose[:4])}
    reference.update({f"start_{c}": float(v) for c, v in zip("xyz", start)})
    reference.update({f"direction_{c}": float(v) for c, v in zip("xyz", ref.direction)})
    reference.update(speed=float(ref.speed_m_per_s), distance=float(ref.distance_m),
                     start_delay=float(ref.start_delay_s))
    return params, reference


def ssp_system(scenario: cfg.Scenario, scenario_dir=None, *, fmi_version: int = 2,
               name: str = "experiment", output_lead: bool = True) -> SspSystem:
    """The SSP system of a scenario (FMUs built into the cache as needed).

    ``output_lead``: the arm FMU's one-step predictor, which gives libcosim's Jacobi
    coupling the Drake loop's timing (module docstring; docs/fmus.md).
    """

    require_fmu_controller(scenario.controller, "the controller FMU is the hybrid controller")
    with MakeHybridStation(scenario, scenario_dir=scenario_dir, add_loggers=False) as station:
        controller_params, reference_params = _controller_and_reference(station)
        resolved = station.resolved.scenario
    h = float(resolved.plant.time_step)
    n = num_joints(resolved)
    environment, env_config = _environment_component(resolved, scenario_dir, fmi_version, h)
    components = [
        SspComponent("arm", ensure_fmu("VelocityControlledArm", fmi_version),
                     arm_fmu_parameters(resolved, drake_timing=output_lead), h),
        SspComponent("controller", ensure_controller_fmu(n, fmi_version), controller_params, h),
        SspComponent("reference", ensure_fmu("CartesianApproach", fmi_version),
                     reference_params, h),
        environment,
    ]
    for c in components:
        ratio = c.step_s / h
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(f"the {c.name}'s step {c.step_s:g} s is not a multiple of the "
                              f"plant step {h:g} s", field="environment.communication_step_s",
                              value=c.step_s)
    return SspSystem(name, components, _connections(n, env_config), h, float(resolved.duration_s),
                     description=resolved.description)


def _fmu_connectors(fmu: Path) -> dict:
    """{variable name: causality} of an FMU's inputs and outputs."""
    md = read_model_description(str(fmu))
    return {v.name: v.causality for v in md.modelVariables if v.causality in ("input", "output")}


def _ssv(name: str, parameters: dict) -> bytes:
    root = ET.Element("ssv:ParameterSet", {"xmlns:ssv": _NS["ssv"], "version": "1.0",
                                           "name": name})
    values = ET.SubElement(root, "ssv:Parameters")
    for key, value in parameters.items():
        p = ET.SubElement(values, "ssv:Parameter", name=key)
        ET.SubElement(p, "ssv:Real", value=repr(float(value)))
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def _ssd(system: SspSystem) -> bytes:
    root = ET.Element("ssd:SystemStructureDescription", {
        "xmlns:ssd": _NS["ssd"], "xmlns:ssc": _NS["ssc"], "xmlns:osp": _NS["osp"],
        "name": system.name, "version": "1.0"})
    sys_el = ET.SubElement(root, "ssd:System", name=system.name,
                           description=system.description or system.name)
    elements = ET.SubElement(sys_el, "ssd:Elements")
    used = {}
    for a, ca, b, cb in system.connections:
        used.setdefault(a, set()).add(ca)
        used.setdefault(b, set()).add(cb)
    for c in system.components:
        comp = ET.SubElement(elements, "ssd:Component", name=c.name,
                             type="application/x-fmu-sharedlibrary",
                             source=f"resources/{c.name}.fmu")
        connectors = ET.SubElement(comp, "ssd:Connectors")
        causality = _fmu_connectors(c.fmu)
        for var in sorted(used.get(c.name, ()), key=list(causality).index):
            con = ET.SubElement(connectors, "ssd:Connector", name=var, kind=causality[var])
            ET.SubElement(con, "ssc:Real")
        bindings = ET.SubElement(comp, "ssd:ParameterBindings")
        ET.SubElement(bindings, "ssd:ParameterBinding", source=f"resources/{c.name}.ssv")
        notes = ET.SubElement(ET.SubElement(comp, "ssd:Annotations"), "ssc:Annotation",
                              type="com.opensimulationplatform")
        ET.SubElement(notes, "osp:StepSizeHint", value=repr(float(c.step_s)))
    conns = ET.SubElement(sys_el, "ssd:Connections")
    for a, ca, b, cb in system.connections:
        ET.SubElement(conns, "ssd:Connection", startElement=a, startConnector=ca,
                      endElement=b, endConnector=cb)
    experiment = ET.SubElement(root, "ssd:DefaultExperiment", startTime="0.0",
                               stopTime=repr(system.duration_s))
    note = ET.SubElement(ET.SubElement(experiment, "ssd:Annotations"), "ssc:Annotation",
                         type="com.opensimulationplatform")
    # One worker thread: the four FMUs take microseconds per step, less than handing
    # them to a pool and back (libcosim's default is one thread per core).
    ET.SubElement(ET.SubElement(note, "osp:Algorithm"), "osp:FixedStepAlgorithm",
                  baseStepSize=repr(system.base_step_s), numWorkerThreads="1")
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def write_ssp(system: SspSystem, out) -> Path:
    """Writes ``system`` as an SSP archive (zip) at ``out`` and returns its path."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(SSD_NAME, _ssd(system))
        for c in system.components:
            zf.write(c.fmu, f"resources/{c.name}.fmu")
            zf.writestr(f"resources/{c.name}.ssv", _ssv(c.name, c.parameters))
    return out


def export_ssp(filename, scenario_name=None, out=None, *, scenario_text=None,
               fmi_version: int = 2, output_lead: bool = True) -> Path:
    """Loads a scenario and writes its SSP package (``out`` default: ``<scenario>.ssp``)."""
    scenario, name, scenario_dir = load_scenario(filename, scenario_name,
                                                 scenario_text=scenario_text)
    system = ssp_system(scenario, scenario_dir, fmi_version=fmi_version, name=name,
                        output_lead=output_lead)
    return write_ssp(system, Path(out) if out is not None else Path(f"{name}.ssp"))


def _variable_references(execution, index: int) -> dict:
    return {v.name.decode(): v.reference for v in execution.slave_variables(index)}


def run_ssp_libcosim(path, *, observe: dict, duration_s: float | None = None,
                     base_step_s: float | None = None) -> dict:
    """Runs an SSP package in libcosim; returns ``{"time_s": t, (component, name): values}``.

    ``observe``: component name -> output names to record at every base step.
    ``duration_s`` None: the package's stopTime. Times go to libcosim in integer
    nanoseconds (its time unit; libcosimpy 0.0.6 crashes on a float). Raises
    SspError when libcosim cannot load or finishes early.
    """
    # lazy: libcosimpy is an optional test dependency (pyproject's [test] extra)
    from libcosimpy import CosimEnums, CosimExecution, CosimLogging, CosimObserver

    # its debug log names every FMI call
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.WARNING)

    path = Path(path).resolve()
    root = ET.fromstring(zipfile.ZipFile(path).read(SSD_NAME))
    experiment = root.find("ssd:DefaultExperiment", _NS)
    stop = float(experiment.get("stopTime")) if duration_s is None else float(duration_s)
    step = base_step_s or float(experiment.find(".//osp:FixedStepAlgorithm", _NS)
                                .get("baseStepSize"))
    step_ns = int(round(step * 1e9))
    steps = int(round(stop / step))
    with tempfile.TemporaryDirectory(prefix="ssp_") as tmp:  # libcosim reads a folder or .ssp
        shutil.copy(path, Path(tmp) / path.name)
        archive = str(Path(tmp) / path.name)
        # Without a step: the package's own algorithm (its base step, one worker thread).
        execution = (CosimExecution.CosimExecution.from_ssp_file(archive) if base_step_s is None
                     else CosimExecution.CosimExecution.from_ssp_file(archive, step_ns))
        observer = CosimObserver.CosimObserver.create_time_series(buffer_size=steps + 2)
        execution.add_observer(observer)
        refs = {}
        for component, names in observe.items():
            index = execution.slave_index_from_instance_name(component)
            if index is None:
                raise SspError(f"{path}: no component {component!r} in the system")
            vrs = _variable_references(execution, index)
            for name in names:
                if name not in vrs:
                    raise SspError(f"{path}: component {component!r} has no variable {name!r}")
                observer.start_time_series(index, vrs[name], CosimEnums.CosimVariableType.REAL)
                refs[(component, name)] = (index, vrs[name])
        if not execution.simulate_until(steps * step_ns):
            raise SspError(f"{path}: libcosim stopped before {stop:g} s "
                           f"(status {execution.status().error_code})")
        result = {}
        for key, (index, vr) in refs.items():
            times, _, values = observer.time_series_real_samples(index, vr, 1, steps + 1)
            result[key] = np.asarray(values, float)
            result["time_s"] = np.asarray(times, float) * 1e-9
        del execution
    return result


def drake_comparison_observables(num_joints: int = 7) -> dict:
    """What :func:`run_ssp_libcosim` must observe for :func:`compare_with_drake`."""
    return {"environment": ["contact_force"],
            "arm": [f"q_{i}" for i in range(1, num_joints + 1)] + ["tcp_z"]}


def compare_with_drake(signals, result, *, lead_steps: int = 1, base_step_s: float = 1e-3,
                       windows=((0.0, 0.28), (0.28, 0.4), (0.4, 1.0), (1.0, math.inf))) -> dict:
    """Largest differences between a libcosim run of the SSP and the project's Drake run.

    ``signals``: the Drake run's signal table (runner.RunResult.signals; the
    contact force ``contact_force_z_N`` = -F for the downward axis); ``result``:
    :func:`run_ssp_libcosim` with :func:`drake_comparison_observables`. Drake's
    sample at t is libcosim's at t - lead_steps * h (the arm's output lead;
    module docstring). Returns max |difference| of the force (N, overall and
    per time window), the joint positions (rad) and the TCP height (m), and the
    number of samples compared, and the peak and final force of both on those samples.
    """
    t_drake = np.asarray(signals["time_s"], float)
    t_cosim = np.asarray(result["time_s"], float) + lead_steps * base_step_s
    keep = t_drake >= t_cosim[0] - 1e-9
    t = t_drake[keep]
    index = np.searchsorted(t_cosim, t - 1e-9)
    keep2 = (index < len(t_cosim))
    t, index = t[keep2], index[keep2]
    if not np.allclose(t_cosim[index], t, atol=1e-9):
        raise SspError("the Drake and libcosim sample times do not line up")
    rows = np.flatnonzero(keep)[keep2]
    force = np.abs(result[("environment", "contact_force")][index]
                   + np.asarray(signals["contact_force_z_N"], float)[rows])
    n = sum(1 for key in result if key[0] == "arm" and key[1].startswith("q_"))
    joints = max(np.abs(result[("arm", f"q_{i}")][index]
                        - np.asarray(signals[f"q_{i - 1}"], float)[rows]).max()
                 for i in range(1, n + 1))
    height = np.abs(result[("arm", "tcp_z")][index] - np.asarray(signals["tcp_z_m"], float)[rows])
    force_cosim = result[("environment", "contact_force")][index]
    force_drake = -np.asarray(signals["contact_force_z_N"], float)[rows]
    out = {"samples": int(len(t)), "force_max_N": float(force.max()),
           "joint_position_max_rad": float(joints), "tcp_z_max_m": float(height.max()),
           # on the compared samples (Drake's log grid): the peak and the last value of each
           "peak_force_N": {"drake": float(force_drake.max()), "libcosim": float(force_cosim.max())},
           "final_force_N": {"drake": float(force_drake[-1]), "libcosim": float(force_cosim[-1])},
           "final_time_s": float(t[-1])}
    for lo, hi in windows:
        inside = (t >= lo) & (t < hi)
        if inside.any():
            out[f"force_max_N[{lo:g},{hi:g})"] = float(force[inside].max())
    return out
