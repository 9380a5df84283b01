"""Cross-checks of the free-motion analysis (eqs. 8, 13) against Drake.

Two checks, because no single one is available for the real diagram:

1. :func:`drake_continuous_linearization` - Drake's ``Linearize`` of a
   *continuous* diagram made of Drake systems that support AutoDiffXd: the
   arm as a continuous ``MultibodyPlant`` (time_step = 0), the velocity loop
   of eq. (6) realised exactly by Drake's ``InverseDynamics`` (computed
   torque with ``v'_d = T^-1 (q'_r - v)``), and the position part of the
   controller as a ``MatrixGain`` ``q'_r = -K_P G (q - q_d)`` with
   G = J^+ S_perp J (classical) or (S_perp J)^+ S_perp J (modified) from
   Drake's Jacobian at q_d. Only that constant matrix comes from our
   formulas; kinematics, dynamics and the linearization are Drake's. The
   project's own diagram cannot be linearized by Drake: its plant is
   discrete (SAP, 1 ms) and its controller a float-only Python LeafSystem.
2. :func:`finite_difference_sampled_map` - the Jacobian of the REAL discrete
   station (the Python controller, the ideal velocity loop, the SAP plant
   with its joint servos) over one controller period Ts, by central finite
   differences in the coordinates (e, e', u_prev): e = q - q_d, e' = q', and
   the command held from the previous sample. Its eigenvalues are compared
   with ``linearization.sampled_free_motion_matrix`` (the paper's lag, exact
   ZOH, no delay) and with :func:`implemented_sampled_map`, the same loop as
   the station realises it: the lag integrated at the plant step h the way
   the velocity loop does (``velocity_loop.ideal_lag_discretization``), the
   controller sampling the state one plant step after t_k and its command
   acting from then on (the timing of the station, measured: see
   :func:`implemented_sampled_map`).

Spectra are compared by :func:`spectrum_distance` (optimal one-to-one
matching of eigenvalues, largest distance of a matched pair).
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from hybrid_systems.analysis.linearization import (
    free_motion_matrix,
    joint_space_selection,
    sampled_free_motion_matrix,
)
from hybrid_systems.analysis.simulated import (
    initialize_and_advance,
    scenario_jacobian,
    scenario_position_gain,
    scenario_selection,
    require_fixed_selection_free_motion,
    scenario_variant,
)
from hybrid_systems import config as cfg
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.parts import kind_of, registered_kinds
from hybrid_systems.robots import add_robot
from hybrid_systems.station import MakeHybridStation, set_station_arm_state
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, Linearize, MatrixGain
from hybrid_systems.velocity_loop import ideal_lag_discretization
from pydrake.systems.analysis import Simulator

__all__ = [
    "spectrum_distance",
    "drake_task_jacobian",
    "joint_space_selection_from",
    "ContinuousCrossCheck",
    "drake_continuous_linearization",
    "implemented_sampled_map",
    "SampledCrossCheck",
    "finite_difference_sampled_map",
]


def spectrum_distance(reference, other):
    """Largest distance of the optimally matched eigenvalue pairs.

    Every eigenvalue of ``reference`` is matched to a distinct one of
    ``other`` (``len(other) >= len(reference)``; extra ones stay unmatched)
    minimizing the total distance (Hungarian method). Returns (largest
    distance, matched ``other`` values in the order of ``reference``).
    """
    a = np.asarray(reference, dtype=complex).ravel()
    b = np.asarray(other, dtype=complex).ravel()
    if b.size < a.size:
        raise DimensionError(f"other ({b.size}) must hold at least as many eigenvalues as "
                             f"reference ({a.size})")
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(cost)
    matched = np.empty(a.size, dtype=complex)
    matched[rows] = b[cols]
    return float(cost[rows, cols].max()), matched


# --------------------------------------------------------------------------
# 1. Continuous diagram of Drake primitives, linearized by Drake


def drake_task_jacobian(plant, context, instance, scenario):
    """Drake's spatial Jacobian of the TCP (kV, W, W) at the context, rows = task directions."""

    frame = plant.GetFrameByName(scenario.controller.tcp_frame, instance)
    J6 = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame,
                                           np.zeros(3), plant.world_frame(), plant.world_frame())
    columns = plant.GetVelocitiesFromArray(instance, np.arange(plant.num_velocities(),
                                                                dtype=float)).astype(int)
    rows = [cfg.DIRECTION_NAMES.index(d) for d in scenario.controller.task_directions]
    return J6[rows][:, columns]


def joint_space_selection_from(J, selection, variant):
    """G = J^+ S_perp J (classical, eq. 8) or (S_perp J)^+ (S_perp J) (modified, eq. 13).

    Written out here once more (not ``linearization.joint_space_selection``) so
    that the continuous cross-check does not share that code path.
    """
    J = np.asarray(J, dtype=float)
    s_perp = 1.0 - np.asarray(selection, dtype=float)
    if variant == "classical":
        J_plus = J.T @ np.linalg.solve(J @ J.T, np.eye(J.shape[0]))
        return J_plus @ (s_perp[:, None] * J)
    if variant in ("modified", "decoupled"):
        J_p = J[s_perp == 1.0]
        return J_p.T @ np.linalg.solve(J_p @ J_p.T, J_p)
    raise ConfigError("unknown controller variant", field="variant", value=variant,
                      allowed=["classical", "modified", "decoupled"])


@dataclass
class ContinuousCrossCheck:
    """Drake's linearization of the continuous diagram vs the analytic Gamma of eq. (8)/(13)."""

    variant: str
    # A of Drake's Linearize, state [q; v] (2n x 2n), and the analytic Gamma.
    drake_A: np.ndarray
    analytic_Gamma: np.ndarray
    drake_eigenvalues: np.ndarray
    analytic_eigenvalues: np.ndarray
    # Largest matched eigenvalue distance, 1/s, and max |A - Gamma| entry.
    max_eigenvalue_difference: float
    max_matrix_difference: float
    # Largest |Drake J - analysis J| entry at q_d (two kinematics implementations).
    max_jacobian_difference: float


def drake_continuous_linearization(scenario):
    """Linearizes the continuous Drake diagram of ``scenario`` at (q_d, 0); see the module doc.

    q_d is the scenario's initial posture, S from ``contact_switch.directions``,
    K_P and T_VR from the scenario. The analytic reference is
    ``linearization.free_motion_matrix`` with the analysis' own Jacobian.
    """

    variant = scenario_variant(scenario)
    q_d = np.asarray(scenario.initial_joint_positions_rad, dtype=float)
    t = np.asarray(scenario.velocity_loop.time_constants_s, dtype=float)
    k = scenario_position_gain(scenario)
    s = scenario_selection(scenario)

    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(0.0))
    instance = add_robot(plant, scenario)
    plant.Finalize()
    n = plant.num_positions(instance)
    if plant.num_positions() != n or plant.num_velocities() != n:
        raise DimensionError("the continuous cross-check needs a plant holding only the arm")
    scratch = plant.CreateDefaultContext()
    plant.SetPositions(scratch, instance, q_d)
    J = drake_task_jacobian(plant, scratch, instance, scenario)
    G = joint_space_selection_from(J, s, variant)
    KG = k[:, None] * G
    # v'_d = T^-1 (q'_r - v), q'_r = -K_P G (q - q_d): a gain on [q; v] plus a constant.
    gain = np.hstack([-(KG / t[:, None]), -np.diag(1.0 / t)])
    feedback = builder.AddSystem(MatrixGain(gain))
    offset = builder.AddSystem(ConstantVectorSource((KG @ q_d) / t))
    accel = builder.AddSystem(Adder(2, n))
    inverse = builder.AddSystem(InverseDynamics(
        plant=plant, mode=InverseDynamics.InverseDynamicsMode.kInverseDynamics))
    builder.Connect(plant.get_state_output_port(), feedback.get_input_port())
    builder.Connect(feedback.get_output_port(), accel.get_input_port(0))
    builder.Connect(offset.get_output_port(), accel.get_input_port(1))
    builder.Connect(plant.get_state_output_port(), inverse.get_input_port_estimated_state())
    builder.Connect(accel.get_output_port(), inverse.get_input_port_desired_acceleration())
    builder.Connect(inverse.get_output_port_generalized_force(),
                    plant.get_applied_generalized_force_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, instance, q_d)
    plant.SetVelocities(plant_context, instance, np.zeros(n))
    linear = Linearize(diagram, context, equilibrium_check_tolerance=1e-9)
    A = linear.A()
    J_analysis = scenario_jacobian(scenario)
    Gamma = free_motion_matrix(J_analysis, s, k, t, variant)
    eig_drake = np.linalg.eigvals(A)
    eig_analytic = np.linalg.eigvals(Gamma)
    diff, _ = spectrum_distance(eig_analytic, eig_drake)
    return ContinuousCrossCheck(
        variant=variant, drake_A=A, analytic_Gamma=Gamma, drake_eigenvalues=eig_drake,
        analytic_eigenvalues=eig_analytic, max_eigenvalue_difference=diff,
        max_matrix_difference=float(np.abs(A - Gamma).max()),
        max_jacobian_difference=float(np.abs(J - J_analysis).max()))


# --------------------------------------------------------------------------
# 2. Finite-difference Jacobian of the real discrete station over one period


def implemented_sampled_map(J, selection, position_gain_per_s, time_constants_s, variant, *,
                            period_s, plant_step_s, sample_delay_steps=1):
    """The sampled free-motion loop as the station realises it, state (e, e', u_prev) (3n).

    Per plant step h the lag moves as ``velocity_loop.ideal_lag_discretization``
    (exact ZOH of the velocity, q(k+1) = q(k) + h q'(k+1)). Over one period
    Ts = N h the first d = ``sample_delay_steps`` steps still use the held
    u_prev; the controller's sample is the state after them,
    u = -K_P G e(t_k + d h), and drives the remaining N - d steps. d = 1 is
    what the station does (measured, docs/analysis.md): the controller's
    update at t_k reads the discrete plant's sampled state output, which
    already holds the result of the plant step taken at t_k; d = 0 is the
    paper's sampling (then the map is ``sampled_free_motion_matrix`` up to the
    lag's position discretization). Returns the 3n x 3n matrix of
    (e, e', u_prev) -> (e(Ts), e'(Ts), u).
    """

    J = np.asarray(J, dtype=float)
    n = J.shape[1]
    steps = int(round(period_s / plant_step_s))
    if steps < 1 or abs(steps * plant_step_s - period_s) > 1e-9:
        raise ConfigError("period_s must be a whole multiple of plant_step_s", field="period_s",
                          value=period_s, allowed=f"k * {plant_step_s}")
    d = int(sample_delay_steps)
    if not 0 <= d < steps:
        raise ConfigError("out of range", field="sample_delay_steps", value=d,
                          allowed=f"0..{steps - 1}")
    A, B = ideal_lag_discretization(time_constants_s, plant_step_s)
    k = np.asarray(position_gain_per_s, dtype=float)
    F = np.hstack([-(k[:, None] * joint_space_selection(J, selection, variant)),
                   np.zeros((n, n))])                     # u = -K_P G e

    def propagate(count):
        # x_count = A^count x + (sum_j A^j) B u for a held u.
        held = sum((np.linalg.matrix_power(A, j) @ B for j in range(count)), np.zeros_like(B))
        return np.linalg.matrix_power(A, count), held

    A_d, B_d = propagate(d)                 # u_prev over the first d steps
    A_r, B_r = propagate(steps - d)         # u over the rest
    sample = np.hstack([A_d, B_d])          # (x, u_prev) -> x(t_k + d h)
    command = F @ sample                    # (x, u_prev) -> u
    M = np.zeros((3 * n, 3 * n))
    M[:2 * n] = A_r @ sample + B_r @ command
    M[2 * n:] = command
    return M


@dataclass
class SampledCrossCheck:
    """Finite-difference Jacobian of the station's sampled map vs the two analytic models."""

    variant: str
    period_s: float
    # (e, e', u_prev) -> (e(Ts), e'(Ts), u): 3n x 3n, from the station by central differences.
    finite_difference_map: np.ndarray
    eigenvalues: np.ndarray
    # sampled_free_motion_matrix(reduced=False): 2n x 2n, and its eigenvalues.
    analysis_map: np.ndarray
    analysis_eigenvalues: np.ndarray
    # implemented_sampled_map: 3n x 3n, and its eigenvalues.
    implemented_map: np.ndarray
    implemented_eigenvalues: np.ndarray
    # Largest matched eigenvalue distances (dimensionless, z-plane).
    max_difference_to_analysis: float
    max_difference_to_implemented: float
    # Spectral radii.
    spectral_radius: float
    analysis_spectral_radius: float
    implemented_spectral_radius: float
    # The leading non-structural pole (largest |z| of the reduced analysis
    # spectrum) and the finite-difference eigenvalue matched to it.
    analysis_leading_pole: complex = 0j
    finite_difference_leading_pole: complex = 0j
    perturbations: dict = field(default_factory=dict)

    def to_dict(self):
        return {"variant": self.variant, "period_s": self.period_s,
                "spectral_radius_finite_difference": self.spectral_radius,
                "spectral_radius_analysis": self.analysis_spectral_radius,
                "spectral_radius_implemented_model": self.implemented_spectral_radius,
                "max_eigenvalue_difference_to_analysis": self.max_difference_to_analysis,
                "max_eigenvalue_difference_to_implemented_model":
                    self.max_difference_to_implemented,
                "leading_pole_analysis": abs(self.analysis_leading_pole),
                "leading_pole_finite_difference": abs(self.finite_difference_leading_pole),
                "perturbations": dict(self.perturbations)}


def finite_difference_sampled_map(scenario, *, position_step_rad=1e-5,
                                  velocity_step_rad_per_s=1e-4, command_step_rad_per_s=1e-4,
                                  scenario_dir=None):
    """Central-difference Jacobian of the real station's map over one controller period.

    The station of ``scenario`` (a free-motion scenario with a fixed selection:
    ``!NoEnvironment``, ``contact_switch.initial_force_controlled``, a
    reference that holds the start pose, the ideal velocity loop) is started
    at t = 0 from q = q_d + e, q' = e' (plant and lag consistent,
    ``station.set_station_arm_state``) with the controller's held command
    u_prev, simulated to t = Ts (the controller's update at 0 is applied, the
    one at Ts not yet), and (q - q_d, q', command) read back. Column j is
    (X(+step_j) - X(-step_j)) / (2 step_j).
    """
    require_fixed_selection_free_motion(scenario, "the sampled-map cross-check")
    if not kind_of(scenario.velocity_loop).exact_lag:
        raise ConfigError("the sampled-map cross-check models the ideal velocity loop",
                          field="velocity_loop", value=type(scenario.velocity_loop).__name__,
                          allowed=[k.name for k in registered_kinds("velocity_loop")
                                   if k.exact_lag])
    station = MakeHybridStation(scenario, scenario_dir=scenario_dir, add_loggers=False)
    resolved = station.scenario
    ts = float(resolved.controller.period_s)
    M = _one_period_jacobian(station, ts, position_step_rad, velocity_step_rad_per_s,
                             command_step_rad_per_s)
    station.close()
    return _compared_with_the_models(
        resolved, M, ts,
        perturbations={"position_step_rad": position_step_rad,
                       "velocity_step_rad_per_s": velocity_step_rad_per_s,
                       "command_step_rad_per_s": command_step_rad_per_s})


def _one_period_jacobian(station, ts, position_step_rad, velocity_step_rad_per_s,
                         command_step_rad_per_s):
    """The central-difference Jacobian of the station's map over one period Ts of the
    state (q - q_d, q', held command), q_d the scenario's start posture."""
    plant, instance = station.plant, station.robot_instance
    controller = station.systems["controller"]
    n = plant.num_positions(instance)
    q_d = np.asarray(station.scenario.initial_joint_positions_rad, dtype=float)
    diagram = station.diagram

    def run(x):
        context = diagram.CreateDefaultContext()
        set_station_arm_state(station, context, q_d + x[:n], x[n:2 * n])
        controller_context = controller.GetMyMutableContextFromRoot(context)
        if controller_context.num_discrete_state_groups() != 1:
            raise DimensionError("expected the controller to hold one discrete state (command)")
        controller_context.SetDiscreteState(0, x[2 * n:])
        simulator = Simulator(diagram, context)
        initialize_and_advance(simulator, ts, what="one-period simulation")
        plant_context = plant.GetMyContextFromRoot(context)
        return np.concatenate([plant.GetPositions(plant_context, instance) - q_d,
                               plant.GetVelocities(plant_context, instance),
                               controller.GetMyContextFromRoot(context)
                               .get_discrete_state(0).get_value()])

    steps = np.concatenate([np.full(n, position_step_rad), np.full(n, velocity_step_rad_per_s),
                            np.full(n, command_step_rad_per_s)])
    M = np.empty((3 * n, 3 * n))
    for j in range(3 * n):
        dx = np.zeros(3 * n)
        dx[j] = steps[j]
        M[:, j] = (run(dx) - run(-dx)) / (2.0 * steps[j])
    return M


def _compared_with_the_models(resolved, M, ts, *, perturbations):
    """The finite-difference map ``M`` beside the analysis' sampled map and the
    implemented-model map of the resolved scenario: their spectra and distances."""
    variant = scenario_variant(resolved)
    J = scenario_jacobian(resolved)
    s = scenario_selection(resolved)
    k = scenario_position_gain(resolved)
    t = np.asarray(resolved.velocity_loop.time_constants_s, dtype=float)
    analysis = sampled_free_motion_matrix(J, s, k, t, variant, ts, reduced=False)
    implemented = implemented_sampled_map(J, s, k, t, variant, period_s=ts,
                                          plant_step_s=float(resolved.plant.time_step))
    eig = np.linalg.eigvals(M)
    eig_a = np.linalg.eigvals(analysis)
    eig_i = np.linalg.eigvals(implemented)
    d_a, _ = spectrum_distance(eig_a, eig)
    d_i, _ = spectrum_distance(eig_i, eig)
    eig_red = np.linalg.eigvals(sampled_free_motion_matrix(J, s, k, t, variant, ts))
    _, matched = spectrum_distance(eig_red, eig)
    lead = int(np.argmax(np.abs(eig_red)))
    return SampledCrossCheck(
        variant=variant, period_s=ts, finite_difference_map=M, eigenvalues=eig,
        analysis_map=analysis, analysis_eigenvalues=eig_a, implemented_map=implemented,
        implemented_eigenvalues=eig_i, max_difference_to_analysis=d_a,
        max_difference_to_implemented=d_i, spectral_radius=float(np.abs(eig).max()),
        analysis_spectral_radius=float(np.abs(eig_a).max()),
        implemented_spectral_radius=float(np.abs(eig_i).max()),
        analysis_leading_pole=complex(eig_red[lead]),
        finite_difference_leading_pole=complex(matched[lead]),
        perturbations=perturbations)
