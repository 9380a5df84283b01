"""Free-motion timing of the velocity-controlled arm alone (no controller, no contact).

``simulate_free_motion`` drives the arm of ``make_arm_rig`` with a smooth
sinusoidal joint-velocity command from a Drake C++ ``Sine`` source and times
``AdvanceTo``: the cost of the plant and the velocity loop without any Python
system (docs/velocity_loop.md, docs/benchmarks.md).
"""

import math
import time

import numpy as np

import hybrid_systems.parts  # noqa: F401 (registers the built-in kinds make_arm_rig looks up)
from hybrid_systems.errors import ConfigError, SimulationError
from hybrid_systems.velocity_loop import make_arm_rig

__all__ = ["FREE_MOTION_AMPLITUDES_RAD_PER_S", "FREE_MOTION_FREQUENCIES_HZ",
           "lag_response_to_sine", "simulate_free_motion"]

#: Free-motion command: q'_r,i = A_i sin(w_i t), starting smoothly from rest.
FREE_MOTION_AMPLITUDES_RAD_PER_S = np.array([0.2, 0.2, 0.25, 0.2, 0.3, 0.3, 0.3])
FREE_MOTION_FREQUENCIES_HZ = np.array([0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55])


def lag_response_to_sine(t, amplitude, omega, time_constant):
    """Exact solution of T v' + v = A sin(w t), v(0) = 0."""
    wt = omega * time_constant
    return amplitude / (1.0 + wt ** 2) * (np.sin(omega * t) - wt * np.cos(omega * t)
                                          + wt * np.exp(-t / time_constant))


def simulate_free_motion(*, config, duration_s=10.0, q0=None, plant_config=None, monitor=None):
    """Runs the arm alone under a smooth sinusoidal joint-velocity command.

    q'_r,i(t) = A_i sin(2 pi f_i t) (``FREE_MOTION_*``; joint excursions
    below 2 A_i / (2 pi f_i) <= 0.26 rad, inside the limits from YUMI_HOME_Q),
    from a Drake C++ ``Sine`` source, at the plant step. No logger: only the
    simulation is timed.

    ``monitor``: optional callable(root_context) -> EventStatus given to
    ``Simulator.set_monitor``; one that reports termination ends the run
    before ``duration_s``, and every result then refers to the time reached.

    Returns
    -------
    dict
        ``sim_time_s`` (the context's time when AdvanceTo returned),
        ``realtime_rate`` (sim_time_s / wall time), ``wall_time_s``,
        ``time_step_s``, ``kind``, ``final_velocity_error_vs_lag_rad_per_s``
        (max over joints, at sim_time_s, of |q' - q'_lag|, q'_lag the exact
        response of eq. (6) to the command) and ``final_joint_excursion_rad``
        (max |q - q0| at sim_time_s).
    """
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import Sine

    if not math.isfinite(duration_s) or duration_s <= 0.0:
        raise ConfigError("expected a duration > 0", field="duration_s", value=duration_s)
    rig = make_arm_rig(config=config, q0=q0, plant_config=plant_config, log_state=False)
    omega = 2.0 * np.pi * FREE_MOTION_FREQUENCIES_HZ
    source = rig.builder.AddNamedSystem(
        "free_motion_command", Sine(FREE_MOTION_AMPLITUDES_RAD_PER_S, omega, np.zeros(7)))
    rig.builder.Connect(source.get_output_port(0), rig.arm.velocity_command)
    diagram = rig.builder.Build()
    simulator = Simulator(diagram)
    if monitor is not None:
        simulator.set_monitor(monitor)
    simulator.Initialize()
    start = time.perf_counter()
    try:
        simulator.AdvanceTo(duration_s)
    except RuntimeError as exc:
        raise SimulationError(f"free-motion simulation failed: {exc}",
                              time_s=simulator.get_context().get_time()) from exc
    wall = time.perf_counter() - start
    sim_time = simulator.get_context().get_time()
    plant_context = rig.plant.GetMyContextFromRoot(simulator.get_context())
    q = rig.plant.GetPositions(plant_context, rig.instance)
    v = rig.plant.GetVelocities(plant_context, rig.instance)
    lag = lag_response_to_sine(sim_time, FREE_MOTION_AMPLITUDES_RAD_PER_S, omega,
                               rig.servo.time_constants_s)
    return {
        "kind": type(config).__name__,
        "sim_time_s": sim_time,
        "wall_time_s": wall,
        "realtime_rate": sim_time / wall,
        "time_step_s": rig.plant.time_step(),
        "final_velocity_error_vs_lag_rad_per_s": float(np.max(np.abs(v - lag))),
        "final_joint_excursion_rad": float(np.max(np.abs(q - rig.arm.q0))),
    }
