"""pydrake's per-step witness query of Python LeafSystems, and its cure (per_step_dispatch).

The mechanism is observed, not timed: a LeafSystem whose ``__getattribute__``
counts the lookups of ``DoGetWitnessFunctions`` shows pybind11 looking the
name up at every step of a discrete plant (sampled ports: an unrestricted
update per step) without the decorator, and once with it.
"""

from pathlib import Path

import pytest

from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from hybrid_systems.per_step_dispatch import (has_cached_witness_dispatch,
                                              no_python_witness_functions)
from hybrid_systems.scenario import load_scenario
from hybrid_systems.station import MakeHybridStation

ROOT = Path(__file__).resolve().parents[1]
STEPS = 50


class _CountingSystem(LeafSystem):
    """
    .. pydrake_system::

        name: _CountingSystem
        input_ports: []
        output_ports: []

    Counts how often pybind11 looks up ``DoGetWitnessFunctions`` on it.
    """

    def __init__(self):
        LeafSystem.__init__(self)
        self.lookups = 0

    def __getattribute__(self, name):
        if name == "DoGetWitnessFunctions":
            object.__setattr__(self, "lookups", object.__getattribute__(self, "lookups") + 1)
        return object.__getattribute__(self, name)


@no_python_witness_functions
class _CountingCachedSystem(_CountingSystem):
    """
    .. pydrake_system::

        name: _CountingCachedSystem
        input_ports: []
        output_ports: []

    The same, decorated.
    """


def _lookups_over_steps(system, steps=STEPS):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    plant.Finalize()
    builder.AddSystem(system)
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    before = system.lookups
    simulator.AdvanceTo(steps * 1e-3)
    return system.lookups - before


def test_undecorated_python_system_is_looked_up_at_every_plant_step():
    # The mechanism the decorator removes: one failed lookup per step.
    assert _lookups_over_steps(_CountingSystem()) >= STEPS


def test_decorated_python_system_is_looked_up_at_most_once():
    # pybind11 found a C++ function, cached "not overridden", and stopped asking.
    # (A fresh class: the cache is per Python type and process.)
    @no_python_witness_functions
    class Fresh(_CountingSystem):
        pass

    assert _lookups_over_steps(Fresh()) <= 1
    assert _lookups_over_steps(_CountingCachedSystem()) <= 1


def test_decorated_system_reports_no_witness_functions_from_python():
    system = _CountingCachedSystem()
    assert system.DoGetWitnessFunctions(system.CreateDefaultContext()) == []
    assert has_cached_witness_dispatch(system)
    assert not has_cached_witness_dispatch(_CountingSystem())


def test_decorator_refuses_other_classes_and_python_witness_overrides():
    with pytest.raises(TypeError, match="LeafSystem subclass"):
        no_python_witness_functions(object)

    class WithWitnesses(LeafSystem):
        def DoGetWitnessFunctions(self, context):
            return []

    with pytest.raises(TypeError, match="overrides DoGetWitnessFunctions"):
        no_python_witness_functions(WithWitnesses)

    class Below(WithWitnesses):
        pass

    with pytest.raises(TypeError, match="WithWitnesses overrides"):
        no_python_witness_functions(Below)


def _python_leaves(diagram):
    for system in diagram.GetSystems():
        if hasattr(system, "GetSystems"):
            yield from _python_leaves(system)
        elif isinstance(system, LeafSystem) and not type(system).__module__.startswith("pydrake"):
            yield system


@pytest.mark.parametrize("path, name", [
    ("fig5_designed.yaml", None),
    ("assembly_peg_in_hole.yaml", "assembly_admittance_offset_1mm"),
    ("assembly_peg_in_hole.yaml", "assembly_admittance_hydroelastic_tilted"),
])
def test_every_python_system_of_the_stations_has_cached_dispatch(path, name):
    scenario, _, folder = load_scenario(ROOT / "scenarios" / path, name)
    with MakeHybridStation(scenario, scenario_dir=folder) as station:
        leaves = list(_python_leaves(station.diagram))
        assert leaves, "the station should hold Python systems"
        slow = [s.get_name() for s in leaves if not has_cached_witness_dispatch(s)]
        assert not slow, f"Python systems paying pydrake's per-step lookup: {slow}"


def test_fmu_environment_class_has_cached_dispatch():
    # lazy: only this test needs the FMU environment module
    from hybrid_systems.environments.fmu import FmuEnvironment
    from hybrid_systems.per_step_dispatch import _CPP_GET_WITNESS_FUNCTIONS

    assert FmuEnvironment.DoGetWitnessFunctions is _CPP_GET_WITNESS_FUNCTIONS
