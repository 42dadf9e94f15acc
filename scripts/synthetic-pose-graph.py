#!/usr/bin/python3
"""Writes a synthetic 3-D pose graph in g2o format for scale benchmarks: N poses
along a helix (20 per turn, rising), odometry edges between consecutive poses and
a loop edge from every second pose to the pose one turn below, measurements with
Gaussian noise (translation sigma 0.02 m, rotation 0.01 rad per axis), no vertices.
Usage: synthetic-pose-graph.py N OUT.g2o [SEED]"""
import sys

import numpy as np


def rotation(axis_angle):
    angle = np.linalg.norm(axis_angle, axis=-1, keepdims=True)
    k = np.where(angle > 0, axis_angle / np.maximum(angle, 1e-300), 0.0)
    kx, ky, kz = k[..., 0], k[..., 1], k[..., 2]
    zero = np.zeros_like(kx)
    kmat = np.stack([np.stack([zero, -kz, ky], -1), np.stack([kz, zero, -kx], -1), np.stack([-ky, kx, zero], -1)], -2)
    a = angle[..., None]
    return np.eye(3) + np.sin(a) * kmat + (1 - np.cos(a)) * kmat @ kmat


def quaternion(r):
    # Rotation matrices to (x, y, z, w), w >= 0 (Shepperd's method is not needed near identity and helix rotations).
    w = np.sqrt(np.maximum(0.0, 1 + r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2])) / 2
    x = np.copysign(np.sqrt(np.maximum(0.0, 1 + r[:, 0, 0] - r[:, 1, 1] - r[:, 2, 2])) / 2, r[:, 2, 1] - r[:, 1, 2])
    y = np.copysign(np.sqrt(np.maximum(0.0, 1 - r[:, 0, 0] + r[:, 1, 1] - r[:, 2, 2])) / 2, r[:, 0, 2] - r[:, 2, 0])
    z = np.copysign(np.sqrt(np.maximum(0.0, 1 - r[:, 0, 0] - r[:, 1, 1] + r[:, 2, 2])) / 2, r[:, 1, 0] - r[:, 0, 1])
    return np.stack([x, y, z, w], -1)


def main():
    n, out = int(sys.argv[1]), sys.argv[2]
    rng = np.random.default_rng(int(sys.argv[3]) if len(sys.argv) > 3 else 1)
    per_turn = 20
    k = np.arange(n)
    a = 2 * np.pi * k / per_turn
    yaw = a + np.pi / 2
    r_world = rotation(np.stack([np.zeros(n), np.zeros(n), yaw], -1))
    t_world = np.stack([5 * np.cos(a), 5 * np.sin(a), 0.3 * k / per_turn], -1)
    i = np.concatenate([k[:-1], k[per_turn::2] - per_turn])
    j = np.concatenate([k[1:], k[per_turn::2]])
    r_rel = np.transpose(r_world[i], (0, 2, 1)) @ r_world[j]
    t_rel = np.einsum("nji,nj->ni", r_world[i], t_world[j] - t_world[i])
    sigma_t, sigma_r = 0.02, 0.01
    r_rel = rotation(sigma_r * rng.standard_normal((len(i), 3))) @ r_rel
    t_rel = t_rel + sigma_t * rng.standard_normal((len(i), 3))
    q = quaternion(r_rel)
    info = np.zeros(21)
    info[[0, 6, 11]] = 1 / sigma_t**2  # upper triangle row by row: I11, I22, I33
    info[[15, 18, 20]] = 4 / sigma_r**2  # I44, I55, I66 (over the quaternion's vector part)
    info_text = " ".join(f"{v:g}" for v in info)
    with open(out, "w") as f:
        for e in range(len(i)):
            f.write(f"EDGE_SE3:QUAT {i[e]} {j[e]} {t_rel[e, 0]:.9f} {t_rel[e, 1]:.9f} {t_rel[e, 2]:.9f} "
                    f"{q[e, 0]:.12f} {q[e, 1]:.12f} {q[e, 2]:.12f} {q[e, 3]:.12f} {info_text}\n")


if __name__ == "__main__":
    main()
