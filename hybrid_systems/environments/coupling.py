"""Will an explicit FMU coupling be stable? A check before the run.

The FMU environment is coupled explicitly (docs/environments.md, "Coupling
and timing"): the force the plant applies over the communication step
``[t_k, t_k + h)`` is the FMU's output computed from the tool state at
``t_{k-1}``. Along the coupling axis the tool is a mass ``m`` (the arm's
operational-space inertia at the TCP), optionally tied to its reference by
the velocity loop's servo (stiffness ``K_s``, damping ``B_s`` at the TCP,
implicit in Drake's SAP plant), and the environment a spring-damper
``k, c``. Drake's discrete plant integrates semi-implicitly (symplectic
Euler: ``v+ = v + h/m (f_ext + f_servo(x+, v+))``, ``x+ = x + h v+``), so
per plant step ``h`` with the force of the previous step

    m (v_{k+1} - v_k) = h (-K_s x_{k+1} - B_s v_{k+1} - k x_{k-1} - c v_{k-1})
    x_{k+1} = x_k + h v_{k+1}

whose characteristic polynomial (``x_k = z^k``) is the cubic

    (1 + a_s + b_s) z^3 - (2 + b_s) z^2 + (1 + alpha + beta) z - beta = 0,
    a_s = h^2 K_s / m,  b_s = h B_s / m,  alpha = h^2 k / m,  beta = h c / m.

The coupling is stable when every root lies inside the unit circle. For a
communication step of ``N`` plant steps the force is held over the N steps
and the lifted one-communication-step map is used instead (it reduces to
the cubic for N = 1; ``tests/test_coupling.py`` checks that). Two facts that
follow and matter (derivation in docs/environments.md):

- with no damping at all (``c = B_s = K_s = 0``) the cubic is
  ``z (z^2 - 2 z + 1 + alpha)``, ``|z|^2 = 1 + alpha``: a free mass on a
  one-step-delayed spring is unstable for every k > 0, so the limit is set
  by dissipation, not by ``(2/h)^2``;
- the stiff implicit servo helps: it makes the arm's own mode stiff and
  damped, so the delayed environment force is a small perturbation of it
  while ``k`` stays well below ``K_s``.

Pure NumPy; ``tcp_coupling_model`` needs a plant.
"""

import math
from dataclasses import asdict, dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from hybrid_systems.errors import ConfigError
from hybrid_systems.environments.fmi_description import fmu_parameters, FmuDescription
from hybrid_systems.paths import resolve_fmu_path

__all__ = [
    "CouplingVerdict",
    "CouplingModel",
    "coupling_map",
    "explicit_coupling_spectral_radius",
    "explicit_coupling_stability",
    "tcp_coupling_model",
    "fmu_parameter_values",
]


@dataclass
class CouplingVerdict:
    """Result of :func:`explicit_coupling_stability`."""

    # True when the spectral radius is < 1 (every mode decays).
    stable: bool
    # Largest |eigenvalue| of the one-communication-step map, dimensionless.
    spectral_radius: float
    # Largest environment stiffness (same damping, mass, servo, step) that is
    # still stable, N/m; inf when none up to 1e15 N/m is unstable, 0 when
    # even k = 0 is not stable (a free mass, no servo: the double root at 1).
    stiffness_limit_N_per_m: float
    # The inputs, for the record.
    stiffness_N_per_m: float
    damping_N_s_per_m: float
    effective_mass_kg: float
    step_s: float
    plant_steps_per_communication_step: int
    servo_stiffness_N_per_m: float
    servo_damping_N_s_per_m: float
    # "none": the FMU's force comes from the inputs at the step's start
    # (SpringDamperWall); "linear": the FMU extrapolates the position with
    # the velocity over the step (GuidedSpring's contact).
    extrapolation: str

    def to_dict(self):
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}

    def __str__(self):
        limit = self.stiffness_limit_N_per_m
        return (f"explicit coupling {'stable' if self.stable else 'UNSTABLE'}: spectral radius "
                f"{self.spectral_radius:.6g} (k = {self.stiffness_N_per_m:.4g} N/m, "
                f"c = {self.damping_N_s_per_m:.4g} N s/m, m = {self.effective_mass_kg:.4g} kg, "
                f"h = {self.step_s:.4g} s); stable up to k = "
                f"{'inf' if not math.isfinite(limit) else f'{limit:.4g}'} N/m")


def _check_number(value, name, *, positive=False):
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError("expected a number", field=name, value=value) from None
    if not math.isfinite(number) or number < 0.0 or (positive and number == 0.0):
        raise ConfigError(f"expected a finite number {'> 0' if positive else '>= 0'}",
                          field=name, value=value)
    return number


def coupling_map(stiffness_N_per_m, damping_N_s_per_m, effective_mass_kg, step_s, *,
                 plant_steps=1, servo_stiffness_N_per_m=0.0, servo_damping_N_s_per_m=0.0,
                 extrapolation="none"):
    """The linear map of one communication step, state [x; v; F_applied] (3x3).

    ``F_applied`` is the environment force the plant applies during the
    coming communication step (computed by the FMU one step earlier); the
    FMU's update at the step's start computes the next one from (x, v):
    ``k x + c v`` ("none") or ``k (x + H v) + c v`` ("linear"), H the
    communication step. The plant step is ``step_s / plant_steps``.
    """
    k = _check_number(stiffness_N_per_m, "stiffness_N_per_m")
    c = _check_number(damping_N_s_per_m, "damping_N_s_per_m")
    m = _check_number(effective_mass_kg, "effective_mass_kg", positive=True)
    H = _check_number(step_s, "step_s", positive=True)
    ks = _check_number(servo_stiffness_N_per_m, "servo_stiffness_N_per_m")
    bs = _check_number(servo_damping_N_s_per_m, "servo_damping_N_s_per_m")
    if int(plant_steps) != plant_steps or plant_steps < 1:
        raise ConfigError("expected an integer >= 1", field="plant_steps", value=plant_steps)
    if extrapolation not in ("none", "linear"):
        raise ConfigError("unknown extrapolation", field="extrapolation", value=extrapolation,
                          allowed=["none", "linear"])
    h = H / int(plant_steps)
    # One plant step with the held force F (on the tool: -F), servo implicit:
    # v+ (m + h B + h^2 K) = m v - h K x - h F;  x+ = x + h v+.
    d = m + h * bs + h * h * ks
    step = np.array([[1.0 - h * h * ks / d, h * m / d, -h * h / d],
                     [-h * ks / d, m / d, -h / d],
                     [0.0, 0.0, 1.0]])
    lifted = np.linalg.matrix_power(step, int(plant_steps))
    # The FMU's update reads the state at the step's start.
    force_row = np.array([k, c + (k * H if extrapolation == "linear" else 0.0), 0.0])
    out = lifted.copy()
    out[2, :] = force_row
    return out


def explicit_coupling_spectral_radius(stiffness_N_per_m, damping_N_s_per_m, effective_mass_kg,
                                      step_s, **kwargs):
    """Largest |eigenvalue| of :func:`coupling_map` (< 1: stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(coupling_map(
        stiffness_N_per_m, damping_N_s_per_m, effective_mass_kg, step_s, **kwargs)))))


#: Spectral radii up to 1 + this count as stable: the free mass's double
#: root at z = 1 (a constant velocity is not an instability of the coupling).
_MARGINAL = 1e-9
_K_MAX = 1e15


def _is_stable(radius):
    return radius < 1.0 + _MARGINAL


def explicit_coupling_stability(stiffness_N_per_m, damping_N_s_per_m, effective_mass_kg, step_s,
                                *, plant_steps=1, servo_stiffness_N_per_m=0.0,
                                servo_damping_N_s_per_m=0.0, extrapolation="none"):
    """Predicts whether an explicitly coupled spring-damper environment is stable.

    Parameters
    ----------
    stiffness_N_per_m, damping_N_s_per_m : float
        The environment's k and c facing the tool (>= 0).
    effective_mass_kg : float
        The tool's mass along the coupling axis (> 0),
        ``1 / (n^T J M^-1 J^T n)`` for the arm (:func:`tcp_coupling_model`).
    step_s : float
        Communication step h (> 0).
    plant_steps : int
        Plant steps per communication step (h / plant time step).
    servo_stiffness_N_per_m, servo_damping_N_s_per_m : float
        The velocity loop's servo at the TCP (implicit; 0: a free mass, the
        conservative choice).
    extrapolation : "none" or "linear"
        How the FMU uses its inputs over the step (see CouplingVerdict).

    Returns
    -------
    CouplingVerdict
        ``stiffness_limit_N_per_m`` is found by bisection on k (relative
        tolerance 1e-6) above the largest stable stiffness of a log scan
        from 1e-3 N/m to 1e15 N/m (the first unstable k of the scan).
    """
    kwargs = dict(plant_steps=plant_steps, servo_stiffness_N_per_m=servo_stiffness_N_per_m,
                  servo_damping_N_s_per_m=servo_damping_N_s_per_m, extrapolation=extrapolation)
    radius = explicit_coupling_spectral_radius(stiffness_N_per_m, damping_N_s_per_m,
                                               effective_mass_kg, step_s, **kwargs)

    def stable_at(k):
        return _is_stable(explicit_coupling_spectral_radius(
            k, damping_N_s_per_m, effective_mass_kg, step_s, **kwargs))

    if not stable_at(0.0):
        limit = 0.0
    else:
        scan = np.logspace(-3, math.log10(_K_MAX), 109)
        unstable = [k for k in scan if not stable_at(k)]
        if not unstable:
            limit = math.inf
        else:
            hi = unstable[0]
            below = scan[scan < hi]
            lo = float(below[-1]) if below.size else 0.0
            while hi - lo > 1e-6 * hi:
                mid = 0.5 * (lo + hi)
                if stable_at(mid):
                    lo = mid
                else:
                    hi = mid
            limit = lo
    return CouplingVerdict(
        stable=_is_stable(radius), spectral_radius=radius, stiffness_limit_N_per_m=limit,
        stiffness_N_per_m=float(stiffness_N_per_m), damping_N_s_per_m=float(damping_N_s_per_m),
        effective_mass_kg=float(effective_mass_kg), step_s=float(step_s),
        plant_steps_per_communication_step=int(plant_steps),
        servo_stiffness_N_per_m=float(servo_stiffness_N_per_m),
        servo_damping_N_s_per_m=float(servo_damping_N_s_per_m), extrapolation=extrapolation)


# --------------------------------------------------------------------------
# The arm side: effective mass and servo at the TCP


@dataclass
class CouplingModel:
    """The arm seen from the environment along a unit axis n at the TCP."""

    # 1 / (n^T J_v M^-1 J_v^T n), kg: the operational-space inertia along n.
    effective_mass_kg: float
    # 1 / (n^T J_v K_s^-1 J_v^T n), N/m: the joint servos' stiffness at the TCP
    # (0 when the servo has no stiffness).
    servo_stiffness_N_per_m: float
    # 1 / (n^T J_v B_s^-1 J_v^T n), N s/m: the servos' damping at the TCP.
    servo_damping_N_s_per_m: float


def _series_along(Jn, diagonal):
    diagonal = np.asarray(diagonal, float)
    if np.any(diagonal <= 0.0):
        return 0.0
    return 1.0 / float(Jn @ (Jn / diagonal))


def tcp_coupling_model(plant, context, *, tcp_frame, axis_W, model_instance,
                       servo_stiffness_N_m_per_rad=None, servo_damping_N_m_s_per_rad=None):
    """Effective mass and servo of the arm at the TCP along ``axis_W``.

    ``M`` is the plant's mass matrix (reflected rotor inertia included) and
    ``J_v`` the TCP's translational Jacobian w.r.t. the arm's velocities, at
    the context's posture; the environment's force ``f n`` at the TCP gives
    the TCP acceleration ``n^T J_v M^-1 J_v^T n f``, hence
    ``m = 1 / (n^T J_v M^-1 J_v^T n)``. The joint servos (diagonal ``K_s``,
    ``B_s``, chain order) act as springs in series seen through ``J_v``:
    a TCP displacement ``n dx`` needs joint motion of least servo energy,
    giving ``K = 1 / (n^T J_v K_s^-1 J_v^T n)`` (likewise for B). With
    ``K_s`` proportional to M's diagonal, ``K / m`` is about the servo's
    bandwidth squared.
    """
    n = np.asarray(axis_W, float)
    n = n / np.linalg.norm(n)
    M = plant.CalcMassMatrix(context)
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, tcp_frame, np.zeros(3), plant.world_frame(),
        plant.world_frame())
    Jn = n @ J
    # Only the arm's velocities: the rest (a plate, say) is not the tool.
    arm = np.zeros(plant.num_velocities(), bool)
    for index in plant.GetJointIndices(model_instance):
        joint = plant.get_joint(index)
        if joint.num_velocities() > 0:
            arm[joint.velocity_start():joint.velocity_start() + joint.num_velocities()] = True
    Ma = M[np.ix_(arm, arm)]
    Jna = Jn[arm]
    mass = 1.0 / float(Jna @ np.linalg.solve(Ma, Jna))
    ks = 0.0 if servo_stiffness_N_m_per_rad is None else _series_along(
        Jna, servo_stiffness_N_m_per_rad)
    bs = 0.0 if servo_damping_N_m_s_per_rad is None else _series_along(
        Jna, servo_damping_N_m_s_per_rad)
    return CouplingModel(effective_mass_kg=mass, servo_stiffness_N_per_m=ks,
                         servo_damping_N_s_per_m=bs)


# --------------------------------------------------------------------------
# FMU parameters and a scenario-level verdict


def fmu_parameter_values(config, scenario_dir=None, *, fmu_path=None):
    """The FMU's Real parameters: start values of its model description, then
    the config's ``parameters`` on top. Returns {name: float}. ``fmu_path``:
    the FMU already resolved (``ResolvedScenario.fmu_path``), else
    ``config.fmu_path`` is resolved from ``scenario_dir``."""

    path = fmu_path if fmu_path is not None else resolve_fmu_path(config.fmu_path, scenario_dir)
    values = {}
    for name, info in fmu_parameters(path).items():
        if isinstance(info.start, (int, float)) and not isinstance(info.start, bool):
            values[name] = float(info.start)
    for parameter in config.parameters:
        values[parameter.name] = float(parameter.value)
    return values


#: Our own FMUs' stiffness and damping facing the tool (by model name), and
#: whether the FMU extrapolates the tool position over its step: the
#: GuidedSpring's contact does, the SpringDamperWall does not.
_OWN_FMU_FACING = {"GuidedSpring": ("contact_stiffness", "contact_damping", "linear"),
                   "SpringDamperWall": ("stiffness", "damping", "none")}


def facing_stiffness_and_damping(env, scenario_dir=None, *, fmu_path=None):
    """(k, c, extrapolation, source) of the FMU's contact facing the tool, or None.

    Our own FMUs by model name (we know which element faces the tool and
    whether the FMU extrapolates). Any other FMU: as declared in the mapping,
    ``stiffness_parameters`` (the largest of them: in a chain of springs the
    tool sees the stiffest at the coupling's high frequencies, a safe upper
    bound) and ``damping_parameters`` (their sum; none declared counts as 0,
    which the criterion rejects for any k > 0), no extrapolation assumed.
    Else None: the stiffness is never guessed from parameter names. ``fmu_path``:
    the FMU already resolved, else ``env.fmu_path`` is resolved from ``scenario_dir``.
    """

    path = fmu_path if fmu_path is not None else resolve_fmu_path(env.fmu_path, scenario_dir)
    values = fmu_parameter_values(env, fmu_path=path)
    model = FmuDescription(path).model_name
    if model in _OWN_FMU_FACING:
        # Ours: we know which element faces the tool and how the FMU steps.
        k_name, c_name, extrapolation = _OWN_FMU_FACING[model]
        return (values[k_name], values.get(c_name, 0.0), extrapolation,
                f"the {model} FMU's {k_name} and {c_name}")
    if env.stiffness_parameters:
        k = max(values[name] for name in env.stiffness_parameters)
        c = sum(values[name] for name in (env.damping_parameters or ()))
        return k, c, "none", "environment.stiffness_parameters / damping_parameters"
    return None
