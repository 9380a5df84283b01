"""The controller FMU in a second co-simulation engine: DNV's libcosim (libcosimpy).

The archive ``hybrid-sim export-controller`` writes for fig5_designed (its start
values only) runs in libcosim, its inputs set per step by an override
manipulator, its outputs read by a last-value observer; the same input
sequence goes through our fmpy-based FmuInstance. The commands must agree
to 1e-12 rad/s (the same binary computes both: what could differ is how the
engines pass time and values), and the selection must be the same.

libcosim counts time in integer nanoseconds: Ts = 40 000 000 ns. It loads
FMI 1.0 and 2.0 FMUs only (through FMI Library 2): libcosimpy 0.0.6 crashes the
process (a segmentation fault in ``add_local_slave``) on an FMI 3.0 archive,
so only the FMI 2.0 export runs here.
"""

import math
from pathlib import Path

import numpy as np
import pytest

libcosimpy = pytest.importorskip("libcosimpy")
pytest.importorskip("pydrake")

from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimManipulator import CosimManipulator  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

from hybrid_systems.control.fmu_controller import controller_fmu_io_names  # noqa: E402
from hybrid_systems.controller_export import export_controller  # noqa: E402
from hybrid_systems.environments.fmi_description import FmuDescription  # noqa: E402
from hybrid_systems.environments.fmi_instance import FmuInstance  # noqa: E402
from hybrid_systems.resolve import resolve_scenario  # noqa: E402
from hybrid_systems.scenario import load_scenario  # noqa: E402


ROOT = Path(__file__).resolve().parents[1]
N = 7
TS_NS = 40_000_000
STEPS = 60


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    scenario, _, folder = load_scenario(ROOT / "scenarios" / "fig5_designed.yaml",
                                        "fig5_designed")
    resolved = resolve_scenario(scenario, folder)
    out = tmp_path_factory.mktemp("vendor_kit")
    export = export_controller(resolved, name="fig5_designed", out_dir=out)
    return export, resolved


def _input_sequence(q0, rng):
    """Per step: the exported inputs' values, a posture drifting from q0 and a
    force that crosses the switch threshold (z goes to force control) and is
    lost again."""
    inputs, _ = controller_fmu_io_names(N)
    for k in range(STEPS):
        q = q0 + 0.02 * np.sin(0.1 * k + np.arange(N))
        qd = 0.05 * np.cos(0.1 * k + np.arange(N))
        wrench = np.zeros(6)
        wrench[5] = -1.2 * math.sin(math.pi * k / 30.0) + 0.01 * rng.normal()
        wrench[3:5] = 0.05 * rng.normal(size=2)
        yield dict(zip(inputs[:2 * N + 6], np.concatenate([q, qd, wrench]).tolist()))


def _run_libcosim(path, sequence):
    description = FmuDescription(path)
    _, outputs = controller_fmu_io_names(N)
    vr = {name: description.real_variable(name, c).valueReference
          for c, names in (("input", controller_fmu_io_names(N)[0]), ("output", outputs))
          for name in names}
    execution = CosimExecution.from_step_size(step_size=TS_NS)
    slave = execution.add_local_slave(CosimLocalSlave(fmu_path=str(path),
                                                      instance_name="controller"))
    manipulator = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    assert execution.add_manipulator(manipulator=manipulator)
    assert execution.add_observer(observer=observer)
    out_refs = [vr[name] for name in outputs]
    rows = []
    for values in sequence:
        assert manipulator.slave_real_values(slave, [vr[k] for k in values],
                                             list(values.values()))
        assert execution.step(), "libcosim step failed"
        rows.append(observer.last_real_values(slave_index=slave, variable_references=out_refs))
    return np.array(rows)


def _run_fmpy(path, sequence):
    inputs, outputs = controller_fmu_io_names(N)
    rows = []
    with FmuInstance(path, inputs=inputs, outputs=outputs) as fmu:
        start = [float(x) for x in fmu._initial_inputs]  # the archive's start values
        for values in sequence:
            current = dict(zip(inputs, start))
            current.update(values)
            fmu.input_values[:] = [current[name] for name in inputs]
            rows.append(list(fmu.step(TS_NS * 1e-9)))
    return np.array(rows)


@pytest.mark.parametrize("version", [2])
def test_controller_fmu_runs_in_libcosim_like_in_fmpy(exported, version):
    export, resolved = exported
    path = next(p for p in export.fmus if p.name.endswith(f"_fmi{version}.fmu"))
    sequence = list(_input_sequence(resolved.q0, np.random.default_rng(3)))
    cosim = _run_libcosim(path, sequence)
    ours = _run_fmpy(path, sequence)
    assert cosim.shape == ours.shape == (STEPS, N + 6)
    assert np.all(np.isfinite(cosim))
    assert np.max(np.abs(cosim[:, :N] - ours[:, :N])) <= 1e-12
    assert np.array_equal(cosim[:, N:], ours[:, N:])
    z = cosim[:, N + 5]
    assert z.max() == 1.0 and z[0] == 0.0  # the switch acted, in libcosim too
