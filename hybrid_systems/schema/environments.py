"""Schema of what the tool touches: the guided spring, walls, FMU environments,
the peg-in-hole fixture, and the assembly task with its metrics.

Every field carries its meaning, unit and default in the comment above it
(re-exported by ``hybrid_systems.config``).
"""

from dataclasses import dataclass, field
import math
from typing import Optional, Union

__all__ = [
    "GuidedSpring",
    "Wall",
    "FmuParameter",
    "FmuEnvironment",
    "NoEnvironment",
    "PEG_CONTACT_MODELS",
    "PegInHole",
    "chamfer_height_m",
    "EnvironmentConfig",
    "AssemblyTask",
    "AssemblyMetricsConfig",
    "COUPLING_CHECKS",
]

#: Allowed values of ``environment.coupling_check`` (FMU environments).
COUPLING_CHECKS = ("refuse", "warn")

# --------------------------------------------------------------------------
# Environments


@dataclass
class GuidedSpring:
    """The paper's environment: a plate on a vertical prismatic guide, held by a spring.

    Native Drake model: plate body, PrismaticJoint along W z, PrismaticSpring
    and joint damping, compliant point contact with the tool tip.
    """

    # Spring stiffness K_e, N/m (> 0).
    stiffness_N_per_m: float = 1000.0
    # Mass of the plate, kg (> 0).
    plate_mass_kg: float = 0.1
    # Viscous damping of the guide, N s/m (>= 0).
    guide_damping_N_s_per_m: float = 0.5
    # Travel of the plate below its rest position, m (> 0).
    travel_m: float = 0.03
    # Centre of the plate's top surface at rest, W, m. None: under the TCP of
    # the initial posture, ``gap_m`` below it.
    surface_position_m: Optional[list[float]] = None
    # Gap between the TCP and the plate at the start, m (used when
    # surface_position_m is None; > 0).
    gap_m: float = 0.005
    # Plate size (x, y, thickness), m.
    plate_size_m: list[float] = field(default_factory=lambda: [0.08, 0.08, 0.01])
    # Compliant contact stiffness between tool tip and plate, N/m (> 0).
    contact_stiffness_N_per_m: float = 1.0e5
    # Linear (Kelvin-Voigt) damping of the contact, N s/m (>= 0): the same
    # law as the GuidedSpring FMU's contact_damping. SAP uses it as the
    # relaxation time c / k; other approximations get the Hunt-Crossley
    # dissipation that equals it at the spring's mid-travel force. Default:
    # a damping ratio of 0.5 for the plate on the contact stiffness (a
    # rubber-padded fingertip), 2 * 0.5 * sqrt(1e5 N/m * 0.1 kg).
    contact_damping_N_s_per_m: float = 100.0
    # Coulomb friction coefficient of the tool tip on the plate (>= 0).
    # Default 0: the environment FMUs are one-dimensional, so native and FMU
    # runs are the same physics only without friction (docs/experiment.md
    # shows what friction adds).
    friction_coefficient: float = 0.0


@dataclass
class Wall:
    """A fixed wall (box) the tool can touch: stiff or soft by its contact stiffness."""

    # Centre of the wall's contact face, W, m. None: under the TCP, gap_m below.
    surface_position_m: Optional[list[float]] = None
    # Gap between the TCP and the wall at the start, m (> 0).
    gap_m: float = 0.005
    # Outward unit normal of the contact face, W.
    normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Size of the wall box (along the face, along the face, thickness), m.
    size_m: list[float] = field(default_factory=lambda: [0.2, 0.2, 0.02])
    # Contact stiffness, N/m (> 0): 1e4 soft, 1e6 stiff.
    contact_stiffness_N_per_m: float = 1.0e5
    # Linear (Kelvin-Voigt) damping of the contact, N s/m (>= 0), as the
    # SpringDamperWall FMU's damping.
    contact_damping_N_s_per_m: float = 20.0
    # Coulomb friction coefficient of the tool tip on the wall (>= 0).
    friction_coefficient: float = 0.3


@dataclass
class FmuParameter:
    """A value for an FMU parameter, with the unit it is given in."""

    # Variable name in the FMU's modelDescription.
    name: str = ""
    # Value, in ``unit``.
    value: float = 0.0
    # Unit name; must equal the variable's unit in the modelDescription.
    # Empty: not checked.
    unit: str = ""


@dataclass
class FmuEnvironment:
    """An environment FMU (FMI 2.0 or 3.0 Co-Simulation), ours or a vendor's.

    The TCP's position and velocity along ``axis`` (a unit vector of W), minus
    ``offset_m``, times ``sign``, feed the FMU inputs; the FMU's force output
    is applied at the TCP along -sign * axis (the environment pushes back).
    """

    # FMU archive; a relative path is taken from the scenario file's folder,
    # then from the current folder; ``fmus/<Model>_fmi<2|3>.fmu`` names one of
    # our own FMUs, built on first use into the per-user cache (docs/fmus.md).
    fmu_path: str = "fmus/GuidedSpring_fmi2.fmu"
    # Unit axis in W along which the tool's motion is measured.
    axis: list[float] = field(default_factory=lambda: [0.0, 0.0, -1.0])
    # Sign applied to the coordinate (+1 or -1).
    sign: float = 1.0
    # Coordinate along ``axis`` that maps to FMU position 0, m. None: the
    # coordinate of the initial TCP plus gap_m (the contact surface).
    offset_m: Optional[float] = None
    # Gap between the TCP and the environment at the start, m.
    gap_m: float = 0.005
    # FMU input that receives the tool position.
    position_input: str = "tool_position"
    # FMU input that receives the tool velocity ("" for none).
    velocity_input: str = "tool_velocity"
    # FMU output that gives the contact force, N.
    force_output: str = "contact_force"
    # Parameters set before initialization.
    parameters: list[FmuParameter] = field(default_factory=list)
    # Names of the FMU parameters that make up the environment's stiffness
    # along ``axis``, combined in series (our GuidedSpring FMU:
    # [spring_stiffness, contact_stiffness]). Their values come from
    # ``parameters`` when set there, else from the FMU's model description.
    # None: our own FMUs declare theirs by model name; a vendor FMU then
    # declares none, and a gain design needs
    # ``gain_design.stiffness_estimate_N_per_m`` (the stiffness is never guessed).
    stiffness_parameters: Optional[list[str]] = None
    # Names of the FMU parameters that damp the contact facing the tool,
    # N s/m, summed (our GuidedSpring FMU: [contact_damping]); with
    # ``stiffness_parameters`` they feed the coupling check before a run
    # (docs/environments.md). None: our own FMUs declare theirs by model name.
    damping_parameters: Optional[list[str]] = None
    # Communication step, s: an integer multiple (>= 1) of the plant step.
    # None: the plant step.
    communication_step_s: Optional[float] = None
    # What validation does when the explicit coupling is predicted unstable
    # (docs/environments.md): "refuse" (exit 2, with the numbers) or "warn"
    # (run anyway; the health checks then judge the run). The CLI's
    # --allow-unstable-coupling sets "warn".
    coupling_check: str = "refuse"


@dataclass
class NoEnvironment:
    """Free motion: nothing to touch."""


#: Contact models of the PegInHole environment.
PEG_CONTACT_MODELS = ("point", "hydroelastic")


@dataclass
class PegInHole:
    """A square peg on the gripper and a square hole in a fixture (box primitives)."""

    # Side of the square peg, m (> 0).
    peg_side_m: float = 0.010
    # Length of the peg along the tool axis, m (> 0).
    peg_length_m: float = 0.040
    # Mass of the peg, kg (> 0); uniform box inertia.
    peg_mass_kg: float = 0.02
    # Distance of the peg's tip face beyond the TCP along the TCP's z axis, m
    # (0: the tip face centre is the TCP; > 0: the tip is further out).
    peg_tip_offset_m: float = 0.0
    # Diametral clearance: bore side minus peg side, m (> 0; 0.1-0.5 mm
    # typical). Per side, when centred: clearance_m / 2.
    clearance_m: float = 0.0003
    # Depth of the hole from the fixture's top face (the entrance, chamfer
    # included) to the bottom, m (> the chamfer height).
    hole_depth_m: float = 0.020
    # Thickness of the four walls, m (> 0; > chamfer_width_m).
    wall_thickness_m: float = 0.010
    # Thickness of the bottom plate, m (> 0).
    bottom_thickness_m: float = 0.005
    # Horizontal width of the chamfer at the entrance, m (>= 0; 0: none).
    chamfer_width_m: float = 0.0
    # Angle of the chamfer's faces above the horizontal, deg (in (0, 90)).
    chamfer_angle_deg: float = 45.0
    # Nominal centre of the hole's entrance, W, m. None: on the peg axis,
    # gap_m below the peg tip of the initial pose (the hole axis along W z).
    hole_position_m: Optional[list[float]] = None
    # Gap between the peg tip and the nominal entrance at the start, m (> 0;
    # used when hole_position_m is None; measured to the chamfer top if any
    # only through hole_position_m).
    gap_m: float = 0.005
    # Fixture position error: offset of the real hole from the nominal in W
    # x and y, m.
    lateral_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # Fixture tilt error about W x and y through the nominal entrance, rad.
    tilt_rad: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # "point" (compliant point contact) or "hydroelastic" (compliant peg,
    # rigid fixture).
    contact_model: str = "point"
    # Point contact: stiffness of the peg-fixture pair, N/m (> 0). Default:
    # a gripped peg (finger compliance in series with the contact), 50 um at
    # 5 N. The force controllers' gains must be designed for it
    # (docs/compliance_controllers.md, docs/assembly.md).
    contact_stiffness_N_per_m: float = 1.0e5
    # Point contact: linear damping of the pair, N s/m (>= 0). Default: a
    # damping ratio of about 0.5 for 0.3 kg (gripper and peg) on 1e5 N/m.
    contact_damping_N_s_per_m: float = 60.0
    # Coulomb friction coefficient peg on fixture (static = dynamic, >= 0).
    friction_coefficient: float = 0.2
    # Hydroelastic: modulus of the compliant peg, Pa (> 0). A face of area A
    # pressed flat sees about E A / (a / 2) (the box's pressure field rises
    # from 0 at the surface to E at its centre, a / 2 inside): the default
    # gives about 1e5 N/m on the tip face, the point contact's default.
    peg_hydroelastic_modulus_Pa: float = 5.0e6
    # Hydroelastic: margin of both geometries, m (>= 0); Drake suggests about
    # 1e-5 at a 1 ms step; keep it well below clearance_m / 2.
    hydroelastic_margin_m: float = 1.0e-5
    # Hydroelastic: Hunt-Crossley dissipation, s/m (>= 0).
    hunt_crossley_dissipation_s_per_m: float = 5.0


def chamfer_height_m(width_m, angle_deg):
    """Height of a PegInHole's entrance funnel, m: ``w tan(angle)`` (0 without a
    chamfer). The bore's walls begin this far below the fixture's top face."""
    return float(width_m * math.tan(math.radians(angle_deg))) if width_m > 0.0 else 0.0


EnvironmentConfig = Union[GuidedSpring, Wall, FmuEnvironment, NoEnvironment, PegInHole]


# --------------------------------------------------------------------------
# Assembly task and its metrics (docs/assembly.md; the sequencer is
# control/assembly_task.py, the metrics assembly_metrics.py)


@dataclass
class AssemblyTask:
    """The peg-in-hole reference sequence (phases in the module docstring)."""

    # Period of the task's state update, s (> 0); use the controller's Ts.
    period_s: float = 0.004
    # Height of the approach point above the nominal entrance, m (> 0).
    approach_height_m: float = 0.003
    # Speed of the move to the approach point, m/s (> 0).
    approach_speed_m_per_s: float = 0.02
    # Speed of the descent along the hole axis from the approach point until
    # contact, m/s (> 0).
    descent_speed_m_per_s: float = 0.005
    # |axial force| that counts as contact, N (> 0).
    contact_threshold_N: float = 1.0
    # Desired axial force while in contact and inserting, N (> 0): the tool
    # pushes with it into the hole (f_d,z = -insertion_force_N).
    insertion_force_N: float = 5.0
    # Directions force-controlled with f_d = 0 (compliant) during contact and
    # insertion, from DIRECTION_NAMES except "z" (which carries the
    # insertion force).
    compliant_directions: list[str] = field(default_factory=lambda: ["x", "y"])
    # Depth below the nominal entrance at which the peg counts as entered, m (> 0).
    entry_depth_m: float = 0.001
    # Depth below the nominal entrance at which the task is done, m (> entry).
    target_depth_m: float = 0.015
    # Jamming: less depth progress than this over jam_window_s, m (> 0).
    jam_progress_m: float = 0.0002
    # Jamming: the window of the progress test, s (> 0).
    jam_window_s: float = 1.0
    # Time in contact without entering after which the hole counts as missed, s (> 0).
    contact_timeout_s: float = 2.0
    # Spiral search: time in contact without entering after which it starts,
    # s (> 0). None: direct insertion only (no search).
    spiral_after_s: Optional[float] = None
    # Spiral search: radial growth per turn, m (> 0); keep it below the
    # chamfer width plus half the clearance (the reach of the guidance).
    spiral_pitch_m: float = 0.001
    # Spiral search: speed along the spiral, m/s (> 0).
    spiral_speed_m_per_s: float = 0.005
    # Spiral search: radius at which the search gives up (missed), m (> 0).
    spiral_max_radius_m: float = 0.004
    # Spiral search: a drop of the tip by this much below the depth at contact
    # ends the search (the peg is over the hole): on to INSERT, m (> 0).
    spiral_drop_m: float = 0.0003
    # Largest allowed |force| (any direction) while in contact, N (> 0).
    max_force_N: float = 30.0
    # Time limit of the whole task, s (> 0).
    time_limit_s: float = 10.0


@dataclass
class AssemblyMetricsConfig:
    """Criteria of success and jamming."""

    # Depth that counts as inserted, m (> 0).
    target_depth_m: float = 0.015
    # Time limit for reaching it, s from the start of the run (> 0).
    time_limit_s: float = 10.0
    # Largest allowed ground-truth contact force magnitude, N (> 0).
    max_force_N: float = 30.0
    # Contact force magnitude that counts as contact, N (> 0).
    contact_threshold_N: float = 0.5
    # Window after first contact in which the peak is the impact force, s (> 0).
    impact_window_s: float = 0.1
    # Jamming: less depth progress than jam_progress_m over jam_window_s ...
    jam_window_s: float = 1.0
    # ... m (> 0) ...
    jam_progress_m: float = 0.0002
    # ... while the axial force at the window's end is at least this and not
    # lower than at its start ("rising with no progress"), N (> 0).
    jam_force_N: float = 2.0
    # The tip counts as in the bore while its centre is within clearance_m / 2
    # plus this of the REAL bore's axis, m (>= 0): the compliant contact lets
    # the peg sink into a wall (10 N on the default 1e5 N/m: 0.1 mm).
    lateral_tolerance_m: float = 1.0e-4
    # The tip counts as at the target depth from target_depth_m minus this,
    # m (>= 0): the task stops at its NOMINAL depth, which a tilted fixture
    # puts up to (1 - cos tilt) depth + offset sin tilt away from the real one
    # (12.5 um + 25 um at 0.05 rad over 10 mm, 0.5 mm across).
    depth_tolerance_m: float = 5.0e-5
    # A run that never touched the fixture (no contact force above
    # contact_threshold_N) is not a success: nothing in its contact history
    # shows an insertion. false: judge the geometry alone.
    require_contact: bool = True
