"""Native Drake environments: the paper's guided spring and a fixed wall.

Both are added to a MultibodyPlant before ``Finalize()`` and are touched by
the tool tip sphere (collision geometry ``tool_tip`` on body ``gripper_r``,
radius 5 mm; with the tool pointing down its lowest point is the TCP).

Contact model (see docs/environments.md for the reasons):

- compliant **point** contact between the tool tip sphere and a box;
- the effective normal stiffness is ``config.contact_stiffness_N_per_m``
  exactly: Drake combines the two geometries' point stiffnesses in series,
  ``k = k_tip k_env / (k_tip + k_env)``, so both get ``2 k``;
- dissipation: a linear (Kelvin-Voigt) contact damping
  ``c = config.contact_damping_N_s_per_m``, the law of our FMUs. The ``sap``
  approximation realises it exactly as the relaxation time ``tau = c / k``;
  the ``lagged`` and ``similar`` approximations use Hunt-Crossley
  dissipation instead, set to ``d = c / F_ref`` so that its damping ``d f_n``
  equals ``c`` at a reference normal force (see ``sap_relaxation_time_s``).
  Drake combines the two geometries' ``d`` as ``(k_env d_tip + k_tip d_env) /
  (k_tip + k_env) = d``.

Ground truth: :class:`ContactForceMonitor` sums the plant's point (and
hydroelastic) contact forces on the tool body and outputs the force the tool
exerts on the environment, in W (conventions: pressing down gives f_z < 0).
"""

from dataclasses import dataclass

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    AddContactMaterial,
    Box,
    ProximityProperties,
    RoleAssign,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import ContactResults, CoulombFriction
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PrismaticJoint,
    PrismaticSpring,
    SpatialInertia,
    WeldJoint,
)
from pydrake.systems.framework import LeafSystem, DiagramBuilder

from hybrid_systems.arm import GRIPPER_BODY_NAME, TOOL_TIP_GEOMETRY_NAME
from hybrid_systems.config import GuidedSpring, Wall
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.per_step_dispatch import no_python_witness_functions
from pydrake.systems.primitives import MatrixGain

__all__ = [
    "FRICTION_COEFFICIENT",
    "NativeEnvironment",
    "ContactForceMonitor",
    "AddGuidedSpring",
    "AddWall",
    "environment_surface_position",
    "sap_relaxation_time_s",
    "total_tool_contact_force",
    "tool_tip_contact_properties",
    "SetToolTipContactProperties",
    "AddGuideAxisContactForce",
]

#: Default Coulomb friction (static = dynamic) of the tool tip on a wall: dry
#: steel on steel. The guided spring's default is frictionless (its config):
#: the environment FMUs are one-dimensional, and the same physics in both is
#: what makes them exchangeable.
FRICTION_COEFFICIENT = 0.3

#: Mass given to the wall body (it is welded, so it only has to be valid), kg.
_WALL_MASS_KG = 1.0


@dataclass(frozen=True)
class NativeEnvironment:
    """What ``AddGuidedSpring`` / ``AddWall`` added to the plant.

    Attributes
    ----------
    name : str
        ``"guided_spring"`` or ``"wall"`` (also the model instance name).
    model_instance : ModelInstanceIndex
        The environment's model instance.
    body : RigidBody
        The plate (guided spring) or the wall body.
    joint : PrismaticJoint or WeldJoint
        The plate's guide, or the wall's weld to the world.
    geometry_id : GeometryId
        The environment's collision geometry.
    surface_position_W : ndarray (3,)
        Centre of the contact face at rest, in W, m.
    surface_normal_W : ndarray (3,)
        Outward unit normal of the contact face, in W.
    contact_stiffness_N_per_m : float
        Effective normal stiffness of the tool-environment contact, N/m.
    spring_stiffness_N_per_m : float or None
        K_e of the guided spring (None for the wall).
    spring_nominal_position_m : float or None
        Nominal position of the PrismaticSpring, m: ``m g / K_e`` above the
        rest position, so that gravity and spring balance at joint position 0.
    tool_body_name : str
        The body whose contact forces the monitor sums.
    """

    name: str
    model_instance: object
    body: object
    joint: object
    geometry_id: object
    surface_position_W: np.ndarray
    surface_normal_W: np.ndarray
    contact_stiffness_N_per_m: float
    spring_stiffness_N_per_m: float = None
    spring_nominal_position_m: float = None
    tool_body_name: str = GRIPPER_BODY_NAME

    def AddContactForceMonitor(self, *, builder, plant):
        """Adds a :class:`ContactForceMonitor` for the tool body, wired to the
        plant's ``contact_results`` port; returns it (output ``F_contact_W``).

        Precondition: ``plant`` is finalized and already in ``builder``.
        """
        monitor = builder.AddNamedSystem(
            f"{self.name}_contact_monitor",
            ContactForceMonitor(plant=plant, tool_body_name=self.tool_body_name))
        builder.Connect(plant.GetOutputPort("contact_results"),
                        monitor.GetInputPort("contact_results"))
        return monitor

    def compression_m(self, plant, plant_context):
        """Spring compression (>= 0 when pressed), m: minus the plate's joint
        position. Only for the guided spring."""
        if not isinstance(self.joint, PrismaticJoint):
            raise ConfigError("compression_m is defined for the guided spring only",
                              field="environment", value=self.name)
        return -self.joint.get_translation(plant_context)


def total_tool_contact_force(contact_results, tool_body_index, tool_geometry_ids):
    """Force the tool exerts on everything it touches, in W, N (3,).

    Parameters
    ----------
    contact_results : ContactResults
        The plant's contact results.
    tool_body_index : BodyIndex
        The tool body.
    tool_geometry_ids : set of GeometryId
        The tool body's collision geometries (for hydroelastic contacts,
        which are reported by geometry).

    Notes
    -----
    Drake reports ``f_Bc_W``, the force on body B of each point pair at the
    contact point. If the tool is B, the tool exerts ``-f_Bc_W`` on A; if
    it is A, it exerts ``+f_Bc_W`` on B. Hydroelastic ``F_Ac_W`` is the
    spatial force on the body of geometry M (= A), likewise.
    """
    total = np.zeros(3)
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        if info.bodyB_index() == tool_body_index:
            total -= info.contact_force()
        elif info.bodyA_index() == tool_body_index:
            total += info.contact_force()
    for i in range(contact_results.num_hydroelastic_contacts()):
        info = contact_results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        force_on_M = info.F_Ac_W().translational()
        if surface.id_M() in tool_geometry_ids:
            total -= force_on_M
        elif surface.id_N() in tool_geometry_ids:
            total += force_on_M
    return total


@no_python_witness_functions
class ContactForceMonitor(LeafSystem):
    """Ground-truth contact force of the tool on the environment.

    .. pydrake_system::

        name: ContactForceMonitor
        input_ports:
        - contact_results
        output_ports:
        - F_contact_W

    ``F_contact_W`` (3) is the sum over all point-pair (and hydroelastic)
    contacts of the tool body of the force the tool exerts on the other body,
    in W, N (see :func:`total_tool_contact_force`). It is the translational
    part of the measured wrench of docs/conventions.md, without sensor
    effects. No state: it is computed only when evaluated (by a logger).

    Preconditions: ``plant`` is finalized and has a body ``tool_body_name``.
    """

    def __init__(self, *, plant, tool_body_name=GRIPPER_BODY_NAME):
        super().__init__()
        if not plant.is_finalized():
            raise ConfigError("the plant must be finalized before adding the contact monitor",
                              field="plant")
        if not plant.HasBodyNamed(tool_body_name):
            raise ConfigError(f"the plant has no body named '{tool_body_name}'",
                              field="tool_body_name", value=tool_body_name)
        body = plant.GetBodyByName(tool_body_name)
        self._tool_body_index = body.index()
        self._tool_geometry_ids = set(plant.GetCollisionGeometriesForBody(body))
        self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("F_contact_W", 3, self._calc_force,
                                     prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc_force(self, context, output):
        results = self.get_input_port(0).Eval(context)
        output.SetFromVector(total_tool_contact_force(
            results, self._tool_body_index, self._tool_geometry_ids))


# --------------------------------------------------------------------------
# helpers


def _vector3(value, name):
    array = np.asarray(value, dtype=float)
    if array.shape != (3,):
        raise DimensionError(f"{name} must have shape (3,); got {array.shape} ({value!r})")
    if not np.all(np.isfinite(array)):
        raise ConfigError("must be finite", field=name, value=list(array))
    return array


def checked_positive(value, name, *, allow_zero=False):
    """``float(value)`` if it is finite and > 0 (>= 0 with ``allow_zero``);
    else a ConfigError at the field ``name`` (None included)."""
    ok = value is not None and np.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ConfigError(f"must be {'>= 0' if allow_zero else '> 0'}", field=name, value=value)
    return float(value)


def environment_surface_position(surface_position_m, gap_m, normal_W, X_WT0, *, field_prefix):
    """Centre of the contact face in W, m.

    ``surface_position_m`` if given, otherwise ``p_WT0 - gap_m n``: ``gap_m``
    below the initial TCP along the face's outward normal ``n`` (the TCP is
    the lowest point of the tool tip sphere, so this is the initial gap).
    """
    if surface_position_m is not None:
        return _vector3(surface_position_m, f"{field_prefix}.surface_position_m")
    if X_WT0 is None:
        raise ConfigError("surface_position_m is None, so X_WT0 (the initial TCP pose) is needed",
                          field=f"{field_prefix}.surface_position_m")
    checked_positive(gap_m, f"{field_prefix}.gap_m")
    return np.asarray(X_WT0.translation(), float) - gap_m * normal_W


def sap_relaxation_time_s(*, contact_stiffness_N_per_m, dissipation_s_per_m,
                          reference_force_N):
    """Relaxation time tau for SAP's linear dissipation, s.

    Hunt-Crossley gives ``f = k x (1 + d v)``: a damping coefficient
    ``d f_n`` that grows with the normal force. SAP's Kelvin-Voigt model has
    ``c = k tau``. Equating them at ``reference_force_N`` gives
    ``tau = d F_ref / k``.
    """
    return dissipation_s_per_m * reference_force_N / contact_stiffness_N_per_m


def _contact_properties(*, stiffness_N_per_m, dissipation_s_per_m, relaxation_time_s,
                        friction_coefficient=FRICTION_COEFFICIENT):
    """Proximity properties of one side of the tool-environment pair.

    Each side gets half the compliance (point stiffness 2 k) and half the
    relaxation time (SAP adds the two), so the pair has exactly k and tau.
    """
    props = ProximityProperties()
    AddContactMaterial(dissipation=dissipation_s_per_m, point_stiffness=2.0 * stiffness_N_per_m,
                       friction=CoulombFriction(friction_coefficient, friction_coefficient),
                       properties=props)
    props.AddProperty("material", "relaxation_time", 0.5 * relaxation_time_s)
    return props


def _linear_contact_properties(*, stiffness_N_per_m, damping_N_s_per_m, friction_coefficient,
                               reference_force_N):
    """Properties of one side of a pair with linear damping ``c`` (both sides get them).

    SAP: relaxation time ``tau = c / k``; Hunt-Crossley (lagged, similar):
    ``d = c / F_ref``, equal to ``c`` at the reference normal force.
    """
    dissipation = damping_N_s_per_m / reference_force_N
    tau = sap_relaxation_time_s(contact_stiffness_N_per_m=stiffness_N_per_m,
                                dissipation_s_per_m=dissipation,
                                reference_force_N=reference_force_N)
    return _contact_properties(stiffness_N_per_m=stiffness_N_per_m,
                               dissipation_s_per_m=dissipation, relaxation_time_s=tau,
                               friction_coefficient=friction_coefficient)


def _tool_tip_geometry(plant, scene_graph, tool_body_name, tool_geometry_name):
    if not plant.HasBodyNamed(tool_body_name):
        raise ConfigError(f"the plant has no tool body named '{tool_body_name}'",
                          field="tool_body_name", value=tool_body_name)
    body = plant.GetBodyByName(tool_body_name)
    inspector = scene_graph.model_inspector()
    names = []
    for geometry_id in plant.GetCollisionGeometriesForBody(body):
        name = inspector.GetName(geometry_id)
        names.append(name)
        if name == tool_geometry_name or name.endswith("::" + tool_geometry_name):
            return geometry_id
    raise ConfigError(f"body '{tool_body_name}' has no collision geometry named "
                      f"'{tool_geometry_name}'", field="tool_geometry_name",
                      value=tool_geometry_name, allowed=names)


def tool_tip_contact_properties(*, stiffness_N_per_m: "ArrayLike", damping_N_s_per_m: "float",
                                friction_coefficient: "float",
                                reference_force_N: "float") -> "ProximityProperties":
    """Proximity properties that give a tool-tip/environment pair EXACTLY the stiffness k.

    Drake combines the two sides' point stiffnesses in series, so a geometry
    of your own set to k against a tool tip left at Drake's default does not
    make a contact of stiffness k. Give these same properties to both sides
    (your geometry, and the tool tip through :func:`SetToolTipContactProperties`):
    each side gets 2 k and half the relaxation time, and the pair has k and
    the linear damping ``damping_N_s_per_m`` (module docstring);
    ``reference_force_N`` is the normal force at which the Hunt-Crossley
    equivalent (lagged and similar approximations) equals that damping.
    """
    k = checked_positive(stiffness_N_per_m, "stiffness_N_per_m")
    c = checked_positive(damping_N_s_per_m, "damping_N_s_per_m", allow_zero=True)
    mu = checked_positive(friction_coefficient, "friction_coefficient", allow_zero=True)
    f_ref = checked_positive(reference_force_N, "reference_force_N")
    return _linear_contact_properties(stiffness_N_per_m=k, damping_N_s_per_m=c,
                                      friction_coefficient=mu, reference_force_N=f_ref)


def SetToolTipContactProperties(*, plant: "MultibodyPlant", scene_graph: "SceneGraph",
                                properties: "ProximityProperties",
                                tool_body_name: "str" = GRIPPER_BODY_NAME,
                                tool_geometry_name: "str" = TOOL_TIP_GEOMETRY_NAME) -> "None":
    """Replaces the tool tip's proximity properties (before ``plant.Finalize()``).

    ``properties``: from :func:`tool_tip_contact_properties`, the same ones
    your environment geometry gets. Raises ConfigError when the plant is
    finalized, the scene graph is missing, or the body/geometry is unknown
    (the message lists the body's collision geometries).
    """
    _assign_tool_tip_properties(plant, scene_graph, tool_body_name, tool_geometry_name,
                                properties)


def AddGuideAxisContactForce(*, builder: "DiagramBuilder", plant: "MultibodyPlant",
                             environment: "NativeEnvironment") -> "Diagram":
    """The ground-truth contact force of a FRICTIONLESS guided spring, in C++ only.

    Without friction the tool can only push the plate along the contact
    normal, and the guide takes every component but the one along its axis,
    so the plate joint's generalized contact force (a C++ output of the plant)
    IS the force the tool exerts on the plate along the guide axis. A
    MatrixGain turns it into ``F_contact_W`` (3, in W) with no Python call per
    logging sample (:class:`ContactForceMonitor`, which reads the contact
    results, serves walls and plates with friction). Returns the subsystem
    ``contact_monitor`` (output ``F_contact_W``).

    Preconditions: ``plant`` finalized and in ``builder``; ``environment``
    from :func:`AddGuidedSpring`.
    """

    joint = environment.joint
    if not isinstance(joint, PrismaticJoint):
        raise ConfigError("the guide-axis contact force is defined for the guided spring only",
                          field="environment", value=environment.name)
    context = plant.CreateDefaultContext()
    R_WF = joint.frame_on_parent().CalcPoseInWorld(context).rotation().matrix()
    axis_W = R_WF @ np.asarray(joint.translation_axis(), float)
    inner = DiagramBuilder()
    gain = inner.AddNamedSystem("along_guide_axis", MatrixGain(axis_W.reshape(3, 1)))
    inner.ExportInput(gain.get_input_port(), "generalized_contact_force")
    inner.ExportOutput(gain.get_output_port(), "F_contact_W")
    monitor = builder.AddNamedSystem("contact_monitor", inner.Build())
    builder.Connect(plant.get_generalized_contact_forces_output_port(environment.model_instance),
                    monitor.GetInputPort("generalized_contact_force"))
    return monitor


def _assign_tool_tip_properties(plant, scene_graph, tool_body_name, tool_geometry_name, props):
    if scene_graph is None:
        raise ConfigError(
            "scene_graph is required: the tool tip's contact properties are set so that the "
            "pair has exactly the configured stiffness (pass the SceneGraph returned by "
            "AddMultibodyPlant)", field="scene_graph")
    if plant.is_finalized():
        raise ConfigError("environments must be added before plant.Finalize()", field="plant")
    geometry_id = _tool_tip_geometry(plant, scene_graph, tool_body_name, tool_geometry_name)
    scene_graph.AssignRole(plant.get_source_id(), geometry_id, props, RoleAssign.kReplace)


def _frame_with_z_along(normal_W):
    """A rotation whose z axis is ``normal_W`` (unit)."""
    return RotationMatrix.MakeFromOneVector(normal_W, 2)


# --------------------------------------------------------------------------
# entry points


def _add_guided_plate(plant, p_WS, *, mass, size, travel, damping, k_e, props):
    """The plate (body origin at the centre of its top face, at ``p_WS`` at rest) on a
    prismatic guide along W z with its spring, preloaded against gravity.
    Returns (instance, plate, joint, spring nominal position, collision geometry id)."""
    instance = plant.AddModelInstance("guided_spring")
    thickness = size[2]
    # Inertia about the plate's centre, shifted to the body origin (top face).
    M_PPo = SpatialInertia.SolidBoxWithMass(mass, *size).Shift([0.0, 0.0, 0.5 * thickness])
    plate = plant.AddRigidBody("plate", instance, M_PPo)
    rest_frame = plant.AddFrame(FixedOffsetFrame(
        "guided_spring_rest", plant.world_frame(), RigidTransform(p_WS), instance))
    joint = plant.AddJoint(PrismaticJoint(
        "guided_spring_guide", rest_frame, plate.body_frame(), [0.0, 0.0, 1.0],
        pos_lower_limit=-travel, pos_upper_limit=0.0, damping=damping))
    g_z = float(plant.gravity_field().gravity_vector()[2])
    nominal = -mass * g_z / k_e
    plant.AddForceElement(PrismaticSpring(joint, nominal, k_e))
    geometry_id = plant.RegisterCollisionGeometry(
        plate, RigidTransform([0.0, 0.0, -0.5 * thickness]), Box(*size), "plate_collision",
        props)
    plant.RegisterVisualGeometry(plate, RigidTransform([0.0, 0.0, -0.5 * thickness]),
                                 Box(*size), "plate_visual", [0.6, 0.6, 0.7, 1.0])
    return instance, plate, joint, nominal, geometry_id


def AddGuidedSpring(*, plant: "MultibodyPlant", config: "GuidedSpring",
                    X_WT0: "Optional[RigidTransform]" = None, scene_graph: "SceneGraph" = None,
                    tool_body_name: "str" = GRIPPER_BODY_NAME,
                    tool_geometry_name: "str" = TOOL_TIP_GEOMETRY_NAME) -> "NativeEnvironment":
    """Adds the paper's guided spring: a plate on a vertical guide, held by K_e.

    Model (model instance ``guided_spring``):

    - plate body P, a box ``plate_size_m`` of mass ``plate_mass_kg``; its
      body frame origin is the centre of its top face;
    - ``PrismaticJoint`` along W z from a frame at the rest surface; joint
      position q (m) is the plate's height above its rest position, limited
      to ``[-travel_m, 0]`` (the guide's end stops; SAP enforces the limits);
      joint damping = ``guide_damping_N_s_per_m``;
    - ``PrismaticSpring`` K_e with nominal position ``x0 = m g / K_e``: the
      spring force ``-K_e (q - x0)`` balances gravity ``-m g`` at ``q = 0``,
      so the plate rests exactly at its surface position (and the upper end
      stop carries no load); pressed down by ``c`` the spring pushes back by
      ``K_e c`` more than at rest, i.e. the static contact force is
      ``K_e c`` (the plate's weight is carried by the preload);
    - compliant point contact with the tool tip (module docstring).

    Parameters
    ----------
    plant : MultibodyPlant
        Not yet finalized.
    config : GuidedSpring
    X_WT0 : RigidTransform, optional
        Initial TCP pose; needed when ``config.surface_position_m`` is None
        (the rest surface is then ``gap_m`` below the TCP).
    scene_graph : SceneGraph
        The plant's SceneGraph (required: the tool tip's proximity
        properties are replaced so the pair has the configured stiffness).
    tool_body_name, tool_geometry_name : str
        The tool body and its tip sphere.

    Returns
    -------
    NativeEnvironment
    """
    if not isinstance(config, GuidedSpring):
        raise ConfigError("expected a GuidedSpring config", field="environment",
                          value=type(config).__name__)
    prefix = "environment"
    k_e = checked_positive(config.stiffness_N_per_m, f"{prefix}.stiffness_N_per_m")
    mass = checked_positive(config.plate_mass_kg, f"{prefix}.plate_mass_kg")
    damping = checked_positive(config.guide_damping_N_s_per_m, f"{prefix}.guide_damping_N_s_per_m",
                        allow_zero=True)
    travel = checked_positive(config.travel_m, f"{prefix}.travel_m")
    k_c = checked_positive(config.contact_stiffness_N_per_m, f"{prefix}.contact_stiffness_N_per_m")
    c_c = checked_positive(config.contact_damping_N_s_per_m, f"{prefix}.contact_damping_N_s_per_m",
                    allow_zero=True)
    mu = checked_positive(config.friction_coefficient, f"{prefix}.friction_coefficient",
                   allow_zero=True)
    size = _vector3(config.plate_size_m, f"{prefix}.plate_size_m")
    if np.any(size <= 0):
        raise ConfigError("all sizes must be > 0", field=f"{prefix}.plate_size_m",
                          value=list(size))
    normal = np.array([0.0, 0.0, 1.0])
    p_WS = environment_surface_position(config.surface_position_m, config.gap_m, normal, X_WT0,
                                        field_prefix=prefix)
    # Reference force of the Hunt-Crossley equivalent: the spring at mid-travel.
    props = _linear_contact_properties(stiffness_N_per_m=k_c, damping_N_s_per_m=c_c,
                                       friction_coefficient=mu,
                                       reference_force_N=0.5 * k_e * travel)
    _assign_tool_tip_properties(plant, scene_graph, tool_body_name, tool_geometry_name, props)

    instance, plate, joint, nominal, geometry_id = _add_guided_plate(
        plant, p_WS, mass=mass, size=size, travel=travel, damping=damping, k_e=k_e, props=props)
    return NativeEnvironment(
        name="guided_spring", model_instance=instance, body=plate, joint=joint,
        geometry_id=geometry_id, surface_position_W=p_WS, surface_normal_W=normal,
        contact_stiffness_N_per_m=k_c, spring_stiffness_N_per_m=k_e,
        spring_nominal_position_m=nominal, tool_body_name=tool_body_name)


def AddWall(*, plant: "MultibodyPlant", config: "Wall", X_WT0: "Optional[RigidTransform]" = None,
            scene_graph: "SceneGraph" = None, tool_body_name: "str" = GRIPPER_BODY_NAME,
            tool_geometry_name: "str" = TOOL_TIP_GEOMETRY_NAME) -> "NativeEnvironment":
    """Adds a fixed wall: a box welded to the world with a compliant face.

    The box (``size_m``: along the face, along the face, thickness) has its
    contact face centred at the surface position with outward normal
    ``normal``; the static contact force is ``k p`` at penetration ``p``
    (``k = contact_stiffness_N_per_m``: 1e4 soft, 1e6 stiff). Contact and
    dissipation as in the module docstring; the SAP relaxation time uses the
    reference force ``k * 1 mm``.

    Parameters and return value as :func:`AddGuidedSpring` (config: Wall).
    """
    if not isinstance(config, Wall):
        raise ConfigError("expected a Wall config", field="environment",
                          value=type(config).__name__)
    prefix = "environment"
    normal = _vector3(config.normal, f"{prefix}.normal")
    norm = np.linalg.norm(normal)
    if norm < 1e-9:
        raise ConfigError("must be non-zero", field=f"{prefix}.normal", value=list(normal))
    normal = normal / norm
    size = _vector3(config.size_m, f"{prefix}.size_m")
    if np.any(size <= 0):
        raise ConfigError("all sizes must be > 0", field=f"{prefix}.size_m", value=list(size))
    k_c = checked_positive(config.contact_stiffness_N_per_m, f"{prefix}.contact_stiffness_N_per_m")
    c_c = checked_positive(config.contact_damping_N_s_per_m, f"{prefix}.contact_damping_N_s_per_m",
                    allow_zero=True)
    mu = checked_positive(config.friction_coefficient, f"{prefix}.friction_coefficient",
                   allow_zero=True)
    p_WS = environment_surface_position(config.surface_position_m, config.gap_m, normal, X_WT0,
                                        field_prefix=prefix)
    # Reference force of the Hunt-Crossley equivalent: 1 mm of penetration.
    props = _linear_contact_properties(stiffness_N_per_m=k_c, damping_N_s_per_m=c_c,
                                       friction_coefficient=mu, reference_force_N=k_c * 1e-3)
    _assign_tool_tip_properties(plant, scene_graph, tool_body_name, tool_geometry_name, props)
    instance = plant.AddModelInstance("wall")
    M = SpatialInertia.SolidBoxWithMass(_WALL_MASS_KG, *size)
    wall = plant.AddRigidBody("wall", instance, M)
    # Wall body frame: origin at the face centre, z along the outward normal.
    X_WF = RigidTransform(_frame_with_z_along(normal), p_WS)
    joint = plant.AddJoint(WeldJoint("wall_weld", plant.world_frame(), wall.body_frame(), X_WF))
    X_FG = RigidTransform([0.0, 0.0, -0.5 * size[2]])
    geometry_id = plant.RegisterCollisionGeometry(wall, X_FG, Box(*size), "wall_collision", props)
    plant.RegisterVisualGeometry(wall, X_FG, Box(*size), "wall_visual", [0.7, 0.6, 0.5, 1.0])
    return NativeEnvironment(
        name="wall", model_instance=instance, body=wall, joint=joint, geometry_id=geometry_id,
        surface_position_W=p_WS, surface_normal_W=normal, contact_stiffness_N_per_m=k_c,
        tool_body_name=tool_body_name)
