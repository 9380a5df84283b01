"""Peg-in-hole: a square peg on the YuMi gripper and a hole fixture of box primitives.

Native Drake model, added to a MultibodyPlant before ``Finalize()`` by
:func:`AddPegInHole` (in the style of ``native.AddGuidedSpring``):

- **peg** (model instance ``peg``): a box ``peg_side_m x peg_side_m x
  peg_length_m`` of mass ``peg_mass_kg``, WELDED to the gripper body
  ``gripper_r``, i.e. downstream of the F/T weld ``ft_sensor_weld``: the wrist
  sensor sees its weight and inertia (and compensates them like the
  gripper's). The peg's axis is the TCP's z axis; its tip face (the body
  origin, frame ``peg_tip``) lies ``peg_tip_offset_m`` beyond the TCP along
  the TCP's z (0: the tip face centre IS the TCP). The tool-tip sphere
  ``tool_tip`` loses its proximity role: the peg is the only collision
  geometry of the tool.
- **fixture** (model instance ``hole_fixture``): one body welded to the
  world, frame H at the centre of the hole's entrance in the fixture's flat
  top face, z along the hole axis pointing OUT of the hole. Four wall boxes
  around a square bore of side ``s = peg_side_m + clearance_m`` (clearance =
  bore side minus peg side: ``clearance_m / 2`` per side when centred), a
  bottom box at ``hole_depth_m`` below the top face, and, with
  ``chamfer_width_m > 0``, four tilted boxes ON the walls whose inner faces
  slope from the bore edge (z = 0) outward by ``chamfer_width_m`` at
  ``chamfer_angle_deg`` above the horizontal: a funnel of height
  ``w tan(angle)`` above the entrance.
- **pose error**: the task's nominal hole frame N is ``hole_position_m``
  (or ``gap_m`` below the peg tip of the initial pose, with the hole axis
  along W z); the real fixture is ``X_WH = X_WN * Translation([dx, dy, 0]) *
  RotX(tilt_x) * RotY(tilt_y)`` with ``lateral_offset_m = [dx, dy]`` and
  ``tilt_rad = [tilt_x, tilt_y]`` (tilt about the nominal entrance centre).

Contact (``contact_model``):

- ``"point"`` (default, for sweeps): compliant point contact, stiffness
  ``contact_stiffness_N_per_m`` exactly for the pair (each side 2 k, as in
  native.py), linear damping ``contact_damping_N_s_per_m`` (SAP relaxation
  time c / k), Coulomb ``friction_coefficient``. Box-box point contact gives
  one point per touching pair (the deepest), so a face-on-face contact acts
  at one point: fine for forces, coarse for torques.
- ``"hydroelastic"``: compliant peg (``peg_hydroelastic_modulus_Pa``), rigid
  fixture, hydroelastic margin ``hydroelastic_margin_m`` on both (Drake's
  guide: about 10 um at a 1 ms step; it must stay well below the clearance
  per side), Hunt-Crossley dissipation ``hunt_crossley_dissipation_s_per_m``.
  The plant's contact model is set to ``hydroelastic_with_fallback``.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    ProximityProperties,
    Role,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import ContactModel, CoulombFriction
from pydrake.multibody.tree import FixedOffsetFrame, SpatialInertia, WeldJoint

from hybrid_systems.arm import GRIPPER_BODY_NAME, TCP_FRAME_NAME, TOOL_TIP_GEOMETRY_NAME
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer

from hybrid_systems.environments.native import (ContactForceMonitor, checked_positive,
                                                total_tool_contact_force)
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.config import PEG_CONTACT_MODELS, PegInHole, chamfer_height_m
from hybrid_systems.per_step_dispatch import no_python_witness_functions

__all__ = [
    "PegInHoleEnvironment",
    "AddPegInHole",
    "hole_box_layout",
    "peg_penetration_m",
    "PegPenetrationMonitor",
    "PegContactMonitor",
    "PEG_BODY_NAME",
    "PEG_TIP_FRAME_NAME",
    "FIXTURE_BODY_NAME",
]

PEG_BODY_NAME = "peg"
PEG_TIP_FRAME_NAME = "peg_tip"
FIXTURE_BODY_NAME = "hole_fixture"
#: Mass given to the welded fixture body (only has to be valid), kg.
_FIXTURE_MASS_KG = 1.0
CONTACT_MODELS = PEG_CONTACT_MODELS


@dataclass(frozen=True)
class PegInHoleEnvironment:
    """What :func:`AddPegInHole` added.

    Attributes
    ----------
    peg_body, fixture_body : RigidBody
    peg_instance, fixture_instance : ModelInstanceIndex
    peg_geometry_id : GeometryId
    fixture_geometry_ids : dict name -> GeometryId (walls, bottom, chamfers)
    peg_tip_frame : Frame  (``peg_tip`` on the peg; z along the TCP's z)
    X_WN : RigidTransform  nominal hole frame (what the task believes)
    X_WH : RigidTransform  real hole frame (with the pose error)
    bore_side_m, clearance_m, hole_depth_m : float
    contact_model : str
    """

    peg_body: object
    fixture_body: object
    peg_instance: object
    fixture_instance: object
    peg_geometry_id: object
    fixture_geometry_ids: dict
    peg_tip_frame: object
    X_WN: RigidTransform
    X_WH: RigidTransform
    bore_side_m: float
    clearance_m: float
    hole_depth_m: float
    contact_model: str
    name: str = "peg_in_hole"

    def AddContactForceMonitor(self, *, builder, plant):
        """A ContactForceMonitor of the peg (output ``F_contact_W``: the force the
        peg exerts on the fixture, W). Precondition: plant finalized, in builder."""
        monitor = builder.AddNamedSystem(
            f"{self.name}_contact_monitor",
            ContactForceMonitor(plant=plant, tool_body_name=PEG_BODY_NAME))
        builder.Connect(plant.GetOutputPort("contact_results"),
                        monitor.GetInputPort("contact_results"))
        return monitor

    def AddPenetrationMonitor(self, *, builder, plant):
        """A PegPenetrationMonitor (output ``penetration_m``: [into a bore wall,
        largest of any pair], m). Precondition: plant finalized, in builder."""
        walls = {gid for name, gid in self.fixture_geometry_ids.items()
                 if name.startswith("wall_")}
        monitor = builder.AddNamedSystem(
            f"{self.name}_penetration_monitor",
            PegPenetrationMonitor(peg_geometry_id=self.peg_geometry_id, wall_geometry_ids=walls))
        builder.Connect(plant.GetOutputPort("contact_results"),
                        monitor.GetInputPort("contact_results"))
        return monitor

    def AddContactAndPenetrationMonitor(self, *, builder, plant):
        """A PegContactMonitor (outputs ``F_contact_W`` and ``penetration_m``): the
        two monitors above in one system. Precondition: plant finalized, in builder."""
        walls = {gid for name, gid in self.fixture_geometry_ids.items()
                 if name.startswith("wall_")}
        monitor = builder.AddNamedSystem(
            f"{self.name}_contact_monitor",
            PegContactMonitor(plant=plant, peg_geometry_id=self.peg_geometry_id,
                              wall_geometry_ids=walls))
        builder.Connect(plant.GetOutputPort("contact_results"),
                        monitor.GetInputPort("contact_results"))
        return monitor

    def insertion_depth_m(self, plant, plant_context):
        """Depth of the peg tip below the REAL entrance along the hole axis, m
        (< 0 above it)."""
        X_WP = self.peg_tip_frame.CalcPoseInWorld(plant_context)
        return -float(self.X_WH.inverse().multiply(X_WP.translation())[2])


def peg_penetration_m(pairs, peg_geometry_id, wall_geometry_ids):
    """[largest penetration into a bore wall, largest of any pair], m, from
    (id_A, id_B, depth) triples of point contacts (pairs without the peg are
    ignored). Empty: [0, 0]."""
    wall, anything = 0.0, 0.0
    for id_A, id_B, depth in pairs:
        if peg_geometry_id not in (id_A, id_B):
            continue
        other = id_B if id_A == peg_geometry_id else id_A
        anything = max(anything, float(depth))
        if other in wall_geometry_ids:
            wall = max(wall, float(depth))
    return np.array([wall, anything])


@no_python_witness_functions
class PegPenetrationMonitor(LeafSystem):
    """Penetration of the peg into the fixture (a health check's input).

    .. pydrake_system::

        name: PegPenetrationMonitor
        input_ports:
        - contact_results
        output_ports:
        - penetration_m

    ``penetration_m`` (2): [largest point-contact depth of the peg into a bore
    wall, largest of any of its point contacts], m (:func:`peg_penetration_m`).
    With compliant point contact the depth is the force over the stiffness; a
    wall penetration that approaches the clearance means the simulated
    clearance no longer exists. Hydroelastic contacts report no depth (their
    pressure field replaces it): the station adds this monitor for point
    contact only; should one be active anyway, the output is NaN (the check
    skips those samples). No state: computed only when evaluated (a logger).
    """

    def __init__(self, *, peg_geometry_id, wall_geometry_ids):
        super().__init__()
        self._peg = peg_geometry_id
        self._walls = set(wall_geometry_ids)
        self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("penetration_m", 2, self._calc,
                                     prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc(self, context, output):
        output.SetFromVector(_results_penetration_m(self.get_input_port(0).Eval(context),
                                                    self._peg, self._walls))


def _results_penetration_m(results, peg_geometry_id, wall_geometry_ids):
    """:func:`peg_penetration_m` of a ContactResults; NaN (2) with a hydroelastic contact."""
    if results.num_hydroelastic_contacts() > 0:
        return np.full(2, np.nan)
    pairs = []
    for i in range(results.num_point_pair_contacts()):
        pp = results.point_pair_contact_info(i).point_pair()
        pairs.append((pp.id_A, pp.id_B, pp.depth))
    return peg_penetration_m(pairs, peg_geometry_id, wall_geometry_ids)


class PegContactMonitor(Diagram):
    """The peg's contact force and its penetration into the fixture, one Python call.

    .. pydrake_system::

        name: PegContactMonitor
        input_ports:
        - contact_results
        output_ports:
        - F_contact_W
        - penetration_m

    ``F_contact_W`` (3) as :class:`ContactForceMonitor` of the peg body;
    ``penetration_m`` (2) as :class:`PegPenetrationMonitor`: the same
    functions of the same input, so the same values. A Python LeafSystem
    computes both into one vector and a C++ ``Demultiplexer`` splits it: one
    Python system where there were two (pydrake calls into every Python
    system at every plant step, evaluated or not) and one call per logging
    sample where there were two (docs/benchmarks.md). No state: computed only
    when evaluated (by the logger).

    Preconditions: ``plant`` finalized; point contact (with hydroelastic
    contact the station uses a ContactForceMonitor alone).
    """

    def __init__(self, *, plant, peg_geometry_id, wall_geometry_ids):
        Diagram.__init__(self)
        builder = DiagramBuilder()
        both = builder.AddNamedSystem("force_and_penetration", _PegForceAndPenetration(
            plant=plant, peg_geometry_id=peg_geometry_id, wall_geometry_ids=wall_geometry_ids))
        split = builder.AddNamedSystem("split", Demultiplexer([3, 2]))
        builder.Connect(both.get_output_port(), split.get_input_port())
        builder.ExportInput(both.get_input_port(), "contact_results")
        builder.ExportOutput(split.get_output_port(0), "F_contact_W")
        builder.ExportOutput(split.get_output_port(1), "penetration_m")
        builder.BuildInto(self)


@no_python_witness_functions
class _PegForceAndPenetration(LeafSystem):
    """
    .. pydrake_system::

        name: _PegForceAndPenetration
        input_ports:
        - contact_results
        output_ports:
        - force_and_penetration

    [F_contact_W (3); penetration_m (2)] of :class:`PegContactMonitor`.
    """

    def __init__(self, *, plant, peg_geometry_id, wall_geometry_ids):
        super().__init__()
        body = plant.GetBodyByName(PEG_BODY_NAME)
        self._peg_body = body.index()
        self._peg_collision_ids = set(plant.GetCollisionGeometriesForBody(body))
        self._peg = peg_geometry_id
        self._walls = set(wall_geometry_ids)
        self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("force_and_penetration", 5, self._calc,
                                     prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc(self, context, output):
        results = self.get_input_port(0).Eval(context)
        if results.num_hydroelastic_contacts() > 0:
            output.SetFromVector(np.concatenate([
                total_tool_contact_force(results, self._peg_body, self._peg_collision_ids),
                _results_penetration_m(results, self._peg, self._walls)]))
            return
        output.SetFromVector(_point_force_and_penetration(results, self._peg_body, self._peg,
                                                          self._walls))


def _point_force_and_penetration(results, peg_body, peg_geometry_id, wall_geometry_ids):
    """[total_tool_contact_force (3), _results_penetration_m (2)] of ContactResults
    with point contacts only, in one pass over the pairs: the same operations in
    the same order on Python floats (NumPy's ``total -= f`` is ``total[k] - f[k]``
    per entry, from +0.0), one ``point_pair_contact_info`` per pair instead of two."""
    fx = fy = fz = 0.0
    wall, anything = 0.0, 0.0
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        if info.bodyB_index() == peg_body:
            f0, f1, f2 = info.contact_force().tolist()
            fx, fy, fz = fx - f0, fy - f1, fz - f2
        elif info.bodyA_index() == peg_body:
            f0, f1, f2 = info.contact_force().tolist()
            fx, fy, fz = fx + f0, fy + f1, fz + f2
        pair = info.point_pair()
        id_A, id_B = pair.id_A, pair.id_B
        if peg_geometry_id not in (id_A, id_B):
            continue
        other = id_B if id_A == peg_geometry_id else id_A
        depth = float(pair.depth)
        anything = max(anything, depth)
        if other in wall_geometry_ids:
            wall = max(wall, depth)
    return [fx, fy, fz, wall, anything]


def _vector(value, n, name):
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise DimensionError(f"{name} must have shape ({n},); got {arr.shape} ({value!r})")
    if not np.all(np.isfinite(arr)):
        raise ConfigError("must be finite", field=name, value=arr.tolist())
    return arr


def hole_box_layout(config):
    """The fixture's boxes in the hole frame H: list of (name, X_HB, size (3,)).

    H: origin at the centre of the entrance in the fixture's top face (z = 0), z out
    of the hole. Bore of side s = peg_side + clearance, bottom face at z = -depth.
    Without chamfer the walls ``wall_+x``/``wall_-x`` (``t x (s + 2t) x depth`` at
    x = +-(s + t)/2) and ``wall_+y``/``wall_-y`` (``s x t x depth`` at
    y = +-(s + t)/2) reach the top face. With a chamfer of width w and angle a the
    entrance is cut into the top: the walls stop at z = -h, h = w tan(a); the faces of
    the boxes ``chamfer_<side>`` run from the bore edge (s/2, -h) to (s/2 + w, 0) (for
    +x; the others by symmetry), w thick behind the face and s + 2 w long; the boxes
    ``top_<side>`` fill the top layer z in [-h, 0] outside the funnel (|x| from
    s/2 + w to s/2 + t), so the top face is flat up to the funnel's edge. ``bottom``
    covers the whole footprint. Needs t > w and depth > h.
    """
    prefix = "environment"
    a = checked_positive(config.peg_side_m, f"{prefix}.peg_side_m")
    c = checked_positive(config.clearance_m, f"{prefix}.clearance_m")
    depth = checked_positive(config.hole_depth_m, f"{prefix}.hole_depth_m")
    t = checked_positive(config.wall_thickness_m, f"{prefix}.wall_thickness_m")
    b = checked_positive(config.bottom_thickness_m, f"{prefix}.bottom_thickness_m")
    w = checked_positive(config.chamfer_width_m, f"{prefix}.chamfer_width_m", allow_zero=True)
    s = a + c
    h = 0.0
    if w > 0.0:
        angle_deg = config.chamfer_angle_deg
        if not (np.isfinite(angle_deg) and 0.0 < angle_deg < 90.0):
            raise ConfigError("must be in (0, 90)", field=f"{prefix}.chamfer_angle_deg",
                              value=angle_deg)
        if w >= t:
            raise ConfigError("must be smaller than wall_thickness_m", field=f"{prefix}.chamfer_width_m",
                              value=w, allowed=f"< {t}")
        h = chamfer_height_m(w, angle_deg)
        if h >= depth:
            raise ConfigError("the chamfer is deeper than the hole", field=f"{prefix}.hole_depth_m",
                              value=depth, allowed=f"> {h:g} (chamfer height)")
    wall_height = depth - h
    z_wall = -h - 0.5 * wall_height
    boxes = [
        ("wall_+x", RigidTransform([0.5 * (s + t), 0.0, z_wall]), np.array([t, s + 2 * t, wall_height])),
        ("wall_-x", RigidTransform([-0.5 * (s + t), 0.0, z_wall]), np.array([t, s + 2 * t, wall_height])),
        ("wall_+y", RigidTransform([0.0, 0.5 * (s + t), z_wall]), np.array([s, t, wall_height])),
        ("wall_-y", RigidTransform([0.0, -0.5 * (s + t), z_wall]), np.array([s, t, wall_height])),
        ("bottom", RigidTransform([0.0, 0.0, -depth - 0.5 * b]), np.array([s + 2 * t, s + 2 * t, b])),
    ]
    if w > 0.0:
        phi = np.radians(config.chamfer_angle_deg)
        length = w / np.cos(phi)                # along the slope
        # +x side, in (x, z): slope from (s/2, -h) to (s/2 + w, 0), direction
        # (cos, sin), inner normal n = (-sin, cos); the box lies behind its face.
        mid = np.array([0.5 * s + 0.5 * w, -0.5 * h])
        n_in = np.array([-np.sin(phi), np.cos(phi)])
        centre = mid - 0.5 * w * n_in
        outer = 0.5 * s + w                     # the funnel's edge in the top face
        top_width = 0.5 * s + t - outer
        for name, yaw in (("+x", 0.0), ("+y", 0.5 * np.pi), ("-x", np.pi), ("-y", -0.5 * np.pi)):
            # Box frame for +x: rotated about y by -phi so its x axis is the slope.
            R_side = RotationMatrix.MakeZRotation(yaw)
            R = R_side.multiply(RotationMatrix.MakeYRotation(-phi))
            p = R_side.multiply(np.array([centre[0], 0.0, centre[1]]))
            boxes.append((f"chamfer_{name}", RigidTransform(R, p), np.array([length, s + 2 * w, w])))
            # Top layer outside the funnel: the x sides span the full footprint in y,
            # the y sides fit between them.
            span = s + 2 * t if name.endswith("x") else 2 * outer
            p_top = R_side.multiply(np.array([outer + 0.5 * top_width, 0.0, -0.5 * h]))
            boxes.append((f"top_{name}", RigidTransform(R_side, p_top),
                          np.array([top_width, span, h])))
    return boxes


def _tool_tip_id(plant, scene_graph, body):
    inspector = scene_graph.model_inspector()
    for geometry_id in plant.GetCollisionGeometriesForBody(body):
        name = inspector.GetName(geometry_id)
        if name == TOOL_TIP_GEOMETRY_NAME or name.endswith("::" + TOOL_TIP_GEOMETRY_NAME):
            return geometry_id
    return None


def _point_properties(stiffness, damping, mu):
    props = ProximityProperties()
    # Each side 2 k and half the relaxation time c / k: the pair has k and c
    # (native.py). The Hunt-Crossley dissipation (used by the lagged/similar
    # approximations only) equals c at the force of 1 mm penetration, as for
    # native.AddWall.
    AddContactMaterial(dissipation=damping / (stiffness * 1e-3),
                       point_stiffness=2.0 * stiffness, friction=CoulombFriction(mu, mu),
                       properties=props)
    props.AddProperty("material", "relaxation_time", 0.5 * damping / stiffness)
    return props


def _peg_contact_properties(plant, config, a, mu, prefix):
    """(peg, fixture) proximity properties of the contact model; hydroelastic also
    switches the plant to hydroelastic contact (with point fallback)."""
    if config.contact_model == "point":
        k = checked_positive(config.contact_stiffness_N_per_m, f"{prefix}.contact_stiffness_N_per_m")
        c = checked_positive(config.contact_damping_N_s_per_m, f"{prefix}.contact_damping_N_s_per_m",
                      allow_zero=True)
        peg_props = _point_properties(k, c, mu)
        fixture_props = _point_properties(k, c, mu)
    else:
        modulus = checked_positive(config.peg_hydroelastic_modulus_Pa,
                            f"{prefix}.peg_hydroelastic_modulus_Pa")
        margin = checked_positive(config.hydroelastic_margin_m, f"{prefix}.hydroelastic_margin_m",
                           allow_zero=True)
        if margin >= 0.25 * config.clearance_m:
            raise ConfigError("the hydroelastic margin must stay below a quarter of the "
                              "clearance (it would make the peg touch the walls early)",
                              field=f"{prefix}.hydroelastic_margin_m", value=margin,
                              allowed=f"< {0.25 * config.clearance_m:g}")
        d = checked_positive(config.hunt_crossley_dissipation_s_per_m,
                      f"{prefix}.hunt_crossley_dissipation_s_per_m", allow_zero=True)
        peg_props = ProximityProperties()
        AddCompliantHydroelasticProperties(resolution_hint=0.5 * a, hydroelastic_modulus=modulus,
                                           properties=peg_props)
        fixture_props = ProximityProperties()
        AddRigidHydroelasticProperties(resolution_hint=0.5 * a, properties=fixture_props)
        for props in (peg_props, fixture_props):
            AddContactMaterial(dissipation=d, friction=CoulombFriction(mu, mu), properties=props)
            props.AddProperty("hydroelastic", "margin", margin)
        plant.set_contact_model(ContactModel.kHydroelasticWithFallback)
    return peg_props, fixture_props


def _hole_frames(config, X_WT0, tip_offset, offset, tilt, prefix):
    """(X_WN, X_WH): the nominal entrance frame (``hole_position_m``, or ``gap_m``
    below the peg tip of the initial pose) and the real one (offset, tilted)."""
    if config.hole_position_m is not None:
        X_WN = RigidTransform(_vector(config.hole_position_m, 3, f"{prefix}.hole_position_m"))
    else:
        if X_WT0 is None:
            raise ConfigError("hole_position_m is None, so X_WT0 (the initial TCP pose) is needed",
                              field=f"{prefix}.hole_position_m")
        gap = checked_positive(config.gap_m, f"{prefix}.gap_m")
        p_tip = X_WT0.multiply(np.array([0.0, 0.0, tip_offset]))
        X_WN = RigidTransform(p_tip - np.array([0.0, 0.0, gap]))
    X_NH = RigidTransform([offset[0], offset[1], 0.0]).multiply(
        RigidTransform(RotationMatrix.MakeXRotation(tilt[0]).multiply(
            RotationMatrix.MakeYRotation(tilt[1]))))
    X_WH = X_WN.multiply(X_NH)
    return X_WN, X_WH


def _checked_peg_fields(config, prefix):
    """The peg's own fields, checked: (side, length, mass, tip offset, friction,
    lateral offset, tilt)."""
    if config.contact_model not in CONTACT_MODELS:
        raise ConfigError("unknown contact model", field=f"{prefix}.contact_model",
                          value=config.contact_model, allowed=list(CONTACT_MODELS))
    a = checked_positive(config.peg_side_m, f"{prefix}.peg_side_m")
    length = checked_positive(config.peg_length_m, f"{prefix}.peg_length_m")
    mass = checked_positive(config.peg_mass_kg, f"{prefix}.peg_mass_kg")
    tip_offset = float(config.peg_tip_offset_m)
    if not np.isfinite(tip_offset):
        raise ConfigError("must be finite", field=f"{prefix}.peg_tip_offset_m", value=tip_offset)
    mu = checked_positive(config.friction_coefficient, f"{prefix}.friction_coefficient", allow_zero=True)
    offset = _vector(config.lateral_offset_m, 2, f"{prefix}.lateral_offset_m")
    tilt = _vector(config.tilt_rad, 2, f"{prefix}.tilt_rad")
    return a, length, mass, tip_offset, mu, offset, tilt


def _add_peg(plant, tool, tcp, tcp_frame_name, *, a, length, mass, tip_offset, peg_props):
    """The peg welded to the tool: (model instance, body, collision geometry, tip frame).

    Body frame P at the centre of the tip face, z along the TCP's z (out of the
    tip), the box behind it.
    """
    peg_instance = plant.AddModelInstance("peg")
    M_PPo = SpatialInertia.SolidBoxWithMass(mass, a, a, length).Shift([0.0, 0.0, -0.5 * length])
    peg = plant.AddRigidBody(PEG_BODY_NAME, peg_instance, M_PPo)
    X_GT = tcp.GetFixedPoseInBodyFrame() if tcp.body().index() == tool.index() else None
    if X_GT is None:
        raise ConfigError("the TCP frame must be fixed on the tool body", field="tcp_frame_name",
                          value=tcp_frame_name)
    X_GP = X_GT.multiply(RigidTransform([0.0, 0.0, tip_offset]))
    plant.AddJoint(WeldJoint("peg_weld", tool.body_frame(), peg.body_frame(), X_GP))
    X_PG_box = RigidTransform([0.0, 0.0, -0.5 * length])
    peg_id = plant.RegisterCollisionGeometry(peg, X_PG_box, Box(a, a, length), "peg_collision",
                                             peg_props)
    plant.RegisterVisualGeometry(peg, X_PG_box, Box(a, a, length), "peg_visual",
                                 [0.8, 0.6, 0.2, 1.0])
    tip_frame = plant.AddFrame(FixedOffsetFrame(PEG_TIP_FRAME_NAME, peg.body_frame(),
                                                RigidTransform(), peg_instance))
    return peg_instance, peg, peg_id, tip_frame


def _add_fixture(plant, X_WH, boxes, fixture_props):
    """The hole fixture welded to the world at the real hole frame H:
    (model instance, body, {box name: collision geometry})."""
    fixture_instance = plant.AddModelInstance("hole_fixture")
    fixture = plant.AddRigidBody(FIXTURE_BODY_NAME, fixture_instance,
                                 SpatialInertia.SolidBoxWithMass(_FIXTURE_MASS_KG, 0.05, 0.05, 0.05))
    plant.AddJoint(WeldJoint("hole_fixture_weld", plant.world_frame(), fixture.body_frame(), X_WH))
    ids = {}
    for name, X_HB, size in boxes:
        ids[name] = plant.RegisterCollisionGeometry(fixture, X_HB, Box(*size),
                                                    f"fixture_{name}", fixture_props)
        plant.RegisterVisualGeometry(fixture, X_HB, Box(*size), f"fixture_{name}_visual",
                                     [0.5, 0.55, 0.6, 0.6])
    return fixture_instance, fixture, ids


def AddPegInHole(*, plant: "MultibodyPlant", scene_graph: "SceneGraph", config: "PegInHole",
                 X_WT0: "Optional[RigidTransform]" = None,
                 tool_body_name: "str" = GRIPPER_BODY_NAME,
                 tcp_frame_name: "str" = TCP_FRAME_NAME):
    """Adds the peg (welded to the tool body) and the hole fixture; before Finalize.

    Parameters
    ----------
    plant : MultibodyPlant, not finalized, with the arm (body ``tool_body_name``
        and frame ``tcp_frame_name``).
    scene_graph : SceneGraph of the plant (the tool tip's proximity role is removed).
    config : PegInHole
    X_WT0 : RigidTransform, optional
        Initial TCP pose; needed when ``hole_position_m`` is None (the nominal
        entrance is then ``gap_m`` below the peg tip, hole axis = W z).

    Returns
    -------
    PegInHoleEnvironment
    """
    if not isinstance(config, PegInHole):
        raise ConfigError("expected a PegInHole config", field="environment",
                          value=type(config).__name__)
    if plant.is_finalized():
        raise ConfigError("environments must be added before plant.Finalize()", field="plant")
    if scene_graph is None:
        raise ConfigError("scene_graph is required (the tool tip's proximity role is removed)",
                          field="scene_graph")
    prefix = "environment"
    a, length, mass, tip_offset, mu, offset, tilt = _checked_peg_fields(config, prefix)
    boxes = hole_box_layout(config)   # validates the fixture's sizes
    peg_props, fixture_props = _peg_contact_properties(plant, config, a, mu, prefix)

    if not plant.HasBodyNamed(tool_body_name):
        raise ConfigError(f"the plant has no tool body named '{tool_body_name}'",
                          field="tool_body_name", value=tool_body_name)
    tool = plant.GetBodyByName(tool_body_name)
    tcp = plant.GetFrameByName(tcp_frame_name)
    tip_id = _tool_tip_id(plant, scene_graph, tool)
    if tip_id is not None:
        scene_graph.RemoveRole(plant.get_source_id(), tip_id, Role.kProximity)

    peg_instance, peg, peg_id, tip_frame = _add_peg(
        plant, tool, tcp, tcp_frame_name, a=a, length=length, mass=mass, tip_offset=tip_offset,
        peg_props=peg_props)

    # Nominal hole frame N and the real one H.
    X_WN, X_WH = _hole_frames(config, X_WT0, tip_offset, offset, tilt, prefix)
    fixture_instance, fixture, ids = _add_fixture(plant, X_WH, boxes, fixture_props)
    return PegInHoleEnvironment(
        peg_body=peg, fixture_body=fixture, peg_instance=peg_instance,
        fixture_instance=fixture_instance, peg_geometry_id=peg_id, fixture_geometry_ids=ids,
        peg_tip_frame=tip_frame, X_WN=X_WN, X_WH=X_WH, bore_side_m=a + config.clearance_m,
        clearance_m=float(config.clearance_m), hole_depth_m=float(config.hole_depth_m),
        contact_model=config.contact_model)
