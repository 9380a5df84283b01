"""The part registry (hybrid_systems.parts): one kind per config class, one lookup.

The proof that a kind from outside the package runs end to end is
tests/test_external_environment_kind.py; these are the registry's own rules.
"""

import dataclasses
import typing

import pytest

from hybrid_systems import config as cfg
from hybrid_systems.errors import ConfigError
from hybrid_systems.parts import (EnvironmentKind, SLOTS, kind_of, register, registered_kinds,
                                  unregister)
from hybrid_systems.parts.checks import FieldChecker


def _union_members(slot):
    field = next(f for f in dataclasses.fields(cfg.Scenario) if f.name == slot)
    return [a for a in typing.get_args(field.type) if a is not type(None)]


def test_every_schema_class_of_every_slot_has_exactly_one_kind():
    """The schema's Unions and the registry agree: nothing is switched on outside it."""
    for slot in ("robot", "velocity_loop", "controller", "environment"):
        members = _union_members(slot)
        kinds = registered_kinds(slot)
        assert sorted(k.config.__name__ for k in kinds) == sorted(m.__name__ for m in members)
        for member in members:
            assert kind_of(member()).config is member
    assert [k.config for k in registered_kinds("task")] == [cfg.AssemblyTask]
    assert {k.config for k in registered_kinds("controller.null_space")} == {
        cfg.NoNullSpace, cfg.PostureNullSpace, cfg.JointLimitNullSpace}


def test_the_variants_and_compliance_come_from_the_kinds():
    variants = {type(c()).__name__: kind_of(c()).variant for c in _union_members("controller")}
    assert variants == {"ModifiedHybridController": "modified",
                        "ClassicalHybridController": "classical",
                        "DecoupledHybridController": "decoupled",
                        "AdmittanceController": "admittance",
                        "ImpedanceController": "impedance"}
    assert [k.config.__name__ for k in registered_kinds("controller") if k.compliant] == [
        "AdmittanceController", "ImpedanceController"]


def test_the_fmu_hooks_come_from_the_kinds():
    """What the FMU exports ask (issue 18): the controller FMU's scheme of each law
    (a value of the FMU's own enumeration), the arm FMU's frames, the exact lag."""
    from hybrid_systems.control.fmu_controller import fmu_controller_kinds, require_fmu_controller
    from hybrid_systems.fmu_models import CONTROLLER_SCHEMES

    schemes = {k.name: k.fmu_scheme for k in registered_kinds("controller")}
    assert schemes == {"ModifiedHybridController": "modified",
                       "ClassicalHybridController": "classical",
                       "DecoupledHybridController": "decoupled",
                       "AdmittanceController": None, "ImpedanceController": None}
    assert {v for v in schemes.values() if v} == set(CONTROLLER_SCHEMES)
    assert fmu_controller_kinds() == ["ModifiedHybridController", "ClassicalHybridController",
                                      "DecoupledHybridController"]
    with pytest.raises(ConfigError) as info:
        require_fmu_controller(cfg.AdmittanceController())
    assert info.value.field == "controller" and "DecoupledHybridController" in str(info.value)
    assert [k.name for k in registered_kinds("velocity_loop") if k.exact_lag] == [
        "IdealVelocityLoop"]
    from hybrid_systems.arm import FT_SENSOR_JOINT_NAME, TCP_FRAME_NAME
    yumi = cfg.YumiRightArm()
    assert kind_of(yumi).sensor_and_tcp_frames(yumi) == (FT_SENSOR_JOINT_NAME, TCP_FRAME_NAME)
    serial = cfg.SerialArm()
    assert kind_of(serial).sensor_and_tcp_frames(serial) == (serial.sensor_weld, serial.tcp_frame)
    assert kind_of(cfg.PlanarArm()).sensor_and_tcp_frames(cfg.PlanarArm()) is None


def test_the_one_dimensional_environments_give_their_tool_coordinate():
    """(a, offset): a . p_WT - offset is the environment's tool coordinate, by hand."""
    import numpy as np
    p_WT0 = np.array([0.3, -0.1, 0.25])
    spring = cfg.GuidedSpring(gap_m=0.01)
    a, offset = kind_of(spring).tool_coordinate(spring, p_WT0)
    # The plate surface gap_m below the TCP: the coordinate starts at -gap_m.
    assert np.allclose(a, [0, 0, -1]) and a @ p_WT0 - offset == pytest.approx(-0.01)
    fmu = cfg.FmuEnvironment(fmu_path="x.fmu", axis=[0.0, 0.0, 2.0], sign=-1.0, gap_m=0.02)
    a, offset = kind_of(fmu).tool_coordinate(fmu, p_WT0)
    # sign * (axis . p - o) with the unit axis, o = axis . p_WT0 + gap_m: -sign * gap_m.
    assert np.allclose(a, [0, 0, -1]) and a @ p_WT0 - offset == pytest.approx(0.02)
    for env in (cfg.Wall(), cfg.NoEnvironment()):
        assert kind_of(env).tool_coordinate(env, p_WT0) is None
        assert kind_of(env).cosimulation_fmu(env, fmi_version=2, plant_step_s=1e-3) is None


def test_an_unregistered_config_is_a_config_error_naming_the_kinds():
    @dataclasses.dataclass
    class Stranger:
        pass

    with pytest.raises(ConfigError) as info:
        kind_of(Stranger())
    assert "no part kind is registered for Stranger" in str(info.value)
    assert "GuidedSpring" in str(info.value)


def test_registering_twice_or_a_clashing_tag_is_refused_and_leaves_the_schema_alone():
    before = _union_members("environment")

    class AnotherGuidedSpring(EnvironmentKind):
        config = cfg.GuidedSpring

    with pytest.raises(ConfigError, match="already registered"):
        register(AnotherGuidedSpring())

    @dataclasses.dataclass
    class Wall:          # the same YAML tag as the schema's !Wall
        gap_m: float = 0.005

    class ClashingWall(EnvironmentKind):
        config = Wall

    with pytest.raises(ConfigError, match="YAML tag !Wall is already registered"):
        register(ClashingWall())
    assert _union_members("environment") == before
    with pytest.raises(ConfigError, match="unknown part slot"):
        register(type("Nowhere", (EnvironmentKind,), {"slot": "gripper",
                                                      "config": cfg.NoEnvironment})())
    with pytest.raises(ConfigError, match="must be a dataclass"):
        register(type("NotAData", (EnvironmentKind,), {"config": int})())
    assert "controller.null_space" in SLOTS


def test_a_null_space_kind_must_be_the_schemas_own():
    @dataclasses.dataclass
    class SpringNullSpace:
        gain_per_s: float = 1.0

    kind = type("SpringNullSpaceKind", (EnvironmentKind,), {
        "slot": "controller.null_space", "config": SpringNullSpace})()
    with pytest.raises(ConfigError, match="kinds are the schema's own"):
        register(kind)


def test_register_and_unregister_rebuild_the_union_and_its_annotation():
    @dataclasses.dataclass
    class Foam:
        stiffness_N_per_m: float = 300.0

    class FoamKind(EnvironmentKind):
        config = Foam

    kind = register(FoamKind())
    try:
        assert _union_members("environment")[-1] is Foam
        assert Foam in typing.get_args(typing.get_type_hints(cfg.Scenario)["environment"])
        assert kind_of(Foam()) is kind
        # What the kind does not implement is its defaults: no stiffness, no system.
        assert kind.stiffness_estimate(Foam()) == (
            None, "a Foam environment has no stiffness")
        assert kind.add_to_diagram(Foam(), builder=None, plant=None, X_WT0=None,
                                   resolved=None) is None
    finally:
        unregister(kind)
    assert Foam not in _union_members("environment")
    assert Foam not in typing.get_args(typing.get_type_hints(cfg.Scenario)["environment"])
    with pytest.raises(ConfigError, match="is not registered"):
        unregister(kind)


def test_the_checker_prefixes_paths_and_shares_its_problems():
    c = FieldChecker()
    env = c.at("environment")
    env.number("gap_m", -1.0, low=0.0, low_open=True)
    env.at("parameters").add("[0].name", "must name an FMU parameter")
    env.add("", "whole part")
    env.root().add("controller.period_s", "root path")
    assert [p.path for p in c.problems] == ["environment.gap_m",
                                            "environment.parameters[0].name",
                                            "environment", "controller.period_s"]
    assert c.problems[0].message == "must be > 0 (got -1.0)"


def test_a_builder_lookup_names_the_slot_its_kinds_and_what_registers_them():
    from hybrid_systems.part_registry import kind_in_slot

    assert kind_in_slot(cfg.IdealVelocityLoop(), "velocity_loop", field="velocity_loop",
                        what="velocity-loop kind").name == "IdealVelocityLoop"
    with pytest.raises(ConfigError) as wrong_slot:
        kind_in_slot(cfg.GuidedSpring(), "velocity_loop", field="a.b", what="velocity-loop kind")
    text = str(wrong_slot.value)
    assert "a.b" in text and "GuidedSpring" in text and "PiVelocityLoop" in text
    assert "importing hybrid_systems.parts" not in text  # the slot has kinds: no hint


def test_a_builder_used_before_the_kinds_are_imported_says_which_import_registers_them():
    import subprocess
    import sys
    probe = (
        "from pydrake.multibody.plant import MultibodyPlant\n"
        "from hybrid_systems.arm import add_yumi_right_arm\n"
        "from hybrid_systems.config import IdealVelocityLoop\n"
        "from hybrid_systems.errors import ConfigError\n"
        "from hybrid_systems.velocity_loop import ConfigureArmServos\n"
        "plant = MultibodyPlant(0.001)\n"
        "arm = add_yumi_right_arm(plant)\n"
        "try:\n"
        "    ConfigureArmServos(plant=plant, model_instance=arm, config=IdealVelocityLoop())\n"
        "except ConfigError as exc:\n"
        "    print('ERROR', exc)\n"
        "import hybrid_systems.parts\n"
        "ConfigureArmServos(plant=plant, model_instance=arm, config=IdealVelocityLoop())\n"
        "print('BUILT')\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert "importing hybrid_systems.parts registers the built-in kinds" in out.stdout
    assert "velocity_loop" in out.stdout and out.stdout.strip().endswith("BUILT")
