"""Robust gain synthesis: gains that keep one contact phase over an uncertainty box.

``hybrid-sim tune`` (docs/tune.md). Given a scenario (its gains are the
starting point and its estimates what the controller knows) and a box of
what is not known (the true environment stiffness, a common factor on every
joint's T_VR or a range per joint, the approach speed), it chooses the
controller's gains (the kind's gain vector, :func:`gain_space`): the hybrid laws' force damping D_z, a
factor on K_P and (modified, decoupled) the velocity feedback P_z; the
admittance's B_z and M_z of its force row and the K_P factor; the impedance's
B_z and M_z; and, where the scenario has a posture null space, its gain; to

    minimize    the worst force settling time over the box
    subject to  one contact phase and no health failure at every box sample,

predicted by the reduced hybrid model (``analysis.reduced_model``) on a grid
over the box (its corners included), with scipy's differential evolution
(constraints by its feasibility rules). A point that does not settle within
the run counts as twice the run's duration. The chosen gains are then
verified by a Drake sweep over the same grid (``sweep.run_sweep``). Where no
gain set covers the box, :func:`pareto_from_evaluations` gives the trade-off
between the stiffness range covered and the worst settling within it, from
every gain set the optimizer evaluated.
"""

import ast
import copy
import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from pydrake.common.yaml import yaml_load_typed
from scipy.optimize import NonlinearConstraint, differential_evolution

from hybrid_systems import config as cfg
from hybrid_systems.analysis import reduced_model, reduced_point
from hybrid_systems.errors import ConfigError
from hybrid_systems.metrics import contact_force_magnitude, count_contact_onsets
from hybrid_systems.parts import kind_of
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.scenario import dump_scenario
from hybrid_systems.sweep import JOURNAL, load_sweep, resolve_sweep, run_sweep

__all__ = ["TuneBox", "BoxModel", "TuneResult", "tune", "evaluate_design",
           "verification_sweep_text", "pareto_front", "pareto_from_evaluations", "gain_space"]

_Z = cfg.DIRECTION_NAMES.index("z")
#: The controller kinds the reduced model and the tuning cover.
_TUNED_CONTROLLERS = (cfg.ModifiedHybridController, cfg.ClassicalHybridController,
                      cfg.DecoupledHybridController, cfg.AdmittanceController,
                      cfg.ImpedanceController)
#: The variants whose extra feedback P (velocity_feedback_linear) is tuned too.
_WITH_VELOCITY_FEEDBACK = ("modified", "decoupled")
#: The variants with a K_P (the impedance law closes its position loop with K).
_WITH_POSITION_GAIN = ("modified", "classical", "decoupled", "admittance")
#: The variants with a virtual / target mass M of their force row.
_WITH_MASS = ("admittance", "impedance")


def gain_space(variant, has_posture):
    """The names of the gains ``tune`` chooses for a controller kind, in vector order.

    ``damping_z``: D_z of the hybrid laws, B_z of the admittance / impedance force
    row (the same schema field, ``controller.damping_N_s_per_m[2]``);
    ``position_gain_factor``: a factor on every joint's K_P; ``velocity_feedback_z``:
    P_z; ``mass_z``: M_z; ``null_space_gain_per_s``: the posture gain.
    """
    names = ["damping_z"]
    if variant in _WITH_POSITION_GAIN:
        names.append("position_gain_factor")
    if variant in _WITH_VELOCITY_FEEDBACK:
        names.append("velocity_feedback_z")
    if variant in _WITH_MASS:
        names.append("mass_z")
    if has_posture:
        names.append("null_space_gain_per_s")
    return names


#: The lift-off margin's force part, N: the contact threshold of the margin verdict
#: is the metric's plus this. The bound of the reduced model's contact-force error
#: after the impact, measured against Drake on the shipped robustness sweeps off the
#: tune box (``studies/tune_margin_errors.py``; docs/tune.md, "The safety margin").
LIFT_OFF_FORCE_MARGIN_N = 0.008


@dataclass
class TuneBox:
    """The uncertainty box (true plant values) and its sample grid."""

    # True environment stiffness range, N/m (log grid, ends included).
    stiffness_N_per_m: tuple = (250.0, 4000.0)
    stiffness_samples: int = 5
    # Factor on every joint's T_VR (of the scenario's velocity loop), log grid:
    # the box's T_VR axis unless time_constant_ranges_s is given.
    time_constant_factor: tuple = (0.5, 2.0)
    # Per joint: the true T_VR range (low, high), s, one pair per joint. Each
    # joint's T_VR is then unknown on its own: the samples are the box's
    # corners (time_constant_corners) and time_constant_samples points of a
    # scrambled Sobol sequence in log T (seeded: the same grid every run).
    time_constant_ranges_s: tuple = None
    # Common factor: number of log-spaced factors (ends included). Per-joint
    # ranges: number of Sobol points inside the box, besides the corners.
    time_constant_samples: int = 3
    # Per-joint ranges: "diagonal" (every joint at its low end, every joint at
    # its high end) or "all" (the 2^n corners).
    time_constant_corners: str = "diagonal"
    # Approach speeds, m/s (each one a layer of the grid).
    speeds_m_per_s: tuple = (0.03,)
    # Run length of every sample, s (None: the scenario's). Long enough for the
    # slowest sample to settle, or "worst settling" is only "not within the run".
    duration_s: float = None
    # Contact-timing margin, s: every sample is also evaluated with the contact
    # this much earlier and later (the plate's rest surface moved by speed x
    # margin). The bound of the reduced model's contact-instant error measured
    # against Drake's impact peaks on the shipped sweeps (docs/tune.md, "The
    # safety margin"; it was 1 ms while the model's contact instant was off by
    # about 0.7 ms, before its sample-timing and contact-onset fixes).
    timing_margin_s: float = 5e-5
    # Lift-off margin, N: one contact phase must hold also by
    # :func:`margin_contact_onsets` (threshold + this, separation - one log
    # period); None: the metric's own count only.
    force_margin_N: float = LIFT_OFF_FORCE_MARGIN_N

    def time_constant_factors(self, base_time_constants_s=None):
        """The T_VR samples as per-joint factors on ``base_time_constants_s`` (tuples).

        A common factor gives 1-tuples (they scale every joint); per-joint
        ranges give n-tuples and need the scenario's T_VR (n values)."""
        if self.time_constant_ranges_s is None:
            _check_range(self.time_constant_factor, "box.time_constant_factor")
            ts = np.geomspace(*self.time_constant_factor,
                              max(int(self.time_constant_samples), 2))
            return [(float(t),) for t in ts]
        ranges = [tuple(float(v) for v in pair) for pair in self.time_constant_ranges_s]
        for i, pair in enumerate(ranges):
            _check_range(pair, f"box.time_constant_ranges_s[{i}]")
        base = None if base_time_constants_s is None else np.asarray(base_time_constants_s,
                                                                     dtype=float)
        if base is None or base.size != len(ranges):
            raise ConfigError("one T_VR range per joint of the scenario",
                              field="box.time_constant_ranges_s", value=len(ranges),
                              allowed=f"{None if base is None else base.size} (low, high) pairs")
        low, high = np.log([r[0] for r in ranges]), np.log([r[1] for r in ranges])
        n = len(ranges)
        if self.time_constant_corners == "all":
            corners = [np.where(np.array(bits, bool), high, low)
                       for bits in np.ndindex(*(2,) * n)]
        elif self.time_constant_corners == "diagonal":
            corners = [low, high]
        else:
            raise ConfigError("unknown corner set", field="box.time_constant_corners",
                              value=self.time_constant_corners, allowed=["diagonal", "all"])
        inside = []
        count = max(int(self.time_constant_samples), 0)
        if count:
            # lazy: scipy.stats (0.4-0.6 s) only for the Sobol points of a per-joint T_VR box
            from scipy.stats import qmc
            with warnings.catch_warnings():
                # The first `count` points of the sequence: still low-discrepancy, only
                # not the balanced set a power of 2 would give (SciPy warns about that).
                warnings.simplefilter("ignore", UserWarning)
                unit = qmc.Sobol(d=n, scramble=True, seed=0).random(count)
            inside = [low + u * (high - low) for u in unit]
        unique = []
        for logs in corners + inside:
            factors = tuple(float(v) for v in np.exp(logs) / base)
            if factors not in unique:
                unique.append(factors)
        return unique

    def grid(self, base_time_constants_s=None):
        """(stiffness, T_VR factors per joint, speed) of every sample, corners included."""
        _check_range(self.stiffness_N_per_m, "box.stiffness_N_per_m")
        if not all(v > 0 for v in self.speeds_m_per_s):
            raise ConfigError("speeds must be > 0", field="box.speeds_m_per_s",
                              value=list(self.speeds_m_per_s), allowed="> 0")
        ks = np.geomspace(*self.stiffness_N_per_m, max(int(self.stiffness_samples), 2))
        ts = self.time_constant_factors(base_time_constants_s)
        return [(float(k), t, float(v)) for v in self.speeds_m_per_s for t in ts for k in ks]


def margin_contact_onsets(signals, *, log_period_s, force_margin_N=LIFT_OFF_FORCE_MARGIN_N,
                          contact_threshold_N=0.05, contact_separation_s=0.02):
    """Contact phases by the metric's count made stricter by the model's error bounds.

    ``metrics.count_contact_onsets`` on the model's contact force, with the
    threshold raised by ``force_margin_N`` (a trough within the model's force
    error of the threshold counts as below it) and the separation shortened by
    one log period (a gap is measured in log samples: a crossing that moves by
    less than a millisecond can lengthen the logged gap by one sample). So a
    sample counts as one contact phase only if it would still be one with its
    force lower by the error bound and its gap one log sample longer.
    """

    time = np.asarray(signals["time_s"], dtype=float)
    columns = {"time_s": _Column(time)}
    for axis in "xyz":
        name = f"contact_force_{axis}_N"
        if name in signals:
            columns[name] = _Column(np.asarray(signals[name], dtype=float))
    magnitude = contact_force_magnitude(columns)
    return count_contact_onsets(magnitude, contact_threshold_N + force_margin_N, time,
                                max(contact_separation_s - log_period_s, 0.0))


class _Column:
    """A NumPy array with ``to_numpy`` (what ``metrics.contact_force_magnitude`` reads)."""

    def __init__(self, values):
        self.values = values

    def to_numpy(self):
        return self.values


def _complete(box_model, gains):
    """A full gains mapping: ``gains`` over the scenario's own values (K_P factor 1,
    P_z 0 as the reference designs use it, M_z and the posture gain as configured)."""
    out = {"damping_z": box_model.nominal_damping_z, "position_gain_factor": 1.0,
           "velocity_feedback_z": 0.0, "mass_z": box_model.nominal_mass_z,
           "null_space_gain_per_s": box_model.nominal_null_space_gain_per_s}
    unknown = set(gains) - set(out)
    if unknown:
        raise ConfigError("unknown gain", field="gains", value=sorted(unknown),
                          allowed=sorted(out))
    for name, value in gains.items():
        if value is not None:
            out[name] = float(value)
    return out


def _as_gains(box_model, damping_z, position_gain_factor=1.0, velocity_feedback_z=0.0, **more):
    """Gains from a mapping, or from the positional (D_z, K_P factor, P_z) of before."""
    if isinstance(damping_z, dict):
        return _complete(box_model, dict(damping_z, **more))
    return _complete(box_model, dict(damping_z=damping_z,
                                     position_gain_factor=position_gain_factor,
                                     velocity_feedback_z=velocity_feedback_z, **more))


def _check_range(pair, name):
    if len(pair) != 2 or not (0 < pair[0] <= pair[1]):
        raise ConfigError("must be two values 0 < low <= high", field=name, value=list(pair),
                          allowed="(low, high), 0 < low <= high")


@dataclass
class BoxModel:
    """The box's samples resolved once: the reduced model is re-evaluated per gain set."""

    scenario: cfg.Scenario
    name: str
    scenario_dir: object
    box: TuneBox
    samples: list
    resolved: list
    nominal_position_gain_per_s: np.ndarray
    nominal_damping_z: float
    variant: str
    # The scenario's M_z (admittance / impedance) and posture gain (None: not the kind's).
    nominal_mass_z: float = None
    nominal_null_space_gain_per_s: float = None

    @property
    def gain_names(self):
        """The gains tuned for this box's controller (:func:`gain_space`)."""
        return gain_space(self.variant, self.nominal_null_space_gain_per_s is not None)

    def nominal_gains(self):
        """The scenario's own gains as a gains mapping (factor 1, P_z as resolved)."""
        return _complete(self, {})
    @classmethod
    def build(cls, scenario, name, scenario_dir, box):

        if not isinstance(scenario.controller, _TUNED_CONTROLLERS):
            raise ConfigError("tune covers the hybrid controllers", field="controller",
                              value=type(scenario.controller).__name__,
                              allowed=[c.__name__ for c in _TUNED_CONTROLLERS])
        scenario = copy.deepcopy(scenario)
        if box.duration_s is not None:
            if not box.duration_s > 0:
                raise ConfigError("must be > 0", field="box.duration_s", value=box.duration_s,
                                  allowed="> 0")
            scenario.duration_s = float(box.duration_s)
        nominal = resolve_scenario(scenario, scenario_dir)
        base_t = np.asarray(nominal.scenario.velocity_loop.time_constants_s, dtype=float)
        samples, resolved = box.grid(base_t), []
        for k, factor, speed in samples:
            s = copy.deepcopy(nominal.scenario)
            # The controller keeps what it knows (K_P, D from the estimates); the
            # plant gets the box's true values.
            s.gain_design = None
            s.controller.position_gain_per_s = [float(v) for v in nominal.position_gain_per_s]
            s.environment.stiffness_N_per_m = k
            s.velocity_loop.time_constants_s = [float(v) for v in base_t * np.asarray(factor)]
            s.reference.speed_m_per_s = speed
            resolved.append(resolve_scenario(s, scenario_dir, validate=False))
        ctl = nominal.scenario.controller
        posture = kind_of(ctl.null_space).mode == "posture"
        return cls(scenario=nominal.scenario, name=name, scenario_dir=scenario_dir, box=box,
                   samples=samples, resolved=resolved,
                   nominal_position_gain_per_s=np.asarray(nominal.position_gain_per_s, float),
                   nominal_damping_z=float(nominal.damping_per_direction["z"]),
                   variant=nominal.variant,
                   nominal_mass_z=(float(ctl.mass_kg[2]) if nominal.variant in _WITH_MASS
                                   else None),
                   nominal_null_space_gain_per_s=(float(ctl.null_space.gain_per_s)
                                                  if posture else None))

    def predict(self, damping_z, position_gain_factor=1.0, velocity_feedback_z=0.0, **more):
        """The reduced model's results at every sample for one gain set.

        ``damping_z`` may also be a gains mapping (:func:`gain_space` names; the
        missing ones at the scenario's values); ``more``: ``mass_z``,
        ``null_space_gain_per_s``.
        """

        g = _as_gains(self, damping_z, position_gain_factor, velocity_feedback_z, **more)
        gains = {"damping_z": g["damping_z"]}
        if self.variant in _WITH_POSITION_GAIN:
            gains["position_gain_per_s"] = (self.nominal_position_gain_per_s
                                            * g["position_gain_factor"])
        if self.variant in _WITH_VELOCITY_FEEDBACK:
            gains["velocity_feedback_z"] = g["velocity_feedback_z"]
        for name in ("mass_z", "null_space_gain_per_s"):
            if g.get(name) is not None:
                gains[name] = g[name]
        points = [reduced_point.point_from_resolved(r, gains=gains) for r in self.resolved]
        margin = self.box.timing_margin_s or 0.0
        shifted = [dataclasses.replace(p, gap_m=p.gap_m + sign * margin * speed)
                   for p, (_, _, speed) in zip(points, self.samples) for sign in (-1.0, 1.0)
                   if margin > 0]
        results = simulate_with_margin(points + shifted, self.box.force_margin_N)
        if not shifted:
            return results
        # Per sample the worst of its three contact instants: a bounce or a
        # health failure in any, and the longest settling.
        out = []
        for i, nominal in enumerate(results[:len(points)]):
            variants = [nominal] + results[len(points) + 2 * i:len(points) + 2 * i + 2]
            worst = dict(nominal)
            for name in ("contact_onsets", "margin_contact_onsets"):
                worst[name] = max(v[name] for v in variants)
            worst["predicted_health_failure"] = any(v["predicted_health_failure"]
                                                    for v in variants)
            settling = [v["force_settling_time_s"] for v in variants]
            worst["force_settling_time_s"] = (None if any(s is None for s in settling)
                                              else max(settling))
            out.append(worst)
        return out


def simulate_with_margin(points, force_margin_N=LIFT_OFF_FORCE_MARGIN_N):
    """``reduced_model.predict`` plus each point's ``margin_contact_onsets``.

    The signals are kept only to count the margin's contact phases
    (:func:`margin_contact_onsets`; with ``force_margin_N`` 0 the separation is
    still one log period shorter; None: no margin, the metric's count) and
    dropped from the results.
    """

    with np.errstate(over="ignore", invalid="ignore"):
        # Gains that make the loop diverge overflow; the model marks them as
        # predicted health failures (which is what the constraint needs).
        results = reduced_model.predict(points, keep_signals=True)
    for point, result in zip(points, results):
        signals = result.pop("signals")
        if force_margin_N is None:
            result["margin_contact_onsets"] = result["contact_onsets"]
            continue
        result["margin_contact_onsets"] = margin_contact_onsets(
            signals, log_period_s=point.log_period_s, force_margin_N=force_margin_N,
            contact_threshold_N=result["contact_threshold_N"],
            contact_separation_s=result["contact_separation_s"])
    return results


def _one_phase(result):
    """One contact phase by the metric and, where computed, by the lift-off margin."""
    return (result["contact_onsets"] == 1
            and result.get("margin_contact_onsets", 1) == 1)


def _summary(results, duration_s):
    bounces = sum(not _one_phase(r) for r in results)
    health = sum(bool(r["predicted_health_failure"]) for r in results)
    settling = [r["force_settling_time_s"] for r in results]
    unsettled = sum(s is None for s in settling)
    worst = max((2.0 * duration_s if s is None else s) for s in settling)
    return {"samples": len(results), "not_one_contact_phase": int(bounces),
            "health_failures": int(health), "not_settled": int(unsettled),
            "worst_settling_s": float(worst),
            "median_settling_s": float(np.median([2.0 * duration_s if s is None else s
                                                  for s in settling]))}


def evaluate_design(box_model, damping_z, position_gain_factor=1.0, velocity_feedback_z=0.0,
                    **more):
    """Summary (bounces, health failures, worst settling) of one gain set over the box.

    ``damping_z`` may be a gains mapping (:func:`gain_space` names), else the
    positional (D_z, K_P factor, P_z) and ``more`` (``mass_z``, ``null_space_gain_per_s``).
    """
    gains = _as_gains(box_model, damping_z, position_gain_factor, velocity_feedback_z, **more)
    results = box_model.predict(gains)
    out = _summary(results, box_model.scenario.duration_s)
    out.update(gains)
    out["results"] = results
    return out


@dataclass
class TuneResult:
    """The tuned gains, their predicted box summary and the optimizer's record."""

    damping_z: float
    position_gain_factor: float
    velocity_feedback_z: float
    position_gain_per_s: list
    predicted: dict
    feasible: bool
    evaluations: int
    message: str
    comparison: dict = field(default_factory=dict)
    # M_z (admittance / impedance) and the posture gain, where the kind has them.
    mass_z: float = None
    null_space_gain_per_s: float = None
    # Every gain set the optimizer evaluated: (gains, per-sample results), for
    # the Pareto front (:func:`pareto_from_evaluations`).
    evaluated: list = field(default_factory=list, repr=False)

    @property
    def gains(self):
        return {"damping_z": self.damping_z, "position_gain_factor": self.position_gain_factor,
                "velocity_feedback_z": self.velocity_feedback_z, "mass_z": self.mass_z,
                "null_space_gain_per_s": self.null_space_gain_per_s}


#: Search bounds: D_z or B_z (N s/m, log), K_P factor (log), P_z (linear), M_z (kg,
#: log; the admittance's virtual mass, the impedance's target mass), the posture
#: gain (1/s, log).
DEFAULT_BOUNDS = {"damping_z": (10.0, 3000.0), "position_gain_factor": (0.25, 2.0),
                  "velocity_feedback_z": (0.0, 2.0), "mass_kg": None,
                  "null_space_gain_per_s": (0.05, 5.0)}
#: M_z bounds per kind: the admittance's force-row filter M / B, the impedance's
#: target mass about T_VR B / (1 + P) (4.95 kg for B = 165 N s/m at 30 ms).
_MASS_BOUNDS = {"admittance": (0.05, 10.0), "impedance": (0.3, 30.0)}
#: Gains searched on a log scale (the others, P_z, linearly).
_LOG_GAINS = ("damping_z", "position_gain_factor", "mass_z", "null_space_gain_per_s")


def _limits(box_model, bounds):
    b = dict(DEFAULT_BOUNDS, **(bounds or {}))
    limits = []
    for name in box_model.gain_names:
        pair = (b["mass_kg"] or _MASS_BOUNDS[box_model.variant]) if name == "mass_z" else b[name]
        limits.append(tuple(np.log10(pair)) if name in _LOG_GAINS else tuple(pair))
    return limits


def _vector_to_gains(box_model, x):
    gains = {name: float(10.0 ** v) if name in _LOG_GAINS else float(v)
             for name, v in zip(box_model.gain_names, x)}
    return _complete(box_model, gains)


def _gains_to_vector(box_model, gains):
    return [math.log10(gains[name]) if name in _LOG_GAINS else gains[name]
            for name in box_model.gain_names]


def tune(box_model, *, maxiter=40, popsize=15, seed=0, bounds=None):
    """Differential evolution over the kind's gains (module docstring); a TuneResult."""

    limits = _limits(box_model, bounds)
    memo = {}

    def evaluate(x):
        key = tuple(np.round(x, 12))
        if key not in memo:
            gains = _vector_to_gains(box_model, x)
            results = box_model.predict(gains)
            memo[key] = (gains, results, _summary(results, box_model.scenario.duration_s))
        return memo[key][2]

    def objective(x):
        return evaluate(x)["worst_settling_s"]

    def violations(x):
        s = evaluate(x)
        return float(s["not_one_contact_phase"] + s["health_failures"])

    # The scenario's gains, clipped just inside the bounds (scipy rescales x0 to
    # [0, 1] and refuses 1 + 1e-16).
    low, high = np.array(limits, dtype=float).T
    inset = 1e-9 * (high - low)
    start = np.clip(_gains_to_vector(box_model, box_model.nominal_gains()), low + inset,
                    high - inset)
    result = differential_evolution(
        objective, limits, constraints=[NonlinearConstraint(violations, -np.inf, 0.0)],
        maxiter=maxiter, popsize=popsize, seed=seed, polish=False, tol=1e-3, x0=start,
        updating="immediate")
    gains = _vector_to_gains(box_model, result.x)
    predicted = evaluate(result.x)
    factor = gains["position_gain_factor"]
    return TuneResult(damping_z=gains["damping_z"], position_gain_factor=factor,
                      velocity_feedback_z=gains["velocity_feedback_z"],
                      mass_z=gains["mass_z"], null_space_gain_per_s=gains["null_space_gain_per_s"],
                      position_gain_per_s=list(box_model.nominal_position_gain_per_s * factor),
                      predicted=predicted, feasible=violations(result.x) == 0.0,
                      evaluations=len(memo), message=str(result.message),
                      evaluated=[(g, r) for g, r, _ in memo.values()])


def _covered_range(box_model, results):
    """The widest run of adjacent box stiffnesses at which every sample (all T_VR
    factors and speeds) keeps one contact phase without a health failure, and the
    worst settling over its samples: (low, high, worst) or None."""
    duration = box_model.scenario.duration_s
    stiffness = sorted({k for k, _, _ in box_model.samples})
    per_k = {k: [] for k in stiffness}
    for (k, _, _), r in zip(box_model.samples, results):
        per_k[k].append(r)
    best, run = None, []
    for k in stiffness + [None]:
        ok = k is not None and all(_one_phase(r) and not r["predicted_health_failure"]
                                   for r in per_k[k])
        if ok:
            run.append(k)
            continue
        if run and (best is None or run[-1] / run[0] > best[1] / best[0]
                    or (run[-1] / run[0] == best[1] / best[0] and run[0] > best[0])):
            worst = max(2.0 * duration if r["force_settling_time_s"] is None
                        else r["force_settling_time_s"] for kk in run for r in per_k[kk])
            best = (run[0], run[-1], worst)
        run = []
    return best


def pareto_from_evaluations(box_model, evaluated):
    """The Pareto front of stiffness range covered against worst settling.

    Over every evaluated gain set (``TuneResult.evaluated``: the optimizer's whole
    population history, plus any others given): its covered range (the widest run
    of adjacent box stiffnesses where every sample keeps one contact phase without
    health failure, as the factor high / low) and the worst settling within that
    range; the non-dominated sets (no other covers at least as wide a range with a
    lower worst settling), widest range first. Rows: the range, its ends, the
    worst settling, the gains.
    """
    rows = []
    for gains, results in evaluated:
        covered = _covered_range(box_model, results)
        if covered is None:
            continue
        low, high, worst = covered
        rows.append({"range_factor": high / low, "low_N_per_m": low, "high_N_per_m": high,
                     "worst_settling_within_s": worst, "gains": dict(gains)})
    rows.sort(key=lambda r: (-r["range_factor"], r["worst_settling_within_s"]))
    front, best = [], math.inf
    for row in rows:
        if row["worst_settling_within_s"] < best:
            front.append(row)
            best = row["worst_settling_within_s"]
    return front


def pareto_front(box_model, *, damping_values, stiffness_values=None):
    """Range against settling over D_z (or B_z), the other gains as the scenario's.

    For each value: the largest stiffness of the box up to which every sample
    keeps one contact phase without health failure (the range), and the worst
    settling over the samples within that range. (A 1-D scan; the front over all
    the gains is :func:`pareto_from_evaluations`.)
    """
    rows = []
    stiffness = sorted({k for k, _, _ in box_model.samples})
    for D in damping_values:
        results = box_model.predict({"damping_z": D})
        held = stiffness[0] * 0.0
        worst = 0.0
        for k in stiffness:
            at = [r for (kk, _, _), r in zip(box_model.samples, results) if kk == k]
            if any(not _one_phase(r) or r["predicted_health_failure"] for r in at):
                break
            held = k
            worst = max([worst] + [2.0 * box_model.scenario.duration_s
                                   if r["force_settling_time_s"] is None
                                   else r["force_settling_time_s"] for r in at])
        rows.append({"damping_z": float(D), "max_stiffness_held_N_per_m": float(held),
                     "worst_settling_within_s": float(worst) if held else math.nan})
    return rows


def tuned_scenario(box_model, result):
    """The scenario with the tuned gains written in (gain design off)."""
    s = copy.deepcopy(box_model.scenario)
    s.gain_design = None
    g = result.gains if isinstance(result, TuneResult) else _complete(box_model, result)
    ctl = s.controller
    damping = list(ctl.damping_N_s_per_m)
    damping[2] = g["damping_z"]
    ctl.damping_N_s_per_m = damping
    if box_model.variant in _WITH_POSITION_GAIN:
        ctl.position_gain_per_s = [float(v) for v in
                                   box_model.nominal_position_gain_per_s
                                   * g["position_gain_factor"]]
    if box_model.variant in _WITH_VELOCITY_FEEDBACK:
        feedback = list(ctl.velocity_feedback_linear)
        feedback[2] = g["velocity_feedback_z"]
        ctl.velocity_feedback_linear = feedback
    if box_model.variant in _WITH_MASS and g["mass_z"] is not None:
        mass = list(ctl.mass_kg)
        mass[2] = g["mass_z"]
        ctl.mass_kg = mass
    if g["null_space_gain_per_s"] is not None:
        ctl.null_space.gain_per_s = g["null_space_gain_per_s"]
    return s


def verification_sweep_text(box_model, scenario_file, scenario_name, sweep_name="tune_verify"):
    """Sweep YAML over the box grid for ``scenario_file`` (the tuned scenario).

    The T_VR axis holds every sample's whole vector (one value per joint), so
    a scenario with unequal T_VR and a box of per-joint ranges are verified
    as the model sampled them."""
    base_t = np.asarray(box_model.scenario.velocity_loop.time_constants_s, dtype=float)
    ks = sorted({k for k, _, _ in box_model.samples})
    ts = list(dict.fromkeys(t for _, t, _ in box_model.samples))
    vs = sorted({v for _, _, v in box_model.samples})
    vectors = [[float(v) for v in base_t * np.asarray(t)] for t in ts]
    return (f"{sweep_name}:\n"
            f"  description: \"hybrid-sim tune: the tuned gains over the uncertainty box\"\n"
            f"  base: {{file: {Path(scenario_file).resolve()}, scenario: {scenario_name}}}\n"
            f"  factors:\n"
            f"  - path: reference.speed_m_per_s\n    values: {vs}\n"
            f"  - path: velocity_loop.time_constants_s\n"
            f"    values: {vectors}\n"
            f"  - path: environment.stiffness_N_per_m\n    values: {ks}\n")


def box_predictions_for_points(box_model, resolved_sweep, result):
    """Reduced-model predictions at the verification sweep's points (by point index)."""


    points = []
    for p in resolved_sweep.points:
        s = yaml_load_typed(schema=cfg.Scenario, data=p.resolved_text,
                            child_name=resolved_sweep.scenario_name)
        points.append(reduced_point.point_from_resolved(
            resolve_scenario(s, resolved_sweep.scenario_dir, validate=False)))
    return dict(zip([p.index for p in resolved_sweep.points], reduced_model.predict(points)))


def replace_result(result, **changes):
    return dataclasses.replace(result, **changes)


# --------------------------------------------------------------------------
# The command: compare, verify, report


def reference_designs(box_model):
    """The scenario's own D (its gain design, if any) and the paper's continuous design.

    For the admittance / impedance: their own 1-D B designs (``resolve.CompliantDesign``,
    sampled and continuous). All with the scenario's other gains (K_P, M_z, the posture
    gain; P = 0). Returns {label: gains mapping}.
    """

    designs = {"scenario": box_model.nominal_gains()}
    base = box_model.scenario
    if base.gain_design is not None:
        for domain, label in (("discrete", "1-D sampled design"),
                              ("continuous", "continuous design (paper)")):
            s = copy.deepcopy(base)
            s.gain_design.domain = domain
            r = resolve_scenario(s, box_model.scenario_dir)
            designs[label] = _complete(box_model,
                                       {"damping_z": float(r.damping_per_direction["z"])})
        designs.pop("scenario")
    return designs


def comparison_table(box_model, result):
    """Predicted box summaries of the reference designs and the tuned gains."""
    rows = {}
    for label, gains in reference_designs(box_model).items():
        e = evaluate_design(box_model, gains)
        e.pop("results")
        rows[label] = e
    tuned = evaluate_design(box_model, result.gains)
    tuned.pop("results")
    rows["tuned"] = tuned
    return rows


def verify(box_model, gains, out_dir, *, label, workers=1, progress=False):
    """A Drake sweep over the box grid with ``gains`` (a gains mapping, or (D_z, K_P
    factor, P_z)).

    Writes the scenario with those gains and the sweep file into ``out_dir``,
    runs the sweep (``sweep.run_sweep``), and returns one row per point: the
    box values, Drake's outcome and the reduced model's prediction.
    """


    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    gains = gains if isinstance(gains, dict) else _as_gains(box_model, *gains)
    gains = _complete(box_model, gains)
    name = f"tune_{label}"
    scenario_file = out_dir / f"{name}.yaml"
    scenario_file.write_text(dump_scenario(tuned_scenario(box_model, gains), name))
    sweep_file = out_dir / f"{name}_verify.yaml"
    sweep_file.write_text(verification_sweep_text(box_model, scenario_file, name,
                                                  sweep_name=f"{name}_verify"))
    resolved = resolve_sweep(load_sweep(sweep_file))
    results_dir = out_dir / f"{name}_verify"
    run_sweep(resolved, results_dir, workers=workers, progress=progress,
              resume=(results_dir / JOURNAL).exists())
    runs = pd.read_parquet(results_dir / "runs.parquet")
    predicted = box_predictions_for_points(box_model, resolved, gains)
    rows = []
    for _, run in runs.iterrows():
        p = predicted[int(run["point"])]
        rows.append({
            "point": int(run["point"]),
            "stiffness_N_per_m": float(run["environment.stiffness_N_per_m"]),
            # The geometric mean of the joints' T_VR (one number per row of the
            # table); the vector itself in T_VR_per_joint_s.
            "T_VR_s": float(np.exp(np.mean(np.log(_vector(run["velocity_loop.time_constants_s"]))))),
            "T_VR_per_joint_s": str(list(_vector(run["velocity_loop.time_constants_s"]))),
            "speed_m_per_s": float(run["reference.speed_m_per_s"]),
            "drake_status": run["status"],
            "drake_contact_phases": int(run["contact_onsets"]),
            "model_contact_phases": int(p["contact_onsets"]),
            "drake_settling_s": _float(run["force_settling_time_s"]),
            "model_settling_s": _float(p["force_settling_time_s"]),
            "drake_rebound": _float(run["force_rebound_fraction"]),
            "model_rebound": _float(p["force_rebound_fraction"])})
    return pd.DataFrame(rows)


def _vector(value):
    """A sweep table's T_VR cell (a number, a list or its text) as an array."""
    if isinstance(value, str):
        value = ast.literal_eval(value)
    return np.atleast_1d(np.asarray(value, dtype=float))


def _float(value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        return math.nan
    return value


def verification_summary(table, duration_s):
    ok = table[table["drake_status"] == "ok"]
    settle = ok["drake_settling_s"].fillna(2.0 * duration_s)
    return {"points": int(len(table)), "ran_ok": int(len(ok)),
            "drake_one_contact_phase": int((ok["drake_contact_phases"] == 1).sum()),
            "model_one_contact_phase": int((table["model_contact_phases"] == 1).sum()),
            "bounce_agreement": float(((ok["drake_contact_phases"] > 1)
                                       == (ok["model_contact_phases"] > 1)).mean()),
            "drake_worst_settling_s": float(settle.max()) if len(ok) else math.nan,
            "model_worst_settling_s": float(table["model_settling_s"].fillna(
                2.0 * duration_s).max()),
            "drake_not_settled": int(ok["drake_settling_s"].isna().sum())}
