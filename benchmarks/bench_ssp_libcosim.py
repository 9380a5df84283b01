"""Benchmark: the Fig. 5 experiment in libcosim (the SSP package) against the Drake run.

Run: ``python benchmarks/bench_ssp_libcosim.py [--repeats R] [--duration S] [--out F.json]``.

In one run, on scenarios/fig5_designed_fmu.yaml (ideal velocity loop, the
guided-spring FMU, the designed D):

- ``drake``: the station as the runner builds it (controller, switch,
  reference, sensor, FMU environment, one logger every 4 ms), timed
  ``Simulator.AdvanceTo(duration)`` (bench_realtime's ``fmu`` case);
- ``drake_no_loggers``: the same without the logger;
- ``libcosim``: the package ``hybrid-sim export-ssp`` writes for the same
  scenario, timed ``CosimExecution.simulate_until(duration)`` (creating the
  execution, which loads the four FMUs, is not timed, as building the
  diagram is not), with a time-series observer of the contact force (the
  counterpart of the logger);
- ``libcosim_no_observer``: the same without the observer.

Realtime rate = simulated time / wall time (and / process CPU time, less
sensitive to the other processes of a shared machine; the package runs
libcosim with one worker thread, so both engines use one core). Each round times the cases in
the order drake, libcosim, drake_no_loggers, libcosim_no_observer, drake,
drake_no_loggers; a
libcosim run's ratio is its rate over the mean of the two Drake runs of the
same kind around it, so a change of the machine's speed affects both alike.
The figures are medians over the rounds. Untimed, the script also runs both
once with their outputs and prints how far libcosim's Fig. 5 is from
Drake's (``ssp.compare_with_drake``). Writes benchmarks/results/bench_ssp_libcosim.json.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import ROOT, RESULTS_DIR, machine_info, median, write_json  # noqa: E402

from bench_realtime import FMU_SCENARIO, build_scenario_case, time_advance_wall_cpu  # noqa: E402

__all__ = ["run_ssp_benchmark", "time_libcosim", "main"]


def _libcosim_execution(archive, observe_force: bool):
    """(execution, duration) of an SSP archive, ready to run (not yet stepped)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(archive))  # its algorithm: 1 ms, one thread
    keep = [execution]
    if observe_force:
        observer = CosimObserver.create_time_series(buffer_size=10_000)
        execution.add_observer(observer)
        index = execution.slave_index_from_instance_name("environment")
        vr = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
        observer.start_time_series(index, vr["contact_force"], CosimVariableType.REAL)
        keep.append(observer)
    return keep


def time_libcosim(archive, duration_s: float, *, observe_force: bool = True) -> tuple:
    """(wall, CPU) realtime rates of one ``simulate_until(duration)`` of a new execution."""
    keep = _libcosim_execution(archive, observe_force)
    execution = keep[0]
    cpu_start = time.process_time()
    start = time.perf_counter()
    ok = execution.simulate_until(int(round(duration_s * 1e9)))
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    if not ok or execution.status().current_time < int(round(duration_s * 1e9)):
        raise RuntimeError(f"libcosim failed on {archive}")
    return duration_s / wall, duration_s / max(cpu, 1e-9)


def _agreement(archive, duration_s, out_dir):
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario
    from hybrid_systems.ssp import (compare_with_drake, drake_comparison_observables,
                                    run_ssp_libcosim)

    scenario, name, folder = load_scenario(FMU_SCENARIO, scenario_text=f"{{duration_s: {duration_s}}}")
    drake = run_scenario(scenario, name=name, out_dir=out_dir, scenario_dir=folder, progress=False,
                         plot=False, write_signals=False)
    cosim = run_ssp_libcosim(archive, observe=drake_comparison_observables(), duration_s=duration_s)
    out = compare_with_drake(drake.signals, cosim)
    out.update(drake_status=drake.metrics["status"],
               libcosim_peak_contact_force_1ms_N=float(cosim[("environment", "contact_force")].max()))
    return out


def run_ssp_benchmark(*, repeats: int = 3, duration_s: float | None = None) -> dict:
    from hybrid_systems.ssp import export_ssp

    with tempfile.TemporaryDirectory(prefix="bench_ssp_") as tmp:
        archive = export_ssp(FMU_SCENARIO, out=Path(tmp) / "fig5.ssp")
        drake = build_scenario_case("fmu", FMU_SCENARIO, duration_s=duration_s)
        bare = build_scenario_case("fmu_no_loggers", FMU_SCENARIO, add_loggers=False,
                                   duration_s=duration_s)
        duration = drake.duration_s
        kinds = ("drake", "libcosim", "drake_no_loggers", "libcosim_no_observer")
        rates = {clock: {k: [] for k in kinds} for clock in ("wall", "cpu")}
        ratios = {clock: {"libcosim": [], "libcosim_no_observer": []} for clock in ("wall", "cpu")}
        try:
            for _ in range(repeats):
                run = {"drake0": time_advance_wall_cpu(drake)[:2],
                       "libcosim": time_libcosim(archive, duration),
                       "bare0": time_advance_wall_cpu(bare)[:2],
                       "libcosim_no_observer": time_libcosim(archive, duration,
                                                             observe_force=False),
                       "drake1": time_advance_wall_cpu(drake)[:2],
                       "bare1": time_advance_wall_cpu(bare)[:2]}
                for c, clock in enumerate(("wall", "cpu")):
                    r = {k: v[c] for k, v in run.items()}
                    rates[clock]["drake"] += [r["drake0"], r["drake1"]]
                    rates[clock]["drake_no_loggers"] += [r["bare0"], r["bare1"]]
                    rates[clock]["libcosim"].append(r["libcosim"])
                    rates[clock]["libcosim_no_observer"].append(r["libcosim_no_observer"])
                    ratios[clock]["libcosim"].append(r["libcosim"] / (0.5 * (r["drake0"]
                                                                           + r["drake1"])))
                    ratios[clock]["libcosim_no_observer"].append(
                        r["libcosim_no_observer"] / (0.5 * (r["bare0"] + r["bare1"])))
        finally:
            drake.close()
            bare.close()
        agreement = _agreement(archive, duration, Path(tmp) / "drake")
    return {"duration_s": duration, "repeats": repeats,
            "realtime_rate": {k: median(v) for k, v in rates["wall"].items()},
            "cpu_realtime_rate": {k: median(v) for k, v in rates["cpu"].items()},
            "realtime_rate_samples": rates,
            "libcosim_over_drake": {k: median(v) for k, v in ratios["wall"].items()},
            "cpu_libcosim_over_drake": {k: median(v) for k, v in ratios["cpu"].items()},
            "libcosim_over_drake_samples": ratios,
            "agreement": agreement, "machine": machine_info()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time, s (default: the scenario's 3 s)")
    parser.add_argument("--out", type=Path, default=RESULTS_DIR / "bench_ssp_libcosim.json")
    args = parser.parse_args(argv)
    result = run_ssp_benchmark(repeats=args.repeats, duration_s=args.duration)
    rate, ratio, agree = result["realtime_rate"], result["libcosim_over_drake"], result["agreement"]
    print(f"Fig. 5 ({result['duration_s']:g} s), medians of {result['repeats']} rounds:")
    print(f"  realtime rate: Drake {rate['drake']:.2f} (no loggers {rate['drake_no_loggers']:.2f}), "
          f"libcosim {rate['libcosim']:.2f} (no observer {rate['libcosim_no_observer']:.2f})")
    print(f"  libcosim / Drake, same round: {ratio['libcosim']:.2f} "
          f"(no observer / no loggers: {ratio['libcosim_no_observer']:.2f})")
    cpu, cpu_ratio = result["cpu_realtime_rate"], result["cpu_libcosim_over_drake"]
    print(f"  CPU time: Drake {cpu['drake']:.2f}, libcosim {cpu['libcosim']:.2f}, ratio "
          f"{cpu_ratio['libcosim']:.2f} (no observer / no loggers "
          f"{cpu_ratio['libcosim_no_observer']:.2f})")
    print(f"  libcosim vs Drake: joints {agree['joint_position_max_rad']:.2g} rad, force max "
          + ", ".join(f"{k[len('force_max_N'):]} {v:.2g} N" for k, v in agree.items()
                      if k.startswith("force_max_N[")))
    peak, final = agree["peak_force_N"], agree["final_force_N"]
    print(f"  on Drake's 4 ms log: peak force Drake {peak['drake']:.4f} N, libcosim "
          f"{peak['libcosim']:.4f} N; at {agree['final_time_s']:g} s Drake {final['drake']:.6f} N, "
          f"libcosim {final['libcosim']:.6f} N (libcosim's 1 ms peak "
          f"{agree['libcosim_peak_contact_force_1ms_N']:.3f} N)")
    print(f"written to {write_json(args.out, result)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
