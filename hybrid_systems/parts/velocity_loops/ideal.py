"""The ``!IdealVelocityLoop`` kind: the paper's assumption T_VR q'' + q' = q'_r exactly.

The systems are ``velocity_loop.systems`` (the lag, integrated exactly, and
the plant's implicit joint PD that holds it); this module holds the loop's
field rules, its servo gains and its deviation from eq. (6) for the
velocity_tracking health check.
"""

import numpy as np

from hybrid_systems.config import IdealVelocityLoop
from hybrid_systems.parts.kinds import VelocityLoopKind
from hybrid_systems.part_registry import kind_of, register
from hybrid_systems.velocity_loop import (check_ideal_loop_fields, design_ideal_servo_gains,
                                          ideal_lag_discretization)

__all__ = ["IdealVelocityLoopKind", "KIND", "mismatch_envelope_ideal"]


def mismatch_envelope_ideal(joint_inertia, servo_stiffness, servo_damping, time_constants_s,
                            plant_step_s):
    """Envelope of the ideal loop's velocity error after a unit command step.

    The plant's implicit PD follows the lag's state; while it accelerates the
    joint at a = du / T it lags by ``J a / (Kp h + Kd)`` (docs/velocity_loop.md),
    i.e. ``delta_s = (J / T) / (Kp h + Kd)`` per unit step (0.19 % for the
    default bandwidth 100 / T, 1.1 % for the instability demos' 30 / T),
    decaying with the lag: ``delta(tau) = delta_s exp(-tau / T)``.
    Returns a function of (tau (s), joint index) -> envelope.
    """
    J = np.asarray(joint_inertia, float)
    T = np.asarray(time_constants_s, float)
    delta = (J / T) / (np.asarray(servo_stiffness, float) * plant_step_s
                       + np.asarray(servo_damping, float))

    def envelope(tau):
        tau = np.asarray(tau, float)
        return delta * np.exp(-np.maximum(tau, 0.0)[..., None] / T)
    return envelope


class IdealVelocityLoopKind(VelocityLoopKind):
    config = IdealVelocityLoop
    exact_lag = True
    loop_name = "ideal"

    def validate(self, loop, scenario, c, scenario_dir):
        n = kind_of(scenario.robot).num_joints(scenario.robot)
        c.vector("servo_stiffness_N_m_per_rad", loop.servo_stiffness_N_m_per_rad, length=n,
                 low=0.0, low_open=True, allow_none=True)
        c.vector("servo_damping_N_m_s_per_rad", loop.servo_damping_N_m_s_per_rad, length=n,
                 low=0.0, low_open=True, allow_none=True)

    def servo_gains(self, loop, joint_inertia):
        """The config's gains, else ``design_ideal_servo_gains`` from the joint inertia."""
        k, b = design_ideal_servo_gains(joint_inertia, loop.time_constants_s)
        if loop.servo_stiffness_N_m_per_rad is not None:
            k = np.asarray(loop.servo_stiffness_N_m_per_rad, float)
        if loop.servo_damping_N_m_s_per_rad is not None:
            b = np.asarray(loop.servo_damping_N_m_s_per_rad, float)
        return np.asarray(k, float), np.asarray(b, float)

    def check_config(self, loop, *, num_joints, field_prefix):
        check_ideal_loop_fields(loop, num_joints=num_joints, field_prefix=field_prefix)

    def lifts_effort_limits(self, loop):
        """The paper's model has no torque saturation."""
        return True

    def reference_discretization(self, loop, time_constants_s, permutation, time_step_s):
        """The lag integrated exactly (``ideal_lag_discretization``); the output is
        the next state x[k+1] = A x[k] + B u[k]."""
        A, B = ideal_lag_discretization(permutation @ time_constants_s, time_step_s)
        return A, B, A, B

    def tracking_envelope(self, loop, *, joint_inertia, plant_step_s):
        k, b = self.servo_gains(loop, joint_inertia)
        return mismatch_envelope_ideal(joint_inertia, k, b, loop.time_constants_s,
                                       plant_step_s)


KIND = register(IdealVelocityLoopKind())
