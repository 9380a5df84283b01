"""Where the classical scheme is unstable in free motion and the modified one is not.

Facts shown here (and tested in tests/test_analysis_instability.py):

* Equal gains cannot do it. With J of full row rank, G = J^+ S_perp J is an
  oblique projector: G^2 = J^+ S_perp (J J^+) S_perp J = G, and its nonzero
  eigenvalues are those of S_perp J J^+ = S_perp, i.e. all 1. With
  K_P = k I and T_VR = t I the error dynamics ``t e'' + e' + k G e = 0``
  split along the eigenvectors of G into ``t s^2 + s + k mu = 0`` with
  mu in {0, 1}: never an eigenvalue in the open right half plane, for any
  posture and selection (``classical_selection_spectrum``).
* Unequal gains can: the joint weights K_P,i / T_VR,i tilt the oblique
  projector and the loop gain along the position-controlled directions
  turns negative at some postures (``search_instability`` counts how often).
* The modified scheme never is unstable (G symmetric PSD, see
  ``hybrid_systems.analysis.linearization``).
* Elbow up / elbow down (the paper's footnote 1): reflecting a planar arm
  about the line from its base to its tip maps one onto the other with the
  same tip. When that line is a coordinate axis the reflection maps S_perp to
  itself and both postures have the *same* spectrum; otherwise unstable
  elbow-down / stable elbow-up pairs exist, and so do the opposite ones
  (``mirror_planar_posture``, ``planar_elbow_cases``).
"""

from dataclasses import dataclass, field
import itertools

import numpy as np

from hybrid_systems.analysis.kinematics import (
    DIRECTION_NAMES,
    PLANAR_DIRECTION_NAMES,
    planar_forward,
    planar_jacobian,
    select_rows,
    tcp_jacobian,
)
from hybrid_systems.analysis.linearization import (
    free_motion_eigenvalues,
    joint_space_selection,
    max_real_part,
    selection_vector,
)
from hybrid_systems.errors import ConfigError

__all__ = [
    "InstabilityCase",
    "classical_selection_spectrum",
    "mirror_planar_posture",
    "elbow_is_up",
    "search_instability",
    "planar_elbow_cases",
    "yumi_instability_cases",
    "instability_cases",
    "PLANAR_LINK_LENGTHS_M",
    "SearchResult",
    "YUMI_VARIED_TIME_CONSTANTS_S",
    "PLANAR_TIME_CONSTANTS_S",
]

#: Link lengths of the planar 3-link arm of the footnote case, m.
PLANAR_LINK_LENGTHS_M = (0.4, 0.3, 0.2)


@dataclass(frozen=True)
class InstabilityCase:
    """A posture, selection and gain set; its eigenvalues are computed on demand.

    ``posture_rad`` is data (found once by ``search_instability`` with the
    seed in ``found_by``); every stability figure is recomputed from it.
    """

    name: str
    # "planar3" (link lengths in link_lengths_m) or "yumi_right" (the YuMi right arm).
    arm: str
    posture_rad: tuple
    task_directions: tuple
    force_directions: tuple
    # K_P, 1/s, one per joint.
    position_gain_per_s: tuple
    # T_VR, s, one per joint.
    time_constants_s: tuple
    link_lengths_m: tuple = ()
    found_by: str = ""
    note: str = ""

    def jacobian(self):
        """Task Jacobian at the posture (rows = task_directions)."""
        q = np.asarray(self.posture_rad, dtype=float)
        if self.arm == "planar3":
            return select_rows(planar_jacobian(q, self.link_lengths_m), self.task_directions,
                               PLANAR_DIRECTION_NAMES)
        return select_rows(tcp_jacobian(q), self.task_directions, DIRECTION_NAMES)

    @property
    def selection(self):
        return selection_vector(self.force_directions, self.task_directions)

    def eigenvalues(self, variant):
        """Reduced free-motion eigenvalues (eq. 8 or 13 without structural zeros)."""
        return free_motion_eigenvalues(self.jacobian(), self.selection, self.position_gain_per_s,
                                       self.time_constants_s, variant)

    def max_real_part(self, variant):
        return float(self.eigenvalues(variant).real.max())

    def to_dict(self):
        """Plain data for a scenario: posture, directions, gains and both spectra' abscissae."""
        return {
            "name": self.name,
            "arm": self.arm,
            "initial_joint_positions_rad": list(self.posture_rad),
            "task_directions": list(self.task_directions),
            "force_directions": list(self.force_directions),
            "position_gain_per_s": list(self.position_gain_per_s),
            "time_constants_s": list(self.time_constants_s),
            "link_lengths_m": list(self.link_lengths_m),
            "classical_max_real_part": self.max_real_part("classical"),
            "modified_max_real_part": self.max_real_part("modified"),
            "found_by": self.found_by,
            "note": self.note,
        }


def classical_selection_spectrum(J, selection):
    """Eigenvalues of J^+ S_perp J, shape (..., n): 0 or 1 for J of full row rank."""
    return np.linalg.eigvals(joint_space_selection(J, selection, "classical"))


def mirror_planar_posture(q, lengths):
    """The planar posture reflected about the base-to-tip line (same tip, other elbow).

    For a reflection about the line at angle theta through the base, absolute
    link angles phi map to 2 theta - phi, so q_1 -> 2 theta - q_1 and the
    relative angles change sign.
    """
    q = np.asarray(q, dtype=float)
    tip = planar_forward(q, lengths)
    theta = np.arctan2(tip[..., 1], tip[..., 0])
    mirrored = -q
    mirrored[..., 0] = 2.0 * theta - q[..., 0]
    return mirrored


def elbow_is_up(q, lengths):
    """True where the first joint after the base lies left of (above) the base-to-tip line."""
    q = np.asarray(q, dtype=float)
    tip = planar_forward(q, lengths)
    elbow = lengths[0] * np.stack([np.cos(q[..., 0]), np.sin(q[..., 0])], axis=-1)
    return tip[..., 0] * elbow[..., 1] - tip[..., 1] * elbow[..., 0] > 0


@dataclass
class SearchResult:
    """Outcome of ``search_instability``: counts per selection and gain set, and the cases."""

    postures: int
    min_singular_value: float
    # {(gain set name, force directions): (classical unstable count, modified unstable count, postures counted)}
    counts: dict = field(default_factory=dict)
    # Best case (largest classical abscissa) per gain set, as InstabilityCase.
    best: dict = field(default_factory=dict)

    def fraction(self, gain_set):
        rows = [v for (g, _), v in self.counts.items() if g == gain_set]
        total = sum(r[2] for r in rows)
        return sum(r[0] for r in rows) / total if total else float("nan")

    def modified_unstable(self):
        return sum(v[1] for v in self.counts.values())


def search_instability(*, arm, gain_sets, postures, task_directions, selections=None,
                       min_singular_value=0.05, joint_margin_rad=None, joint_limits_rad=None,
                       link_lengths_m=PLANAR_LINK_LENGTHS_M, tolerance=1e-9, found_by="",
                       arm_name=None):
    """Counts classical/modified instabilities over postures x selections x gain sets.

    Parameters
    ----------
    arm : "planar3", "yumi_right" (the hand-written kinematics), or the
        plant kinematics of any serial arm (an ``analysis.plant_kinematics.
        PlantKinematics``, e.g. ``robots.robot_kinematics(robot)``; the cases
        are then named after ``arm_name``)
    gain_sets : dict name -> (position_gain_per_s (n,), time_constants_s (n,))
        Each must satisfy Sigma = I - K_P T_VR >= 0 (eq. 19), else ConfigError.
    postures : ndarray (N, n)
    selections : list of tuples of force directions, or None for every
        selection with at least one force and one position direction.
    min_singular_value : float
        Postures whose task Jacobian has a smaller singular value are skipped
        (instability near a singularity is not the phenomenon of interest).
    joint_margin_rad, joint_limits_rad : optional
        Skip postures closer than the margin to a limit ((n,), (n,)) pair.

    Returns
    -------
    SearchResult
    """
    postures = np.asarray(postures, dtype=float)
    if arm == "planar3":
        J = select_rows(planar_jacobian(postures, link_lengths_m), task_directions,
                        PLANAR_DIRECTION_NAMES)
    elif arm == "yumi_right":
        J = select_rows(tcp_jacobian(postures), task_directions, DIRECTION_NAMES)
    elif hasattr(arm, "tcp_jacobian"):
        J = select_rows(arm.tcp_jacobian(postures), task_directions, DIRECTION_NAMES)
        if joint_limits_rad is None and joint_margin_rad is not None:
            joint_limits_rad = (arm.position_lower_rad, arm.position_upper_rad)
        arm = arm_name or "serial_arm"
    else:
        raise ConfigError("unknown arm", field="arm", value=arm,
                          allowed=["planar3", "yumi_right", "a PlantKinematics"])
    keep = np.linalg.svd(J, compute_uv=False)[:, -1] >= min_singular_value
    if joint_margin_rad is not None:
        lo, hi = (np.asarray(a, dtype=float) for a in joint_limits_rad)
        keep &= np.all((postures > lo + joint_margin_rad) & (postures < hi - joint_margin_rad), axis=1)
    J, postures = J[keep], postures[keep]
    if selections is None:
        m = len(task_directions)
        selections = [tuple(d for d, b in zip(task_directions, bits) if b)
                      for bits in itertools.product((0, 1), repeat=m) if 0 < sum(bits) < m]
    result = SearchResult(postures=int(keep.sum()), min_singular_value=min_singular_value)
    for gain_name, (k_p, t_vr) in gain_sets.items():
        k_p, t_vr = np.asarray(k_p, dtype=float), np.asarray(t_vr, dtype=float)
        if np.any(k_p * t_vr > 1.0):
            raise ConfigError("Sigma = I - K_P T_VR must be >= 0 (eq. 19)",
                              field=f"gain_sets.{gain_name}", value=(k_p * t_vr).tolist())
        best_value, best_case = -np.inf, None
        for force in selections:
            s = selection_vector(force, task_directions)
            classical = max_real_part(J, s, k_p, t_vr, "classical")
            modified = max_real_part(J, s, k_p, t_vr, "modified")
            unstable = classical > tolerance
            result.counts[(gain_name, tuple(force))] = (
                int(unstable.sum()), int((modified > tolerance).sum()), int(classical.size))
            if classical.size and classical.max() > best_value:
                i = int(np.argmax(classical))
                best_value = classical[i]
                best_case = InstabilityCase(
                    name=f"{arm}_instability_{gain_name}", arm=arm,
                    posture_rad=tuple(float(v) for v in np.round(postures[i], 4)),
                    task_directions=tuple(task_directions), force_directions=tuple(force),
                    position_gain_per_s=tuple(float(v) for v in k_p),
                    time_constants_s=tuple(float(v) for v in t_vr),
                    link_lengths_m=tuple(link_lengths_m) if arm == "planar3" else (),
                    found_by=found_by)
        if best_value > tolerance:
            result.best[gain_name] = best_case
    return result


#: Joint time constants of the "critical per joint" gain set on the YuMi arm
#: (bigger, slower joints near the base), s; K_P = T_VR^-1 / 4 joint by joint.
YUMI_VARIED_TIME_CONSTANTS_S = (0.04, 0.04, 0.03, 0.03, 0.02, 0.02, 0.02)
#: Planar arm: joint time constants, s; K_P = T_VR^-1 / 4 joint by joint.
PLANAR_TIME_CONSTANTS_S = (0.05, 0.03, 0.02)


def _critical(time_constants):
    return tuple(1.0 / (4.0 * t) for t in time_constants)


def planar_elbow_cases():
    """The footnote pair: the planar 3-link arm elbow down (classical unstable) and mirrored up.

    Both have the same tip, the same selection (force in x, position in y) and
    the same per-joint critically tuned gains K_P,i = 1 / (4 T_VR,i). The
    elbow-down posture was found by ``search_instability`` (seed 11, 40,000
    uniform postures, smallest singular value of J >= 0.1, 30 unstable).
    Returns (elbow_down_case, elbow_up_case).
    """
    down = InstabilityCase(
        name="planar3_instability_elbow_down", arm="planar3",
        posture_rad=(0.4858, 0.3482, 0.2349), task_directions=PLANAR_DIRECTION_NAMES,
        force_directions=("x",), position_gain_per_s=_critical(PLANAR_TIME_CONSTANTS_S),
        time_constants_s=PLANAR_TIME_CONSTANTS_S, link_lengths_m=PLANAR_LINK_LENGTHS_M,
        found_by="search_instability(seed=11, N=40000, min_singular_value=0.1)",
        note="classical unstable elbow down; the mirrored elbow-up posture is stable")
    mirrored = mirror_planar_posture(np.array(down.posture_rad), np.array(PLANAR_LINK_LENGTHS_M))
    up = InstabilityCase(
        name="planar3_stable_elbow_up", arm="planar3",
        posture_rad=tuple(float(v) for v in mirrored), task_directions=PLANAR_DIRECTION_NAMES,
        force_directions=("x",), position_gain_per_s=down.position_gain_per_s,
        time_constants_s=down.time_constants_s, link_lengths_m=PLANAR_LINK_LENGTHS_M,
        found_by="mirror_planar_posture(planar3_instability_elbow_down)",
        note="same tip, elbow mirrored: classical stable")
    return down, up


def yumi_instability_cases():
    """YuMi right-arm postures where the classical scheme is unstable with the paper's S = z.

    Found by ``search_instability`` over 10,000 uniform postures inside the
    joint limits (seed 7, 0.3 rad margin, smallest singular value of the
    6 x 7 Jacobian >= 0.03), all 62 mixed selections and four gain sets.
    With equal gains none was unstable; with these gain sets about 0.6 %
    ("critical per joint") and 1.0 % ("varied K_P, equal T_VR") of the
    (posture, selection) pairs were. The cases hold with the controller
    sampled at Ts = 0.04 s as well (``sampled_spectral_radius`` > 1).
    """
    directions = DIRECTION_NAMES
    return (
        InstabilityCase(
            name="yumi_right_instability_z_critical_per_joint", arm="yumi_right",
            posture_rad=(-2.0054, 0.2461, 2.3305, 0.5725, -2.1041, 0.0034, 0.668),
            task_directions=directions, force_directions=("z",),
            position_gain_per_s=_critical(YUMI_VARIED_TIME_CONSTANTS_S),
            time_constants_s=YUMI_VARIED_TIME_CONSTANTS_S,
            found_by="search_instability(seed=7, N=10000, min_singular_value=0.03, margin 0.3 rad)",
            note="K_P,i = 1/(4 T_VR,i) with slower base joints"),
        InstabilityCase(
            name="yumi_right_instability_z_varied_position_gains", arm="yumi_right",
            posture_rad=(0.61, -0.179, -2.508, 0.0509, -3.8121, 0.0814, -0.8538),
            task_directions=directions, force_directions=("z",),
            position_gain_per_s=(8.33, 8.33, 6.0, 6.0, 4.0, 4.0, 4.0),
            time_constants_s=(0.03,) * 7,
            found_by="search_instability(seed=7, N=10000, min_singular_value=0.03, margin 0.3 rad)",
            note="equal T_VR, wrist gains lower than the base gains"),
    )


def instability_cases():
    """Every shipped case whose classical scheme is unstable (planar footnote case first)."""
    return (planar_elbow_cases()[0],) + yumi_instability_cases()
