"""FmuEnvironment: loading and checking FMUs, stepping, the state model, errors,
and the cross-validation of the guided-spring FMU against the native model.

Uses the project's own FMUs (built on demand by ``ensure_fmus``) and the tool
rig of tests/rigs.py.
"""

import re
import shutil

import numpy as np
import pytest

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from hybrid_systems.config import FmuEnvironment as FmuConfig
from hybrid_systems.config import FmuParameter, GuidedSpring
from hybrid_systems.environments.fmu import AddFmuEnvironment, FmuEnvironment, TcpPointKinematics
from hybrid_systems.environments.fmi_instance import FmuInstance
from hybrid_systems.environments.fmi_description import (
    FmuLoadError, FmuStateError, FmuStepError, FmuUnitError, FmuVariableError,
)
from hybrid_systems.paths import resolve_fmu_path
from hybrid_systems.environments.native import AddGuidedSpring
from hybrid_systems.errors import ConfigError, SimulationError
from hybrid_systems.fmu_build import build_fmu, fmu_path

from rigs import TIP_RADIUS_M, build_tool_rig, edited_fmu_copy

VERSIONS = (2, 3)


pytestmark = pytest.mark.usefixtures("built_fmus")


def _guided_fmu(version):
    return fmu_path("GuidedSpring", version)


# --------------------------------------------------------------------------
# FmuInstance


@pytest.mark.parametrize("version", VERSIONS)
def test_parameters_by_name_set_the_static_compression(version):
    k_e, k_c, x = 2000.0, 1.0e5, 0.01
    params = [FmuParameter("spring_stiffness", k_e, "N/m"),
              FmuParameter("contact_stiffness", k_c, "N/m")]
    with FmuInstance(_guided_fmu(version), parameters=params,
                     inputs=["tool_position", "tool_velocity"]) as fmu:
        assert fmu.fmi_major == version
        assert fmu.output_names == ("contact_force", "plate_position", "plate_velocity",
                                    "compression")
        fmu.input_values[0] = x
        for _ in range(3000):
            out = fmu.step(1e-3)
        force, compression = out[0], out[3]
        assert fmu.time == pytest.approx(3.0)
    # Springs in series (hand): s = x k_c / (k_c + K_e), F = K_e s.
    assert compression == pytest.approx(x * k_c / (k_c + k_e), rel=1e-3)
    assert force == pytest.approx(k_e * compression, rel=1e-3)


def test_state_snapshots_restore_exactly_and_close_is_idempotent():
    fmu = FmuInstance(_guided_fmu(2), inputs=["tool_position", "tool_velocity"])
    fmu.input_values[0] = 0.002
    for _ in range(10):
        fmu.step(1e-3)
    snapshot = fmu.get_state()
    first = [list(fmu.step(1e-3)) for _ in range(20)]
    fmu.set_state(snapshot, 0.010)
    again = [list(fmu.step(1e-3)) for _ in range(20)]
    assert first == again
    # In-place reuse returns the same handle.
    assert fmu.get_state(snapshot) is snapshot
    fmu.close()
    fmu.close()
    assert fmu.closed
    with pytest.raises(FmuStateError, match="closed"):
        fmu.get_state()


def test_load_errors_name_the_problem(tmp_path):
    source = _guided_fmu(2)
    with pytest.raises(FmuLoadError, match="file not found"):
        FmuInstance(tmp_path / "missing.fmu")
    not_zip = tmp_path / "text.fmu"
    not_zip.write_text("hello")
    with pytest.raises(FmuLoadError, match="not a zip"):
        FmuInstance(not_zip)

    def model_exchange_only(xml):
        xml = re.sub(r"<CoSimulation.*?</CoSimulation>",
                     '<ModelExchange modelIdentifier="GuidedSpring"/>', xml, flags=re.S)
        assert "CoSimulation" not in xml
        return xml

    (tmp_path / "me").mkdir()
    me = edited_fmu_copy(tmp_path / "me" / source.name, source, model_exchange_only)
    with pytest.raises(FmuLoadError, match="no CoSimulation.*ModelExchange"):
        FmuInstance(me)
    (tmp_path / "nobin").mkdir()
    no_binary = edited_fmu_copy(tmp_path / "nobin" / source.name, source, drop_binaries=True)
    with pytest.raises(FmuLoadError, match="no binary for this platform.*linux64"):
        FmuInstance(no_binary)


@pytest.mark.parametrize("version", VERSIONS)
def test_variable_and_unit_errors_list_what_is_valid(version):
    path = _guided_fmu(version)
    with pytest.raises(FmuVariableError, match=r"unknown parameter\(s\) \['spring_k'\].*"
                                               r"spring_stiffness") as info:
        FmuInstance(path, parameters=[FmuParameter("spring_k", 1.0)])
    assert info.value.variable == "spring_k" and "GuidedSpring" in str(info.value)
    with pytest.raises(FmuVariableError, match="input variable 'tool_pos' unknown.*tool_position"):
        FmuInstance(path, inputs=["tool_pos"])
    with pytest.raises(FmuVariableError, match="causality 'parameter'"):
        FmuInstance(path, inputs=["travel"])
    with pytest.raises(FmuVariableError, match="output variable 'force'.*contact_force"):
        FmuInstance(path, required_outputs=["force"])
    with pytest.raises(FmuUnitError, match="'spring_stiffness' given in 'N/mm'.*'N/m'") as info:
        FmuInstance(path, parameters=[FmuParameter("spring_stiffness", 1.0, "N/mm")])
    assert info.value.variable == "spring_stiffness"


def test_resolve_fmu_path_finds_the_cached_builds_of_our_fmus(tmp_path):
    assert resolve_fmu_path("fmus/GuidedSpring_fmi2.fmu") == fmu_path("GuidedSpring", 2)
    assert resolve_fmu_path("GuidedSpring_fmi3.fmu").resolve() == fmu_path("GuidedSpring", 3)
    local = tmp_path / "GuidedSpring_fmi2.fmu"
    shutil.copy(fmu_path("GuidedSpring", 2), local)
    assert resolve_fmu_path("GuidedSpring_fmi2.fmu", tmp_path) == local


# --------------------------------------------------------------------------
# FmuEnvironment in a diagram

# Tool: approach at 0.02 m/s from 2 mm above the rest surface, 12 mm down,
# dwell, retract, rest. TCP coordinate along +z (0 = rest surface).
APPROACH_SPEED = 0.02
PROFILE_TIMES = [0.0, 0.05, 0.65, 0.95, 1.55, 1.7]
PROFILE_HEIGHTS = [0.002, 0.002, -0.010, -0.010, 0.002, 0.002]


def _fmu_config(version, **kwargs):
    # Surface at z = 0, tool moving along -z: position = -z_TCP.
    kwargs.setdefault("offset_m", 0.0)
    return FmuConfig(fmu_path=str(_guided_fmu(version)), **kwargs)


def _fmu_rig(config, times=PROFILE_TIMES, heights=PROFILE_HEIGHTS, log_period_s=1e-3):
    rig = build_tool_rig(times, heights)
    env = AddFmuEnvironment(builder=rig["builder"], plant=rig["plant"], config=config,
                            X_WT0=None)
    force_log = LogVectorOutput(env.GetOutputPort("F_contact_W"), rig["builder"], log_period_s)
    outputs_log = LogVectorOutput(env.GetOutputPort("fmu_outputs"), rig["builder"],
                                  log_period_s)
    diagram = rig["builder"].Build()
    return rig, env, diagram, force_log, outputs_log


def _native_force_trajectory(config, duration_s):
    rig = build_tool_rig(PROFILE_TIMES, PROFILE_HEIGHTS, add_environment=lambda p, s:
                         AddGuidedSpring(plant=p, config=config, scene_graph=s))
    monitor = rig["environment"].AddContactForceMonitor(builder=rig["builder"],
                                                        plant=rig["plant"])
    logger = LogVectorOutput(monitor.GetOutputPort("F_contact_W"), rig["builder"], 1e-3)
    simulator = Simulator(rig["builder"].Build())
    simulator.AdvanceTo(duration_s)
    log = logger.FindLog(simulator.get_context())
    return log.sample_times(), log.data()


@pytest.mark.parametrize("version", VERSIONS)
def test_cross_validation_native_vs_fmu_guided_spring(version):
    """Same plate mass, K_e, guide damping, travel, contact stiffness and
    linear contact damping (SAP's relaxation time c/k natively, the FMU's
    contact_damping); same prescribed tool motion. What remains is the FMU's
    explicit coupling: its force is one communication step old."""
    native = GuidedSpring(surface_position_m=[0.0, 0.0, 0.0])
    duration = PROFILE_TIMES[-1]
    times, native_force = _native_force_trajectory(native, duration)
    params = [FmuParameter("plate_mass", native.plate_mass_kg, "kg"),
              FmuParameter("spring_stiffness", native.stiffness_N_per_m, "N/m"),
              FmuParameter("guide_damping", native.guide_damping_N_s_per_m, "N.s/m"),
              FmuParameter("travel", native.travel_m, "m"),
              FmuParameter("contact_stiffness", native.contact_stiffness_N_per_m, "N/m"),
              FmuParameter("contact_damping", native.contact_damping_N_s_per_m, "N.s/m")]
    rig, env, diagram, force_log, _ = _fmu_rig(_fmu_config(version, parameters=params))
    with env:
        simulator = Simulator(diagram)
        simulator.AdvanceTo(duration)
        log = force_log.FindLog(simulator.get_context())
        fmu_force = log.data()
        np.testing.assert_allclose(log.sample_times(), times)
    diff = fmu_force[2] - native_force[2]
    max_diff, rms_diff = np.max(np.abs(diff)), np.sqrt(np.mean(diff ** 2))
    # At touch-down the damper force c_c v appears within one step: the
    # explicit coupling can be off by that much for one sample.
    impact = native.contact_damping_N_s_per_m * APPROACH_SPEED
    # Quasi-static phases (ramp, dwell, retract), 50 ms away from touch-down
    # and from the velocity steps of the profile, where the FMU's damper
    # term c_c (v_tool - v_plate) jumps by up to c_c v = 1 N.
    touch = PROFILE_TIMES[1] + PROFILE_HEIGHTS[0] / APPROACH_SPEED
    kinks = [touch] + PROFILE_TIMES[2:5]
    quasi = (times > touch) & (times < PROFILE_TIMES[4] - PROFILE_HEIGHTS[0] / APPROACH_SPEED)
    for kink in kinks:
        quasi &= np.abs(times - kink) > 0.05
    quasi_max = np.max(np.abs(diff[quasi]))
    one_step = native.stiffness_N_per_m * APPROACH_SPEED * env.communication_step_s
    print(f"\nFMI {version}: native vs FMU contact force: max |dF| = {max_diff:.4f} N, "
          f"RMS = {rms_diff:.4f} N, quasi-static max = {quasi_max:.4f} N "
          f"(one-step lag K_e v h = {one_step:.4f} N), peak {np.max(-native_force[2]):.3f} N")
    assert max_diff <= 1.2 * impact
    assert rms_diff <= 0.1
    assert quasi_max <= 2.0 * one_step
    dwell = (times > 0.8) & (times < 0.94)
    np.testing.assert_allclose(fmu_force[2][dwell], native_force[2][dwell], rtol=0.005)
    # Pressing down: the tool pushes the plate along -z, no lateral force.
    assert np.all(fmu_force[2] <= 0) and np.all(fmu_force[:2] == 0)


def test_axis_sign_and_offset_mapping_and_force_direction():
    # Horizontal axis, sign -1: the FMU position is -(a . p - o).
    rig = build_tool_rig([0.0, 1.0], [0.0, 0.0])
    config = FmuConfig(fmu_path=str(fmu_path("SpringDamperWall", 2)), axis=[2.0, 0.0, 0.0],
                       sign=-1.0, offset_m=0.3)
    env = FmuEnvironment(plant=rig["plant"], config=config, fmu_path=config.fmu_path)
    with env:
        X_WB = RigidTransform([0.25, 0.0, 0.1])
        V_WB = SpatialVelocity(w=[0.0, 0.0, 2.0], v=[0.1, 0.0, 0.0])
        position, velocity = env.tool_coordinates(X_WB, V_WB)
        # TCP = body - r z; a = x: p_x = 0.25, v_x = 0.1 + (w x r)_x = 0.1.
        assert position == pytest.approx(-(0.25 - 0.3))
        assert velocity == pytest.approx(-0.1)
        applied = env._applied_force(3.0)
        # The environment pushes the tool along -sign a = +x.
        np.testing.assert_allclose(applied.F_Bq_W.translational(), [3.0, 0.0, 0.0])
        np.testing.assert_allclose(applied.p_BoBq_B, [0.0, 0.0, -TIP_RADIUS_M])
        # Rotation enters the TCP velocity through w x r.
        X_rot = RigidTransform()
        V_spin = SpatialVelocity(w=[0.0, 10.0, 0.0], v=[0.0, 0.0, 0.0])
        _, v_spin = env.tool_coordinates(X_rot, V_spin)
        # w x r = (0,10,0) x (0,0,-r) = (-10 r, 0, 0); times sign -1.
        assert v_spin == pytest.approx(10.0 * TIP_RADIUS_M)


def test_offset_default_is_the_surface_gap_below_the_initial_tcp():
    rig = build_tool_rig([0.0, 1.0], [0.0, 0.0])
    X_WT0 = RigidTransform([0.4, -0.2, 0.18])
    config = FmuConfig(fmu_path=str(_guided_fmu(2)), gap_m=0.005)
    with FmuEnvironment(plant=rig["plant"], config=config, fmu_path=config.fmu_path,
                        X_WT0=X_WT0) as env:
        # axis -z: offset = -0.18 + 0.005; the initial TCP maps to -gap.
        assert env.offset_m == pytest.approx(-0.175)
        assert env.tool_coordinates(RigidTransform([0.4, -0.2, 0.18 + TIP_RADIUS_M]),
                                    SpatialVelocity())[0] == pytest.approx(-0.005)


def test_communication_step_must_be_a_multiple_of_the_plant_step():
    rig = build_tool_rig([0.0, 1.0], [0.0, 0.0])
    for bad in (0.0005, 0.0015):
        with pytest.raises(ConfigError, match="communication_step_s"):
            FmuEnvironment(plant=rig["plant"], config=_fmu_config(2, communication_step_s=bad),
                           fmu_path=str(_guided_fmu(2)))
    with pytest.raises(ConfigError, match="sign"):
        FmuEnvironment(plant=rig["plant"], config=_fmu_config(2, sign=0.5),
                       fmu_path=str(_guided_fmu(2)))
    with pytest.raises(ConfigError, match="offset_m"):
        FmuEnvironment(plant=rig["plant"], config=FmuConfig(), fmu_path=str(_guided_fmu(2)))


def test_communication_step_of_several_plant_steps_holds_the_force():
    config = _fmu_config(2, communication_step_s=0.004)
    rig, env, diagram, force_log, outputs_log = _fmu_rig(config, [0.0, 0.01, 0.3],
                                                         [0.0005, 0.0005, -0.005])
    with env:
        simulator = Simulator(diagram)
        simulator.AdvanceTo(0.3)
        log = force_log.FindLog(simulator.get_context())
        force = log.data()[2]
        t = log.sample_times()
    # The update at t_k sets the force held over [t_k, t_k + h); a logger's
    # sample at t_k is published before that update, so the samples in
    # (t_k, t_k + h] are equal, and consecutive blocks differ (in contact).
    in_contact = t > 0.1
    blocks = np.ceil(t[in_contact] / 0.004 - 1e-9)
    firsts = []
    for b in np.unique(blocks):
        values = force[in_contact][blocks == b]
        assert np.all(values == values[0])
        firsts.append(values[0])
    assert np.all(np.diff(firsts) != 0)
    assert np.min(force) < -1.0


@pytest.fixture(scope="module")
def hooked_guided_fmu3(tmp_path_factory):
    """The test build of the FMI 3 GuidedSpring (with the fail_at_time hook)."""
    return build_fmu("GuidedSpring", 3, out_dir=tmp_path_factory.mktemp("hooks"), test_hooks=True)


def test_fmu_error_mid_run_raises_with_its_time_and_the_log_keeps_its_samples(hooked_guided_fmu3):
    fail_at = 0.05
    config = _fmu_config(3, parameters=[FmuParameter("fail_at_time", fail_at, "s")])
    config.fmu_path = str(hooked_guided_fmu3)
    rig, env, diagram, force_log, _ = _fmu_rig(config)
    with env:
        simulator = Simulator(diagram)
        with pytest.raises(FmuStepError, match=r"GuidedSpring.*fmi3DoStep: returned Error.*fail_at_time") as info:
            simulator.AdvanceTo(0.2)
        error = info.value
        assert isinstance(error, SimulationError)
        # doStep(t, h) fails once t + h reaches fail_at_time.
        assert error.time_s == pytest.approx(fail_at - env.communication_step_s, abs=1e-9)
        assert error.call == "fmi3DoStep"
        log = force_log.FindLog(simulator.get_context())
        assert log.num_samples() > 0
        assert log.sample_times()[-1] == pytest.approx(error.time_s - 1e-3, abs=1.1e-3)


def _simulate(simulator, env, t_end, log):
    simulator.AdvanceTo(t_end)
    return log.FindLog(simulator.get_context())


def test_reset_and_copied_contexts_restore_the_fmu_state():
    config = _fmu_config(2)
    times, heights = [0.0, 0.05, 0.3], [0.001, 0.001, -0.004]
    rig, env, diagram, force_log, outputs_log = _fmu_rig(config, times, heights)
    with env:
        simulator = Simulator(diagram)
        first = _simulate(simulator, env, 0.3, outputs_log).data().copy()
        # Reset: the default context has serial 0, so the FMU is re-initialized.
        context = simulator.get_mutable_context()
        context.SetTimeStateAndParametersFrom(diagram.CreateDefaultContext())
        outputs_log.FindMutableLog(context).Clear()
        simulator.Initialize()
        second = _simulate(simulator, env, 0.3, outputs_log).data()
        np.testing.assert_array_equal(first, second)

        # A clone at t = 0.2, pinned; the original runs on; then the clone
        # continues and must match the original's continuation.
        simulator = Simulator(diagram)
        simulator.AdvanceTo(0.2)
        clone = simulator.get_context().Clone()
        env.PinState(env.GetMyContextFromRoot(clone))
        reference = _simulate(simulator, env, 0.3, outputs_log)
        ref_values = reference.data()[:, reference.sample_times() > 0.2 + 1e-9].copy()
        outputs_log.FindMutableLog(clone).Clear()
        branch = Simulator(diagram, clone)
        branch.AdvanceTo(0.3)
        branch_log = outputs_log.FindLog(clone)
        values = branch_log.data()[:, branch_log.sample_times() > 0.2 + 1e-9]
        np.testing.assert_array_equal(values, ref_values)
        assert np.max(np.abs(values[0])) > 0.5  # in contact: the state matters

        # An unpinned context older than the ring cannot be restored.
        simulator = Simulator(diagram)
        simulator.AdvanceTo(0.1)
        stale = simulator.get_context().Clone()
        simulator.AdvanceTo(0.2)
        with pytest.raises(FmuStateError, match="no snapshot"):
            Simulator(diagram, stale).AdvanceTo(0.15)


def test_repeated_update_of_one_context_is_deterministic():
    rig, env, diagram, _, _ = _fmu_rig(_fmu_config(2), [0.0, 1.0], [-0.002, -0.002])
    with env:
        simulator = Simulator(diagram)
        simulator.AdvanceTo(0.05)
        root = simulator.get_context()
        context = env.GetMyContextFromRoot(root)
        del context
        values = []
        for _ in range(2):
            scratch = root.Clone()
            sub = env.GetMyMutableContextFromRoot(scratch)
            state = sub.get_mutable_state()
            env._update(sub, state)
            values.append(np.array(state.get_discrete_state().get_vector(0).value()))
        np.testing.assert_array_equal(values[0], values[1])
        assert values[0][0] > 0.5


def test_add_fmu_environment_refuses_a_connected_force_input():
    rig = build_tool_rig([0.0, 1.0], [0.0, 0.0])
    from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
    mux = rig["builder"].AddSystem(ExternallyAppliedSpatialForceMultiplexer(1))
    rig["builder"].Connect(mux.get_output_port(),
                           rig["plant"].GetInputPort("applied_spatial_force"))
    with pytest.raises(ConfigError, match="already connected"):
        AddFmuEnvironment(builder=rig["builder"], plant=rig["plant"], config=_fmu_config(2),
                          X_WT0=None)


def test_tcp_kinematics_from_the_state_vector_equal_the_plant_body_outputs():
    # The update's route (scratch context, J_v v) against the plant's own
    # body pose and spatial velocity outputs through tool_coordinates, on the
    # YuMi arm at random states.
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    from hybrid_systems.arm import add_yumi_right_arm

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.001), builder)
    add_yumi_right_arm(plant)
    plant.Finalize()
    config = FmuConfig(fmu_path=str(_guided_fmu(2)), axis=[0.3, -0.4, 0.866], sign=-1.0,
                       offset_m=0.1)
    rng = np.random.default_rng(7)
    with FmuEnvironment(plant=plant, config=config, fmu_path=config.fmu_path) as env:
        context = plant.CreateDefaultContext()
        tcp = plant.GetFrameByName("tcp")
        kinematics = TcpPointKinematics(plant, tcp)
        for _ in range(20):
            x = np.concatenate([rng.uniform(-1.5, 1.5, 7), rng.uniform(-2.0, 2.0, 7)])
            plant.SetPositionsAndVelocities(context, x)
            body = tcp.body()
            X_WB = plant.get_body_poses_output_port().Eval(context)[int(body.index())]
            V_WB = plant.get_body_spatial_velocities_output_port().Eval(context)[
                int(body.index())]
            expected = env.tool_coordinates(X_WB, V_WB)
            p_WT, v_WT = kinematics.position_velocity(x)
            np.testing.assert_allclose(p_WT, tcp.CalcPoseInWorld(context).translation(),
                                       atol=1e-12)
            np.testing.assert_allclose(
                v_WT, tcp.CalcSpatialVelocityInWorld(context).translational(), atol=1e-12)
            np.testing.assert_allclose(env.point_coordinates(p_WT, v_WT), expected, atol=1e-12)


class _PlantPhaseProbe(LeafSystem):
    """
    .. pydrake_system::

        name: _PlantPhaseProbe
        input_ports:
        - applied_spatial_force
        - fmu_outputs
        output_ports: []

    A periodic unrestricted update at the plant step, as the sampled plant's
    own step is: it records (t, force on the tool, FMU outputs) as the
    plant's step at t sees them.
    """

    def __init__(self, period_s, output_count):
        super().__init__()
        self._applied = self.DeclareAbstractInputPort(
            "applied_spatial_force", AbstractValue.Make([ExternallyAppliedSpatialForce()]))
        self._outputs = self.DeclareVectorInputPort("fmu_outputs", output_count)
        self.seen = []
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._record)

    def _record(self, context, state):
        forces = self._applied.Eval(context)
        self.seen.append((context.get_time(), forces[0].F_Bq_W.translational()[2],
                          np.array(self._outputs.Eval(context))))


def test_the_plant_applies_the_force_of_the_previous_communication_step():
    # Drake computes simultaneous unrestricted updates (the sampled plant's
    # step and the environment's) from the same context: the plant's step at
    # t_k applies the force the FMU returned at t_k, i.e. from its step over
    # [t_k - h, t_k] with the tool of t_k - h (docs/environments.md).
    rig = build_tool_rig(PROFILE_TIMES, PROFILE_HEIGHTS)
    env = AddFmuEnvironment(builder=rig["builder"], plant=rig["plant"], config=_fmu_config(2),
                            X_WT0=None)
    h = rig["plant"].time_step()
    probe = rig["builder"].AddSystem(_PlantPhaseProbe(h, len(env.output_names)))
    rig["builder"].Connect(env.GetOutputPort("applied_spatial_force"),
                           probe.GetInputPort("applied_spatial_force"))
    rig["builder"].Connect(env.GetOutputPort("fmu_outputs"), probe.GetInputPort("fmu_outputs"))
    returned = {}  # FMU force by the end time of the step that returned it, in steps
    original = env.fmu.step

    def recording_step(step_h):
        result = original(step_h)
        returned[round(env.fmu.time / h)] = float(result[env._force_index])
        return result

    env.fmu.step = recording_step
    with env:
        simulator = Simulator(rig["builder"].Build())
        simulator.AdvanceTo(0.25)
    in_contact = 0
    for t, force_on_tool_z, outputs in probe.seen[1:]:
        k = round(t / h)
        F = returned[k]
        assert outputs[env._force_index] == F
        # f_W = -sigma F a on the tool (the environment pushes back).
        assert force_on_tool_z == pytest.approx(-env.sign * F * env.axis_W[2], abs=1e-15)
        in_contact += F > 0.0
    assert in_contact > 50
    # The force changes from step to step in contact, so the equalities above
    # single out the step: the one that ended at t_k, not the one starting there.
    changing = sum(returned[k] != returned[k + 1] for k in returned if k + 1 in returned
                   and returned[k] > 0.0)
    assert changing > 50


def test_the_station_reads_the_resolved_fmu_path(monkeypatch):
    """One hop (issue 18): the station's FMU environment opens the file resolution
    found (ResolvedScenario.fmu_path) and looks for it nowhere again."""
    from pathlib import Path

    from hybrid_systems import paths
    from hybrid_systems.environments import fmu as fmu_module
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.scenario import load_scenario
    from hybrid_systems.station import MakeHybridStation

    scenario_file = Path(__file__).resolve().parents[1] / "scenarios" / "fig5_designed_fmu.yaml"
    scenario, _, folder = load_scenario(scenario_file)
    resolved = resolve_scenario(scenario, folder, validate=False)
    assert resolved.fmu_path.is_absolute() and resolved.fmu_path.is_file()
    calls = []

    def counting(*args, **kwargs):
        calls.append(args)
        return paths.resolve_fmu_path(*args, **kwargs)

    monkeypatch.setattr(paths, "resolve_fmu_path", counting)
    monkeypatch.setattr(fmu_module, "resolve_fmu_path", counting)
    with MakeHybridStation(resolved, add_loggers=False) as station:
        assert station.systems["environment"]._fmu.path == resolved.fmu_path
    assert calls == []
