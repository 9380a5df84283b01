"""Metrics of a peg-in-hole run from its signals frame (pure pandas/NumPy).

A failed insertion is a result, not an error: :func:`assembly_metrics` always
returns a dict, with ``success`` False and ``reason`` saying why.

Signals frame (:func:`signals_frame` builds one; the station's signals.csv
should carry the same columns):

| column | meaning |
|---|---|
| ``time_s`` | sample time, s |
| ``insertion_depth_m`` | peg tip depth below the nominal hole entrance along the hole axis, m (< 0 above) |
| ``force_{x,y,z}_N``, ``torque_{x,y,z}_N_m`` | F/T reading, tool on environment, W (docs/conventions.md) |
| ``contact_force_{x,y,z}_N`` | simulator ground truth: force of the peg on the fixture, W |
| ``task_state`` | phase of the AssemblyTaskSequencer (0 approach .. 4 jammed), optional |

The hole axis is W z (the peg goes down), so the axial force is
``-force_z_N`` and the lateral force ``hypot(force_x_N, force_y_N)``.
"""

from dataclasses import dataclass
import math

import numpy as np
import pandas as pd

from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.config import AssemblyMetricsConfig  # noqa: F401  (re-exported)

__all__ = [
    "AssemblyMetricsConfig",
    "ASSEMBLY_METRIC_DOCS",
    "signals_frame",
    "first_contact_time",
    "jam_time",
    "assembly_metrics",
]

_DONE, _JAMMED = 3, 4


ASSEMBLY_METRIC_DOCS = {
    "success": "depth >= target_depth_m reached by time_limit_s, peak contact force <= "
               "max_force_N, no jam detected before the depth was reached, and the task "
               "(if logged) did not end jammed",
    "reason": "'ok' or why the run failed (several reasons joined by '; ')",
    "max_depth_m": "largest insertion_depth_m",
    "final_depth_m": "insertion_depth_m at the last sample",
    "first_contact_time_s": "first time |contact force| > contact_threshold_N (NaN: none)",
    "depth_reached_time_s": "first time insertion_depth_m >= target_depth_m (NaN: never)",
    "insertion_time_s": "depth_reached_time_s - first_contact_time_s (from the start if "
                        "there was no contact before)",
    "peak_contact_force_N": "max |contact_force| (ground truth)",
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


def signals_frame(*, t, depth_m, wrench_W, contact_force_W, task_state=None):
    """The signals frame from arrays: t (N,), depth (N,), wrench (N, 6) [torque; force],
    contact force (N, 3), task_state (N,) or None."""
    t = np.asarray(t, float)
    n = t.size
    wrench = np.asarray(wrench_W, float)
    contact = np.asarray(contact_force_W, float)
    depth = np.asarray(depth_m, float)
    if wrench.shape != (n, 6) or contact.shape != (n, 3) or depth.shape != (n,):
        raise DimensionError(f"expected depth ({n},), wrench ({n}, 6), contact ({n}, 3); got "
                             f"{depth.shape}, {wrench.shape}, {contact.shape}")
    data = {"time_s": t, "insertion_depth_m": depth}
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


def _required(frame, columns):
    missing = [c for c in columns if c not in frame]
    if missing:
        raise ConfigError("the signals frame lacks columns", field="signals", value=missing,
                          allowed=list(frame.columns))


def _contact_magnitude(frame):
    return np.sqrt(sum(frame[f"contact_force_{a}_N"].to_numpy() ** 2 for a in "xyz"))


def first_contact_time(frame, threshold_N):
    """First time_s with |contact force| > threshold (NaN if none)."""
    mag = _contact_magnitude(frame)
    above = np.flatnonzero(mag > threshold_N)
    return float(frame["time_s"].to_numpy()[above[0]]) if above.size else math.nan


def jam_time(frame, config, *, after_s=-math.inf, until_s=math.inf):
    """First end time of a jam window (see ASSEMBLY_METRIC_DOCS["jam_time_s"]) that starts
    at or after ``after_s`` (the first contact) and ends by ``until_s``; NaN if none."""
    t = frame["time_s"].to_numpy()
    depth = frame["insertion_depth_m"].to_numpy()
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


def assembly_metrics(frame, config=None):
    """Metrics of one run (dict; keys and meanings in ASSEMBLY_METRIC_DOCS)."""
    config = AssemblyMetricsConfig() if config is None else config
    _required(frame, ["time_s", "insertion_depth_m", "force_x_N", "force_y_N", "force_z_N",
                      "torque_x_N_m", "torque_y_N_m", "torque_z_N_m", "contact_force_x_N",
                      "contact_force_y_N", "contact_force_z_N"])
    if len(frame) == 0:
        return {"success": False, "reason": "no samples"}
    t = frame["time_s"].to_numpy()
    depth = frame["insertion_depth_m"].to_numpy()
    mag = _contact_magnitude(frame)
    reached = np.flatnonzero(depth >= config.target_depth_m)
    t_reached = float(t[reached[0]]) if reached.size else math.nan
    t_contact = first_contact_time(frame, config.contact_threshold_N)
    if math.isnan(t_contact) or (not math.isnan(t_reached) and t_contact > t_reached):
        insertion_time = t_reached - float(t[0])
    else:
        insertion_time = t_reached - t_contact
    lateral = np.hypot(frame["force_x_N"].to_numpy(), frame["force_y_N"].to_numpy())
    torque = np.sqrt(sum(frame[f"torque_{a}_N_m"].to_numpy() ** 2 for a in "xyz"))
    out = {
        "max_depth_m": float(depth.max()),
        "final_depth_m": float(depth[-1]),
        "first_contact_time_s": t_contact,
        "depth_reached_time_s": t_reached,
        "insertion_time_s": float(insertion_time),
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
    task_final = None
    out["task_done_time_s"] = math.nan
    if "task_state" in frame:
        states = frame["task_state"].to_numpy()
        task_final = int(round(states[-1]))
        done = np.flatnonzero(np.round(states) == _DONE)
        if done.size:
            out["task_done_time_s"] = float(t[done[0]])
    out["task_final_state"] = task_final

    reasons = []
    if math.isnan(t_reached) or t_reached > config.time_limit_s:
        reasons.append(f"depth {config.target_depth_m:g} m not reached within "
                       f"{config.time_limit_s:g} s (max {out['max_depth_m']:.6g} m)")
    if out["peak_contact_force_N"] > config.max_force_N:
        reasons.append(f"contact force {out['peak_contact_force_N']:.4g} N exceeded "
                       f"{config.max_force_N:g} N")
    if not math.isnan(out["jam_time_s"]):
        reasons.append(f"jammed at {out['jam_time_s']:.4g} s (force rising with no progress)")
    if task_final == _JAMMED:
        reasons.append("the task sequence ended jammed")
    out["success"] = not reasons
    out["reason"] = "ok" if not reasons else "; ".join(reasons)
    return out
