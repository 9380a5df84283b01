"""The 10,000-posture eigenvalue map with the Jacobians read from the plant.

    PYTHONPATH=. python3 benchmarks/bench_plant_kinematics.py [--postures N] [--repeat R]

Builds the map of ``hybrid_systems.analysis.linearization.scan_postures``
(largest real part of the reduced spectrum of eqs. (8) and (13), both
variants, S = z, K_P = 8.33 1/s, T_VR = 0.03 s) for N uniform YuMi postures
inside the limits, once with ``PlantKinematics`` (read from the plant) and
once with today's hand-written ``analysis.kinematics.tcp_jacobian``, in the
same run, alternating; prints the best times, their ratio, and the Panda's
map time with its plant kinematics. Target: the plant path within 2 s.
"""

import argparse
import time

import numpy as np

from hybrid_systems.analysis import kinematics as hand
from hybrid_systems.analysis.linearization import scan_postures, selection_vector
from hybrid_systems.analysis.plant_kinematics import plant_kinematics
from hybrid_systems.serial_arm import franka_panda_config, yumi_right_arm_config

TASK = ["rx", "ry", "rz", "x", "y", "z"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--postures", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    s = selection_vector(["z"], TASK)
    K, T = np.full(7, 1 / 0.12), np.full(7, 0.03)
    yumi, _ = plant_kinematics(yumi_right_arm_config())
    panda, _ = plant_kinematics(franka_panda_config())
    q_y = yumi.random_postures(args.postures, seed=0)
    q_p = panda.random_postures(args.postures, seed=0)
    times = {"plant": [], "hand": [], "panda": [], "kin_plant": [], "kin_hand": []}
    for _ in range(args.repeat):
        r_plant = scan_postures(yumi.tcp_jacobian, q_y, s, K, T)
        times["plant"].append(r_plant["elapsed_s"])
        r_hand = scan_postures(hand.tcp_jacobian, q_y, s, K, T)
        times["hand"].append(r_hand["elapsed_s"])
        times["panda"].append(scan_postures(panda.tcp_jacobian, q_p, s, K, T)["elapsed_s"])
        t0 = time.perf_counter()
        yumi.tcp_jacobian(q_y)
        times["kin_plant"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        hand.tcp_jacobian(q_y)
        times["kin_hand"].append(time.perf_counter() - t0)
    # The Jacobians agree to rounding (4e-16). The maps agree less well: with
    # 4 K_P T_VR = 1 the joint modes are a *defective* double pole at -1/(2 T_VR),
    # which an O(1e-16) change of J moves by O(sqrt(1e-16) / conditioning), up to
    # 1e-2 1/s at the few near-singular samples. That is eigvals' sensitivity,
    # not a kinematic difference.
    jac_diff = float(np.abs(yumi.tcp_jacobian(q_y) - hand.tcp_jacobian(q_y)).max())
    assert jac_diff < 1e-12, f"the Jacobians differ by {jac_diff}"
    diff = max(float(np.abs(r_plant[v] - r_hand[v]).max()) for v in ("classical", "modified"))
    best = {k: min(v) for k, v in times.items()}
    print(f"{args.postures} postures, both variants, best of {args.repeat}:")
    print(f"  YuMi map, plant kinematics : {best['plant']:.3f} s (target <= 2 s: "
          f"{'met' if best['plant'] <= 2.0 else 'MISSED'})")
    print(f"  YuMi map, hand kinematics  : {best['hand']:.3f} s")
    print(f"  ratio plant / hand (map)   : {best['plant'] / best['hand']:.3f}")
    print(f"  Jacobians alone            : plant {1e3 * best['kin_plant']:.1f} ms, hand "
          f"{1e3 * best['kin_hand']:.1f} ms, ratio {best['kin_plant'] / best['kin_hand']:.2f}")
    print(f"  Panda map, plant kinematics: {best['panda']:.3f} s")
    print(f"  largest difference: Jacobians {jac_diff:.1e}, maps {diff:.1e} 1/s (defective "
          f"double pole at -1/(2 T_VR), see the source)")
    return best


if __name__ == "__main__":
    main()
