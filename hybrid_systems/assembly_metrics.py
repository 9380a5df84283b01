"""Metrics of a peg-in-hole run from its signals frame (pure pandas/NumPy).

A failed insertion is a result, not an error: :func:`assembly_metrics` always
returns a dict, with ``success`` False and ``reason`` saying why.

Signals frame (:func:`signals_frame` builds one; the station's signals.csv
should carry the same columns):

| column | meaning |
|---|---|
| ``time_s`` | sample time, s |
| ``insertion_depth_m`` | peg tip depth below the NOMINAL entrance (the task's own measure), m (< 0 above) |
| ``hole_tip_{x,y}_m`` | peg tip centre in the REAL hole frame H (the fixture as built: offset and tilt), lateral, m |
| ``hole_tip_depth_m`` | peg tip depth below the real fixture's top face along the real hole axis (-z in H), m |
| ``force_{x,y,z}_N``, ``torque_{x,y,z}_N_m`` | F/T reading, tool on environment, W (docs/conventions.md) |
| ``contact_force_{x,y,z}_N`` | simulator ground truth: force of the peg on the fixture, W |
| ``task_state`` | phase of the AssemblyTaskSequencer (0 approach .. 4 jammed), optional |

The hole axis is W z (the peg goes down), so the axial force is
``-force_z_N`` and the lateral force ``hypot(force_x_N, force_y_N)``.

The verdict is judged on the real geometry (docs/assembly.md section 3): the
tip must be IN THE BORE of the fixture as built (below the bore's entrance,
i.e. deeper than the chamfer's height, and within the clearance of the bore's
axis), at the target depth, with a contact history of an insertion (the peg
touched the fixture, did not jam, the task did not end jammed). The task's
own nominal depth is logged but never judges the run: a fixture moved away
from under the peg, or a peg held in the funnel, is a failure with its reason.
"""

from dataclasses import dataclass
import math

import numpy as np
import pandas as pd

from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.metrics import contact_force_magnitude
from hybrid_systems.config import AssemblyMetricsConfig
from hybrid_systems.config import chamfer_height_m

__all__ = [
    "BoreGeometry",
    "bore_geometry",
    "ASSEMBLY_METRIC_DOCS",
    "signals_frame",
    "first_contact_time",
    "jam_time",
    "assembly_metrics",
    "in_bore",
    "hole_tip_columns",
]

_DONE, _JAMMED = 3, 4


ASSEMBLY_METRIC_DOCS = {
    "success": "the peg tip is in the bore of the REAL fixture (hole_tip_depth_m below the "
               "chamfer's height and max(|hole_tip_x_m|, |hole_tip_y_m|) <= clearance_m / 2 + "
               "lateral_tolerance_m) at hole_tip_depth_m >= target_depth_m - depth_tolerance_m "
               "by time_limit_s and still at the end; the peg touched the fixture (peak "
               "contact force >= contact_threshold_N, unless require_contact is false); peak "
               "contact force <= max_force_N; no jam before the depth was reached; the task "
               "(if logged) did not end jammed",
    "reason": "'ok' or why the run failed (several reasons joined by '; ')",
    "max_depth_m": "largest hole_tip_depth_m (below the real fixture's top face)",
    "final_depth_m": "hole_tip_depth_m at the last sample",
    "final_lateral_error_m": "max(|hole_tip_x_m|, |hole_tip_y_m|) at the last sample: the "
                             "tip's distance from the real bore's axis",
    "in_bore_limit_m": "clearance_m / 2 + lateral_tolerance_m: the largest lateral error "
                       "that counts as in the bore",
    "first_contact_time_s": "first time |contact force| > contact_threshold_N (NaN: none)",
    "depth_reached_time_s": "first time the tip is in the real bore at the target depth "
                            "(see success; NaN: never)",
    "insertion_time_s": "depth_reached_time_s - first_contact_time_s (from the start if "
                        "there was no contact before)",
    "peak_contact_force_N": "max |contact_force| (ground truth; metrics.contact_force_magnitude, "
                            "the same figure as metrics.json's top-level peak_contact_force_N)",
    "rms_contact_force_N": "RMS of |contact_force| from the first contact to the end "
                           "(or to depth_reached_time_s if reached)",
    "impact_force_N": "max |contact_force| within impact_window_s after the first contact",
    "peak_axial_force_N": "max of -force_z_N (sensor; pushing into the hole > 0)",
    "peak_lateral_force_N": "max hypot(force_x_N, force_y_N) (sensor)",
    "peak_torque_N_m": "max |torque| (sensor)",
    "jam_time_s": "first end of a window of jam_window_s, starting at or after the first "
                  "contact, with depth progress < "
                  "jam_progress_m, axial force at its end >= jam_force_N and not below its "
                  "start, before the depth was reached (NaN: none)",
    "task_final_state": "last task_state (None when not logged)",
    "task_done_time_s": "first time task_state is done (NaN: never or not logged)",
}


@dataclass(frozen=True)
class BoreGeometry:
    """What the verdict needs of the fixture as built (frame H: the real hole frame,
    origin at the entrance centre in the top face, z out of the hole)."""

    #: Diametral clearance, bore side minus peg side, m.
    clearance_m: float
    #: Depth below the top face at which the bore's walls begin (the funnel's height), m.
    chamfer_height_m: float
    #: Horizontal width of the funnel at the top face, m (0: no chamfer).
    chamfer_width_m: float
    #: Depth of the hole from the top face to the bottom, m.
    hole_depth_m: float
    #: Side of the square peg, m (with the wall thickness: where the fixture ends).
    peg_side_m: float = 0.010
    #: Thickness of the walls around the bore, m.
    wall_thickness_m: float = 0.010


def bore_geometry(environment):
    """The BoreGeometry of a PegInHole config."""
    return BoreGeometry(
        clearance_m=float(environment.clearance_m),
        chamfer_height_m=chamfer_height_m(environment.chamfer_width_m,
                                          environment.chamfer_angle_deg),
        chamfer_width_m=float(environment.chamfer_width_m),
        hole_depth_m=float(environment.hole_depth_m), peg_side_m=float(environment.peg_side_m),
        wall_thickness_m=float(environment.wall_thickness_m))


def signals_frame(*, t, depth_m, wrench_W, contact_force_W, task_state=None,
                  tip_in_hole_m=None):
    """The signals frame from arrays: t (N,), nominal depth (N,), wrench (N, 6)
    [torque; force], contact force (N, 3), task_state (N,) or None, and the peg tip
    in the REAL hole frame H (N, 3) or None: None means the fixture is exactly where
    the task believes it (tip on the axis, real depth = nominal depth), for frames
    made by hand."""
    t = np.asarray(t, float)
    n = t.size
    wrench = np.asarray(wrench_W, float)
    contact = np.asarray(contact_force_W, float)
    depth = np.asarray(depth_m, float)
    if wrench.shape != (n, 6) or contact.shape != (n, 3) or depth.shape != (n,):
        raise DimensionError(f"expected depth ({n},), wrench ({n}, 6), contact ({n}, 3); got "
                             f"{depth.shape}, {wrench.shape}, {contact.shape}")
    if tip_in_hole_m is None:
        tip = np.column_stack([np.zeros(n), np.zeros(n), -depth])
    else:
        tip = np.asarray(tip_in_hole_m, float)
        if tip.shape != (n, 3):
            raise DimensionError(f"tip_in_hole_m must have shape ({n}, 3); got {tip.shape}")
    data = {"time_s": t, "insertion_depth_m": depth}
    data.update(hole_tip_columns(tip))
    for i, axis in enumerate("xyz"):
        data[f"force_{axis}_N"] = wrench[:, 3 + i]
    for i, axis in enumerate("xyz"):
        data[f"torque_{axis}_N_m"] = wrench[:, i]
    for i, axis in enumerate("xyz"):
        data[f"contact_force_{axis}_N"] = contact[:, i]
    if task_state is not None:
        ts = np.asarray(task_state, float)
        if ts.shape != (n,):
            raise DimensionError(f"task_state must have shape ({n},); got {ts.shape}")
        data["task_state"] = ts
    return pd.DataFrame(data)


def hole_tip_columns(tip_in_hole_m):
    """The frame's columns of the tip in the real hole frame H, from (N, 3) positions."""
    tip = np.asarray(tip_in_hole_m, float)
    return {"hole_tip_x_m": tip[:, 0], "hole_tip_y_m": tip[:, 1],
            "hole_tip_depth_m": -tip[:, 2]}


def _required(frame, columns):
    missing = [c for c in columns if c not in frame]
    if missing:
        raise ConfigError("the signals frame lacks columns", field="signals", value=missing,
                          allowed=list(frame.columns))


def _contact_magnitude(frame):
    return contact_force_magnitude(frame)


def first_contact_time(frame, threshold_N):
    """First time_s with |contact force| > threshold (NaN if none)."""
    mag = _contact_magnitude(frame)
    above = np.flatnonzero(mag > threshold_N)
    return float(frame["time_s"].to_numpy()[above[0]]) if above.size else math.nan


def jam_time(frame, config, *, after_s=-math.inf, until_s=math.inf):
    """First end time of a jam window (see ASSEMBLY_METRIC_DOCS["jam_time_s"]) that starts
    at or after ``after_s`` (the first contact) and ends by ``until_s``; NaN if none."""
    t = frame["time_s"].to_numpy()
    depth = frame["hole_tip_depth_m"].to_numpy()
    axial = -frame["force_z_N"].to_numpy()
    start = np.searchsorted(t, t - config.jam_window_s - 1e-9, side="left")
    for k in range(t.size):
        if t[k] > until_s:
            break
        j = start[k]
        if t[j] < after_s - 1e-12 or t[k] - t[j] < config.jam_window_s - 1e-9:
            continue
        if (depth[k] - depth[j] < config.jam_progress_m and axial[k] >= config.jam_force_N
                and axial[k] >= axial[j]):
            return float(t[k])
    return math.nan


def in_bore(frame, config, bore):
    """Per sample: (tip in the real bore, tip in the bore at the target depth)."""
    depth = frame["hole_tip_depth_m"].to_numpy()
    lateral = np.maximum(np.abs(frame["hole_tip_x_m"].to_numpy()),
                         np.abs(frame["hole_tip_y_m"].to_numpy()))
    inside = (depth > bore.chamfer_height_m) & (
        lateral <= 0.5 * bore.clearance_m + config.lateral_tolerance_m)
    return inside, inside & (depth >= config.target_depth_m - config.depth_tolerance_m)


_COLUMNS = ["time_s", "hole_tip_x_m", "hole_tip_y_m", "hole_tip_depth_m", "force_x_N",
            "force_y_N", "force_z_N", "torque_x_N_m", "torque_y_N_m", "torque_z_N_m",
            "contact_force_x_N", "contact_force_y_N", "contact_force_z_N"]


def assembly_metrics(frame, config=None, *, bore):
    """Metrics of one run (dict; keys and meanings in ASSEMBLY_METRIC_DOCS).

    ``bore``: the BoreGeometry of the fixture as built (:func:`bore_geometry`).
    """
    config = AssemblyMetricsConfig() if config is None else config
    _required(frame, _COLUMNS)
    if len(frame) == 0:
        return {"success": False, "reason": "no samples"}
    t = frame["time_s"].to_numpy()
    depth = frame["hole_tip_depth_m"].to_numpy()
    mag = _contact_magnitude(frame)
    _, at_depth = in_bore(frame, config, bore)
    reached = np.flatnonzero(at_depth)
    t_reached = float(t[reached[0]]) if reached.size else math.nan
    t_contact = first_contact_time(frame, config.contact_threshold_N)
    if math.isnan(t_contact) or (not math.isnan(t_reached) and t_contact > t_reached):
        insertion_time = t_reached - float(t[0])
    else:
        insertion_time = t_reached - t_contact
    out = _force_figures(frame, config, t, mag, t_contact, t_reached)
    lateral_end = max(abs(float(frame["hole_tip_x_m"].iloc[-1])),
                      abs(float(frame["hole_tip_y_m"].iloc[-1])))
    out.update({
        "max_depth_m": float(depth.max()),
        "final_depth_m": float(depth[-1]),
        "final_lateral_error_m": lateral_end,
        "in_bore_limit_m": 0.5 * bore.clearance_m + config.lateral_tolerance_m,
        "first_contact_time_s": t_contact,
        "depth_reached_time_s": t_reached,
        "insertion_time_s": float(insertion_time),
    })
    out.update(_task_figures(frame, t))
    reasons = _geometry_reasons(out, config, bore, t_reached, bool(at_depth[-1]))
    reasons += _contact_reasons(out, config)
    out["success"] = not reasons
    out["reason"] = "ok" if not reasons else "; ".join(reasons)
    return out


def _force_figures(frame, config, t, mag, t_contact, t_reached):
    lateral = np.hypot(frame["force_x_N"].to_numpy(), frame["force_y_N"].to_numpy())
    torque = np.sqrt(sum(frame[f"torque_{a}_N_m"].to_numpy() ** 2 for a in "xyz"))
    out = {
        "peak_contact_force_N": float(mag.max()),
        "peak_axial_force_N": float((-frame["force_z_N"].to_numpy()).max()),
        "peak_lateral_force_N": float(lateral.max()),
        "peak_torque_N_m": float(torque.max()),
    }
    if math.isnan(t_contact):
        out["rms_contact_force_N"] = 0.0
        out["impact_force_N"] = 0.0
    else:
        end = t_reached if not math.isnan(t_reached) else math.inf
        window = (t >= t_contact) & (t <= end)
        out["rms_contact_force_N"] = float(np.sqrt(np.mean(mag[window] ** 2)))
        impact = (t >= t_contact) & (t <= t_contact + config.impact_window_s)
        out["impact_force_N"] = float(mag[impact].max())
    out["jam_time_s"] = math.nan if math.isnan(t_contact) else jam_time(
        frame, config, after_s=t_contact,
        until_s=t_reached if not math.isnan(t_reached) else math.inf)
    return out


def _task_figures(frame, t):
    out = {"task_done_time_s": math.nan, "task_final_state": None}
    if "task_state" in frame:
        states = frame["task_state"].to_numpy()
        out["task_final_state"] = int(round(states[-1]))
        done = np.flatnonzero(np.round(states) == _DONE)
        if done.size:
            out["task_done_time_s"] = float(t[done[0]])
    return out


def _geometry_reasons(out, config, bore, t_reached, at_depth_at_end):
    """Why the tip is not (or no longer) in the real bore at the target depth."""
    mm = 1e3
    if not math.isnan(t_reached) and t_reached <= config.time_limit_s:
        if at_depth_at_end:
            return []
        return [f"the peg left the bore after reaching the depth (at the end: "
                f"{mm * out['final_depth_m']:.3g} mm deep, {mm * out['final_lateral_error_m']:.3g}"
                f" mm off the bore's axis)"]
    limit = out["in_bore_limit_m"]
    depth, h = out["final_depth_m"], bore.chamfer_height_m
    if 0.0 < depth <= h and out["final_lateral_error_m"] <= limit + bore.chamfer_width_m * (
            1.0 - depth / h):
        return [f"the peg tip never entered the bore: it ended in the funnel "
                f"({mm * depth:.4g} mm below the top face, {mm * out['final_lateral_error_m']:.3g}"
                f" mm off the axis; the bore begins {mm * h:.4g} mm below the top face, "
                f"under the chamfer)"]
    lateral = out["final_lateral_error_m"]
    fixture_edge = 0.5 * (bore.peg_side_m + bore.clearance_m) + bore.wall_thickness_m
    if limit < lateral <= fixture_edge and depth > h:
        # The tip centre inside the wall's footprint below the entrance: only a peg
        # that overlaps the wall gets there (a soft contact pressed sideways).
        return [f"the peg sank into the bore wall: its tip ended {mm * lateral:.4g} mm from "
                f"the real bore's axis, {mm * (lateral - 0.5 * bore.clearance_m):.3g} mm "
                f"beyond the clearance per side (in the bore: <= {mm * limit:.4g} mm with "
                f"lateral_tolerance_m), {mm * depth:.4g} mm below the top face"]
    if lateral > limit:
        return [f"missed the hole: the peg tip ended {mm * out['final_lateral_error_m']:.4g} mm "
                f"from the real bore's axis (in the bore: <= {mm * limit:.4g} mm), "
                f"{mm * out['final_depth_m']:.4g} mm below its top face"]
    if depth <= h:
        return [f"the peg tip never entered the bore: it ended above its entrance "
                f"({mm * depth:.4g} mm below the top face; the bore begins {mm * h:.4g} mm "
                f"below it)"]
    late = "" if math.isnan(t_reached) else f" (reached at {t_reached:.4g} s)"
    return [f"depth {config.target_depth_m:g} m in the bore not reached within "
            f"{config.time_limit_s:g} s{late} (max {out['max_depth_m']:.6g} m)"]


def _contact_reasons(out, config):
    reasons = []
    if config.require_contact and math.isnan(out["first_contact_time_s"]):
        reasons.append(f"never touched the fixture (peak contact force "
                       f"{out['peak_contact_force_N']:.3g} N <= contact_threshold_N = "
                       f"{config.contact_threshold_N:g} N): no contact history of an insertion "
                       f"(assembly_metrics.require_contact: false judges the geometry alone)")
    if out["peak_contact_force_N"] > config.max_force_N:
        reasons.append(f"contact force {out['peak_contact_force_N']:.4g} N exceeded "
                       f"{config.max_force_N:g} N")
    if not math.isnan(out["jam_time_s"]):
        reasons.append(f"jammed at {out['jam_time_s']:.4g} s (force rising with no progress)")
    if out["task_final_state"] == _JAMMED:
        reasons.append("the task sequence ended jammed")
    return reasons
