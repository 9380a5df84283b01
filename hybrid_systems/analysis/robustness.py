"""The analytic side of a robustness study: what the design models predict at the TRUE values.

A gain design assumes a stiffness and a T_VR; the plant has others. For a
resolved scenario (gains from the estimates, plant from the truth) this
evaluates, at the plant's true K_e and T_VR and the gains actually used:

- the 1-D sampled force loop of the design (docs/gain_design.md): its pole
  pair, spectral radius and equivalent damping ratio;
- the full sampled contact loop at the contact posture
  (``analysis.full_loop``, docs/full_loop_design.md): every pole, its
  spectral radius, the slow coupled pole and the coupling c.

The prediction "bounces" is "the sampled loop is unstable" (spectral radius
>= 1): after the switch the force loop then grows until the tool leaves the
surface, so the run has more than one contact phase. A stable but poorly
damped loop rings without necessarily losing contact; it is reported as
"oscillates" (the damping ratio below ``OSCILLATION_DAMPING_RATIO``).
Whether such a loop lifts the tool off (a nonlinear event: the unilateral
contact opens) is predicted by the reduced hybrid model
(``analysis.reduced_model``), not by a threshold on the damping ratio.
docs/robustness.md compares these predictions with simulated sweeps.
"""

from dataclasses import asdict, dataclass

import numpy as np

from hybrid_systems import config as cfg
from hybrid_systems.analysis.design import (discrete_pair_damping_ratio, reduced_force_model,
                                            sampled_force_poles_1d)
from hybrid_systems.analysis.full_loop import full_loop
from hybrid_systems.errors import ConfigError
from hybrid_systems.robots import robot_plant
from pydrake.multibody.tree import JacobianWrtVariable

__all__ = ["ForceLoopPrediction", "predict_force_loop", "OSCILLATION_DAMPING_RATIO"]

#: Below this equivalent damping ratio a stable sampled pair is called
#: oscillating: its step response overshoots by more than 16 %
#: (exp(-pi zeta / sqrt(1 - zeta^2)) at zeta = 0.5).
OSCILLATION_DAMPING_RATIO = 0.5



@dataclass
class ForceLoopPrediction:
    """What the design models say about one resolved scenario (plain values, JSON-ready)."""

    # True environment stiffness along the force direction, N/m.
    true_stiffness_N_per_m: float
    # True equivalent time constant J_f T J_f^+ of the force direction, s.
    true_equivalent_time_constant_s: float
    # D and P the controller uses in that direction.
    damping_N_s_per_m: float
    velocity_feedback: float
    period_s: float
    # The 1-D sampled pair (design model).
    one_d_poles_z: list
    one_d_spectral_radius: float
    one_d_damping_ratio: float
    # The full sampled loop at the contact posture.
    full_loop_spectral_radius: float
    full_loop_slow_pole_per_s: float
    full_loop_min_damping_ratio: float
    coupling: float
    # Verdicts.
    predicted_stable: bool
    # Unstable sampled loop (the a-priori criterion).
    predicted_bounce: bool
    predicted_oscillation: bool

    def to_dict(self):
        out = asdict(self)
        out["one_d_poles_z"] = [[float(z.real), float(z.imag)] for z in self.one_d_poles_z]
        return out


def predict_force_loop(resolved, *, direction: str = "z") -> ForceLoopPrediction:
    """Predictions for a ResolvedScenario at its plant's true values (module docstring).

    ``direction``: the force-controlled translational direction studied.
    """

    scenario = resolved.scenario
    if direction not in scenario.contact_switch.directions or direction not in "xyz":
        raise ConfigError("must be a translational force-controlled direction",
                          field="direction", value=direction,
                          allowed=[d for d in scenario.contact_switch.directions if d in "xyz"])
    k_true, source = (resolved.environment_stiffness_N_per_m,
                      resolved.environment_stiffness_source)
    if k_true is None:
        raise ConfigError(f"the true stiffness is unknown: {source}", field="environment")
    ctl = scenario.controller
    T_true = np.asarray(scenario.velocity_loop.time_constants_s, dtype=float)
    plant, instance, context = robot_plant(scenario)
    frame = plant.GetFrameByName(ctl.tcp_frame, instance)
    J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, np.zeros(3),
                                          plant.world_frame(), plant.world_frame())
    row = cfg.DIRECTION_NAMES.index(direction)
    A = reduced_force_model(J[[row]], T_true)
    D = resolved.damping_per_direction[direction]
    P = resolved.velocity_feedback_per_direction[direction]
    Ts = float(ctl.period_s)
    z = sampled_force_poles_1d(k_true, A[0, 0], D, P, Ts)
    rho_1d = float(np.max(np.abs(z)))
    zeta_1d = float(discrete_pair_damping_ratio(z[0], z[1], Ts)) if rho_1d < 1.0 else float("nan")
    loop = full_loop(J, time_constants_s=T_true, force_directions=[direction],
                     task_directions=list(ctl.task_directions), damping=D,
                     stiffness_N_per_m=k_true, position_gain_per_s=resolved.position_gain_per_s,
                     velocity_feedback=P, variant=resolved.variant, period_s=Ts)
    rho_full = float(loop.spectral_radius)
    stable = rho_full < 1.0 and rho_1d < 1.0
    zeta_full = float(loop.min_damping_ratio("discrete")) if stable else float("nan")
    return ForceLoopPrediction(
        true_stiffness_N_per_m=float(k_true), true_equivalent_time_constant_s=float(A[0, 0]),
        damping_N_s_per_m=float(D), velocity_feedback=float(P), period_s=Ts,
        one_d_poles_z=list(z), one_d_spectral_radius=rho_1d, one_d_damping_ratio=zeta_1d,
        full_loop_spectral_radius=rho_full,
        full_loop_slow_pole_per_s=float(-loop.discrete_decay_rate_per_s),
        full_loop_min_damping_ratio=zeta_full,
        coupling=float(np.asarray(loop.coupling).reshape(-1)[0]),
        predicted_stable=bool(stable), predicted_bounce=bool(not stable),
        predicted_oscillation=bool(stable and zeta_full < OSCILLATION_DAMPING_RATIO))
