#!/usr/bin/python3
"""Independent reference for tests/bench/lidar_only_kitti_test.cpp: rigid scan-to-scan
registration of consecutive KITTI frames with numpy and scipy, sharing no code with plumb.

usage: kitti_icp_check.py KITTI_DIR FRAMES

For k = 0 .. FRAMES-2 prints "k translation_norm_m rotation_angle_deg" of the motion that maps
frame k+1 onto frame k. Each frame: float32 x y z intensity, range 2.5 .. 100 m, one point per
0.5 m voxel (the first). Registration: point-to-plane ICP (normals from the 8 nearest points of
frame k, kept when the neighbourhood is planar), Cauchy weights with a 0.1 m scale, matches
within 1 m, from the identity until the step is below 1e-7. Every point is taken as it is (no
motion correction), like plumb's run with estimator.yaw_fallback.deskew: false.
Exits 77 when numpy or scipy cannot be imported, so the test can skip with the reason.
"""
import sys

try:
    import numpy as np
    from scipy.spatial import cKDTree
    from scipy.spatial.transform import Rotation
except ImportError as e:  # pragma: no cover
    print("numpy/scipy unavailable: %s" % e, file=sys.stderr)
    sys.exit(77)


def load(path):
    p = np.fromfile(path, dtype=np.float32).reshape(-1, 4)[:, :3].astype(float)
    r = np.linalg.norm(p, axis=1)
    p = p[(r > 2.5) & (r < 100.0)]
    key = np.floor(p / 0.5).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    return p[np.sort(first)]


def normals(points, tree):
    _, nn = tree.query(points, k=8)
    out = np.zeros_like(points)
    ok = np.zeros(len(points), dtype=bool)
    for i in range(len(points)):
        q = points[nn[i]] - points[nn[i]].mean(axis=0)
        w, v = np.linalg.eigh(q.T @ q)
        if w[1] > 0.01 * w[2] and w[0] < 0.05 * w[1]:
            out[i] = v[:, 0]
            ok[i] = True
    return out, ok


def register(target, source):
    tree = cKDTree(target)
    n_target, ok = normals(target, tree)
    rot = np.eye(3)
    t = np.zeros(3)
    for _ in range(100):
        moved = source @ rot.T + t
        dist, j = tree.query(moved)
        m = (dist < 1.0) & ok[j]
        n = n_target[j[m]]
        p = moved[m]
        r = np.sum(n * (p - target[j[m]]), axis=1)
        w = 1.0 / (1.0 + (r / 0.1) ** 2)
        jac = np.hstack([np.cross(p, n), n])
        dx = -np.linalg.solve((jac * w[:, None]).T @ jac, (jac * w[:, None]).T @ r)
        d_rot = Rotation.from_rotvec(dx[:3]).as_matrix()
        rot = d_rot @ rot
        t = d_rot @ t + dx[3:]
        if np.linalg.norm(dx) < 1e-7:
            break
    return np.linalg.norm(t), np.degrees(np.linalg.norm(Rotation.from_matrix(rot).as_rotvec()))


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    directory, frames = sys.argv[1], int(sys.argv[2])
    scans = [load("%s/%06d.bin" % (directory, k)) for k in range(frames)]
    for k in range(frames - 1):
        trans_m, rot_deg = register(scans[k], scans[k + 1])
        print("%d %.6f %.6f" % (k, trans_m, rot_deg))
    return 0


if __name__ == "__main__":
    sys.exit(main())
