"""Identification of the velocity loop's equivalent time constants T_VR,i.

Each joint gets a velocity step on the arm alone (``make_arm_rig``) and a
least-squares fit of q'_i(t) = step (1 - exp(-t / T)) over a window of
``FIT_WINDOW_IN_TIME_CONSTANTS`` T_VR,i (``hybrid-sim identify``;
docs/velocity_loop.md).
"""

from dataclasses import dataclass, field
import math

import numpy as np

from hybrid_systems.arm import YUMI_HOME_Q
from hybrid_systems.config import PiVelocityLoop
from hybrid_systems.errors import ConfigError
from hybrid_systems.velocity_loop.design import (
    FIT_WINDOW_IN_TIME_CONSTANTS,
    fit_first_order_time_constant,
)
from hybrid_systems.velocity_loop.systems import make_arm_rig
from pydrake.systems.analysis import Simulator

__all__ = [
    "JointIdentification",
    "IdentificationResult",
    "identify_velocity_loop",
    "format_identification",
]


@dataclass
class JointIdentification:
    """Fit of one joint's velocity step response."""

    joint: str
    design_time_constant_s: float
    fitted_time_constant_s: float
    rms_fit_error_rad_per_s: float
    step_rad_per_s: float

    @property
    def relative_deviation(self):
        """(fitted - design) / design."""
        return (self.fitted_time_constant_s - self.design_time_constant_s) / self.design_time_constant_s

    @property
    def relative_rms_fit_error(self):
        """RMS fit error / |step|."""
        return self.rms_fit_error_rad_per_s / abs(self.step_rad_per_s)


@dataclass
class IdentificationResult:
    """Per-joint equivalent time constants of a velocity loop."""

    kind: str
    time_step_s: float
    duration_s: list
    joints: list = field(default_factory=list)

    def to_dict(self):
        return {
            "kind": self.kind,
            "time_step_s": self.time_step_s,
            "joints": [{
                "joint": j.joint,
                "design_time_constant_s": j.design_time_constant_s,
                "fitted_time_constant_s": j.fitted_time_constant_s,
                "relative_deviation": j.relative_deviation,
                "rms_fit_error_rad_per_s": j.rms_fit_error_rad_per_s,
                "relative_rms_fit_error": j.relative_rms_fit_error,
                "step_rad_per_s": j.step_rad_per_s,
                "duration_s": d,
            } for j, d in zip(self.joints, self.duration_s)],
        }

    def to_table(self):
        return format_identification(self)


def format_identification(result):
    """Plain-text table of an IdentificationResult."""
    lines = [f"velocity loop {result.kind}, plant step {result.time_step_s * 1e3:g} ms",
             f"{'joint':<16}{'T design ms':>12}{'T fit ms':>10}{'dev %':>8}"
             f"{'RMS rad/s':>12}{'RMS/step %':>12}{'window s':>10}"]
    for j, d in zip(result.joints, result.duration_s):
        lines.append(f"{j.joint:<16}{j.design_time_constant_s * 1e3:>12.2f}"
                     f"{j.fitted_time_constant_s * 1e3:>10.2f}{j.relative_deviation * 100:>8.2f}"
                     f"{j.rms_fit_error_rad_per_s:>12.2e}{j.relative_rms_fit_error * 100:>12.3f}"
                     f"{d:>10.3f}")
    return "\n".join(lines)


def identify_velocity_loop(*, config=None, q0=None, step_rad_per_s=0.2, duration_s=None,
                           joints=None, plant_config=None, arm=None):
    """Identifies each joint's equivalent T_VR,i from a simulated velocity step.

    For each joint i (all by default; ``joints`` = names or indices), starting
    at rest at ``q0``, commands q'_r,i = ``step_rad_per_s`` from t = 0 (the
    other joints zero), records the plant's joint velocity at every plant
    step over ``duration_s`` (default 10 T_VR,i), and fits
    q'_i(t) = step (1 - exp(-t / T)) by least squares.

    ``arm``: a ``config.SerialArm`` (a scenario's ``!SerialArm``)
    of any serial arm, q0 default its ``home_q``; None: the YuMi at
    YUMI_HOME_Q (``make_arm_rig``).

    Returns
    -------
    IdentificationResult
    """

    config = PiVelocityLoop() if config is None else config
    if not math.isfinite(step_rad_per_s) or step_rad_per_s == 0.0:
        raise ConfigError("expected a finite non-zero step", field="step_rad_per_s",
                          value=step_rad_per_s)
    if arm is None and q0 is None:
        q0 = YUMI_HOME_Q
    rig = make_arm_rig(config=config, q0=q0, plant_config=plant_config, arm=arm)
    diagram = rig.build()
    names = list(rig.joint_names)
    n = len(names)
    time_constants = rig.servo.time_constants_s
    indices = _joint_indices(joints, names)
    h = rig.plant.time_step()
    result = IdentificationResult(kind=type(config).__name__, time_step_s=h, duration_s=[])
    for i in indices:
        window = (FIT_WINDOW_IN_TIME_CONSTANTS * time_constants[i] if duration_s is None
                  else float(duration_s))
        if not math.isfinite(window) or window < 5 * h:
            raise ConfigError("expected a duration of at least 5 plant steps", field="duration_s",
                              value=duration_s)
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        command = np.zeros(n)
        command[i] = step_rad_per_s
        diagram.GetInputPort("velocity_command").FixValue(context, command)
        simulator.Initialize()
        simulator.AdvanceTo(window + 0.5 * h)
        log = rig.logger.FindLog(context)
        t = log.sample_times()
        v = log.data()[n + i]
        keep = t > 0.5 * h
        fitted, rms = fit_first_order_time_constant(t[keep], v[keep], step_rad_per_s,
                                                    initial_guess_s=time_constants[i])
        result.joints.append(JointIdentification(
            joint=names[i], design_time_constant_s=float(time_constants[i]),
            fitted_time_constant_s=fitted, rms_fit_error_rad_per_s=rms,
            step_rad_per_s=float(step_rad_per_s)))
        result.duration_s.append(window)
    return result


def _joint_indices(joints, names):
    n = len(names)
    if joints is None:
        return list(range(n))
    out = []
    for joint in joints:
        if isinstance(joint, str):
            if joint not in names:
                raise ConfigError("unknown joint", field="joints", value=joint,
                                  allowed=list(names))
            out.append(names.index(joint))
        elif isinstance(joint, (int, np.integer)) and 0 <= joint < n:
            out.append(int(joint))
        else:
            raise ConfigError(f"expected a joint name or an index in [0, {n})", field="joints",
                              value=joint)
    return out
