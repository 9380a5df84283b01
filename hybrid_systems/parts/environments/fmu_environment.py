"""The ``!FmuEnvironment`` kind: an environment FMU (FMI 2.0 / 3.0 Co-Simulation).

The system is ``environments.fmu.AddResolvedFmuEnvironment`` (``AddFmuEnvironment``
of the resolved path); checking the archive without running it is
``environments.fmi_description``; the explicit
coupling's stability is ``environments.coupling``. This module holds what the
rest of the package asks of the kind: the field rules (and the FMU's own),
its path found once per command (:func:`located_fmu_path`: the archive check,
the coupling verdict and resolution read it), its declared stiffness, the
coupling check before a run and its geometry for the health checks.
"""

import math
import warnings
from pathlib import Path

import numpy as np

from hybrid_systems.config import COUPLING_CHECKS, FmuEnvironment
from hybrid_systems.environments.coupling import (explicit_coupling_stability,
                                                  facing_stiffness_and_damping,
                                                  fmu_parameter_values, tcp_coupling_model)
from hybrid_systems.environments.fmi_description import (FmuError, check_fmu_environment,
                                                         default_stiffness_parameters,
                                                         fmu_path_problem, fmu_stiffness)
from hybrid_systems.environments.fmu import AddResolvedFmuEnvironment
from hybrid_systems.errors import ConfigError
from hybrid_systems.parts.kinds import DiagramPart, EnvironmentGeometry, EnvironmentKind
from hybrid_systems.part_registry import kind_of, register
from hybrid_systems.paths import FmuPathError, resolve_fmu_path
from hybrid_systems.velocity_loop import joint_inertia_diagonal

__all__ = ["FmuEnvironmentKind", "KIND", "CouplingWarning", "fmu_coupling_verdict",
           "coupling_problem", "located_fmu_path"]


def located_fmu_path(env, scenario_dir=None):
    """The FMU file ``env.fmu_path`` names, found once per config object.

    The one call of :func:`~hybrid_systems.paths.resolve_fmu_path` of a command:
    validation's archive check, the stiffness check and the coupling verdict,
    then resolution (which works on a copy of the validated scenario, and so of
    this record) read what it found. It is kept on the config object with the
    ``fmu_path`` text and folder it was found for, so a config whose path or
    folder changed is resolved again; a path that resolves to nothing raises
    :class:`~hybrid_systems.paths.FmuPathError` every time (nothing is kept).
    """
    folder = str(Path(scenario_dir).resolve()) if scenario_dir is not None else None
    key = (env.fmu_path, folder)
    found = env.__dict__.get("_located_fmu_path")
    if found is None or found[0] != key:
        found = (key, resolve_fmu_path(env.fmu_path, scenario_dir))
        env.__dict__["_located_fmu_path"] = found
    return found[1]


def fmu_coupling_verdict(scenario, *, scenario_dir=None, servo=False):
    """The coupling verdict of a scenario with an FmuEnvironment (its kind's
    ``check_before_run`` asks; precondition: ``scenario.environment`` is one).

    The FMU's stiffness and damping facing the tool come from
    :func:`facing_stiffness_and_damping` (None when the FMU declares none:
    the check cannot run, and validation says so). The arm's effective mass and servo at
    the TCP are taken at the initial posture along ``environment.axis``.
    ``servo=False`` (default) ignores the servo: a free mass, the model the
    runs confirm (docs/environments.md); ``servo=True`` adds the velocity
    loop's servo at the TCP, which the runs show to be optimistic.
    """
    env = scenario.environment
    facing = facing_stiffness_and_damping(env, fmu_path=located_fmu_path(env, scenario_dir))
    if facing is None:
        return None
    k, c, extrapolation, _ = facing
    robot_kind = kind_of(scenario.robot)
    q0 = scenario.initial_joint_positions_rad
    if q0 is None:
        q0 = robot_kind.default_posture(scenario.robot)
    plant_step = scenario.plant.time_step
    H = env.communication_step_s or plant_step
    steps = max(1, int(round(H / plant_step)))
    plant, instance, context = robot_kind.plant_at(scenario.robot, q0)
    frame = plant.GetFrameByName(scenario.controller.tcp_frame, instance)
    ks_joint = bs_joint = None
    if servo:
        loop = scenario.velocity_loop
        inertia = joint_inertia_diagonal(plant, context, instance)
        ks_joint, bs_joint = kind_of(loop).servo_gains(loop, inertia)
    model = tcp_coupling_model(plant, context, tcp_frame=frame, axis_W=env.axis,
                               model_instance=instance, servo_stiffness_N_m_per_rad=ks_joint,
                               servo_damping_N_m_s_per_rad=bs_joint)
    return explicit_coupling_stability(
        k, c, model.effective_mass_kg, H, plant_steps=steps,
        servo_stiffness_N_per_m=model.servo_stiffness_N_per_m,
        servo_damping_N_s_per_m=model.servo_damping_N_s_per_m, extrapolation=extrapolation)



def coupling_problem(scenario, *, scenario_dir=None, verdict=None):
    """A message for scenario validation when the FMU coupling is predicted
    unstable (None when it is stable, or not checked); precondition: an
    FmuEnvironment. ``verdict``: :func:`fmu_coupling_verdict`'s, when computed.

    Validation reports it at ``environment`` (exit 2) unless the user allows
    it explicitly.
    """
    if verdict is None:
        verdict = fmu_coupling_verdict(scenario, scenario_dir=scenario_dir)
    if verdict is None or verdict.stable:
        return None
    return (f"the explicit FMU coupling is predicted unstable: spectral radius "
            f"{verdict.spectral_radius:.6g} > 1 for stiffness {verdict.stiffness_N_per_m:.4g} "
            f"N/m, damping {verdict.damping_N_s_per_m:.4g} N s/m, tool mass "
            f"{verdict.effective_mass_kg:.4g} kg at the TCP, communication step "
            f"{verdict.step_s:.4g} s; stable up to {verdict.stiffness_limit_N_per_m:.4g} N/m "
            f"(k < (c / h)(1 - c h / m) for the free mass, docs/environments.md): lower the "
            f"stiffness, raise the damping or shorten environment.communication_step_s")


class CouplingWarning(UserWarning):
    """An FMU coupling predicted unstable, run anyway (``coupling_check: warn``)."""


class FmuEnvironmentKind(EnvironmentKind):
    config = FmuEnvironment
    passive_by_construction = False

    def validate(self, env, scenario, c, scenario_dir):
        # The same checks as a run (file, archive, model description,
        # platform binary, variables, parameters, units), nothing instantiated.
        # Their paths are the scenario's (environment.<field>).
        root = c.root()
        try:
            fmu_path = located_fmu_path(env, scenario_dir)
        except FmuPathError as exc:
            root.add(*fmu_path_problem(exc))
        else:
            for path, message in check_fmu_environment(env, scenario_dir, fmu_path=fmu_path):
                root.add(path, message)
        c.unit_vector("axis", env.axis)
        if env.sign not in (1.0, -1.0):
            c.add("sign", f"must be +1 or -1 (got {env.sign!r})")
        c.number("offset_m", env.offset_m, allow_none=True)
        c.number("gap_m", env.gap_m, low=0.0, low_open=True)
        if not env.position_input:
            c.add("position_input", "must name an FMU input")
        if not env.force_output:
            c.add("force_output", "must name an FMU output")
        for i, p in enumerate(env.parameters):
            if not p.name:
                c.add(f"parameters[{i}].name", "must name an FMU parameter")
            c.number(f"parameters[{i}].value", p.value)
        c.choice("coupling_check", env.coupling_check, COUPLING_CHECKS)
        c.number("communication_step_s", env.communication_step_s, low=0.0, low_open=True,
                 allow_none=True)

    def stiffness_problem(self, env, scenario_dir):
        if self._declares_stiffness(env, scenario_dir):
            return None
        return ("must be given: the FMU environment declares no stiffness (set "
                "environment.stiffness_parameters to the FMU parameter(s) that make up its "
                "stiffness, or give the estimate here, N/m); the design never assumes one")

    @staticmethod
    def _declares_stiffness(env, scenario_dir):
        if env.stiffness_parameters:
            return True
        if env.stiffness_parameters is not None:
            return False
        try:
            return bool(default_stiffness_parameters(located_fmu_path(env, scenario_dir)))
        except (ConfigError, FmuError):
            return True  # the file itself is reported at environment.fmu_path

    def check_before_run(self, env, scenario, c, scenario_dir):
        """The explicit FMU coupling's stability (docs/environments.md)."""
        verdict = fmu_coupling_verdict(scenario, scenario_dir=scenario_dir)
        if verdict is None:
            warnings.warn(CouplingWarning(
                "the explicit FMU coupling was not checked: the FMU is not one of ours and "
                "declares no environment.stiffness_parameters / damping_parameters"))
            return
        message = coupling_problem(scenario, verdict=verdict)
        if message is None:
            return
        if env.coupling_check == "warn":
            warnings.warn(CouplingWarning(message + " (running anyway: coupling_check is "
                                                    "'warn'; the health checks judge the run)"))
            return
        c.add("environment", message + "; to run it anyway set environment.coupling_check: "
                                       "warn or pass --allow-unstable-coupling")

    def relax_coupling_check(self, env):
        env.coupling_check = "warn"

    def resolve(self, env, scenario_dir):
        """The FMU path, absolute (found once, :func:`located_fmu_path`; every consumer
        reads ``ResolvedScenario.fmu_path`` or the resolved config's ``fmu_path``)."""
        fmu_path = located_fmu_path(env, scenario_dir)
        env.fmu_path = str(fmu_path)
        return {"fmu_path": fmu_path}

    def environment_file(self, env, scenario_dir):
        """The FMU file (:func:`located_fmu_path`: validation found it already)."""
        try:
            return located_fmu_path(env, scenario_dir)
        except (OSError, ValueError):  # validation reports a missing FMU
            return None

    def stiffness_estimate(self, env, fmu_path=None):
        """The declared ``stiffness_parameters`` in series, each from the mapping's
        ``parameters`` when set there, else the model description's start value."""
        if fmu_path is None:
            fmu_path = Path(env.fmu_path)   # absolute once resolved
        names = env.stiffness_parameters
        source = "environment.stiffness_parameters"
        if names is None:
            names = default_stiffness_parameters(fmu_path)
            source = "the project's own FMU's stiffness parameters"
        if not names:
            return None, "the FMU environment declares no stiffness_parameters"
        k = fmu_stiffness(fmu_path, names, {p.name: float(p.value) for p in env.parameters})
        return k, f"{source} ({' in series with '.join(names)})"

    def add_to_diagram(self, env, *, builder, plant, X_WT0, resolved):
        # The path resolution found (one hop: the resolved scenario's).
        system = AddResolvedFmuEnvironment(builder=builder, plant=plant, config=env,
                                           fmu_path=resolved.fmu_path, X_WT0=X_WT0)
        return DiagramPart(system=system, contact_port=system.GetOutputPort("F_contact_W"),
                           closable=True)

    def health_geometry(self, env, station, *, scenario_dir=None, default_travel_m=0.03):
        system = station.systems.get("environment")
        # The path resolution found (one hop: the resolved scenario's).
        values = fmu_parameter_values(env, fmu_path=station.resolved.fmu_path)
        axis = np.asarray(system.axis_W, float)
        p0 = np.asarray(station.X_WT0.translation(), float)
        # The environment lies where its surface is, seen from the tool's
        # start: the default offset puts it gap_m along +axis, whatever
        # ``sign`` says about the FMU's coordinate.
        side = np.sign(system.offset_m - axis @ p0) or system.sign
        surface = p0 + (system.offset_m - axis @ p0) * axis
        if "contact_stiffness" in values:
            k, c = values["contact_stiffness"], values.get("contact_damping", 0.0)
            spring = values.get("spring_stiffness")
        else:
            k, c = values.get("stiffness", math.inf), values.get("damping", 0.0)
            spring = None
        return EnvironmentGeometry(into_W=side * axis, surface_W=surface,
                                   contact_stiffness_N_per_m=k, contact_damping_N_s_per_m=c,
                                   spring_stiffness_N_per_m=spring,
                                   travel_m=values.get("travel", default_travel_m))

    def tool_coordinate(self, env, p_WT0):
        """a = sign * axis (unit), offset = sign * o, o = offset_m or axis . p_WT0 + gap_m
        (``environments.fmu.FmuEnvironment``'s mapping)."""
        axis = np.asarray(env.axis, float)
        axis = axis / np.linalg.norm(axis)
        o = (env.offset_m if env.offset_m is not None
             else float(axis @ np.asarray(p_WT0, float)) + env.gap_m)
        return env.sign * axis, env.sign * float(o)

    def cosimulation_fmu(self, env, *, fmi_version, plant_step_s):
        """The scenario's own FMU (the resolved, absolute path), its parameters and step."""
        return (Path(env.fmu_path), {p.name: float(p.value) for p in env.parameters},
                env.communication_step_s or plant_step_s, env)


KIND = register(FmuEnvironmentKind())
