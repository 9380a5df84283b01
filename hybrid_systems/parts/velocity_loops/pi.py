"""The ``!PiVelocityLoop`` kind: a decentralized PI velocity loop per joint.

The systems are ``velocity_loop.systems`` (gains designed from the joint
inertia so that each loop approximates the lag T_VR); this module holds the
loop's field rules, the PD its servo realises and its deviation from eq. (6)
for the velocity_tracking health check.
"""

import numpy as np

from hybrid_systems.config import PiVelocityLoop
from hybrid_systems.parts.kinds import VelocityLoopKind
from hybrid_systems.part_registry import register
from hybrid_systems.velocity_loop import (check_pi_loop_fields, design_pi_gains,
                                          pi_pole_time_constant_factor,
                                          pi_reference_discretization, pi_step_response)

__all__ = ["PiVelocityLoopKind", "KIND", "mismatch_envelope_pi"]


def mismatch_envelope_pi(time_constants_s, integral_ratio, setpoint_weight=0.0):
    """Envelope of the PI loop's deviation from eq. (6) after a unit command step.

    delta(tau) = y_PI(tau) - (1 - exp(-tau / T)), y_PI the PI loop's step
    response (``velocity_loop.pi_step_response`` with T' = kappa T, the design
    that makes its equivalent lag T), made monotone: env(tau) = sup over
    tau' >= tau of |delta(tau')|. It depends on tau / T only; for the default
    (r, beta) = (0.1, 0) its peak is 7.0 % of the step at 0.2 T.
    """

    kappa = pi_pole_time_constant_factor(integral_ratio, setpoint_weight)
    u = np.linspace(0.0, 60.0, 12001)
    delta = np.abs(pi_step_response(u, kappa, integral_ratio, setpoint_weight) - (1 - np.exp(-u)))
    env = np.maximum.accumulate(delta[::-1])[::-1]
    T = np.asarray(time_constants_s, float)

    def envelope(tau):
        tau = np.asarray(tau, float)
        return np.interp(np.maximum(tau, 0.0)[..., None] / T, u, env, right=0.0)
    return envelope


class PiVelocityLoopKind(VelocityLoopKind):
    config = PiVelocityLoop
    loop_name = "pi"

    def validate(self, loop, scenario, c, scenario_dir):
        c.number("integral_ratio", loop.integral_ratio, low=0.0, high=0.25, low_open=True)
        c.number("setpoint_weight", loop.setpoint_weight, low=0.0, high=1.0)

    def servo_gains(self, loop, joint_inertia):
        """The PD that realises the PI loop (Kp = Ki, Kd = Kv, ``design_pi_gains``)."""
        ki, kv, _ = design_pi_gains(joint_inertia, loop.time_constants_s, loop.integral_ratio,
                                    loop.setpoint_weight)
        return np.asarray(ki, float), np.asarray(kv, float)

    def check_config(self, loop, *, num_joints, field_prefix):
        check_pi_loop_fields(loop, field_prefix=field_prefix)

    def servo_design(self, loop, joint_inertia):
        """``design_pi_gains``: (K_i, K_v, the two real closed-loop pole time constants)."""
        return design_pi_gains(joint_inertia, loop.time_constants_s, loop.integral_ratio,
                               loop.setpoint_weight)

    def lifts_effort_limits(self, loop):
        """Kept from the model file unless ``torque_limits`` is false."""
        return not loop.torque_limits

    def reference_discretization(self, loop, time_constants_s, permutation, time_step_s):
        """The integral of the command, output [z + h u; beta u]
        (``pi_reference_discretization``)."""
        return pi_reference_discretization(len(time_constants_s), time_step_s,
                                           loop.setpoint_weight)

    def tracking_envelope(self, loop, *, joint_inertia, plant_step_s):
        return mismatch_envelope_pi(loop.time_constants_s, loop.integral_ratio,
                                    loop.setpoint_weight)


KIND = register(PiVelocityLoopKind())
