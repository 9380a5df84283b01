"""Long runs of the explicit FMU coupling near its stiffness limit (docs/environments.md).

The Defaults approach on the SpringDamperWall FMU (c = 20 N s/m, h = 1 ms)
at the stiffnesses the earlier table ran for only 0.35 s of contact, now for
``--contact`` seconds, the tool held in position control with its reference
``--press`` inside the wall so the contact lasts, health checks recording
without stopping.
For each run it prints the predicted spectral radius of the coupling
(``environments.coupling``), the health verdicts (environment passivity,
TCP speed) and the growth of the contact-force oscillation: the RMS of the
force about its 50 ms moving mean in the first and the last second of
contact, and their ratio per second against the predicted radius^(1/h).

    PYTHONPATH=$PWD nice python3 studies/coupling_long_runs.py --out /tmp/coupling_long
"""

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def _run(stiffness, out_dir, duration_s, press_m):
    from hybrid_systems.parts.environments.fmu_environment import fmu_coupling_verdict
    from hybrid_systems.health import HealthConfig
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario

    # The tool stays in position control (the switch never fires) and its
    # reference ends ``press_m`` inside the wall's rest surface, so the contact
    # lasts and only the explicit coupling acts on it. (With the switch, f_d = 0
    # lets the tool leave the stiff wall after the impact; pressing with f_d in
    # force control makes the sampled force loop itself unstable at these
    # stiffnesses with the Defaults D, and the run then tests that loop.)
    text = ("{duration_s: %.3f, contact_switch: {directions: [z], threshold_N: 1.0e+9}, "
            "reference: {distance_m: %.6g}, "
            "environment: !FmuEnvironment {fmu_path: "
            "fmus/SpringDamperWall_fmi2.fmu, gap_m: 0.005, parameters: [{name: stiffness, "
            "value: %.6e, unit: N/m}, {name: damping, value: 20.0, unit: N.s/m}]}}"
            % (duration_s, 0.005 + press_m, stiffness))
    s, name, folder = load_scenario(ROOT / "scenarios" / "test_scenarios.yaml", "Defaults",
                                    scenario_text=text, allow_unstable_coupling=True)
    verdict = fmu_coupling_verdict(s, scenario_dir=folder)
    s.health = HealthConfig(stop_on_violation=False)
    result = run_scenario(s, name=name, out_dir=out_dir / f"k{stiffness:g}", scenario_dir=folder,
                          progress=False)
    return verdict, result


def _oscillation(signals):
    t = signals["time_s"].to_numpy()
    f = signals["contact_force_z_N"].to_numpy()
    touching = np.flatnonzero(np.abs(f) > 0.05)
    if touching.size == 0:
        return None
    start = t[touching[0]]
    dt = t[1] - t[0]
    window = max(1, int(round(0.05 / dt)))
    mean = pd.Series(f).rolling(window, center=True, min_periods=1).mean().to_numpy()
    ripple = f - mean

    def rms(a, b):
        pick = (t >= a) & (t < b)
        return float(np.sqrt(np.mean(ripple[pick] ** 2)))

    end = t[-1]
    first, last = rms(start + 0.1, start + 1.1), rms(end - 1.0, end)
    span = (end - 0.5) - (start + 0.6)
    return {"contact_start_s": float(start), "contact_duration_s": float(end - start),
            "ripple_rms_first_s_N": first, "ripple_rms_last_s_N": last,
            "ripple_growth_per_s": (last / first) ** (1.0 / span) if first > 0 else None}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="/tmp/coupling_long")
    parser.add_argument("--contact", type=float, default=4.0, help="seconds of contact")
    parser.add_argument("--stiffness", type=float, nargs="+", default=[2.5e4, 3e4])
    parser.add_argument("--press", type=float, default=5e-4,
                        help="how far the position reference ends inside the wall, m")
    args = parser.parse_args(argv)
    out = Path(args.out)
    rows = []
    for k in args.stiffness:
        verdict, result = _run(k, out, duration_s=args.contact + 0.45, press_m=args.press)
        signals = pd.read_csv(out / f"k{k:g}" / "signals.csv")
        health = result.metrics["health"]
        row = {"stiffness_N_per_m": k, "predicted_radius": verdict.spectral_radius,
               "predicted_growth_per_s": verdict.spectral_radius ** 1000.0,
               "status": result.metrics["status"],
               "passivity_J": health["environment_passivity"]["value"],
               "passivity_passed": health["environment_passivity"]["passed"],
               "tcp_speed_passed": health["tcp_speed"]["passed"],
               "peak_contact_force_N": result.metrics["peak_contact_force_N"],
               "contact_onsets": result.metrics["contact_onsets"],
               "final_force_N": result.metrics["final_force_N"],
               **(_oscillation(signals) or {})}
        rows.append(row)
        print(json.dumps(row))
    pd.DataFrame(rows).to_csv(out / "coupling_long_runs.csv", index=False)


if __name__ == "__main__":
    main()
