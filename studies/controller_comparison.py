"""The five-controller table of docs/controller_comparison.md (issue 20).

Controllers: modified (the paper's), classical (Craig-Raibert), decoupled
(docs/decoupled_controller.md), admittance, impedance; each at EQUAL joint
dynamics (T_VR = 0.03 s on every joint) and at the assumed UNEQUAL spread
``schema.common.UNEQUAL_T_VR_SPREAD_S`` (0.06 s at the base to 0.015 s at the
wrist), K_P = T_VR,i^-1 / 4 per joint wherever a law has K_P.

Parts (each writes one CSV into --out; ``report`` prints the table and draws
the plots into docs/figures/controller_comparison/):

- ``free``: free-motion stability over 10,000 random YuMi postures (0.3 rad
  inside the limits, z force-controlled with f = 0: the setting of eqs. (8),
  (13)). Each law's linear feedback q'_r = -L [dq; q'] is read off the pure
  NumPy law itself (it is linear in x_e = -J dq and q' at a posture), then the
  continuous and the sampled (Ts = 0.04 s) loops' eigenvalues; for the three
  hybrid laws checked against the analytic G of analysis/linearization.py.
- ``fig5``: the Fig. 5 experiment (guided spring, 0.03 m/s, f_d = 0,
  Ts = 0.04 s), gains designed for damping ratio 1: contact phases, rebound,
  settling, the slowest pole fitted to the simulated force (AR(2) on the
  controller samples of the decay) against the designed one.
- ``peg``: peg-in-hole at 0.1 and 0.5 mm clearance, offsets 0-2 mm and tilts
  (the scenarios and gains of docs/assembly.md, studies/assembly_study.py; a
  REDUCED grid, ``OFFSETS_MM`` and ``TILTS_RAD``).
- ``robust``: a REDUCED robustness grid of docs/robustness.md on the Fig. 5
  task: true K_e / K_est in {0.25, 4} x true T_VR / T_est in {0.5, 2} (its
  four corners) plus the nominal ``fig5`` run, gains designed from the
  estimates; the fraction of runs with one contact phase.

    PYTHONPATH=$PWD python3 studies/controller_comparison.py free fig5 peg robust --out /tmp/cmp
    PYTHONPATH=$PWD python3 studies/controller_comparison.py report --out /tmp/cmp
"""

import argparse
import copy
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "studies"))
import assembly_study  # noqa: E402  (the peg-in-hole scenarios and their gains)

from hybrid_systems import config as cfg  # noqa: E402
from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S  # noqa: E402

CONTROLLERS = ("modified", "classical", "decoupled", "admittance", "impedance",
               "decoupled_weighted")
#: The decoupled law with the gain-weighted position part (position_inverse: gain_weighted,
#: k_bar the geometric mean of K_P; docs/decoupled_controller.md section 8).
WEIGHTED = "decoupled_weighted"
SETTINGS = {"equal": (0.03,) * 7, "unequal": tuple(UNEQUAL_T_VR_SPREAD_S)}
FIG5 = ROOT / "scenarios" / "fig5_designed.yaml"
SPRING = ROOT / "scenarios" / "assembly_guided_spring_compliance.yaml"
COMPLIANT_FIG5 = {"admittance": "guided_spring_admittance_designed",
                  "impedance": "guided_spring_impedance_designed"}
HYBRID = {"modified": cfg.ModifiedHybridController, "classical": cfg.ClassicalHybridController,
          "decoupled": cfg.DecoupledHybridController}
TS_FIG5 = 0.04
#: Peg-in-hole grid (REDUCED for CPU, said in docs/controller_comparison.md): every offset
#: 0-2 mm at 0.1 mm clearance (the goal of issue 20 needs them all), 0 / 1 / 2 mm at
#: 0.5 mm; tilts 0.02 and 0.05 rad of docs/assembly.md's 0.01-0.05 at both clearances.
OFFSETS_MM = {0.1: (0.0, 0.5, 1.0, 1.5, 2.0), 0.5: (0.0, 1.0, 2.0)}
TILTS_RAD = (0.02, 0.05)
#: Robustness grid (REDUCED): the four corners of docs/robustness.md's 63 points
#: (K_e / K_est 0.25 and 4, T_VR / T_est 0.5 and 2); the report adds the nominal
#: point, the ``fig5`` run.
K_SCALES = (0.25, 4.0)
T_SCALES = (0.5, 2.0)
#: ``--robust-grid full``: docs/robustness.md's whole grid, K_e / K_est 0.25-4 (9, log)
#: x T_VR / T_est 0.5-2 (7, log), as scenarios/sweeps/robustness.yaml robustness_discrete.
FULL_K_SCALES = tuple(float(v) for v in np.logspace(np.log10(0.25), np.log10(4.0), 9))
FULL_T_SCALES = tuple(float(v) for v in np.logspace(np.log10(0.5), np.log10(2.0), 7))
FIGURES = ROOT / "docs" / "figures" / "controller_comparison"


# --------------------------------------------------------------------------
# Controller configs


def _hybrid_config(kind, template):
    """A hybrid config of ``kind`` with the fields of ``template`` (a hybrid config) copied."""
    cls = HYBRID["decoupled" if kind == WEIGHTED else kind]
    shared = {f: copy.deepcopy(getattr(template, f)) for f in cls.__dataclass_fields__
              if hasattr(template, f)}
    config = cls(**shared)
    if kind == WEIGHTED:
        config.position_inverse = "gain_weighted"
    return config


def _equivalent_time_constant(scenario, T):
    """a = J_f T (J_f N_p)^+ at the initial posture: the force row's first-moment T_VR.

    The compliant laws map every row through J^+, whose force column is (J_f N_p)^+
    (docs/decoupled_controller.md, section 2), so this is their force row's mean lag."""
    from hybrid_systems.analysis.design import reduced_force_model
    from hybrid_systems.analysis.simulated import scenario_jacobian
    from hybrid_systems.resolve import apply_robot_defaults
    s = apply_robot_defaults(copy.deepcopy(scenario))
    J = scenario_jacobian(s)
    rows = list(s.controller.task_directions)
    force = [rows.index(d) for d in s.contact_switch.directions]
    position = [i for i in range(len(rows)) if i not in force]
    return float(reduced_force_model(J[force], np.asarray(T), J[position])[0, 0])


def fig5_scenario(controller, setting, k_scale=1.0, t_scale=1.0):
    """The Fig. 5 scenario of ``controller`` with gains designed from the estimates
    (K_e of the nominal spring, T_VR of ``setting``) and the truth scaled."""
    from hybrid_systems.scenario import load_scenario
    T_est = np.asarray(SETTINGS[setting])
    if controller in HYBRID or controller == WEIGHTED:
        s = load_scenario(FIG5, "fig5_designed")[0]
        s.controller = _hybrid_config(controller, s.controller)
        s.gain_design.time_constants_estimate_s = [float(v) for v in T_est]
    else:
        s = load_scenario(SPRING, COMPLIANT_FIG5[controller])[0]
        # Their 1-D designs need equal T (validation): the force row's equivalent T.
        a = _equivalent_time_constant(s, T_est)
        s.gain_design.time_constants_estimate_s = [a] * 7
        if controller == "admittance":
            s.controller.position_gain_per_s = [0.25 / float(v) for v in T_est]
    k_nominal = s.environment.stiffness_N_per_m
    contact = s.environment.contact_stiffness_N_per_m
    s.gain_design.stiffness_estimate_N_per_m = [k_nominal * contact / (k_nominal + contact)]
    s.environment.stiffness_N_per_m = k_nominal * k_scale
    s.velocity_loop.time_constants_s = [float(v) * t_scale for v in T_est]
    return s


def peg_scenario(controller, setting, clearance_mm, offset_mm, tilt_rad, study):
    base = "modified" if controller in ("decoupled", WEIGHTED) else controller
    s, name = assembly_study._scenario(dict(study=study, controller=base, clearance_mm=clearance_mm,
                                            offset_mm=offset_mm, tilt_rad=tilt_rad))
    if controller in ("decoupled", WEIGHTED):
        s.controller = _hybrid_config(controller, s.controller)
    s.velocity_loop.time_constants_s = list(SETTINGS[setting])
    return s, f"{name.replace(base, controller, 1)}_{setting}"


# --------------------------------------------------------------------------
# Free motion: the laws' own linear feedback over 10,000 postures


def _law_feedback(controller, J, selection, T, gains):
    """L (n x 2n) of q'_r = -L [dq; q'] read off the pure law at one posture."""
    from hybrid_systems.control import compliance_laws as cl
    from hybrid_systems.control import laws
    from hybrid_systems.control.decoupled import decoupled_velocity_command
    m, n = J.shape
    zeros_m = np.zeros(m)

    def command(dq, v):
        x_e = -J @ dq
        if controller in ("modified", "decoupled"):
            law = laws.modified_velocity_command if controller == "modified" \
                else decoupled_velocity_command
            return law(jacobian=J, pose_error=x_e, force_measured=zeros_m, force_desired=zeros_m,
                       joint_velocity=v, selection=selection, position_gain=gains["kp"],
                       damping=gains["D"], validate=False)
        if controller == WEIGHTED:
            return decoupled_velocity_command(
                jacobian=J, pose_error=x_e, force_measured=zeros_m, force_desired=zeros_m,
                joint_velocity=v, selection=selection, position_gain=gains["kp"],
                damping=gains["D"], cartesian_gain=float(np.exp(np.mean(np.log(gains["kp"])))),
                validate=False)
        if controller == "classical":
            return laws.classical_velocity_command(
                jacobian=J, pose_error=x_e, force_measured=zeros_m, force_desired=zeros_m,
                selection=selection, position_gain=gains["kp"], damping=gains["D"],
                validate=False)
        if controller == "admittance":
            # f = 0: the virtual state decays on its own (triangular), e = w = 0 here.
            modes = cl.row_modes(np.ones(m, dtype=bool), selection)
            return cl.admittance_velocity_command(jacobian=J, pose_error=x_e, offset=zeros_m,
                                                  rate=zeros_m, modes=modes,
                                                  position_gain=gains["kp"])
        return cl.impedance_velocity_command(
            jacobian=J, pose_error=x_e, force_measured=zeros_m, force_desired=zeros_m,
            joint_velocity=v, selection=selection, mass=gains["M"], damping=gains["B"],
            stiffness=gains["K"], time_constants_s=gains["T_law"])

    eye = np.eye(n)
    L = np.empty((n, 2 * n))
    for j in range(n):
        L[:, j] = -command(eye[j], np.zeros(n))
        L[:, n + j] = -command(np.zeros(n), eye[j])
    return L


def _spectra(L, T, period_s, structural):
    """Largest Re s (continuous) and largest |z| (sampled) without ``structural`` poles."""
    from hybrid_systems.analysis.linearization import lag_zoh_matrices
    n = L.shape[-2]
    A = np.zeros(L.shape[:-2] + (2 * n, 2 * n))
    A[..., :n, n:] = np.eye(n)
    A[..., n:, :n] = -L[..., :n] / T[:, None]
    A[..., n:, n:] = -(np.eye(n) + L[..., n:]) / T[:, None]
    s = np.linalg.eigvals(A)
    Phi, Gam = lag_zoh_matrices(T, period_s)
    z = np.linalg.eigvals(Phi - Gam @ L)
    # The structural poles (ker of the position part): s = 0 and z = 1, removed by count.
    s_sorted = np.take_along_axis(s, np.argsort(np.abs(s), axis=-1), axis=-1)[..., structural:]
    z_sorted = np.take_along_axis(z, np.argsort(np.abs(z - 1.0), axis=-1), axis=-1)[..., structural:]
    return s_sorted.real.max(axis=-1), np.abs(z_sorted).max(axis=-1)


def _free_gains(controller, setting):
    """The gains each law runs with in free motion (its Fig. 5 design)."""
    from hybrid_systems.resolve import resolve_scenario
    r = resolve_scenario(fig5_scenario(controller, setting))
    ctl = r.scenario.controller
    rows = [cfg.DIRECTION_NAMES.index(d) for d in ctl.task_directions]
    full = lambda ang, lin: np.concatenate([ang, lin])[rows]   # noqa: E731
    gains = {"kp": np.asarray(r.position_gain_per_s), "T_law": r.time_constants_assumed_s}
    if controller in HYBRID or controller == WEIGHTED:
        gains["D"] = full(ctl.damping_N_m_s_per_rad, ctl.damping_N_s_per_m)
    else:
        gains.update(M=full(ctl.inertia_kg_m2, ctl.mass_kg),
                     B=full(ctl.damping_N_m_s_per_rad, ctl.damping_N_s_per_m),
                     K=full(ctl.stiffness_N_m_per_rad, ctl.stiffness_N_per_m))
    return gains


def _force_inverse_conditioning(J, out):
    """sigma = |J_f N_p| (z force row) and the coupling c over the postures (docs section 5)."""
    from hybrid_systems.analysis.full_loop import coupling
    from hybrid_systems.control.decoupled import position_null_space_projector
    sigma = np.array([np.linalg.norm(Ji[5] @ position_null_space_projector(Ji[:5])) for Ji in J])
    c = coupling(J, force_directions=["z"], task_directions=list(cfg.DIRECTION_NAMES))[:, 0, 0]
    stats = {"sigma_min_m": float(sigma.min()), "sigma_p1_m": float(np.percentile(sigma, 1)),
             "sigma_median_m": float(np.median(sigma)),
             "fraction_below_force_pinv_threshold": float(np.mean(
                 sigma < cfg.DecoupledHybridController().force_pseudo_inverse
                 .manipulability_threshold)),
             "coupling_median": float(np.median(c)), "coupling_max": float(c.max())}
    print(stats, flush=True)
    (Path(out) / "free_conditioning.json").write_text(json.dumps(stats, indent=2))


def free_motion(out, count=10000, seed=0, controllers=CONTROLLERS):
    from hybrid_systems.analysis.linearization import max_real_part, sampled_spectral_radius
    from hybrid_systems.analysis.plant_kinematics import plant_kinematics
    from hybrid_systems.serial_arm import yumi_right_arm_config
    kin, _ = plant_kinematics(yumi_right_arm_config())
    q = kin.random_postures(count, seed=seed)
    J = kin.tcp_jacobian(q)
    selection = np.array([0, 0, 0, 0, 0, 1.0])
    _force_inverse_conditioning(J, out)
    rows = []
    for setting, T in SETTINGS.items():
        T = np.asarray(T)
        for controller in controllers:
            gains = _free_gains(controller, setting)
            L = np.stack([_law_feedback(controller, Ji, selection, T, gains) for Ji in J])
            re_s, abs_z = _spectra(L, T, TS_FIG5, structural=2)
            row = dict(setting=setting, controller=controller, postures=count,
                       stable_continuous=float(np.mean(re_s < 0)),
                       stable_sampled=float(np.mean(abs_z < 1)),
                       worst_re_s_per_s=float(re_s.max()), worst_abs_z=float(abs_z.max()))
            if controller in HYBRID:
                # Second way: the analytic G of eqs. (8)/(13) (decoupled: eq. 13).
                analytic = max_real_part(J, selection, gains["kp"], T, controller)
                analytic_z = sampled_spectral_radius(J, selection, gains["kp"], T, controller,
                                                     TS_FIG5)
                row["max_difference_to_analytic"] = float(max(
                    np.abs(analytic - re_s).max(), np.abs(analytic_z - abs_z).max()))
            print(row, flush=True)
            rows.append(row)
    path = Path(out) / "free.csv"
    table = pd.DataFrame(rows)
    if path.is_file() and set(controllers) != set(CONTROLLERS):
        # A partial run (--controllers) replaces only its own rows.
        old = pd.read_csv(path)
        table = pd.concat([old[~old.controller.isin(controllers)], table])
    table.to_csv(path, index=False)


# --------------------------------------------------------------------------
# Simulated points


def fitted_slow_pole(signals, period_s, *, relative_rank=1e-6, max_order=8, keep=1e-2):
    """Slowest pole of the force decay after the peak, by the matrix-pencil method.

    After the force peak the contact loop is linear (one contact phase, the force
    beyond the deadband), so its controller samples are ``const + sum_i a_i z_i^k``.
    On the differences d_k = f(k+1) - f(k) (the constant gone) until they reach
    round-off: the Hankel matrix's rank p (singular values above ``relative_rank``
    of the largest, at most ``max_order``), the poles z_i from the shift
    invariance of its right singular vectors, the amplitudes a_i by least squares;
    the slowest pole is the largest |z_i| among the modes with |a_i| above ``keep``
    of the largest. Checked (in-sample, docs/controller_comparison.md) against the
    full sampled loop model: modified 1.414 vs 1.414 1/s (equal T_VR) and 1.632 vs
    1.658 (unequal), decoupled 13.48 vs 13.72 (equal). Returns
    (|z| max, rate -ln|z| / Ts, samples), or NaNs when there is no transient.
    """
    t = signals["time_s"].to_numpy()
    f = signals["contact_force_z_N"].to_numpy()
    on = np.abs(t / period_s - np.round(t / period_s)) < 1e-6
    f = f[on]
    k0 = int(np.argmax(np.abs(f)))
    d = np.diff(f[k0:])
    if d.size < 8 or not np.abs(f[k0] - f[-1]) > 0.5:
        return float("nan"), float("nan"), int(d.size)   # no contact transient to fit
    alive = np.flatnonzero(np.abs(d) > 1e-9 * np.abs(d).max())
    d = d[: alive[-1] + 1]
    count = d.size
    width = count // 2
    hankel = np.array([d[i:i + width + 1] for i in range(count - width)])
    _, values, Vt = np.linalg.svd(hankel, full_matrices=False)
    order = int(min(max_order, np.sum(values > relative_rank * values[0])))
    V = Vt[:order].T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:])
    amplitudes = np.linalg.lstsq(np.power.outer(z, np.arange(count)).T, d.astype(complex),
                                 rcond=None)[0]
    significant = np.abs(amplitudes) > keep * np.abs(amplitudes).max()
    rho = float(np.abs(z[significant]).max())
    return rho, float(-np.log(rho) / period_s), int(count)


def _designed_pole(controller, resolved):
    """|z| max and rate of the loop the design promises (its 1-D model at its design)."""
    from hybrid_systems.control import compliance_laws as cl
    d = resolved.design
    if controller in HYBRID or controller == WEIGHTED:
        rho = float(np.abs(d.discrete_poles).max())
    else:
        M = float(d.mass_kg[0])
        B = float(d.B_N_s_per_m[0])
        K_e = float(d.stiffness_N_per_m[0])
        if controller == "admittance":
            _, Phi = cl.admittance_force_row_loop(mass_kg=M, damping_N_s_per_m=B,
                                                  env_stiffness_N_per_m=K_e,
                                                  time_constant_s=d.time_constant_s,
                                                  period_s=d.period_s)
        else:
            _, Phi = cl.impedance_row_loop(mass_kg=M, damping_N_s_per_m=B, stiffness_N_per_m=0.0,
                                           env_stiffness_N_per_m=K_e,
                                           time_constant_s=d.time_constant_s, period_s=d.period_s)
        rho = float(np.abs(np.linalg.eigvals(Phi)).max())
    return rho, float(-np.log(rho) / TS_FIG5)


def _run_fig5(point, out):
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.runner import run_scenario
    s = fig5_scenario(point["controller"], point["setting"], point.get("k_scale", 1.0),
                      point.get("t_scale", 1.0))
    s.health.stop_on_violation = False
    resolved = resolve_scenario(s, FIG5.parent)
    name = (f"{point['part']}_{point['controller']}_{point['setting']}"
            f"_k{point.get('k_scale', 1.0)}_t{point.get('t_scale', 1.0)}")
    result = run_scenario(resolved, name=name, out_dir=Path(out) / name, progress=False)
    m = result.metrics
    rho_d, rate_d = _designed_pole(point["controller"], resolved)
    rho_f, rate_f, samples = fitted_slow_pole(result.signals, TS_FIG5)
    row = dict(point, name=name, status=m["status"], contact_onsets=m.get("contact_onsets"),
               force_rebound_N=m.get("force_rebound_N"),
               force_rebound_fraction=m.get("force_rebound_fraction"),
               peak_contact_force_N=m.get("peak_contact_force_N"),
               force_settling_time_s=m.get("force_settling_time_s"),
               designed=str(m.get("designed_D_N_s_per_m") or m.get("designed_B_N_s_per_m")),
               designed_abs_z=rho_d, designed_rate_per_s=rate_d, fitted_abs_z=rho_f,
               fitted_rate_per_s=rate_f, fitted_samples=samples,
               health_failed=",".join(k for k, v in m.get("health", {}).items()
                                      if not v["passed"]))
    if point["controller"] in HYBRID:
        row["full_loop_rate_per_s"] = _full_loop_rate(point["controller"], resolved)
    return row


def _full_loop_rate(controller, resolved):
    """Decay rate of the slowest pole that moves with D (full sampled contact loop)."""
    from hybrid_systems.analysis.full_loop import full_loop
    from hybrid_systems.analysis.simulated import scenario_jacobian
    s = resolved.scenario
    D = resolved.design.D_N_s_per_m[0]
    kw = dict(time_constants_s=s.velocity_loop.time_constants_s, force_directions=["z"],
              task_directions=list(s.controller.task_directions),
              stiffness_N_per_m=resolved.design.stiffness_N_per_m[0],
              position_gain_per_s=resolved.position_gain_per_s, variant=controller,
              period_s=TS_FIG5)
    J = scenario_jacobian(s)
    loop, moved = full_loop(J, damping=D, **kw), full_loop(J, damping=D * 1.01, **kw)
    poles = loop.discrete_poles
    moving = [p for p in poles if np.min(np.abs(moved.discrete_poles - p)) > 1e-7]
    return float(-np.log(max(np.abs(moving))) / TS_FIG5)


def _run_peg(point, out):
    from hybrid_systems.runner import run_scenario
    s, name = peg_scenario(point["controller"], point["setting"], point["clearance_mm"],
                           point["offset_mm"], point["tilt_rad"], point["study"])
    done = Path(out) / name / "metrics.json"
    if done.is_file():
        # Resumed study: the run of this very point is on disk (its own metrics.json).
        m = json.loads(done.read_text())
    else:
        m = run_scenario(s, name=name, out_dir=Path(out) / name,
                         scenario_dir=assembly_study.PEG.parent, progress=False).metrics
    a = m.get("assembly", {})
    return dict(point, name=name, status=m["status"], success=bool(a.get("success")),
                reason=a.get("reason"), task_phase=a.get("task_phase"),
                insertion_time_s=a.get("insertion_time_s"),
                peak_contact_force_N=a.get("peak_contact_force_N"),
                peak_wall_penetration_m=a.get("peak_wall_penetration_m"),
                health_failed=",".join(k for k, v in m.get("health", {}).items()
                                       if not v["passed"]))


def run_point(args):
    point, out = args
    try:
        return (_run_peg if point["part"] == "peg" else _run_fig5)(point, out)
    except Exception as exc:   # a point that cannot be built is a row, not the end
        return dict(point, status="error", reason=f"{type(exc).__name__}: {exc}")


def _points(part, controllers=CONTROLLERS):
    for setting in SETTINGS:
        for controller in controllers:
            base = dict(part=part, controller=controller, setting=setting)
            if part == "fig5":
                yield base
            elif part == "robust":
                for k in K_SCALES:
                    for t in T_SCALES:
                        yield dict(base, k_scale=k, t_scale=t)
            elif part == "peg":
                for c in assembly_study.CLEARANCES_MM:
                    for dx in OFFSETS_MM[c]:
                        yield dict(base, study="offset", clearance_mm=c, offset_mm=dx,
                                   tilt_rad=0.0)
                    for tilt in TILTS_RAD:
                        yield dict(base, study="tilt", clearance_mm=c, offset_mm=0.0,
                                   tilt_rad=tilt)


def simulate(part, out, workers, controllers=CONTROLLERS):
    points = list(_points(part, controllers))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        rows = list(pool.map(run_point, [(p, out) for p in points]))
    table = pd.DataFrame(rows)
    path = Path(out) / f"{part}.csv"
    if path.is_file() and set(controllers) != set(CONTROLLERS):
        old = pd.read_csv(path)
        table = pd.concat([old[~old.controller.isin(controllers)], table])
    table.to_csv(path, index=False)
    print(f"{part}: {len(rows)} points, {int((table.status == 'ok').sum())} ok", flush=True)


# --------------------------------------------------------------------------
# Report


def _read(out, part):
    path = Path(out) / f"{part}.csv"
    return pd.read_csv(path) if path.is_file() else None


def _fig5_row(out, fig5, setting, controller):
    """The Fig. 5 row, its slowest pole fitted again from the run's signals on disk."""
    r = fig5[(fig5.setting == setting) & (fig5.controller == controller)].iloc[0].copy()
    signals = pd.read_csv(Path(out) / r["name"] / "signals.csv")
    r["fitted_abs_z"], r["fitted_rate_per_s"], r["fitted_samples"] = fitted_slow_pole(
        signals, TS_FIG5)
    return r


NO_CONTACT = "never touched the fixture"


def inserted(table):
    """Runs that ended inserted: status ok (health passed) and the verdict from the real
    geometry a success, or its ONLY reason that the peg never touched the fixture (a clean
    insertion of a centred peg: the verdict's require_contact, which judges the geometry
    alone when false, docs/assembly.md)."""
    reason = table.reason.astype(str)
    clean = reason.str.startswith(NO_CONTACT) & ~reason.str.contains(";")
    return table.status.eq("ok") & (table.success.astype(str).eq("True") | clean)


def _peg_summary(peg, controller, setting, clearance):
    sub = peg[(peg.controller == controller) & (peg.setting == setting)
              & (peg.clearance_mm == clearance)]
    ok = inserted(sub)
    off, tilt = sub.study == "offset", sub.study == "tilt"
    return f"{int(ok[off].sum())}/{int(off.sum())} + {int(ok[tilt].sum())}/{int(tilt.sum())}"


def table_rows(out):
    """One markdown row per (setting, controller)."""
    free, fig5, peg, robust = (_read(out, p) for p in ("free", "fig5", "peg", "robust"))
    lines = ["| T_VR | controller | free motion stable (cont. / sampled) | worst Re s (1/s) / abs z "
             "| Fig. 5 phases | rebound (N) | settling (s) | slowest pole fitted / designed (1/s) "
             "| peg 0.1 mm (offsets + tilts) | peg 0.5 mm | one contact phase (robust) |",
             "|---" * 11 + "|"]
    for setting in SETTINGS:
        for c in CONTROLLERS:
            cells = [setting, c]
            if free is not None:
                r = free[(free.setting == setting) & (free.controller == c)].iloc[0]
                cells += [f"{100 * r.stable_continuous:.2f} % / {100 * r.stable_sampled:.2f} %",
                          f"{r.worst_re_s_per_s:+.3f} / {r.worst_abs_z:.4f}"]
            else:
                cells += ["-", "-"]
            if fig5 is not None:
                r = _fig5_row(out, fig5, setting, c)
                cells += [f"{r.contact_onsets:.0f}", f"{r.force_rebound_N:.3f}",
                          f"{r.force_settling_time_s:.3f}",
                          f"{r.fitted_rate_per_s:.2f} / {r.designed_rate_per_s:.2f} "
                          f"({100 * (r.fitted_rate_per_s / r.designed_rate_per_s - 1):+.1f} %)"
                          + (f"; full loop {r.full_loop_rate_per_s:.2f}"
                             if np.isfinite(r.get("full_loop_rate_per_s", np.nan)) else "")]
            else:
                cells += ["-"] * 4
            cells += ([_peg_summary(peg, c, setting, cl) for cl in (0.1, 0.5)]
                      if peg is not None else ["-", "-"])
            if robust is not None:
                sub = robust[(robust.setting == setting) & (robust.controller == c)]
                if sub.empty:
                    cells.append("not run")
                    lines.append("| " + " | ".join(cells) + " |")
                    continue
                if fig5 is not None:
                    sub = pd.concat([sub, fig5[(fig5.setting == setting)
                                               & (fig5.controller == c)]])
                one = (sub.status.eq("ok") & sub.contact_onsets.eq(1)).sum()
                cells.append(f"{int(one)}/{len(sub)}")
            else:
                cells.append("-")
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def goal_check(out):
    """Item 4 of issue 20 per controller at the unequal spread (None where a part is missing)."""
    free, fig5, peg = (_read(out, p) for p in ("free", "fig5", "peg"))
    lines = ["| controller | stable at every posture (unequal, sampled) | slowest pole within 5 % "
             "| inserts at every offset 0-2 mm, 0.1 mm | all three |", "|---" * 5 + "|"]
    for c in CONTROLLERS:
        verdicts = []
        if free is not None:
            r = free[(free.setting == "unequal") & (free.controller == c)].iloc[0]
            verdicts.append(r.stable_sampled == 1.0 and r.stable_continuous == 1.0)
        if fig5 is not None:
            r = _fig5_row(out, fig5, "unequal", c)
            verdicts.append(abs(r.fitted_rate_per_s / r.designed_rate_per_s - 1) <= 0.05)
        if peg is not None:
            sub = peg[(peg.controller == c) & (peg.setting == "unequal") & (peg.clearance_mm == 0.1)
                      & (peg.study == "offset")]
            verdicts.append(bool(inserted(sub).all()))
        text = ["yes" if v else "**no**" for v in verdicts]
        lines.append(f"| {c} | " + " | ".join(text) + f" | {'yes' if all(verdicts) else '**no**'} |")
    return lines


def plots(out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    FIGURES.mkdir(parents=True, exist_ok=True)
    fig5 = _read(out, "fig5")
    if fig5 is not None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True)
        for ax, setting in zip(axes, SETTINGS):
            for c in CONTROLLERS:
                r = fig5[(fig5.setting == setting) & (fig5.controller == c)].iloc[0]
                sig = pd.read_csv(Path(out) / r["name"] / "signals.csv")
                ax.plot(sig.time_s, sig.contact_force_z_N, label=c)
            ax.set_title(f"Fig. 5 force, {setting} T_VR")
            ax.set_xlabel("time (s)")
        axes[0].set_ylabel("contact force z (N)")
        axes[0].legend()
        fig.tight_layout()
        fig.savefig(FIGURES / "fig5_force.png", dpi=110)
    peg = _read(out, "peg")
    if peg is not None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.4), sharey=True)
        for ax, setting in zip(axes, SETTINGS):
            for k, c in enumerate(CONTROLLERS):
                sub = peg[(peg.controller == c) & (peg.setting == setting)
                          & (peg.clearance_mm == 0.1) & (peg.study == "offset")]
                ok = inserted(sub).astype(float)
                ax.plot(sub.offset_mm, ok + 0.04 * (k - 2), "o-", label=c)
            ax.set_title(f"peg-in-hole, 0.1 mm clearance, {setting} T_VR")
            ax.set_xlabel("lateral offset (mm)")
            ax.set_yticks([0, 1], ["fail", "success"])
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(FIGURES / "peg_offsets.png", dpi=110)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("parts", nargs="+", choices=["free", "fig5", "peg", "robust", "report"])
    parser.add_argument("--out", required=True)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--postures", type=int, default=10000)
    parser.add_argument("--controllers", nargs="+", choices=CONTROLLERS, default=list(CONTROLLERS),
                        help="run only these controllers (their rows replace the old ones)")
    parser.add_argument("--robust-grid", choices=["corners", "full"], default="corners",
                        help="robust: the 4 corners (default) or the whole 9 x 7 grid")
    args = parser.parse_args(argv)
    if args.robust_grid == "full":
        global K_SCALES, T_SCALES
        K_SCALES, T_SCALES = FULL_K_SCALES, FULL_T_SCALES
    Path(args.out).mkdir(parents=True, exist_ok=True)
    for part in args.parts:
        if part == "free":
            free_motion(args.out, count=args.postures, controllers=args.controllers)
        elif part == "report":
            print("\n".join(table_rows(args.out)))
            print()
            print("\n".join(goal_check(args.out)))
            plots(args.out)
        else:
            simulate(part, args.out, args.workers, args.controllers)


if __name__ == "__main__":
    main()
