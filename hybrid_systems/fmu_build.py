"""Build the project's own FMUs (C99, FMI 2.0 and FMI 3.0 Co-Simulation): the
environments and the velocity-controlled arm of eq. (6).

The variable metadata below is the single source of truth: it is written into
each ``modelDescription.xml`` and into a generated C header
(``<Model>_vars.h``) that the C sources include, so the XML and the binary
cannot disagree about value references, defaults or causalities.

The parameters the native environments also have (plate mass, stiffnesses,
dampings, travel) take their default start values from the default instances
``hybrid_systems.config.GuidedSpring()`` and ``Wall()``, so the native and the
FMU environments have one set of defaults.

Usage::

    hybrid-sim build-fmus [--force] [--out-dir DIR]
    python -m hybrid_systems.fmu_build [--force] [--out-dir DIR]

By default archives go to the per-user cache,
``<cache>/fmus/<source key>/<Model>_fmi<2|3>.fmu`` (:func:`default_out_dir`;
``<cache>`` is :func:`hybrid_systems.paths.cache_dir`), never into the package
folder. The source key is a digest of everything an archive is built from, so
builds of different sources never overwrite each other. Test builds
(``test_hooks=True``) add the ``fail_at_time`` and ``abort_at_time``
parameters, compiled in with ``-DHS_TEST_HOOKS``. See docs/fmus.md.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from hybrid_systems import paths
from hybrid_systems.arm import (FLANGE_TO_SENSOR, GRIPPER_TO_TCP, SENSOR_TO_GRIPPER,
                                YUMI_HOME_Q, YUMI_RIGHT_ARM_TABLE)
from hybrid_systems.config import (
    DEFAULT_T_VR_S, DecoupledHybridController, ModifiedHybridController, ContactSwitchConfig,
)
from hybrid_systems.config import CartesianApproach as _CartesianApproachDefaults
from hybrid_systems.config import GuidedSpring as _GuidedSpringDefaults
from hybrid_systems.config import Wall as _WallDefaults
from hybrid_systems.errors import HybridSystemsError

__all__ = [
    "FmuBuildError",
    "MODELS",
    "FMI_VERSIONS",
    "TEST_HOOK_PARAMETERS",
    "build_fmu",
    "build_fmus",
    "ensure_fmu",
    "ensure_fmus",
    "fmu_path",
    "default_out_dir",
    "source_key",
    "fmi_include_dir",
    "controller_model",
    "controller_model_name",
    "build_controller_fmu",
    "ensure_controller_fmu",
    "main",
]

SRC_DIR = paths.fmu_sources_dir()
COMMON_DIR = SRC_DIR / "common"
MODELS_DIR = SRC_DIR / "models"

FMI_VERSIONS = paths.OWN_FMI_VERSIONS

#: Parameters only a test build (``test_hooks=True``, ``-DHS_TEST_HOOKS``) has.
TEST_HOOK_PARAMETERS = ("fail_at_time", "abort_at_time")
TEST_HOOKS_FLAG = "-DHS_TEST_HOOKS"

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"]
# Keep internal symbols private (only the fmi2*/fmi3* functions are exported,
# they carry visibility("default") from the FMI headers) and refuse to link
# if anything outside libc and libm would be needed at load time.
EXTRA_FLAGS = ["-fvisibility=hidden", "-Wl,-z,defs"]
# The math library (sqrt, sin, atan2 of the controller's kinematics), after the sources.
LDLIBS = ["-lm"]


class FmuBuildError(HybridSystemsError, RuntimeError):
    """Raised when an FMU cannot be built; names the model and carries gcc's stderr."""

    def __init__(self, model: str, fmi_version: int, message: str, stderr: str = ""):
        self.model = model
        self.fmi_version = fmi_version
        self.stderr = stderr
        text = f"building {model} (FMI {fmi_version}.0) failed: {message}"
        if stderr:
            text += "\n--- compiler output ---\n" + stderr.rstrip()
        super().__init__(text)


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

    @property
    def token(self) -> str:
        """GUID / instantiationToken; changes whenever the interface or a source changes."""
        text = (self.name + "|" + "|".join(repr(v) for v in self.variables)
                + f"|test_hooks={self.test_hooks}|defines={self.defines}|sources={source_key()}")
        return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "hybrid_systems:" + text)) + "}"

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


#: The shipped models (without test hooks), by name.
MODELS: dict[str, Model] = {name: make() for name, make in _FACTORIES.items()}
if tuple(MODELS) != paths.OWN_FMU_MODELS:  # paths resolves our names without importing this
    raise AssertionError(f"paths.OWN_FMU_MODELS {paths.OWN_FMU_MODELS} != {tuple(MODELS)}")

COMMON_SOURCES = ("fmu_core.c", "fmu_core.h", "model.h")
GLUE = {2: "fmi2_glue.c", 3: "fmi3_glue.c"}
BINARY_DIR = {2: "linux64", 3: "x86_64-linux"}

LOG_CATEGORIES = (
    ("logStatusError", "Errors (always reported)"),
    ("logStatusWarning", "Warnings (always reported)"),
    ("logInfo", "Diagnostics, only with debug logging on"),
)


# ---------------------------------------------------------------------------
# paths
# ---------------------------------------------------------------------------


def _check(model: str, fmi_version: int, test_hooks: bool = False) -> Model:
    if model not in MODELS:
        raise KeyError(f"unknown model {model!r}; known: {sorted(MODELS)}")
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be one of {list(FMI_VERSIONS)}, not {fmi_version!r}")
    return _FACTORIES[model](True) if test_hooks else MODELS[model]


def source_key() -> str:
    """Digest (16 hex digits) of every input of the builds: the C sources, this
    module (the metadata and the XML writers) and the compiler flags."""
    digest = hashlib.sha256()
    extra = sorted({f for m in MODELS.values() for f in m.extra_sources} | set(CONTROLLER_SOURCES))
    files = [COMMON_DIR / f for f in (*COMMON_SOURCES, *GLUE.values(), *extra)]
    files += [MODELS_DIR / m.c_file for m in MODELS.values()]
    files += [MODELS_DIR / CONTROLLER_C_FILE]
    files.append(Path(__file__).resolve())
    for f in files:
        digest.update(f.name.encode() + b"\0")
        try:
            digest.update(f.read_bytes())
        except FileNotFoundError:
            digest.update(b"<missing>")
        digest.update(b"\0")
    digest.update(" ".join(CFLAGS + EXTRA_FLAGS + LDLIBS).encode())
    return digest.hexdigest()[:16]


def default_out_dir() -> Path:
    """Where builds go by default: ``<cache>/fmus/<source key>`` (not created here)."""
    return paths.cache_dir() / "fmus" / source_key()


def fmu_path(model: str, fmi_version: int) -> Path:
    """Path of the archive ``<default_out_dir>/<model>_fmi<fmi_version>.fmu`` (not built
    here; :func:`ensure_fmu` builds it)."""
    _check(model, fmi_version)
    return default_out_dir() / f"{model}_fmi{fmi_version}.fmu"


def fmi_include_dir() -> Path:
    """Folder with the standard FMI headers shipped in the fmpy wheel."""
    # lazy: fmpy is heavy; loaded only when this runs
    import fmpy

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file() or not (path / "fmi3Functions.h").is_file():
        raise FileNotFoundError(f"FMI headers not found in {path}")
    return path


def _archive_token(archive: Path, fmi_version: int) -> str | None:
    """The guid / instantiationToken of an archive, None if it is not a readable FMU of
    this FMI version with its binary."""
    try:
        with zipfile.ZipFile(archive) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
            names = set(zf.namelist())
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return None
    binary = f"binaries/{BINARY_DIR[fmi_version]}/{root.get('modelName')}.so"
    if root.get("fmiVersion") != f"{fmi_version}.0" or binary not in names:
        return None
    return root.get("guid") or root.get("instantiationToken")


def _is_stale(model: Model, fmi_version: int, archive: Path) -> bool:
    """True unless ``archive`` is an FMU built from the current sources and metadata
    (its token, a digest of both, equals the model's)."""
    if not archive.is_file():
        return True
    return _archive_token(archive, fmi_version) != model.token


# ---------------------------------------------------------------------------
# generated files
# ---------------------------------------------------------------------------


def _fmt(x: float) -> str:
    return repr(float(x))


def _c_double(x: float) -> str:
    text = repr(float(x))
    if "e" not in text and "." not in text:
        text += ".0"
    return text


def _vars_header(model: Model) -> str:
    n = max(v.vr for v in model.variables)
    if sorted(v.vr for v in model.variables) != list(range(1, n + 1)):
        raise ValueError(f"{model.name}: value references must be 1..N without gaps")
    by_vr = {v.vr: v for v in model.variables}
    lines = [
        f"/* {model.vars_header_name} - GENERATED by hybrid_systems/fmu_build.py, do not edit. */",
        f"#ifndef HS_{model.name.upper()}_VARS_H",
        f"#define HS_{model.name.upper()}_VARS_H",
        "",
        f'#define HS_GENERATED_IDENTIFIER "{model.name}"',
        f'#define HS_GENERATED_TOKEN "{model.token}"',
        f"#define HS_GENERATED_NUM_VARS {n}u",
        "#if HS_GENERATED_NUM_VARS >= HS_MAX_VARS",
        '#error "more variables than HS_MAX_VARS (model.h)"',
        "#endif",
        *[f"#define {name} {value}" for name, value in model.defines],
        "",
    ]
    if model.test_hooks:
        lines += ["/* A test build: it declares the test hooks, so it must be compiled with them. */",
                  "#ifndef HS_TEST_HOOKS",
                  f'#error "this {model.name} variant declares the test hooks: compile with '
                  f'{TEST_HOOKS_FLAG}"',
                  "#endif", ""]
    else:
        lines += ["/* A shipped build: no test hooks. */",
                  "#ifdef HS_TEST_HOOKS",
                  f'#error "this {model.name} variant has no test hooks: compile without '
                  f'{TEST_HOOKS_FLAG}"',
                  "#endif", ""]
    for v in model.variables:
        lines.append(f"#define VR_{v.name} {v.vr}u")
    lines.append("")
    for name, groups in model.c_arrays:
        lines.append(f"#define {name} {_c_initializer(groups)}")
    lines += ["", "#define HS_GENERATED_VAR_TABLE { \\", '    {"time", HS_KIND_LOCAL, 0.0, 0.0, 0}, \\']
    for vr in range(1, n + 1):
        v = by_vr[vr]
        kind = _C_KIND[(v.causality, v.variability)]
        start = _c_double(v.start if v.start is not None else 0.0)
        vmin = _c_double(v.min) if v.min is not None else "-1.0e308"
        lines.append(f'    {{"{v.name}", {kind}, {start}, {vmin}, {int(v.min_open)}}}, \\')
    lines += ["}", "", "#endif", ""]
    return "\n".join(lines)


def _c_initializer(names) -> str:
    """A C initializer of value-reference macros: a name, or nested tuples of names."""
    if isinstance(names, str):
        return f"VR_{names}"
    return "{" + ", ".join(_c_initializer(n) for n in names) + "}"


def _indent(elem: ET.Element) -> None:
    ET.indent(elem, space="  ")


def _unit_definitions(parent: ET.Element, model: Model) -> None:
    used = sorted({v.unit for v in model.variables if v.unit is not None} | {"s"})
    units = ET.SubElement(parent, "UnitDefinitions")
    for name in used:
        u = ET.SubElement(units, "Unit", name=name)
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})


def _log_categories(parent: ET.Element) -> None:
    cats = ET.SubElement(parent, "LogCategories")
    for name, desc in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=desc)


def _default_experiment(parent: ET.Element) -> None:
    ET.SubElement(parent, "DefaultExperiment", startTime="0.0", stopTime="1.0", stepSize="0.001")


def _c_sources(model: Model, fmi_version: int) -> list[str]:
    return ["fmu_core.c", GLUE[fmi_version], model.c_file,
            *[f for f in model.extra_sources if f.endswith(".c")]]


def _variable_attributes(v):
    """The attributes a variable has in both FMI versions' modelDescription."""
    attrs = {
        "name": v.name,
        "valueReference": str(v.vr),
        "description": v.description,
        "causality": v.causality,
        "variability": v.variability,
    }
    if v.causality == "output":
        attrs["initial"] = "calculated"
    return attrs


def _value_attributes(v: Variable) -> dict:
    """unit, start and (closed) min of a Real / Float64 variable, the same in FMI 2 and 3."""
    attrs = {"unit": v.unit} if v.unit is not None else {}
    if v.start is not None:
        attrs["start"] = _fmt(v.start)
    if v.min is not None and not v.min_open:
        attrs["min"] = _fmt(v.min)
    return attrs


def _root_attributes(model: Model, version: int) -> dict:
    """The fmiModelDescription attributes; the model's token is FMI 2's guid and FMI 3's
    instantiationToken."""
    attrs = {"fmiVersion": f"{version}.0", "modelName": model.name,
             "guid" if version == 2 else "instantiationToken": model.token,
             "description": model.description, "author": "hybrid_systems project",
             "version": "1.0", "generationTool": "hybrid_systems.fmu_build",
             "variableNamingConvention": "flat"}
    if version == 2:
        attrs["numberOfEventIndicators"] = "0"
    return attrs


def _model_description_fmi2(model: Model) -> str:
    root = ET.Element("fmiModelDescription", _root_attributes(model, 2))
    cs = ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": model.name,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "false",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false",
        },
    )
    files = ET.SubElement(cs, "SourceFiles")
    for f in _c_sources(model, 2):
        ET.SubElement(files, "File", name=f)
    _unit_definitions(root, model)
    _log_categories(root)
    _default_experiment(root)
    mv = ET.SubElement(root, "ModelVariables")
    index = {}
    for i, v in enumerate(sorted(model.variables, key=lambda v: v.vr), start=1):
        index[v.vr] = i
        attrs = _variable_attributes(v)
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        ET.SubElement(sv, "Real", _value_attributes(v))
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in sorted(model.variables, key=lambda v: v.vr) if v.causality == "output"]
    out_el = ET.SubElement(ms, "Outputs")
    for v in outputs:
        deps = [index[d] for d in v.output_deps]
        ET.SubElement(
            out_el,
            "Unknown",
            {
                "index": str(index[v.vr]),
                "dependencies": " ".join(map(str, deps)),
                "dependenciesKind": " ".join("dependent" for _ in deps),
            },
        )
    init_el = ET.SubElement(ms, "InitialUnknowns")
    for v in outputs:
        attrs = {"index": str(index[v.vr])}
        if v.initial_deps is not None:
            attrs["dependencies"] = " ".join(str(index[d]) for d in v.initial_deps)
        ET.SubElement(init_el, "Unknown", attrs)
    _indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _model_description_fmi3(model: Model) -> str:
    root = ET.Element("fmiModelDescription", _root_attributes(model, 3))
    ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": model.name,
            "needsExecutionTool": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canGetAndSetFMUState": "true",
            "canSerializeFMUState": "true",
            "providesDirectionalDerivatives": "false",
            "providesAdjointDerivatives": "false",
            "providesPerElementDependencies": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "maxOutputDerivativeOrder": "0",
            "providesIntermediateUpdate": "false",
            "mightReturnEarlyFromDoStep": "false",
            "canReturnEarlyAfterIntermediateUpdate": "false",
            "hasEventMode": "false",
            "providesEvaluateDiscreteStates": "false",
        },
    )
    _unit_definitions(root, model)
    _log_categories(root)
    _default_experiment(root)
    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(
        mv,
        "Float64",
        {
            "name": "time",
            "valueReference": "0",
            "description": "Simulation time",
            "causality": "independent",
            "variability": "continuous",
            "unit": "s",
        },
    )
    for v in sorted(model.variables, key=lambda v: v.vr):
        attrs = _variable_attributes(v)
        attrs.update(_value_attributes(v))
        ET.SubElement(mv, "Float64", attrs)
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in sorted(model.variables, key=lambda v: v.vr) if v.causality == "output"]
    for v in outputs:
        ET.SubElement(
            ms,
            "Output",
            {
                "valueReference": str(v.vr),
                "dependencies": " ".join(map(str, v.output_deps)),
                "dependenciesKind": " ".join("dependent" for _ in v.output_deps),
            },
        )
    for v in outputs:
        attrs = {"valueReference": str(v.vr)}
        if v.initial_deps is not None:
            attrs["dependencies"] = " ".join(map(str, v.initial_deps))
        ET.SubElement(ms, "InitialUnknown", attrs)
    _indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _build_description_fmi3(model: Model) -> str:
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model.name)
    sfs = ET.SubElement(bc, "SourceFileSet", language="C99")
    for f in _c_sources(model, 3):
        ET.SubElement(sfs, "SourceFile", name=f)
    _indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


# ---------------------------------------------------------------------------
# build
# ---------------------------------------------------------------------------


def _check_platform(model: str, fmi_version: int) -> None:
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuBuildError(
            model, fmi_version, f"only x86_64 Linux binaries are built (this is {sys.platform}/{platform.machine()})"
        )


def stage_fmu(model_name: str, fmi_version: int, stage_dir: Path, test_hooks: bool = False) -> Path:
    """Write modelDescription.xml and sources/ of one FMU into stage_dir (no binary)."""
    return _stage_model(_check(model_name, fmi_version, test_hooks), fmi_version, stage_dir)


def _stage_model(model: Model, fmi_version: int, stage_dir: Path) -> Path:
    """:func:`stage_fmu` of a Model object (the controller's are made per joint count)."""
    stage_dir = Path(stage_dir)
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    sources = stage_dir / "sources"
    sources.mkdir(parents=True)
    for f in (*COMMON_SOURCES, *model.extra_sources):
        shutil.copy2(COMMON_DIR / f, sources / f)
    shutil.copy2(COMMON_DIR / GLUE[fmi_version], sources / GLUE[fmi_version])
    for f in model.extra_sources:
        shutil.copy2(COMMON_DIR / f, sources / f)
    shutil.copy2(MODELS_DIR / model.c_file, sources / model.c_file)
    (sources / model.vars_header_name).write_text(_vars_header(model))
    if fmi_version == 2:
        md = _model_description_fmi2(model)
    else:
        md = _model_description_fmi3(model)
        (sources / "buildDescription.xml").write_text(_build_description_fmi3(model))
    (stage_dir / "modelDescription.xml").write_text(md)
    return stage_dir


def _compile(model: Model, fmi_version: int, stage_dir: Path) -> Path:
    gcc = shutil.which("gcc")
    if gcc is None:
        raise FmuBuildError(model.name, fmi_version, "gcc not found on PATH")
    sources = stage_dir / "sources"
    out_dir = stage_dir / "binaries" / BINARY_DIR[fmi_version]
    out_dir.mkdir(parents=True, exist_ok=True)
    binary = out_dir / f"{model.name}.so"
    cmd = [
        gcc,
        *CFLAGS,
        *EXTRA_FLAGS,
        *([TEST_HOOKS_FLAG] if model.test_hooks else []),
        f"-I{sources}",
        f"-I{fmi_include_dir()}",
        *[str(sources / f) for f in _c_sources(model, fmi_version)],
        "-o",
        str(binary),
        *LDLIBS,
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuBuildError(
            model.name, fmi_version, f"gcc exited with status {proc.returncode}: {' '.join(cmd)}", proc.stderr
        )
    return binary


def zip_fmu(stage_dir: Path, archive: Path) -> Path:
    """Zip an extracted FMU directory into archive (atomically replaced)."""
    archive.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=archive.name + ".", suffix=".tmp", dir=archive.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(stage_dir.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(stage_dir).as_posix())
        os.chmod(tmp, 0o644)
        os.replace(tmp, archive)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return archive


def _out_dir(out_dir, test_hooks: bool) -> Path:
    if out_dir is not None:
        return Path(out_dir).expanduser().resolve()
    # Test builds never take the shipped archives' place in the cache.
    return default_out_dir() / "test_hooks" if test_hooks else default_out_dir()


def build_fmu(model_name: str, fmi_version: int, out_dir: str | os.PathLike | None = None,
              test_hooks: bool = False) -> Path:
    """Build one FMU archive ``<out_dir>/<model>_fmi<version>.fmu`` and return its path.

    Parameters
    ----------
    model_name : str
        One of :data:`MODELS` (``GuidedSpring``, ``SpringDamperWall``).
    fmi_version : int
        2 or 3.
    out_dir : path, optional
        Output folder (created). Default: :func:`default_out_dir`, or its
        ``test_hooks/`` subfolder for a test build.
    test_hooks : bool
        A test build: compiled with ``-DHS_TEST_HOOKS`` and declaring the
        tunable parameters ``fail_at_time`` (doStep returns Error once the end
        of the step reaches it) and ``abort_at_time`` (doStep calls abort()
        there), both in s, -1 = never. The shipped archives have neither.
    """
    model = _check(model_name, fmi_version, test_hooks)
    return _build_model(model, fmi_version, _out_dir(out_dir, test_hooks))


def _build_model(model: Model, fmi_version: int, out: Path) -> Path:
    _check_platform(model.name, fmi_version)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".{model.name}_fmi{fmi_version}_", dir=out) as tmp:
        stage = _stage_model(model, fmi_version, Path(tmp) / "fmu")
        _compile(model, fmi_version, stage)
        return zip_fmu(stage, out / f"{model.name}_fmi{fmi_version}.fmu")


def build_controller_fmu(num_joints: int, fmi_version: int,
                         out_dir: str | os.PathLike | None = None,
                         start_values: dict | None = None, test_hooks: bool = False) -> Path:
    """Build the controller FMU ``<out_dir>/HybridController<n>_fmi<version>.fmu``.

    ``start_values`` as in :func:`controller_model`; ``out_dir`` default:
    :func:`default_out_dir` (only for the default start values: a build with
    other start values needs its own folder, as it has another token).
    """
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be one of {list(FMI_VERSIONS)}, not {fmi_version!r}")
    if out_dir is None and (start_values or test_hooks):
        raise ValueError("a controller build with start values or test hooks needs an out_dir")
    model = controller_model(num_joints, start_values, test_hooks)
    out = default_out_dir() if out_dir is None else Path(out_dir).expanduser().resolve()
    return _build_model(model, fmi_version, out)


def ensure_controller_fmu(num_joints: int, fmi_version: int) -> Path:
    """The controller FMU with default start values in the cache, built if missing or stale
    (the Drake loop sets every parameter before initialization)."""
    model = controller_model(num_joints)
    out = default_out_dir()
    archive = out / f"{model.name}_fmi{fmi_version}.fmu"
    if not _is_stale(model, fmi_version, archive):
        return archive
    with _build_lock(out):
        if _is_stale(model, fmi_version, archive):
            build_controller_fmu(num_joints, fmi_version)
    return archive


@contextlib.contextmanager
def _build_lock(out_dir: Path):
    """Serialize builds into one folder across processes (e.g. pytest-xdist workers)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / ".build.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def build_fmus(out_dir: str | os.PathLike | None = None, force: bool = False,
               test_hooks: bool = False) -> list[Path]:
    """Build every shipped archive (each of :data:`MODELS` x FMI 2.0, 3.0).

    Archives that are up to date (built from the current sources and metadata,
    which their token records) are kept unless ``force`` is true. ``out_dir``
    and ``test_hooks`` as in :func:`build_fmu`. Returns the paths of all the
    archives. Raises FmuBuildError if a build fails.
    """
    out = _out_dir(out_dir, test_hooks)
    paths_ = []
    with _build_lock(out):
        for name in MODELS:
            for version in FMI_VERSIONS:
                archive = out / f"{name}_fmi{version}.fmu"
                if force or _is_stale(_check(name, version, test_hooks), version, archive):
                    build_fmu(name, version, out, test_hooks)
                paths_.append(archive)
    return paths_


def ensure_fmu(model_name: str, fmi_version: int) -> Path:
    """The shipped archive of one model and FMI version in the cache, built if it is
    missing or stale: the one place where the project builds its FMUs on demand."""
    model = _check(model_name, fmi_version)
    out = default_out_dir()
    archive = out / f"{model.name}_fmi{fmi_version}.fmu"
    if not _is_stale(model, fmi_version, archive):  # the fast path takes no lock
        return archive
    with _build_lock(out):
        if _is_stale(model, fmi_version, archive):
            build_fmu(model.name, fmi_version, out)
    return archive


def ensure_fmus() -> list[Path]:
    """All shipped archives in the cache, each built if missing or stale."""
    return [ensure_fmu(name, version) for name in MODELS for version in FMI_VERSIONS]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hybrid_systems.fmu_build", description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="rebuild even if the archives are up to date")
    parser.add_argument("--out-dir", type=Path, default=None,
                        help=f"output folder (default: the per-user cache, now {default_out_dir()})")
    args = parser.parse_args(argv)
    try:
        built = build_fmus(out_dir=args.out_dir, force=args.force)
    except FmuBuildError as exc:
        print(exc, file=sys.stderr)
        return 1
    for p in built:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
