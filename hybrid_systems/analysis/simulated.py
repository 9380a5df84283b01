"""The analysis applied to simulated runs: free-motion growth rates, force decay, energy audit.

Glue between the Drake station (``hybrid_systems.station``) and the pure
NumPy analysis of this package:

* :func:`predicted_free_motion` - the eq. (8)/(13) abscissa and the sampled
  spectral radius of a free-motion scenario (fixed selection, no contact);
* :func:`simulate_scenario` - builds the station and simulates it from an
  initial state that is consistent for the velocity loop (the plant AND the
  lag of eq. (6) start at ``initial_joint_velocities_rad_per_s``), returning
  the runner's signals table;
* :func:`position_error` and :func:`fit_exponential_rate` - the TCP pose error
  in the position-controlled task rows and the slope of ``ln |error|``;
* :func:`free_motion_growth` - both together: measured vs predicted rate;
* :func:`force_decay_ratios` - successive-sample ratios of the contact force
  after its peak, to compare with the predicted discrete poles;
* :func:`energy_audit_of_run` - inequality (26) on a run's signals.

Why the initial state is set here and not by the runner: the ideal velocity
loop is a discrete lag whose state the plant's stiff joint servo follows. A
velocity written only into the plant is a kick that the servo removes within
a few milliseconds (the lag still says q' = 0); writing it into the lag as
well makes it an initial condition of eq. (6), which is what the
linearization describes.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from hybrid_systems.analysis.kinematics import (
    DIRECTION_NAMES,
    PLANAR_DIRECTION_NAMES,
    planar_jacobian,
    select_rows,
)
from hybrid_systems.analysis.linearization import (
    free_motion_eigenvalues,
    sampled_free_motion_matrix,
    selection_vector,
)
from hybrid_systems.errors import ConfigError, DimensionError, SimulationError
from hybrid_systems.resolve import controller_variant, position_gain_per_s
from hybrid_systems.robots import robot_kinematics, robot_mass_matrices
from hybrid_systems.runner import signals_frame
from hybrid_systems.station import MakeHybridStation, set_station_arm_state
from hybrid_systems.parts import kind_of, registered_kinds
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from hybrid_systems.control.laws import pose_error
from hybrid_systems.analysis.bounds import alpha_2_bound

__all__ = [
    "scenario_variant",
    "scenario_position_gain",
    "scenario_selection",
    "scenario_jacobian",
    "predicted_free_motion",
    "require_fixed_selection_free_motion",
    "simulate_scenario",
    "initialize_and_advance",
    "position_error",
    "fit_exponential_rate",
    "FreeMotionGrowth",
    "free_motion_growth",
    "force_decay_ratios",
    "energy_audit_of_run",
]


# --------------------------------------------------------------------------
# What the scenario says, in the analysis' terms


def require_fixed_selection_free_motion(scenario, purpose):
    """Raises ConfigError unless the scenario is free motion with S fixed from t = 0
    (the setting of eqs. (8)/(13))."""
    if not kind_of(scenario.environment).free_motion:
        raise ConfigError(f"{purpose} needs free motion (!NoEnvironment)", field="environment",
                          value=type(scenario.environment).__name__,
                          allowed=[k.name for k in registered_kinds("environment")
                                   if k.free_motion])
    if not scenario.contact_switch.initial_force_controlled:
        raise ConfigError("the selection must be fixed from the start",
                          field="contact_switch.initial_force_controlled", value=False,
                          allowed=[True])


def _is_planar(scenario):
    return not kind_of(scenario.robot).spatial


def scenario_variant(scenario):
    """"modified", "classical" or "decoupled": the controller kind's variant
    (``resolve.controller_variant``), of the hybrid schemes only."""
    variant = controller_variant(scenario.controller)
    if variant not in ("modified", "classical", "decoupled"):
        raise ConfigError("unknown controller kind", field="controller",
                          value=type(scenario.controller).__name__,
                          allowed=["ModifiedHybridController", "ClassicalHybridController",
                                   "DecoupledHybridController"])
    return variant


def scenario_position_gain(scenario):
    """K_P in use (n,), 1/s: ``resolve.position_gain_per_s``, the one derivation
    (the configured gains or T_VR^-1 / 4 of the time constants the controller
    assumes; a resolved scenario holds it written in)."""
    return position_gain_per_s(scenario)


def scenario_selection(scenario):
    """Diagonal of S over the task rows with the switched directions in force control."""
    return selection_vector(scenario.contact_switch.directions,
                            scenario.controller.task_directions)


def scenario_jacobian(scenario, q=None):
    """Task Jacobian (rows ``controller.task_directions``) at q (default: initial posture).

    A spatial arm's kinematics are read from its plant once
    (``robots.robot_kinematics``, vectorized NumPy; for the YuMi equal to the
    hand-written ``analysis.kinematics`` to 1e-12); a planar arm's closed form.
    q may be a stack (..., n).
    """
    q = np.asarray(scenario.initial_joint_positions_rad if q is None else q, dtype=float)
    rows = scenario.controller.task_directions
    if _is_planar(scenario):
        unknown = [d for d in rows if d not in PLANAR_DIRECTION_NAMES]
        if unknown:
            raise ConfigError("a planar arm's task rows are x and y",
                              field="controller.task_directions", value=list(rows),
                              allowed=list(PLANAR_DIRECTION_NAMES))
        return select_rows(planar_jacobian(q, scenario.robot.link_lengths_m), rows,
                           PLANAR_DIRECTION_NAMES)
    return select_rows(robot_kinematics(scenario.robot).tcp_jacobian(q), rows, DIRECTION_NAMES)


def predicted_free_motion(scenario):
    """The analysis' prediction for a free-motion scenario with a fixed selection.

    Returns a dict: ``variant``; ``continuous_eigenvalue`` (the reduced
    eigenvalue of eq. (8)/(13) with the largest real part, complex) and
    ``continuous_rate_per_s`` (its real part); ``period_s``; ``sampled_pole``
    (eigenvalue of ``sampled_free_motion_matrix`` with the largest modulus)
    and ``sampled_spectral_radius``; ``sampled_rate_per_s`` = ln(rho) / Ts,
    the growth (> 0) or decay (< 0) rate of the sampled loop in 1/s.
    """
    variant = scenario_variant(scenario)
    J = scenario_jacobian(scenario)
    s = scenario_selection(scenario)
    k = scenario_position_gain(scenario)
    t = np.asarray(scenario.velocity_loop.time_constants_s, dtype=float)
    ts = float(scenario.controller.period_s)
    eig = free_motion_eigenvalues(J, s, k, t, variant)
    lead = eig[np.argmax(eig.real)]
    z = np.linalg.eigvals(sampled_free_motion_matrix(J, s, k, t, variant, ts))
    pole = z[np.argmax(np.abs(z))]
    rho = float(abs(pole))
    return {"variant": variant, "continuous_eigenvalue": complex(lead),
            "continuous_rate_per_s": float(lead.real), "period_s": ts,
            "sampled_pole": complex(pole), "sampled_spectral_radius": rho,
            "sampled_rate_per_s": math.log(rho) / ts}


# --------------------------------------------------------------------------
# Simulation from a consistent initial state


def simulate_scenario(scenario, *, duration_s=None, scenario_dir=None, initial_positions=None,
                      initial_velocities=None):
    """Builds the station of ``scenario`` and simulates it; returns (station, signals).

    The arm starts at ``initial_positions`` (default: the scenario's initial
    posture, which is also where the reference holds the TCP) with joint
    velocities ``initial_velocities`` (default: the scenario's
    ``initial_joint_velocities_rad_per_s`` or 0), set consistently in the
    plant and the lag (:func:`set_station_arm_state`). ``signals`` is the
    runner's table (``runner.signals_frame``). Raises SimulationError when the
    simulation stops early.
    """


    station = MakeHybridStation(scenario, scenario_dir=scenario_dir)
    resolved = station.scenario
    n = station.plant.num_positions(station.robot_instance)
    q = np.asarray(resolved.initial_joint_positions_rad if initial_positions is None
                   else initial_positions, dtype=float)
    if initial_velocities is None:
        initial_velocities = resolved.initial_joint_velocities_rad_per_s
    v = np.zeros(n) if initial_velocities is None else np.asarray(initial_velocities, float)
    simulator = Simulator(station.diagram)
    ApplySimulatorConfig(resolved.simulator, simulator)
    context = simulator.get_mutable_context()
    set_station_arm_state(station, context, q, v)
    duration = resolved.duration_s if duration_s is None else float(duration_s)
    try:
        initialize_and_advance(simulator, duration, what="simulation of the scenario")
    finally:
        station.close()
    return station, signals_frame(station, context)


def initialize_and_advance(simulator, until_s, *, what):
    """``Initialize()`` then ``AdvanceTo(until_s)``; a Drake failure becomes a
    SimulationError naming ``what`` and the time the simulation reached."""
    try:
        simulator.Initialize()
        simulator.AdvanceTo(until_s)
    except RuntimeError as exc:
        raise SimulationError(f"{what} failed: {exc}",
                              time_s=simulator.get_context().get_time()) from exc


# --------------------------------------------------------------------------
# Growth of the free-motion error


def position_error(station, signals):
    """TCP pose error x_e in the position-controlled task rows, from the logged q.

    x_e = [rotation vector of R_d R^T; p_d - p] (the controller's definition,
    ``laws.orientation_error``), with the desired pose the TCP pose at the
    scenario's initial posture (the reference holds it: free-motion scenarios
    have ``reference.distance_m = 0``), evaluated with Drake's kinematics of
    ``station.plant``. Returns (time_s (N,), errors (N, m_p), row names).
    """

    scenario = station.scenario
    ref = scenario.reference
    if ref.distance_m != 0.0 and ref.speed_m_per_s != 0.0:
        raise ConfigError("the free-motion error needs a reference that holds the start pose",
                          field="reference.distance_m", value=ref.distance_m, allowed="0")
    rows = [d for d in scenario.controller.task_directions
            if d not in scenario.contact_switch.directions]
    index = [DIRECTION_NAMES.index(d) for d in rows]
    plant, instance = station.plant, station.robot_instance
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(scenario.controller.tcp_frame, instance)
    world = plant.world_frame()
    X_d = station.X_WT0
    R_d, p_d = X_d.rotation().matrix(), X_d.translation() + np.asarray(ref.start_offset_m)
    n = plant.num_positions(instance)
    q_all = signals[[f"q_{i}" for i in range(n)]].to_numpy()
    errors = np.empty((q_all.shape[0], len(index)))
    for k, q in enumerate(q_all):
        plant.SetPositions(context, instance, q)
        X = plant.CalcRelativeTransform(context, world, frame)
        errors[k] = pose_error(X.rotation().matrix(), X.translation(), R_d, p_d)[index]
    return signals["time_s"].to_numpy(), errors, rows


def fit_exponential_rate(time_s, magnitude, *, start_s=0.0, end_s=None):
    """Least-squares slope of ln(magnitude) over [start_s, end_s], 1/s.

    Returns (rate, intercept, rms residual of ln). Samples with magnitude 0
    are skipped (ln undefined); at least 3 samples are needed.
    """
    t = np.asarray(time_s, dtype=float)
    m = np.asarray(magnitude, dtype=float)
    if t.shape != m.shape or t.ndim != 1:
        raise DimensionError(f"time_s and magnitude must be 1-D of equal shape; got {t.shape} "
                             f"and {m.shape}")
    end = t[-1] if end_s is None else end_s
    keep = (t >= start_s - 1e-12) & (t <= end + 1e-12) & (m > 0) & np.isfinite(m)
    if keep.sum() < 3:
        raise ConfigError("fewer than 3 usable samples in the fit window", field="start_s",
                          value=(start_s, end), allowed=f"inside [{t[0]}, {t[-1]}]")
    A = np.stack([t[keep], np.ones(keep.sum())], axis=1)
    y = np.log(m[keep])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    residual = float(np.sqrt(np.mean((A @ coef - y) ** 2)))
    return float(coef[0]), float(coef[1]), residual


@dataclass
class FreeMotionGrowth:
    """Measured vs predicted growth of the free-motion error of one run."""

    variant: str
    period_s: float
    # Sample instants k Ts and the norm of the position-row pose error there.
    sample_times_s: np.ndarray
    error_norm: np.ndarray
    rows: list
    # Fit window and the measured slope of ln ||x_e,p|| (1/s) with its rms residual.
    fit_start_s: float
    fit_end_s: float
    measured_rate_per_s: float
    fit_residual: float
    # ||x_e,p|| at the end / at the first sample after the start of the fit window.
    growth_factor: float
    prediction: dict = field(default_factory=dict)

    def to_dict(self):
        p = self.prediction
        return {"variant": self.variant, "period_s": self.period_s,
                "measured_rate_per_s": self.measured_rate_per_s,
                "predicted_sampled_rate_per_s": p.get("sampled_rate_per_s"),
                "predicted_continuous_rate_per_s": p.get("continuous_rate_per_s"),
                "sampled_spectral_radius": p.get("sampled_spectral_radius"),
                "measured_factor_per_period": math.exp(self.measured_rate_per_s * self.period_s),
                "growth_factor": self.growth_factor, "fit_window_s": [self.fit_start_s,
                                                                      self.fit_end_s],
                "fit_residual": self.fit_residual}


def free_motion_growth(scenario, *, fit_start_s, fit_end_s=None, duration_s=None,
                       scenario_dir=None):
    """Simulates a free-motion scenario and fits the growth of its position error.

    The error is sampled at the controller instants k Ts (the instants the
    sampled analysis describes), its norm fitted with
    :func:`fit_exponential_rate` over [fit_start_s, fit_end_s]; the window
    should start after the non-dominant modes have died out.
    """
    require_fixed_selection_free_motion(scenario, "free-motion growth")
    station, signals = simulate_scenario(scenario, duration_s=duration_s,
                                         scenario_dir=scenario_dir)
    t, errors, rows = position_error(station, signals)
    ts = float(station.scenario.controller.period_s)
    on_sample = np.abs(t / ts - np.round(t / ts)) < 1e-6
    t_s, e_s = t[on_sample], np.linalg.norm(errors[on_sample], axis=1)
    end = t_s[-1] if fit_end_s is None else fit_end_s
    rate, _, residual = fit_exponential_rate(t_s, e_s, start_s=fit_start_s, end_s=end)
    window = (t_s >= fit_start_s - 1e-12) & (t_s <= end + 1e-12)
    first, last = e_s[window][0], e_s[window][-1]
    return FreeMotionGrowth(variant=scenario_variant(station.scenario), period_s=ts,
                            sample_times_s=t_s, error_norm=e_s, rows=rows,
                            fit_start_s=float(fit_start_s), fit_end_s=float(end),
                            measured_rate_per_s=rate, fit_residual=residual,
                            growth_factor=float(last / first) if first > 0 else math.inf,
                            prediction=predicted_free_motion(station.scenario))


# --------------------------------------------------------------------------
# Contact runs


def force_decay_ratios(signals, *, axis="z", period_s, column="contact_force_{axis}_N",
                       samples=6):
    """Ratios |f(t_p + (k+1) Ts)| / |f(t_p + k Ts)| after the peak t_p of |f|.

    For a loop dominated by one real discrete pole z these ratios approach z;
    for a pair they oscillate. Returns (peak time, peak |f|, ratios (samples,)).
    The signals' time grid must hold the instants t_p + k Ts (a logging period
    that divides Ts).
    """
    t = signals["time_s"].to_numpy()
    f = np.abs(signals[column.format(axis=axis)].to_numpy())
    if f.size == 0:
        raise DimensionError("the signals table is empty")
    peak = int(np.argmax(f))
    picks = []
    for k in range(samples + 1):
        target = t[peak] + k * period_s
        i = int(np.argmin(np.abs(t - target)))
        if abs(t[i] - target) > 1e-6:
            raise ConfigError("the log does not hold the instants t_peak + k Ts",
                              field="period_s", value=period_s,
                              allowed="a multiple of the logging period, inside the run")
        picks.append(f[i])
    picks = np.asarray(picks)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = picks[1:] / picks[:-1]
    return float(t[peak]), float(f[peak]), ratios


def _damping_vector(scenario):
    ctl = scenario.controller
    full = dict(zip(DIRECTION_NAMES, list(ctl.damping_N_m_s_per_rad) + list(ctl.damping_N_s_per_m)))
    return np.array([full[d] for d in ctl.task_directions])


def energy_audit_of_run(signals, scenario, *, alpha_2=None, posture_stride=25,
                        force_source="sensor", start_s=None, end_s=None):
    """Inequality (26) on a simulated YuMi contact run (``analysis.energy.energy_audit``).

    Parameters
    ----------
    signals : DataFrame of the run (runner's columns: time_s, q_i, qdot_i,
        torque_*_N_m, force_*_N, contact_force_*_N).
    scenario : the resolved scenario of the run (``station.scenario`` or the
        run's ``scenario_resolved.yaml``), for T_VR, D and the task rows.
    alpha_2 : float, optional. Default: eq. (25) over the run's postures
        (every ``posture_stride``-th sample), D the controller's damping on
        the task rows, M(q) from Drake.
    force_source : "sensor" (the F/T reading, [torque; force], the default;
        needs a run logged with ``logging.measured_force: every_sample``, since
        the default log holds the controller's held samples, not the
        continuous reading) or "contact" (the simulator's contact force,
        forces only).
    start_s, end_s : optional audit window (the integrals start at start_s).
        Inequality (26) is a statement about the force loop (21); before the
        switch to force control the position loop drives the arm and is no
        part of the supply rate, so audit a contact run from its switch time.

    tau_e = J^T (f_d - f_ext) with f_ext the wrench the tool exerts on the
    environment (docs/conventions.md) and f_d the desired wrench, which is 0
    outside force control and ``force_ref_z_N`` in z (the runner logs only
    that component; the other desired components are 0 in our scenarios).

    Returns (EnergyAudit, info dict with alpha_2, alpha_2_selected, the
    postures used and the force source).
    """
    # lazy: analysis.energy loads scipy.integrate (0.4-0.6 s), for the energy audit only
    from hybrid_systems.analysis.energy import energy_audit, external_joint_torques

    if _is_planar(scenario):
        raise ConfigError("the energy audit of a run needs a contact run of a spatial arm",
                          field="robot", value="PlanarArm", allowed=["YumiRightArm", "SerialArm"])
    n = len(scenario.initial_joint_positions_rad)
    signals = _audit_window(signals, start_s, end_s)
    t = signals["time_s"].to_numpy()
    q = signals[[f"q_{i}" for i in range(n)]].to_numpy()
    qd = signals[[f"qdot_{i}" for i in range(n)]].to_numpy()
    rows = [DIRECTION_NAMES.index(d) for d in scenario.controller.task_directions]
    J6 = robot_kinematics(scenario.robot).tcp_jacobian(q)
    J = J6[:, rows]
    wrench, desired = _audit_wrenches(signals, scenario, force_source)
    tau_e = external_joint_torques(J, wrench[:, rows], desired[:, rows])
    info = {"force_source": force_source, "window_s": [float(t[0]), float(t[-1])]}
    if alpha_2 is None:
        alpha_2 = _alpha_2_over_the_run(scenario, J, q, rows, posture_stride, info)
    info["alpha_2"] = float(alpha_2)
    audit = energy_audit(time_s=t, joint_velocities=qd, tau_e=tau_e,
                         time_constants_s=scenario.velocity_loop.time_constants_s,
                         alpha_2=float(alpha_2))
    return audit, info


def _audit_window(signals, start_s, end_s):
    """The rows of ``signals`` inside [start_s, end_s] (either end optional)."""
    time_all = signals["time_s"].to_numpy()
    keep = np.ones(time_all.size, dtype=bool)
    if start_s is not None:
        keep &= time_all >= start_s - 1e-12
    if end_s is not None:
        keep &= time_all <= end_s + 1e-12
    if keep.sum() < 2:
        raise ConfigError("the audit window holds fewer than 2 samples", field="start_s",
                          value=(start_s, end_s),
                          allowed=f"inside [{time_all[0]}, {time_all[-1]}]")
    return signals[keep]


def _audit_wrenches(signals, scenario, force_source):
    """The wrench f_ext ([torque; force], per sample) from ``force_source``, and the
    desired wrench f_d (``force_ref_z_N`` in z, else 0)."""
    size = len(signals["time_s"])
    wrench = np.zeros((size, 6))
    if force_source == "sensor":
        if scenario.logging.measured_force != "every_sample":
            raise ConfigError(
                "the audit's supply rate needs the continuous F/T reading, but this run's "
                "force_* columns hold the controller's held samples; rerun with "
                "logging.measured_force: every_sample, or use force_source='contact'",
                field="logging.measured_force", value=scenario.logging.measured_force,
                allowed=["every_sample"])
        for i, a in enumerate("xyz"):
            wrench[:, i] = signals[f"torque_{a}_N_m"].to_numpy()
            wrench[:, 3 + i] = signals[f"force_{a}_N"].to_numpy()
    elif force_source == "contact":
        for i, a in enumerate("xyz"):
            wrench[:, 3 + i] = signals[f"contact_force_{a}_N"].to_numpy()
    else:
        raise ConfigError("unknown force source", field="force_source", value=force_source,
                          allowed=["sensor", "contact"])
    desired = np.zeros((size, 6))
    if "force_ref_z_N" in signals:
        desired[:, 5] = signals["force_ref_z_N"].to_numpy()
    return wrench, desired


def _alpha_2_over_the_run(scenario, J, q, rows, posture_stride, info):
    """alpha_2 of eq. (25) over every ``posture_stride``-th posture of the run, D the
    controller's damping on the task rows; records what it used in ``info``."""
    stride = max(1, int(posture_stride))
    postures = q[::stride]
    d = _damping_vector(scenario)
    switched = [rows.index(DIRECTION_NAMES.index(s)) for s in scenario.contact_switch.directions
                if s in scenario.controller.task_directions]
    selection = np.zeros(len(rows))
    selection[switched] = 1.0
    bound = alpha_2_bound(J[::stride], robot_mass_matrices(scenario.robot, postures), d,
                          postures,
                          selection=selection)
    info.update(alpha_2_selected=bound.alpha_2_selected, postures=int(postures.shape[0]),
                damping=d.tolist())
    return bound.alpha_2
