"""Metrics of a run, computed from its signals table (pure pandas/NumPy).

Every metric is documented with its definition; ``compute_metrics`` takes the
same DataFrame that is written to ``signals.csv``, so a user can recompute any
figure from the file.
"""

import math

import numpy as np

__all__ = ["compute_metrics", "count_contact_onsets", "settling_time", "settling_time_where",
           "METRIC_DOCS",
           "NULL_REASONS", "contact_force_magnitude"]

#: Definitions of the metrics in metrics.json.
METRIC_DOCS = {
    "status": "'ok', or 'failed' with 'reason': why the run stopped early",
    "peak_force_N": "max |force_<axis>_N| (sensor, switched direction) over the run; with the "
                    "default logging.measured_force these are the controller's samples",
    "peak_contact_force_N": "max over the run of |contact force|, the norm of the ground-truth "
                            "contact_force_{x,y,z}_N (contact_force_magnitude; the assembly "
                            "block's peak_contact_force_N is the same figure)",
    "contact_onsets": "number of separate contact phases in |contact force| (ground truth): "
                      "rising crossings of contact_threshold_N after at least "
                      "contact_separation_s without contact; 1 means no bounce",
    "contact_separation_s": "gap without contact that separates two contact phases (shorter "
                            "gaps are the plate's micro-bounces on the tool at impact)",
    "contact_dropouts": "every rising crossing of contact_threshold_N, however short the gap",
    "contact_threshold_N": "force above which the tool counts as in contact for contact_onsets",
    "switch_time_s": "first time the switched direction is in force control (NaN: never)",
    "force_settling_time_s": "first time after which, to the end of the run, the switched "
                             "direction is in force control (mode), |f - f_d| <= "
                             "force_deadband_N + settle_band_N, and the tool is in contact "
                             "(|contact force| > contact_threshold_N) whenever |f_d| is outside "
                             "that band (a force only contact can give): f the sensor force in "
                             "the switched direction (on the controller's sample grid with the "
                             "default logging.measured_force), f_d the force reference "
                             "(force_ref_z_N); the deadband is the controller's, within which "
                             "it does not act. Independent of the run's length once settled. "
                             "null (see null_reasons) when the run failed, never touched, ends "
                             "in position control (a fallback is not a settled force), ends "
                             "out of contact with f_d != 0, or ends outside the band",
    "force_settling_band_N": "the band of force_settling_time_s: force_deadband_N + settle_band_N",
    "force_settling_to_final_time_s": "first time after which |f - final_force_N| <= "
                                      "settle_band_N holds to the end, in force control and "
                                      "(for a final force outside the band of 0) in contact "
                                      "as above: settling to the run's own last value; it "
                                      "depends on the run's length. null as above",
    "null_reasons": "for every metric that is null: why it is not defined",
    "max_position_deviation_m": "max |tcp - tcp_ref| over the run in the translational "
                                "directions that stay position-controlled",
    "final_force_N": "mean sensor force in the switched direction over the last 5 % of the run",
    "controlled_peak_force_N": "max |contact force| from the switch to force control "
                               "on (the controlled response; the impact transient before the "
                               "controller's first force-control sample is excluded)",
    "force_rebound_N": "largest rise of the ground-truth contact force magnitude after its "
                       "controlled peak (max over t > t_peak of |f|(t) - min |f| on [t_peak, t])",
    "force_rebound_fraction": "force_rebound_N / controlled_peak_force_N (null: no contact "
                              "force after the switch)",
    "realtime_rate": "simulated time / wall-clock time of the simulation loop",
    "wall_time_s": "wall-clock time of the simulation loop, s",
    "simulated_time_s": "time the simulation reached, s",
}


def contact_force_magnitude(signals):
    """|contact force| per sample: the Euclidean norm of the ground-truth
    contact_force_{x,y,z}_N columns present (absent ones count 0). The one
    definition behind every contact figure (peak_contact_force_N, contact_onsets,
    the rebound; the assembly block's figures too)."""
    # Sized by the time column, not len(signals): a column mapping (the reduced
    # model's table) has no row count of its own.
    squares = np.zeros(len(signals["time_s"].to_numpy()))
    for axis in "xyz":
        col = f"contact_force_{axis}_N"
        if col in signals:
            squares = squares + np.asarray(signals[col].to_numpy(), dtype=float) ** 2
    return np.sqrt(squares)


def count_contact_onsets(force_magnitude, threshold, time=None, min_separation_s=0.0):
    """Number of rising crossings of ``threshold`` (a signal starting above counts once).

    With ``time`` and ``min_separation_s``, a crossing counts only after at
    least ``min_separation_s`` below the threshold.
    """
    above = np.asarray(force_magnitude) > threshold
    if above.size == 0:
        return 0
    rising = np.nonzero(above[1:] & ~above[:-1])[0] + 1
    if time is None or min_separation_s <= 0.0:
        return int(above[0]) + int(rising.size)
    time = np.asarray(time)
    falling = np.nonzero(~above[1:] & above[:-1])[0] + 1
    count = int(above[0])
    for k in rising:
        previous_falls = falling[falling < k]
        if previous_falls.size == 0 or time[k] - time[previous_falls[-1]] >= min_separation_s:
            count += 1
    return count


def settling_time_where(time, settled):
    """First time after which ``settled`` (bool per sample) holds to the end (NaN if
    it does not hold at the last sample)."""
    time = np.asarray(time)
    settled = np.asarray(settled, dtype=bool)
    if not settled.size or not settled[-1]:
        return math.nan
    outside = np.nonzero(~settled)[0]
    return float(time[outside[-1] + 1]) if outside.size else float(time[0])


def _regulated(in_force, in_contact, target, band):
    """Samples where a force can count as settled: in force control, and in contact
    unless the target is within the band of 0 (a zero force needs no contact)."""
    return in_force & (in_contact | (np.abs(target) <= band))


def _end_reason(in_force, in_contact, target, band, in_band):
    """Why a settling time is null at the run's end (None: it is not null for this)."""
    if not in_force[-1]:
        return NULL_REASONS["not_in_force_control"]
    if not in_contact[-1] and abs(target[-1]) > band:
        return NULL_REASONS["no_contact_at_end"]
    if not in_band[-1]:
        return NULL_REASONS["not_settled"]
    return None


def settling_time(time, signal, final, band):
    """First time after which |signal - final| <= band holds to the end (NaN if never)."""
    time = np.asarray(time)
    outside = np.abs(np.asarray(signal) - final) > band
    if not outside.any():
        return float(time[0]) if time.size else math.nan
    last = int(np.nonzero(outside)[0][-1])
    return float(time[last + 1]) if last + 1 < time.size else math.nan


#: Why a metric is null (the values of metrics.json's null_reasons).
NULL_REASONS = {
    "failed": "the run failed (status: failed), so the figure would describe a truncated or "
              "unphysical run",
    "no_contact": "the tool never touched the environment (contact_onsets = 0)",
    "not_settled": "the force is outside the band at the end of the run",
    "not_in_force_control": "the switched direction is in position control at the end of the "
                            "run (e.g. the contact switch fell back after losing contact): a "
                            "force that is not regulated has not settled",
    "no_contact_at_end": "the tool is out of contact at the end of the run while f_d is "
                         "outside the band of 0: the force it asks for was not reached",
    "no_switch": "the switched direction never went to force control",
    "no_controlled_force": "no contact force after the switch to force control",
    "no_position_axes": "no translational direction stays position-controlled",
}


def _rebound(magnitude):
    if magnitude.size == 0:
        return 0.0
    peak = int(np.argmax(magnitude))
    tail = magnitude[peak:]
    running_min = np.minimum.accumulate(tail)
    return float(np.max(tail - running_min))


def _nan_to_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def compute_metrics(signals, *, switched_axis="z", position_axes=("x", "y"),
                    contact_threshold_N=0.05, contact_separation_s=0.02, settle_band_N=0.1,
                    force_deadband_N=0.0, failed=False):
    """Metrics of a run from its signals DataFrame (see METRIC_DOCS).

    ``switched_axis`` is the translational direction that switches to force
    control; ``position_axes`` those that stay position-controlled;
    ``force_deadband_N`` the controller's deadband (settling band =
    deadband + ``settle_band_N``); ``failed``: the run did not complete
    physically, so figures that need a whole run are null. A null metric has
    its reason in ``null_reasons``.
    """
    t = signals["time_s"].to_numpy()
    out = {}
    reasons = {}
    force_col = f"force_{switched_axis}_N"
    ref_col = f"force_ref_{switched_axis}_N"
    f = signals[force_col].to_numpy() if force_col in signals else np.zeros_like(t)
    fd = signals[ref_col].to_numpy() if ref_col in signals else np.zeros_like(t)
    fc_mag = contact_force_magnitude(signals)
    out["peak_force_N"] = float(np.max(np.abs(f))) if f.size else 0.0
    out["peak_contact_force_N"] = float(np.max(fc_mag)) if fc_mag.size else 0.0
    out["contact_threshold_N"] = contact_threshold_N
    out["contact_onsets"] = count_contact_onsets(fc_mag, contact_threshold_N, t,
                                                 contact_separation_s)
    out["contact_separation_s"] = contact_separation_s
    out["contact_dropouts"] = count_contact_onsets(fc_mag, contact_threshold_N)
    mode = signals["mode"].to_numpy() if "mode" in signals else np.zeros_like(t)
    switched = np.nonzero(mode > 0.5)[0]
    out["switch_time_s"] = float(t[switched[0]]) if switched.size else math.nan
    if not switched.size:
        reasons["switch_time_s"] = NULL_REASONS["no_switch"]
    n_tail = max(1, int(round(0.05 * t.size)))
    final = float(np.mean(f[-n_tail:])) if f.size else math.nan
    out["final_force_N"] = final
    band = force_deadband_N + settle_band_N
    out["force_settling_band_N"] = band
    in_force = mode > 0.5
    in_contact = fc_mag > contact_threshold_N
    if failed:
        why = NULL_REASONS["failed"]
    elif out["contact_onsets"] == 0:
        why = NULL_REASONS["no_contact"]
    else:
        why = None
    for key, target, width in (("force_settling_time_s", fd, band),
                               ("force_settling_to_final_time_s", np.full_like(f, final),
                                settle_band_N)):
        value = math.nan
        if why is None and f.size:
            in_band = np.abs(f - target) <= width
            value = settling_time_where(
                t, in_band & _regulated(in_force, in_contact, target, width))
            if not math.isfinite(value):
                reasons[key] = _end_reason(in_force, in_contact, target, width, in_band) or \
                    NULL_REASONS["not_settled"]
        elif why is not None:
            reasons[key] = why
        out[key] = value
    if failed:
        out["final_force_N"] = math.nan
        reasons["final_force_N"] = NULL_REASONS["failed"]
    deviations = [np.abs(signals[f"tcp_{a}_m"].to_numpy() - signals[f"tcp_ref_{a}_m"].to_numpy())
                  for a in position_axes if f"tcp_{a}_m" in signals]
    out["max_position_deviation_m"] = float(np.max(deviations)) if deviations else math.nan
    if not deviations:
        reasons["max_position_deviation_m"] = NULL_REASONS["no_position_axes"]
    controlled = fc_mag[switched[0]:] if switched.size else fc_mag
    out["controlled_peak_force_N"] = float(np.max(controlled)) if controlled.size else 0.0
    rebound = _rebound(controlled)
    out["force_rebound_N"] = rebound
    peak = out["controlled_peak_force_N"]
    out["force_rebound_fraction"] = rebound / peak if peak > 0 else math.nan
    if not peak > 0:
        reasons["force_rebound_fraction"] = NULL_REASONS["no_controlled_force"]
    out = {k: _nan_to_none(v) for k, v in out.items()}
    out["null_reasons"] = {k: reasons.get(k, "not defined")
                           for k, v in out.items() if v is None}
    return out
