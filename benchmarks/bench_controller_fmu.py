"""Benchmark: per-sample cost of the controller FMU against the Python controller.

Run: ``python benchmarks/bench_controller_fmu.py [--calls N] [--batches B]``

From one real mid-contact context (scenarios/fig5_designed.yaml simulated until
force control in z has held 0.2 s: bench_per_call.mid_contact_context), in one
process and with interleaved batches (a load change affects all alike):

- ``python_update_us``: the station's ``HybridForceMotionController`` periodic
  update through Drake (``EvalUniquePeriodicDiscreteUpdate``, time nudged by
  1 ns per call so the cache does not answer);
- ``fmu_update_us``: an ``FmuController`` of the same config on the same
  plant, same inputs, same route through Drake (its time advanced by one
  sample per call, as the FMU requires), its own switch off, so both compute
  the same law from the same ports;
- ``python_law_us``: ``compute_command`` alone (Drake kinematics + laws);
- ``fmu_step_us``: the FMU's set-inputs + doStep + get-outputs alone
  (``FmuInstance.step``, raw FMI function pointers).

Ratios: ``fmu_update_us / python_update_us`` (the per-sample cost in the
loop) and ``fmu_step_us / python_law_us``. Before timing, the two updates'
commands are checked equal (1e-12 relative). Results also go to
benchmarks/results/controller_fmu.json.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_per_call import (controller_timers, fixed_input_context,  # noqa: E402
                            mid_contact_context, time_interleaved)
from common import RESULTS_DIR, BenchmarkError, machine_info, write_json  # noqa: E402

import hybrid_systems.parts  # noqa: E402,F401 (registers the built-in kinds the systems look up)
from hybrid_systems.control.fmu_controller import FmuController  # noqa: E402


def fmu_timers(station, source_context):
    """(update timer, step timer, command) of an FmuController beside the station's controller."""
    python = station.systems["controller"]
    fmu = FmuController(station.plant, station.scenario.controller,
                        model_instance=station.robot_instance,
                        time_constants_s=station.resolved.time_constants_assumed_s,
                        q_rest=station.resolved.q0)
    # Its own context (it has one more state group), inputs fixed to the Python one's.
    context = fmu.CreateDefaultContext()
    for i in range(python.num_input_ports()):
        port = python.get_input_port(i)
        fmu.GetInputPort(port.get_name()).FixValue(context,
                                                   port.EvalAbstract(source_context).Clone())
    Ts = fmu.period_s

    def update(k):
        # The next sample each call: the FMU only steps forward, one Ts at a time.
        context.SetTime(0.0 if fmu._next_time is None else fmu._next_time)
        return fmu.EvalUniquePeriodicDiscreteUpdate(context)

    command = np.asarray(update(0).get_vector(0).get_value()).copy()
    instance = fmu._fmu

    def step(k):
        instance.time = fmu._next_time
        fmu._next_time += Ts
        instance.step(Ts)

    return fmu, update, step, command, python


def run(calls, batches):
    mid = mid_contact_context()
    station, root = mid.station, mid.simulator.get_context()
    python = station.systems["controller"]
    source = python.GetMyContextFromRoot(root)
    py_context = fixed_input_context(python, source)
    py_update, py_law, py_command = controller_timers(python, py_context)
    fmu, fmu_update, fmu_step, fmu_command, _ = fmu_timers(station, source)
    scale = max(1.0, float(np.max(np.abs(py_command))))
    if not np.max(np.abs(fmu_command - py_command)) <= 1e-12 * scale:
        raise BenchmarkError(f"FMU and Python commands differ: {fmu_command} vs {py_command}")
    times = time_interleaved({"python_update": py_update, "fmu_update": fmu_update,
                              "python_law": py_law, "fmu_step": fmu_step},
                             calls=calls, batches=batches)
    fmu.close()
    result = {f"{k}_us": v[0] for k, v in times.items()}
    result.update({f"{k}_best_us": v[1] for k, v in times.items()})
    result["fmu_over_python_update_ratio"] = result["fmu_update_us"] / result["python_update_us"]
    result["fmu_step_over_python_law_ratio"] = result["fmu_step_us"] / result["python_law_us"]
    result.update(selection=mid.selection.tolist(), force_z_N=mid.force_z_N, time_s=mid.time_s,
                  calls=calls, batches=batches, machine=machine_info())
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=200)
    parser.add_argument("--batches", type=int, default=15)
    args = parser.parse_args(argv)
    result = run(args.calls, args.batches)
    write_json(RESULTS_DIR / "controller_fmu.json", result)
    for key in ("python_update_us", "fmu_update_us", "python_law_us", "fmu_step_us"):
        print(f"{key:>20}: {result[key]:8.1f} us (best {result[key[:-3] + '_best_us']:.1f})")
    print(f"per-sample cost, FMU / Python controller update: "
          f"{result['fmu_over_python_update_ratio']:.3f}")
    print(f"FMU doStep / Python law alone: {result['fmu_step_over_python_law_ratio']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
