"""What the project's own FMUs are: the variable tables of every model (the
environments, the velocity-controlled arm, the reference and the hybrid
controller), the single source of truth that ``fmu_build`` writes into each
``modelDescription.xml`` and into the generated C header the sources include.

The parameters the native environments also have take their default start
values from the default config instances (``config.GuidedSpring()``,
``Wall()``, ``CartesianApproach()``), and the controller's from the
controller configs, so native and FMU parts have one set of defaults.
Building, caching and the XML live in :mod:`hybrid_systems.fmu_build`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_systems import locations
from hybrid_systems.arm import (FLANGE_TO_SENSOR, GRIPPER_TO_TCP, SENSOR_TO_GRIPPER,
                                YUMI_HOME_Q, YUMI_RIGHT_ARM_TABLE)
from hybrid_systems.config import (
    DEFAULT_T_VR_S, DecoupledHybridController, ModifiedHybridController, ContactSwitchConfig,
)
from hybrid_systems.config import CartesianApproach as _CartesianApproachDefaults
from hybrid_systems.config import GuidedSpring as _GuidedSpringDefaults
from hybrid_systems.config import Wall as _WallDefaults

__all__ = [
    "UNITS", "Variable", "Model", "MODELS",
    "arm_default_chain", "transform_names", "transform_values",
    "CONTROLLER_C_FILE", "CONTROLLER_SOURCES", "CONTROLLER_SCHEMES", "CONTROLLER_NULL_SPACES",
    "CONTROLLER_MAX_JOINTS", "SPATIAL_SUFFIXES", "controller_model", "controller_model_name",
    "model_with_test_hooks",
]

# ---------------------------------------------------------------------------
# model metadata
# ---------------------------------------------------------------------------

# unit name -> SI base unit exponents
UNITS: dict[str, dict[str, int]] = {
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "1": {},
    "1/s": {"s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
}

_C_KIND = {
    ("parameter", "fixed"): "HS_KIND_FIXED_PARAMETER",
    ("parameter", "tunable"): "HS_KIND_TUNABLE_PARAMETER",
    ("input", "continuous"): "HS_KIND_INPUT",
    ("output", "continuous"): "HS_KIND_OUTPUT",
    ("local", "continuous"): "HS_KIND_LOCAL",
}


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    causality: str  # parameter | input | output | local
    variability: str  # fixed | tunable | continuous
    unit: str
    description: str
    start: float | None = None  # parameters and inputs
    min: float | None = None  # smallest legal value (parameters)
    min_open: bool = False  # value must be strictly greater than min
    # ModelStructure (outputs): value references of the knowns they depend on;
    # initial_deps None: on every known (the dependencies attribute is left out)
    output_deps: tuple[int, ...] = ()
    initial_deps: tuple[int, ...] | None = ()


@dataclass(frozen=True)
class Model:
    name: str
    c_file: str
    description: str
    variables: tuple[Variable, ...]
    # A test build: declares the TEST_HOOK_PARAMETERS and is compiled with -DHS_TEST_HOOKS.
    test_hooks: bool = False
    # Shared sources of fmus/src/common/ beyond the runtime (COMMON_SOURCES),
    # .c and .h (the controller's kinematics and pseudo-inverse).
    extra_sources: tuple[str, ...] = ()
    # Name of the generated variable header; None: ``<name>_vars.h``.
    vars_header: str | None = None
    # Extra ``#define NAME VALUE`` lines of the generated header.
    defines: tuple[tuple[str, str], ...] = ()

    @property
    def vars_header_name(self) -> str:
        return self.vars_header or f"{self.name}_vars.h"
    # (macro, nested variable names): array initializers of value references written into
    # the generated header, so the C code indexes groups of variables (the arm's joints).
    c_arrays: tuple[tuple[str, tuple], ...] = ()

    def var(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)


def _numbered(specs, test_hooks):
    """Variables with value references 1..N in order, the test hooks (if any) last.

    ``specs``: (name, causality, variability, unit, description, start, min,
    min_open, output_deps, initial_deps), the dependencies given by name.
    """
    specs = list(specs)
    if test_hooks:
        specs += [
            ("fail_at_time", "parameter", "tunable", "s",
             "Test hook: doStep returns an error once the end of the step reaches this time "
             "(< 0: never)", -1.0, None, False, (), ()),
            ("abort_at_time", "parameter", "tunable", "s",
             "Test hook: doStep calls abort() (kills the process) once the end of the step "
             "reaches this time (< 0: never)", -1.0, None, False, (), ()),
        ]
    vr = {s[0]: i for i, s in enumerate(specs, start=1)}
    return tuple(Variable(name, vr[name], causality, variability, unit, description, start,
                          vmin, min_open, tuple(vr[d] for d in out_deps),
                          None if init_deps is None else tuple(vr[d] for d in init_deps))
                 for (name, causality, variability, unit, description, start, vmin, min_open,
                      out_deps, init_deps) in specs)


def _guided_spring(test_hooks: bool = False) -> Model:
    """GuidedSpring; the parameters the native model shares start at config.GuidedSpring()'s
    defaults."""
    P, I, O = "parameter", "input", "output"
    d = _GuidedSpringDefaults()
    tool_in = ("tool_position", "tool_velocity")
    specs = (
        ("plate_mass", P, "fixed", "kg", "Mass of the guided plate (> 0)",
         d.plate_mass_kg, 0.0, True, (), ()),
        ("spring_stiffness", P, "tunable", "N/m", "Stiffness of the return spring",
         d.stiffness_N_per_m, 0.0, False, (), ()),
        ("guide_damping", P, "tunable", "N.s/m", "Viscous damping of the guide",
         d.guide_damping_N_s_per_m, 0.0, False, (), ()),
        ("travel", P, "fixed", "m", "Travel of the plate: 0 <= s <= travel (> 0)",
         d.travel_m, 0.0, True, (), ()),
        ("end_stop_stiffness", P, "fixed", "N/m",
         "Stiffness of the end stops at s = 0 and s = travel", 1.0e6, 0.0, False, (), ()),
        ("end_stop_damping", P, "fixed", "N.s/m", "Damping of the end stops (push only)",
         50.0, 0.0, False, (), ()),
        ("contact_stiffness", P, "tunable", "N/m", "Penalty stiffness of the tool-plate contact",
         d.contact_stiffness_N_per_m, 0.0, False, (), ()),
        ("contact_damping", P, "tunable", "N.s/m", "Penalty damping of the tool-plate contact",
         d.contact_damping_N_s_per_m, 0.0, False, (), ()),
        ("internal_step", P, "fixed", "s", "Internal integration step (symplectic Euler, > 0)",
         1.0e-4, 0.0, True, (), ()),
        ("tool_position", I, "continuous", "m",
         "Tool tip position along s; 0 = tip at the rest surface of the plate, > 0 toward the "
         "plate", 0.0, None, False, (), ()),
        ("tool_velocity", I, "continuous", "m/s",
         "Tool tip velocity along s; also extrapolates tool_position within a step", 0.0, None,
         False, (), ()),
        ("contact_force", O, "continuous", "N",
         "Force of the tool on the plate along +s (>= 0), end of step", None, None, False,
         tool_in, ("contact_stiffness", "contact_damping") + tool_in),
        ("plate_position", O, "continuous", "m", "Plate position s, end of step",
         None, None, False, tool_in, ()),
        ("plate_velocity", O, "continuous", "m/s", "Plate velocity ds/dt, end of step",
         None, None, False, tool_in, ()),
        ("compression", O, "continuous", "m", "Spring compression (= plate_position), end of step",
         None, None, False, tool_in, ()),
    )
    return Model("GuidedSpring", "guided_spring.c",
                 "Guided spring-loaded plate touched by a tool through a penalty contact",
                 _numbered(specs, test_hooks), test_hooks)


def _spring_damper_wall(test_hooks: bool = False) -> Model:
    """SpringDamperWall; stiffness and damping start at config.Wall()'s defaults."""
    P, I, O = "parameter", "input", "output"
    d = _WallDefaults()
    specs = (
        ("stiffness", P, "tunable", "N/m", "Penalty stiffness of the wall",
         d.contact_stiffness_N_per_m, 0.0, False, (), ()),
        ("damping", P, "tunable", "N.s/m", "Penalty damping of the wall",
         d.contact_damping_N_s_per_m, 0.0, False, (), ()),
        ("wall_position", P, "tunable", "m", "Wall surface position along the tool axis",
         0.0, None, False, (), ()),
        ("tool_position", I, "continuous", "m",
         "Tool tip position along the axis, > 0 into the wall", 0.0, None, False, (), ()),
        ("tool_velocity", I, "continuous", "m/s", "Tool tip velocity along the axis",
         0.0, None, False, (), ()),
        ("contact_force", O, "continuous", "N",
         "Force the tool exerts on the wall along +axis (>= 0), from the inputs set before "
         "doStep", None, None, False, ("tool_position", "tool_velocity"),
         ("stiffness", "damping", "wall_position", "tool_position", "tool_velocity")),
        ("penetration", O, "continuous", "m",
         "max(0, tool_position - wall_position), from the inputs set before doStep",
         None, None, False, ("tool_position",), ("wall_position", "tool_position")),
    )
    return Model("SpringDamperWall", "spring_damper_wall.c",
                 "Static penalty wall (spring-damper contact)", _numbered(specs, test_hooks),
                 test_hooks)


def _pose_matrix(xyz, rpy) -> np.ndarray:
    """4x4 homogeneous transform of URDF xyz / fixed-axis rpy (R = Rz Ry Rx)."""
    (cr, sr), (cp, sp), (cy, sy) = ((np.cos(a), np.sin(a)) for a in rpy)
    X = np.eye(4)
    X[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                 [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                 [-sp, cp * sr, cp * cr]]
    X[:3, 3] = xyz
    return X


def arm_default_chain() -> tuple[np.ndarray, np.ndarray]:
    """The YuMi right arm's chain in the controller FMU's form, from arm.py's table.

    Returns ``(A, X_TS)``: the fixed transforms A_0 .. A_n (4x4 each) of
    ``X_WT(q) = A_0 Rz(q_1) A_1 ... Rz(q_n) A_n`` (A_0 = joint 1's frame in the
    world, the base at the origin; A_n = flange -> sensor -> gripper -> TCP),
    the form ``analysis.plant_kinematics`` reads from the plant, and the pose
    of the sensor frame S in the TCP frame (S = the F/T weld's frame = the
    gripper frame).
    """
    A = [_pose_matrix(row.xyz_m, row.rpy_rad) for row in YUMI_RIGHT_ARM_TABLE]
    A.append(_pose_matrix(*FLANGE_TO_SENSOR) @ _pose_matrix(*SENSOR_TO_GRIPPER)
             @ _pose_matrix(*GRIPPER_TO_TCP))
    return np.stack(A), np.linalg.inv(_pose_matrix(*GRIPPER_TO_TCP))


def transform_names(prefix: str) -> tuple[str, ...]:
    """The 12 parameter names of one fixed transform: ``<prefix>_R11 .. _R33, _px, _py, _pz``
    (the controller FMU's chain_T<i> form)."""
    return (tuple(f"{prefix}_R{r}{c}" for r in (1, 2, 3) for c in (1, 2, 3))
            + tuple(f"{prefix}_p{a}" for a in "xyz"))


def transform_values(prefix: str, X) -> dict[str, float]:
    """{name: value} of a 4x4 transform under :func:`transform_names`."""
    X = np.asarray(X, float)
    return dict(zip(transform_names(prefix), [*X[:3, :3].ravel().tolist(),
                                              *X[:3, 3].tolist()]))


def _transform_specs(prefix, X, what):
    return [(name, "parameter", "fixed", None if "_R" in name else "m",
             f"{what}: {'rotation entry ' + name[-2:] if '_R' in name else 'translation ' + name[-1]}",
             value, None, False, (), ()) for name, value in transform_values(prefix, X).items()]


#: Suffixes of the arm FMU's vector outputs: TCP pose and twist, wrench (with units, what).
ARM_POSE = ((("qw", None, "orientation R_WT, quaternion w (>= 0)"),)
            + tuple((f"q{c}", None, f"orientation R_WT, quaternion {c}") for c in "xyz")
            + tuple((c, "m", f"position p_WT, {c}, in W") for c in "xyz"))
ARM_TWIST = (tuple((f"w{c}", "rad/s", f"angular velocity w_WT, {c}, in W") for c in "xyz")
             + tuple((f"v{c}", "m/s", f"velocity v_WT, {c}, in W") for c in "xyz"))
ARM_WRENCH = (tuple((f"t{c}", "N.m", f"torque about {c}") for c in "xyz")
              + tuple((f"f{c}", "N", f"force along {c}") for c in "xyz"))


def _arm_parameter_specs(A, X_TS) -> list:
    """The arm FMU's parameters: the chain (A_0 .. A_n, axes), the sensor frame, T_VR, q0,
    the environment axis and offset, the integration."""
    P = "parameter"
    n = len(A) - 1
    specs = []
    for i in range(n + 1):
        what = ("W to the frame of joint 1" if i == 0 else
                f"joint {i}'s frame (after its rotation) to "
                + (f"joint {i + 1}'s frame" if i < n else "the TCP frame"))
        specs += _transform_specs(f"chain_T{i}", A[i], f"Fixed transform A_{i}, {what}")
    specs += [(f"chain_axis{i}_{c}", P, "fixed", None,
               f"Axis of joint {i} in its frame, {c} (normalized by the FMU)",
               1.0 if c == "z" else 0.0, None, False, (), ())
              for i in range(1, n + 1) for c in "xyz"]
    specs += _transform_specs("sensor_frame", X_TS, "Pose X_TS of the wrist sensor frame S "
                              "in the TCP frame")
    specs += [(f"time_constant_{i}", P, "fixed", "s",
               f"T_VR of joint {i} in eq. (6), T_VR q'' + q' = q'_r (> 0)",
               float(DEFAULT_T_VR_S), 0.0, True, (), ()) for i in range(1, n + 1)]
    specs += [(f"q_initial_{i}", P, "fixed", "rad",
               f"Position of joint {i} at the start (the arm starts at rest)",
               float(YUMI_HOME_Q[i - 1]), None, False, (), ()) for i in range(1, n + 1)]
    specs += [(f"environment_axis_{c}", P, "fixed", None,
               f"Environment axis a in W, {c} (normalized by the FMU): the direction the tool "
               "pushes", (0.0, 0.0, -1.0)[k], None, False, (), ()) for k, c in enumerate("xyz")]
    specs += [("environment_offset", P, "fixed", "m",
               "tool_position = a . p_WT - environment_offset", 0.0, None, False, (), ()),
              ("internal_step", P, "fixed", "s",
               "Internal step dt of the exact-lag / discrete-plant integration (> 0)",
               1.0e-3, 0.0, True, (), ()),
              ("output_lead", P, "fixed", None,
               "0: the outputs are the joints' state at the end of the step; 1: one internal "
               "step ahead under the held command (cancels a Jacobi master's one-step coupling "
               "delay; docs/fmus.md)", 0.0, None, False, (), ())]
    return specs


def _arm_io_specs(n: int) -> list:
    """The arm FMU's inputs (commands, contact force) and outputs."""
    I, O = "input", "output"
    commands = tuple(f"qdot_cmd_{i}" for i in range(1, n + 1))
    specs = [(c, I, "continuous", "rad/s", f"Velocity command q'_r of joint {i}, held over "
               "the step", 0.0, None, False, (), ()) for i, c in enumerate(commands, start=1)]
    specs += [("contact_force", I, "continuous", "N",
               "Force of the environment on the tool along -a (>= 0 when it pushes back), "
               "e.g. an environment FMU's contact_force", 0.0, None, False, (), ())]

    def out(name, unit, description, deps=commands):
        return (name, O, "continuous", unit, description, None, None, False, deps, None)

    specs += [out(f"q_{i}", "rad", f"Position of joint {i}, end of step")
              for i in range(1, n + 1)]
    specs += [out(f"qd_{i}", "rad/s", f"Velocity of joint {i}, end of step")
              for i in range(1, n + 1)]
    specs += [out(f"tcp_{a}", unit, f"TCP {what}, end of step")
              for a, unit, what in ARM_POSE + ARM_TWIST]
    specs += [out("tool_position", "m", "a . p_WT - environment_offset (an environment FMU's "
                  "tool_position)"),
              out("tool_velocity", "m/s", "a . v_WT (an environment FMU's tool_velocity)")]
    deps = commands + ("contact_force",)
    specs += [out(f"wrench_tcp_{a}", unit, f"Wrench the tool exerts on the environment, {what}, "
                  "about the TCP in W (massless tool; the controller's wrench_measured)", deps)
              for a, unit, what in ARM_WRENCH]
    specs += [out(f"wrench_sensor_{a}", unit, f"Wrench the tool exerts on the environment, "
                  f"{what}, about the sensor frame's origin in S (massless tool)", deps)
              for a, unit, what in ARM_WRENCH]
    return specs


def _velocity_controlled_arm(test_hooks: bool = False) -> Model:
    """VelocityControlledArm: eq. (6) per joint on the YuMi right arm's chain (defaults from
    arm.py; T_VR config.DEFAULT_T_VR_S; initial posture arm.YUMI_HOME_Q). Its chain
    parameters are the controller FMU's (chain_T<i>_*, chain_axis<i>_*)."""
    A, X_TS = arm_default_chain()
    n = len(A) - 1
    specs = _arm_parameter_specs(A, X_TS) + _arm_io_specs(n)
    joints = range(1, n + 1)
    arrays = (
        ("HS_ARM_CHAIN_VRS", tuple(transform_names(f"chain_T{i}") for i in range(n + 1))),
        ("HS_ARM_AXIS_VRS", tuple(tuple(f"chain_axis{i}_{c}" for c in "xyz") for i in joints)),
        ("HS_ARM_SENSOR_FRAME_VRS", transform_names("sensor_frame")),
        ("HS_ARM_TIME_CONSTANT_VRS", tuple(f"time_constant_{i}" for i in joints)),
        ("HS_ARM_INITIAL_POSITION_VRS", tuple(f"q_initial_{i}" for i in joints)),
        ("HS_ARM_VELOCITY_COMMAND_VRS", tuple(f"qdot_cmd_{i}" for i in joints)),
        ("HS_ARM_POSITION_VRS", tuple(f"q_{i}" for i in joints)),
        ("HS_ARM_VELOCITY_VRS", tuple(f"qd_{i}" for i in joints)),
        ("HS_ARM_TCP_POSE_VRS", tuple(f"tcp_{a}" for a, _, _ in ARM_POSE)),
        ("HS_ARM_TCP_TWIST_VRS", tuple(f"tcp_{a}" for a, _, _ in ARM_TWIST)),
        ("HS_ARM_WRENCH_TCP_VRS", tuple(f"wrench_tcp_{a}" for a, _, _ in ARM_WRENCH)),
        ("HS_ARM_WRENCH_SENSOR_VRS", tuple(f"wrench_sensor_{a}" for a, _, _ in ARM_WRENCH)),
        ("HS_ARM_ENVIRONMENT_AXIS_VRS", tuple(f"environment_axis_{c}" for c in "xyz")),
    )
    return Model("VelocityControlledArm", "velocity_controlled_arm.c",
                 "Velocity-controlled serial arm, eq. (6) T_VR q'' + q' = q'_r per joint, with its "
                 "forward kinematics and the wrist wrench of a massless tool",
                 _numbered(specs, test_hooks), test_hooks,
                 extra_sources=("serial_chain.c", "serial_chain.h"),
                 defines=(("HS_ARM_NUM_JOINTS", str(n)),), c_arrays=arrays)


def _rot_z(angle: float) -> np.ndarray:
    X = np.eye(4)
    X[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    return X


def _quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z), w >= 0, of a rotation matrix (Shepperd)."""
    trace = np.trace(R)
    i = int(np.argmax([trace, R[0, 0], R[1, 1], R[2, 2]]))
    if i == 0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        a, b, c = (i - 1, i % 3, (i + 1) % 3)
        s = 2.0 * np.sqrt(1.0 + R[a, a] - R[b, b] - R[c, c])
        q = [0.0] * 4
        q[0] = (R[c, b] - R[b, c]) / s
        q[1 + a] = 0.25 * s
        q[1 + b] = (R[a, b] + R[b, a]) / s
        q[1 + c] = (R[a, c] + R[c, a]) / s
    q = np.asarray(q) * (1.0 if q[0] >= 0 else -1.0)
    return tuple(float(v) for v in q / np.linalg.norm(q))


def _cartesian_approach(test_hooks: bool = False) -> Model:
    """CartesianApproach: the reference of config.CartesianApproach (its defaults), starting
    at the TCP of the arm FMU's default chain and posture (the YuMi home pose)."""
    P, O = "parameter", "output"
    d = _CartesianApproachDefaults()
    A, _ = arm_default_chain()
    X_WT = A[0]
    for q, A_i in zip(YUMI_HOME_Q, A[1:]):
        X_WT = X_WT @ _rot_z(q) @ A_i
    quaternion = _quaternion(X_WT[:3, :3])
    specs = [(f"orientation_q{c}", P, "fixed", None, f"Desired TCP orientation, held: unit "
              f"quaternion {c} (W)", quaternion[k], None, False, (), ())
             for k, c in enumerate("wxyz")]
    specs += [(f"start_{c}", P, "fixed", "m", f"Start of the approach, {c} in W",
               float(X_WT[k, 3] + d.start_offset_m[k]), None, False, (), ())
              for k, c in enumerate("xyz")]
    specs += [(f"direction_{c}", P, "fixed", None, f"Direction of the approach in W, {c} "
               "(normalized by the FMU)", float(d.direction[k]), None, False, (), ())
              for k, c in enumerate("xyz")]
    specs += [("speed", P, "fixed", "m/s", "Speed of the approach (>= 0)", d.speed_m_per_s,
               0.0, False, (), ()),
              ("distance", P, "fixed", "m", "Length of the approach (>= 0)", d.distance_m, 0.0,
               False, (), ()),
              ("start_delay", P, "fixed", "s", "Time before the motion starts (>= 0)",
               d.start_delay_s, 0.0, False, (), ())]
    pose = [(f"q{c}", None, f"orientation quaternion {c}") for c in "wxyz"]
    pose += [(c, "m", f"position {c} in W") for c in "xyz"]
    twist = [(f"w{c}", "rad/s", f"angular velocity {c} in W (0)") for c in "xyz"]
    twist += [(f"v{c}", "m/s", f"velocity {c} in W") for c in "xyz"]
    specs += [(f"pose_desired_{a}", O, "continuous", unit, f"Desired TCP pose: {what}, at the "
               "end of the step", None, None, False, (), None) for a, unit, what in pose]
    specs += [(f"twist_desired_{a}", O, "continuous", unit, f"Desired TCP twist: {what}, at "
               "the end of the step", None, None, False, (), None) for a, unit, what in twist]
    return Model("CartesianApproach", "cartesian_approach.c",
                 "Straight Cartesian approach of the TCP at constant speed, then hold: the "
                 "hybrid controller's reference pose", _numbered(specs, test_hooks), test_hooks)


_FACTORIES = {"GuidedSpring": _guided_spring, "SpringDamperWall": _spring_damper_wall,
              "VelocityControlledArm": _velocity_controlled_arm,
              "CartesianApproach": _cartesian_approach}


# ---------------------------------------------------------------------------
# the hybrid controller (fmus/src/models/hybrid_controller.c)
# ---------------------------------------------------------------------------

#: The controller's model file and its shared sources in fmus/src/common/.
CONTROLLER_C_FILE = "hybrid_controller.c"
CONTROLLER_SOURCES = ("serial_chain.c", "serial_chain.h", "dense_pinv.c", "dense_pinv.h")
#: Spatial directions in Drake's order, as the suffixes of the 6-vector variables.
SPATIAL_SUFFIXES = ("rx", "ry", "rz", "x", "y", "z")
#: Largest joint count the C sources accept (dense_pinv.h, serial_chain.h).
CONTROLLER_MAX_JOINTS = 16
#: The scheme parameter's values.
CONTROLLER_SCHEMES = {"modified": 1.0, "classical": 2.0, "decoupled": 3.0}
#: The null_space parameter's values.
CONTROLLER_NULL_SPACES = {"none": 0.0, "posture": 1.0, "joint_limit": 2.0}


def controller_model_name(num_joints: int) -> str:
    """The modelIdentifier of the controller FMU for ``num_joints`` joints."""
    return f"HybridController{int(num_joints)}"


def _controller_parameter_specs(n: int) -> list:
    """(name, variability, unit, description, default, min, min_open) of every parameter."""
    c = ModifiedHybridController()
    force_pinv = DecoupledHybridController().force_pseudo_inverse
    d_ang, d_lin = c.damping_N_m_s_per_rad, c.damping_N_s_per_m
    F = "fixed"
    out = [
        ("scheme", F, "1", "Control law: 1 = modified (eqs. 12a, 12b), 2 = classical (section "
         "2.2), 3 = decoupled (docs/decoupled_controller.md)", 1.0, None, False),
        ("sample_period", F, "s", "Controller sample period Ts; every communication step must "
         "equal it (one step = one sample)", c.period_s, 0.0, True),
    ]
    out += [(f"task_row_{a}", F, "1", f"1: direction {a} of W is a task row (row of J), 0: not",
             1.0, None, False) for a in SPATIAL_SUFFIXES]
    out += [(f"position_gain_{i}", F, "1/s", f"K_P of joint {i}", 0.25 / DEFAULT_T_VR_S, 0.0,
             True) for i in range(1, n + 1)]
    out += [(f"damping_{a}", F, "N.m.s/rad", f"D of direction {a} (force law v = D^-1 f_e)",
             d_ang[k], 0.0, True) for k, a in enumerate(SPATIAL_SUFFIXES[:3])]
    out += [(f"damping_{a}", F, "N.s/m", f"D of direction {a} (force law v = D^-1 f_e)",
             d_lin[k], 0.0, True) for k, a in enumerate(SPATIAL_SUFFIXES[3:])]
    out += [(f"velocity_feedback_{a}", F, "1", f"P of direction {a}: the term -P J q' of the "
             "modified and decoupled schemes (>= 0)", 0.0, 0.0, False) for a in SPATIAL_SUFFIXES]
    out += [
        ("force_deadband", F, "N", "Deadband on the measured force in force rows (>= 0)",
         c.force_deadband_N, 0.0, False),
        ("torque_deadband", F, "N.m", "Deadband on the measured torque in force rows (>= 0)",
         c.torque_deadband_N_m, 0.0, False),
        ("feedforward_reference_velocity", F, "1", "1: add (S_perp J)^+ x'_d (classical: "
         "J^+ S_perp x'_d) from the twist_desired inputs", 0.0, None, False),
        ("pinv_damping", F, "1", "lambda of the damped least squares (units of the singular "
         "values), applied below manipulability_threshold", c.pseudo_inverse.damping, 0.0, False),
        ("manipulability_threshold", F, "1", "w_0: damping ramps in below w = prod(sigma) < w_0 "
         "(0: never damped)", c.pseudo_inverse.manipulability_threshold, 0.0, False),
        ("force_pinv_damping", F, "1", "lambda of the damped (S J N_p)^+ of the decoupled scheme "
         "(scheme = 3), applied below force_manipulability_threshold", force_pinv.damping, 0.0,
         False),
        ("force_manipulability_threshold", F, "1", "w_0 of (S J N_p)^+: damping ramps in below "
         "w = prod(sigma(S J N_p)) < w_0 (0: never damped; scheme = 3 only)",
         force_pinv.manipulability_threshold, 0.0, False),
        ("position_inverse", F, "1", "Position part of the decoupled scheme (scheme = 3): 0 "
         "joint K_P (S_perp J)^+, 1 gain-weighted k_bar K_P^(1/2) (S_perp J K_P^(1/2))^+",
         0.0, None, False),
        ("cartesian_position_gain", F, "1/s", "k_bar of the gain-weighted position part "
         "(position_inverse = 1)", 0.25 / DEFAULT_T_VR_S, 0.0, True),
        ("null_space", F, "1", "zeta of (I - J^+ J) zeta: 0 none, 1 posture k (q_rest - q), "
         "2 joint limits", 0.0, None, False),
        ("null_space_gain", F, "1/s", "k of the null-space vector", 1.0, 0.0, False),
        ("null_space_margin", F, "rad", "Distance from a joint limit where the push starts "
         "(null_space = 2)", 0.3, 0.0, False),
        ("clamp_null_space", F, "1", "1: scale zeta so that |zeta| <= |q'| (after eq. 26)",
         0.0, None, False),
    ]
    out += [(f"q_rest_{i}", F, "rad", f"Rest posture of joint {i} (null_space = 1)", 0.0, None,
             False) for i in range(1, n + 1)]
    out += [(f"q_lower_{i}", F, "rad", f"Lower position limit of joint {i} (null_space = 2)",
             -3.14159, None, False) for i in range(1, n + 1)]
    out += [(f"q_upper_{i}", F, "rad", f"Upper position limit of joint {i} (null_space = 2)",
             3.14159, None, False) for i in range(1, n + 1)]
    return out + _controller_switch_and_chain_specs(n)


def _controller_switch_and_chain_specs(n: int) -> list:
    """The contact switch's and the kinematic chain's rows of :func:`_controller_parameter_specs`."""

    sw = ContactSwitchConfig()
    F = "fixed"
    out = [
        ("contact_switch", F, "1", "1: the internal contact switch sets the selection; 0: the "
         "selection_* inputs do", 1.0, None, False),
    ]
    out += [(f"switch_{a}", F, "1", f"1: the switch moves direction {a} to force control on "
             "contact", 1.0 if a in sw.directions else 0.0, None, False)
            for a in SPATIAL_SUFFIXES]
    out += [
        ("switch_threshold_force", F, "N", "Switch once |f| > this in a switched translational "
         "direction", sw.threshold_N, 0.0, True),
        ("switch_threshold_torque", F, "N.m", "Switch once |torque| > this in a switched "
         "rotational direction", sw.threshold_N_m, 0.0, True),
        ("release_threshold_force", F, "N", "Contact counts as lost while |f| < this (0 < "
         "release <= threshold)", sw.threshold_N, 0.0, True),
        ("release_threshold_torque", F, "N.m", "Contact counts as lost while |torque| < this",
         sw.threshold_N_m, 0.0, True),
        ("return_to_position_after", F, "s", "Back to position control after contact was lost "
         "this long (<= 0: never)", -1.0, None, False),
        ("initial_force_controlled", F, "1", "1: the switched directions start in force control",
         0.0, None, False),
    ]
    for i in range(n + 1):
        what = ("W to the frame of joint 1" if i == 0 else
                f"joint {i}'s frame (after its rotation) to " +
                (f"joint {i + 1}'s frame" if i < n else "the TCP frame"))
        for r in range(3):
            for k in range(3):
                out.append((f"chain_T{i}_R{r + 1}{k + 1}", F, "1",
                            f"Fixed transform A_{i}, {what}: rotation entry ({r + 1}, {k + 1})",
                            1.0 if r == k else 0.0, None, False))
        for k, a in enumerate("xyz"):
            out.append((f"chain_T{i}_p{a}", F, "m", f"Fixed transform A_{i}, {what}: "
                        f"translation {a}", 0.0, None, False))
    for i in range(1, n + 1):
        for a in "xyz":
            out.append((f"chain_axis{i}_{a}", F, "1", f"Axis of joint {i} in its frame, {a} "
                        "(normalized by the FMU)", 1.0 if a == "z" else 0.0, None, False))
    return out


def _controller_io_specs(n: int) -> tuple[list, list]:
    """(inputs, outputs) as (name, unit, description, start) of the controller."""
    inputs = [(f"q_{i}", "rad", f"Position of joint {i}", 0.0) for i in range(1, n + 1)]
    inputs += [(f"qd_{i}", "rad/s", f"Velocity of joint {i}", 0.0) for i in range(1, n + 1)]
    wrench = [("tx", "N.m", "torque about x"), ("ty", "N.m", "torque about y"),
              ("tz", "N.m", "torque about z"), ("fx", "N", "force along x"),
              ("fy", "N", "force along y"), ("fz", "N", "force along z")]
    inputs += [(f"wrench_measured_{a}", u, f"Measured wrench the tool exerts on the environment, "
                f"{what}, in W (about the TCP)", 0.0) for a, u, what in wrench]
    inputs += [(f"pose_desired_{a}", "1", f"Desired TCP orientation, quaternion {a} (W)",
                1.0 if a == "qw" else 0.0) for a in ("qw", "qx", "qy", "qz")]
    inputs += [(f"pose_desired_{a}", "m", f"Desired TCP position {a} in W", 0.0) for a in "xyz"]
    inputs += [(f"twist_desired_{a}", "rad/s", f"Desired TCP angular velocity {a[1]} in W "
                "(feed-forward only)", 0.0) for a in ("wx", "wy", "wz")]
    inputs += [(f"twist_desired_{a}", "m/s", f"Desired TCP velocity {a[1]} in W (feed-forward "
                "only)", 0.0) for a in ("vx", "vy", "vz")]
    inputs += [(f"wrench_desired_{a}", u, f"Desired wrench f_d (tool on environment), {what}, "
                "in W; read in force-controlled rows only", 0.0) for a, u, what in wrench]
    inputs += [(f"selection_{a}", "1", f"Selection of direction {a} (1 force, 0 position), read "
                "when contact_switch = 0", 0.0) for a in SPATIAL_SUFFIXES]
    outputs = [(f"qdot_cmd_{i}", "rad/s", f"Joint velocity command q'_r of joint {i}, computed "
                "from the inputs at the step's start, to hold over the step")
               for i in range(1, n + 1)]
    outputs += [(f"selection_active_{a}", "1", f"Selection used in the latest sample, direction "
                 f"{a}") for a in SPATIAL_SUFFIXES]
    outputs += [("has_switched", "1", "1 once the contact switch has switched a direction"),
                ("first_switch_time", "s", "Time of the first switch to force control (0 before)")]
    return inputs, outputs


def controller_model(num_joints: int, start_values: dict | None = None,
                     test_hooks: bool = False) -> Model:
    """The controller FMU's Model for ``num_joints`` joints.

    ``start_values``: parameter or input name -> start value written into the model
    description (``hybrid-sim export-controller`` writes a scenario's gains
    and kinematics this way); the others keep their defaults (the config's
    defaults; an identity chain with z axes). Unknown names: KeyError.
    """
    n = int(num_joints)
    if not 1 <= n <= CONTROLLER_MAX_JOINTS:
        raise ValueError(f"num_joints must be in 1..{CONTROLLER_MAX_JOINTS}; got {num_joints!r}")
    P, I, O = "parameter", "input", "output"
    params = _controller_parameter_specs(n)
    start_values = dict(start_values or {})
    inputs, outputs = _controller_io_specs(n)
    unknown = sorted(set(start_values) - {p[0] for p in params} - {i[0] for i in inputs})
    if unknown:
        raise KeyError(f"unknown controller parameters or inputs {unknown}")
    switch_deps = ("contact_switch", "initial_force_controlled",
                   *[f"switch_{a}" for a in SPATIAL_SUFFIXES],
                   *[f"selection_{a}" for a in SPATIAL_SUFFIXES])
    specs = [(name, P, var, unit, desc, float(start_values.get(name, start)), vmin, open_, (), ())
             for name, var, unit, desc, start, vmin, open_ in params]
    specs += [(name, I, "continuous", unit, desc, float(start_values.get(name, start)), None,
               False, (), ()) for name, unit, desc, start in inputs]
    specs += [(name, O, "continuous", unit, desc, None, None, False, (),
               switch_deps if name.startswith("selection_active") else ())
              for name, unit, desc in outputs]
    return Model(controller_model_name(n), CONTROLLER_C_FILE,
                 f"Velocity-based hybrid force/motion controller (modified, classical and decoupled "
                 f"schemes) "
                 f"of a {n}-joint serial arm; one communication step = one sample",
                 _numbered(specs, test_hooks), test_hooks, extra_sources=CONTROLLER_SOURCES,
                 vars_header="HybridController_vars.h",
                 defines=(("HC_NUM_JOINTS", str(n)),))


def model_with_test_hooks(name: str) -> Model:
    """The shipped model ``name`` with the test-hook parameters (``-DHS_TEST_HOOKS``)."""
    return _FACTORIES[name](True)


#: The shipped models (without test hooks), by name.
MODELS: dict[str, Model] = {name: make() for name, make in _FACTORIES.items()}
if tuple(MODELS) != locations.OWN_FMU_MODELS:  # locations names them without importing this
    raise AssertionError(f"locations.OWN_FMU_MODELS {locations.OWN_FMU_MODELS} != {tuple(MODELS)}")
