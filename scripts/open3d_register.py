#!/usr/bin/env python3
"""The Open3D peer of tp_bench_registration (issue 16 part 3).

Registers SOURCE (the observed points, PLY) onto TARGET (the CT skin points, PLY) with Open3D's
global registration (RANSAC on FPFH correspondences, with its edge-length and distance checkers) and
point-to-plane ICP, or only the ICP from --init (re-registration). Writes one JSON object:
  {"target_from_source": 4x4 rows, "coarse_s", "fine_s", "fitness", "inlier_rmse_m", "open3d"}
Times are measured here around the Open3D calls only (not the import or the file reading). Run it
with OMP_NUM_THREADS=1 for the one-core comparison. Settings (voxel, radii, thresholds) are the
command-line options; tp_bench_registration passes the tuned ones.
"""
import argparse
import json
import time

import numpy as np
import open3d as o3d


def prepare(pcd, voxel, normal_radius, feature_radius):
    down = pcd.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=normal_radius, max_nn=30))
    fpfh = None
    if feature_radius > 0:
        fpfh = o3d.pipelines.registration.compute_fpfh_feature(
            down, o3d.geometry.KDTreeSearchParamHybrid(radius=feature_radius, max_nn=100))
    return down, fpfh


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--source", required=True)
    ap.add_argument("--target", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--init", default="", help="16 comma-separated numbers: ICP only from this")
    ap.add_argument("--coarse-voxel", type=float, default=0.005)
    ap.add_argument("--normal-radius", type=float, default=0.012)
    ap.add_argument("--feature-radius", type=float, default=0.030)
    ap.add_argument("--ransac-distance", type=float, default=0.0075)
    ap.add_argument("--ransac-iterations", type=int, default=100000)
    ap.add_argument("--ransac-confidence", type=float, default=0.999)
    ap.add_argument("--fine-voxel", type=float, default=0.0025)
    ap.add_argument("--fine-distance", type=float, default=0.005)
    ap.add_argument("--fine-iterations", type=int, default=40)
    ap.add_argument("--seed", type=int, default=42)
    a = ap.parse_args()

    o3d.utility.random.seed(a.seed)
    source = o3d.io.read_point_cloud(a.source)
    target = o3d.io.read_point_cloud(a.target)
    if len(source.points) == 0 or len(target.points) == 0:
        raise SystemExit(f"open3d_register: empty point set ({a.source}: {len(source.points)}, "
                         f"{a.target}: {len(target.points)})")
    reg = o3d.pipelines.registration
    # The target's features and normals are the model's: computed once, as tp's CtRegistration
    # does in its constructor, so not timed.
    tgt_c, tgt_f = prepare(target, a.coarse_voxel, a.normal_radius, a.feature_radius)
    tgt_fine, _ = prepare(target, a.fine_voxel, a.normal_radius, 0)

    coarse_s = 0.0
    if a.init:
        init = np.array([float(x) for x in a.init.split(",")]).reshape(4, 4)
    else:
        t0 = time.perf_counter()
        src_c, src_f = prepare(source, a.coarse_voxel, a.normal_radius, a.feature_radius)
        result = reg.registration_ransac_based_on_feature_matching(
            src_c, tgt_c, src_f, tgt_f, False, a.ransac_distance,
            reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
             reg.CorrespondenceCheckerBasedOnDistance(a.ransac_distance)],
            reg.RANSACConvergenceCriteria(a.ransac_iterations, a.ransac_confidence))
        coarse_s = time.perf_counter() - t0
        init = result.transformation
    t0 = time.perf_counter()
    src_fine = source.voxel_down_sample(a.fine_voxel)
    icp = reg.registration_icp(src_fine, tgt_fine, a.fine_distance, init,
                               reg.TransformationEstimationPointToPlane(),
                               reg.ICPConvergenceCriteria(max_iteration=a.fine_iterations))
    fine_s = time.perf_counter() - t0
    out = {
        "target_from_source": np.asarray(icp.transformation).tolist(),
        "coarse_s": coarse_s,
        "fine_s": fine_s,
        "fitness": icp.fitness,
        "inlier_rmse_m": icp.inlier_rmse,
        "open3d": o3d.__version__,
    }
    with open(a.out, "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
