"""``hybrid-sim export-controller``: the scenario's hybrid controller as FMUs for a vendor.

Writes, into one folder, the controller FMU in FMI 2.0 and 3.0 Co-Simulation
(``HybridController<n>_fmi<2|3>.fmu``, C99 sources and a Linux x86_64 binary
inside) whose start values are the resolved scenario's gains, selection,
switch, kinematic chain, initial posture and reference, and a README.md for
the vendor (ports, units, frames, the sign of the wrench, the timing).
docs/vendors.md, "What a vendor receives", describes the package.
"""

from dataclasses import dataclass
from pathlib import Path

from hybrid_systems.control.fmu_controller import (controller_parameters, desired_wrench_of_switch,
                                                   require_fmu_controller)
from hybrid_systems.control.switch_reference import pose_vector_from_transform
from hybrid_systems.parts import kind_of
from hybrid_systems.resolve import ResolvedScenario, resolve_scenario
from hybrid_systems.robots import robot_plant
from hybrid_systems.fmu_build import build_controller_fmu

__all__ = ["ControllerExport", "controller_start_values", "export_controller",
           "vendor_readme"]



@dataclass
class ControllerExport:
    """What :func:`export_controller` wrote."""

    fmus: list
    readme: Path
    num_joints: int
    start_values: dict


def _python_controller(resolved):
    """The Python controller of the resolved scenario on the robot's own plant."""
    plant, instance, _ = robot_plant(resolved.scenario, q=resolved.q0)
    # The kind's Python law (a kind with a controller FMU has one; require_fmu_controller).
    system = kind_of(resolved.scenario.controller).python_task_factory()
    return system(
        plant, resolved.scenario.controller, model_instance=instance,
        time_constants_s=resolved.time_constants_assumed_s, q_rest=resolved.q0)


def controller_start_values(resolved):
    """(start values, the Python controller) of a ResolvedScenario's controller FMU.

    Parameters as :func:`hybrid_systems.control.fmu_controller.controller_parameters`
    derives them (the contact switch on unless the scenario has an assembly
    task, whose sequencer then drives the selection inputs); inputs: q = q0,
    q' = 0, the reference pose X_WT(q0), f_d of the switch.
    """
    s = resolved.scenario
    require_fmu_controller(s.controller)
    controller = _python_controller(resolved)
    switch = s.contact_switch if s.task is None else None
    values = controller_parameters(controller, switch_config=switch)
    values.update({f"q_{i + 1}": float(v) for i, v in enumerate(resolved.q0.tolist())})
    X_WT0, _ = controller.tcp_kinematics(resolved.q0)
    pose = pose_vector_from_transform(X_WT0).tolist()
    values.update(dict(zip([f"pose_desired_{a}" for a in ("qw", "qx", "qy", "qz", "x", "y", "z")],
                           pose)))
    wrench = desired_wrench_of_switch(switch).tolist()
    values.update(dict(zip([f"wrench_desired_{a}" for a in ("tx", "ty", "tz", "fx", "fy", "fz")],
                           wrench)))
    return values, controller


def export_controller(scenario, *, name, out_dir, scenario_dir=None, fmi_versions=(2, 3)):
    """Writes the controller FMUs and README.md of ``scenario`` into ``out_dir``.

    ``scenario``: a Scenario (resolved here) or a ResolvedScenario. Returns a
    :class:`ControllerExport`.
    """

    resolved = (scenario if isinstance(scenario, ResolvedScenario)
                else resolve_scenario(scenario, scenario_dir))
    values, controller = controller_start_values(resolved)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n = controller._n
    fmus = [build_controller_fmu(n, version, out_dir=out, start_values=values)
            for version in fmi_versions]
    readme = out / "README.md"
    readme.write_text(vendor_readme(resolved, name=name, values=values, num_joints=n,
                                    fmu_names=[p.name for p in fmus]))
    return ControllerExport(fmus=fmus, readme=readme, num_joints=n, start_values=values)


def _row(names, values, digits=6):
    return ", ".join(f"{k} = {values[k]:.{digits}g}" for k in names)


def vendor_readme(resolved, *, name, values, num_joints, fmu_names):
    """The README.md of an export: what the FMU is, its ports, units, frames, timing."""
    s = resolved.scenario
    n = num_joints
    scheme = _SCHEME_NAMES[values["scheme"]]
    rows = [a for a in ("rx", "ry", "rz", "x", "y", "z") if values[f"task_row_{a}"] == 1.0]
    switched = [a for a in ("rx", "ry", "rz", "x", "y", "z") if values.get(f"switch_{a}") == 1.0]
    switch_text = (
        f"on: directions {switched} switch from position to force control once "
        f"|f| > {values['switch_threshold_force']:g} N (|torque| > "
        f"{values['switch_threshold_torque']:g} N m); contact counts as lost below "
        f"{values['release_threshold_force']:g} N; return to position control after "
        + (f"{values['return_to_position_after']:g} s of loss"
           if values["return_to_position_after"] > 0 else "never (no return)")
        if values["contact_switch"] == 1.0 else
        "off: the selection_* inputs choose force (1) or position (0) control per direction")
    gains = _row([f"position_gain_{i}" for i in range(1, n + 1)], values)
    damping = _row([f"damping_{a}" for a in ("rx", "ry", "rz", "x", "y", "z")], values)
    fields = dict(
        name=name, description=s.description, files=", ".join(f"`{f}`" for f in fmu_names),
        scheme=scheme, n=n, rows=rows, gains=gains, damping=damping, switch_text=switch_text,
        tcp_frame=s.controller.tcp_frame,
        feedforward="on" if values["feedforward_reference_velocity"] == 1.0 else "off",
        decoupled_singularity=(_decoupled_text(values) if values["scheme"] == 3.0 else ""),
        **{k: values[k] for k in ("pinv_damping", "manipulability_threshold", "force_deadband",
                                  "torque_deadband", "sample_period")})
    return _README.format(**fields)


#: The README's name of each ``scheme`` value (fmu_models.CONTROLLER_SCHEMES).
_SCHEME_NAMES = {1.0: "modified (eqs. 12a, 12b)", 2.0: "classical (section 2.2)",
                 3.0: "decoupled (modified position part, force correction in the null "
                      "space of the position rows)"}

def _decoupled_text(values):
    """The decoupled scheme's paragraph of "Near singular postures" (and its position part)."""
    text = _DECOUPLED_SINGULARITY.format(**values)
    if values.get("position_inverse") == 1.0:
        text += _GAIN_WEIGHTED.format(**values)
    return text


#: The decoupled scheme's paragraph of "Near singular postures".
_DECOUPLED_SINGULARITY = """
Decoupled scheme: the force correction goes through (S J N_p)^+, damped the
same way with its own lambda = {force_pinv_damping:g} below the
manipulability {force_manipulability_threshold:g} of S J N_p (its singular
values measure how far the force rows are from the position rows' row space,
m for a translational row). Damping changes its gains only, never its range:
the force correction still moves no position-controlled direction.
"""

#: The decoupled scheme's gain-weighted position part (position_inverse = 1).
_GAIN_WEIGHTED = """
Position part: gain-weighted (position_inverse = 1), q'_r,p = k_bar K_P^(1/2)
(S_perp J K_P^(1/2))^+ x_e with k_bar = {cartesian_position_gain:g} 1/s, so the
position-controlled directions converge at the one rate k_bar whatever the
spread of K_P (S_perp J q'_r,p = k_bar x_e); its inverse is damped as J^+.
"""


#: The vendor README (docs/vendors.md); fields filled by :func:`vendor_readme`.
_README = """# Hybrid force/motion controller FMU: scenario `{name}`

{description}

Files: {files} (FMI Co-Simulation, version in the name; C99
sources in `sources/`, a Linux x86_64 binary in `binaries/`). Written by
`hybrid-sim export-controller` of the hybrid_systems project; every start value
below is the resolved scenario's. Rebuild the binary for another platform from
`sources/` (C99, libc and libm only; FMI 3: `sources/buildDescription.xml`).

## What it computes

The velocity-based hybrid force/motion controller of Listmann, Hans and
Wahrburg, {scheme} scheme, for a {n}-joint serial arm with a velocity
interface (each joint follows T_VR q'' + q' = q'_r):

    modified:  q'_r = K_P (S_perp J)^+ x_e + (S J)^+ (D^-1 (f_d - f) - P J q') + (I - J^+ J) zeta
    classical: q'_r = K_P J^+ S_perp x_e + J^+ S D^-1 (f_d - f) + (I - J^+ J) zeta
    decoupled: q'_r = K_P (S_perp J)^+ x_e + (S J N_p)^+ (D^-1 (f_d - f) - P J q')
                      + (I - J^+ J) zeta,   N_p = I - (S_perp J)^+ (S_perp J)

J: rows {rows} of the TCP's spatial Jacobian (computed inside the FMU from
the chain parameters `chain_*`), x_e = [rotation vector of R_d R^T; p_d - p],
S the selection (1 = force-controlled), every pseudo-inverse a damped least
squares one (lambda = {pinv_damping:g} ramped in below manipulability
{manipulability_threshold:g}).

Gains: {gains} (1/s); {damping} (N s/m and N m s/rad);
deadbands {force_deadband:g} N, {torque_deadband:g} N m.
Contact switch: {switch_text}.

## Timing: one communication step = one controller sample

Use the communication step Ts = sample_period = {sample_period:g} s (another
step size is an error). doStep(t, Ts) reads the inputs you set before it, as
their values at t, runs the contact switch at t and outputs q'_r(t), the joint
velocity command to apply (hold) over [t, t + Ts). Before the first step the
command is 0. A Gauss-Seidel master that steps the controller before the arm
applies q'_r(t) over [t, t + Ts), as the project's Drake loop does; a Jacobi
master (all FMUs stepped on the values of t) applies it one sample later.

## Inputs (set before every doStep)

| name | unit | meaning |
|---|---|---|
| `q_1` .. `q_{n}` | rad | joint positions, chain order (start: the scenario's initial posture) |
| `qd_1` .. `qd_{n}` | rad/s | joint velocities |
| `wrench_measured_tx ty tz` | N m | measured torque at the TCP, in W |
| `wrench_measured_fx fy fz` | N | measured force at the TCP, in W |
| `pose_desired_qw qx qy qz` | 1 | desired TCP orientation, unit quaternion of R_WT (w first) |
| `pose_desired_x y z` | m | desired TCP position in W (start: the TCP at the initial posture) |
| `twist_desired_wx .. vz` | rad/s, m/s | reference velocity in W (used with feed-forward only: {feedforward}) |
| `wrench_desired_tx .. fz` | N m, N | f_d, read in force-controlled directions only |
| `selection_rx .. z` | 1 | selection when the internal switch is off |

**Sign of the wrench:** `[torque; force]` about the TCP origin, expressed in the
base frame W, as the wrench the **tool exerts on the environment**. Pressing down
on a surface below the tool gives `wrench_measured_fz < 0`; the F/T sensor's
reading (the environment on the tool) is its negative. With f_d = 0 a tool
that presses down is commanded up.

**Frames:** W is the robot's base frame (the world of the chain: `chain_T0_*`
is the transform from W to joint 1's frame); T is the TCP frame `{tcp_frame}`
(`chain_T{n}_*` ends there). Joint i rotates about `chain_axis{{i}}_*` in its frame.

## Outputs

| name | unit | meaning |
|---|---|---|
| `qdot_cmd_1` .. `qdot_cmd_{n}` | rad/s | joint velocity command q'_r of the latest sample |
| `selection_active_rx .. z` | 1 | the selection that sample used |
| `has_switched`, `first_switch_time` | 1, s | whether and when the switch first moved to force control |

## Near singular postures

Below the manipulability threshold the damping bounds every gain of J^+ by
1 / (2 lambda): the command stays finite through a singularity (it loses
accuracy in the least-manipulable direction instead). With damping 0 the exact
pseudo-inverse is used and the command grows like 1 / sigma_min.
{decoupled_singularity}"""
