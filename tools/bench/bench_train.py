#!/usr/bin/python3
"""Training throughput of tools/mmism_train: samples/s of one optimiser step (forward +
backward + Adam) for the 2D part (depth with the photometric loss's neighbour frames t-1/t+1 and
ego-motion, seg, pose heads) and for the 3D branch (det, predicted and lidar points), batch 4.

    tools/python-env tools/bench/bench_train.py \
        [--threads 2] [--batch 4] [--iters 5] [--num-points 20000] [--precision auto|fp32|bf16]
        [--skip-2d] [--skip-3d] [--json out.json]

Random frames at 256x192 (no file reading). The 3D branch uses mmism.point_ops when importable
($MMISM_POINT_OPS_PATH, default build/python), else the reference point ops (printed). Run it
through tools/python-env: it also sets the allocator up as training runs use it."""
import argparse
import json
import time

import numpy as np
import torch

from mmism_ref.config import make_config
from mmism_ref.model import MMISM
from mmism_train.centernet_targets import multi_pose_targets
from mmism_train.objective import (PRECISIONS, MultiTaskObjective, collate_coco, collate_frames,
                                  resolve_precision)
from mmism_train.point_ops_hook import CachedOps, fast_ops


def frame(rng, i):
    rgb = rng.integers(0, 256, (192, 256, 3), dtype=np.uint8)
    depth = rng.uniform(0.5, 6.0, (192, 256)).astype(np.float32)
    box = ("chair", np.array([0.0, 0.0, 2.0]), np.array([0.6, 0.6, 0.9]), np.eye(3))
    return {"image_id": f"bench_{i}", "rgb": rgb, "depth": depth, "has_depth": True,
            "K": np.array([211.5, 211.5, 127.5, 95.5], np.float32), "pose": np.eye(4),
            "seg_hard": rng.integers(0, 150, (192, 256)), "boxes": [box],
            "nbr_rgb": [rgb, rgb], "nbr_depth": [depth, depth], "nbr_valid": np.ones(2, np.float32)}


def person(rng):
    t = multi_pose_targets([((60, 20, 160, 180), np.concatenate(
        [rng.uniform(70, 150, (17, 2)), np.full((17, 1), 2.0)], 1))])
    t["rgb"] = rng.integers(0, 256, (192, 256, 3), dtype=np.uint8)
    return t


# Steps before timing: the first allocates and builds oneDNN's primitives, the second still
# ran 1.5-2.5x slower than the later ones (profile of a bf16 2D step).
WARMUP = 2


def time_steps(objective, params, fb, cb, iters):
    opt = torch.optim.Adam(params, lr=1e-4)
    times = []
    for i in range(iters + WARMUP):
        t0 = time.perf_counter()
        opt.zero_grad(set_to_none=True)
        total, _ = objective(fb, cb)
        total.backward()
        opt.step()
        if i >= WARMUP:
            times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--iters", type=int, default=5)
    p.add_argument("--num-points", type=int, default=20000)
    p.add_argument("--precision", choices=("auto",) + PRECISIONS, default="auto",
                   help="as tools/train's (auto: bf16 where the CPU has it in hardware)")
    p.add_argument("--skip-2d", action="store_true")
    p.add_argument("--skip-3d", action="store_true")
    p.add_argument("--json")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    a.precision = resolve_precision(a.precision, torch.device("cpu"))
    rng = np.random.default_rng(0)
    torch.manual_seed(0)
    model = MMISM(make_config({"num_points": a.num_points}))
    model.train()
    params = [q for q in model.parameters()]
    fb = collate_frames([frame(rng, i) for i in range(a.batch)])
    cb = collate_coco([person(rng) for _ in range(a.batch)])
    res = {"threads": a.threads, "batch": a.batch, "precision": a.precision}
    if not a.skip_2d:
        s = time_steps(MultiTaskObjective(model, ("depth", "ego", "seg", "pose"), precision=a.precision),
                       params, fb, cb, a.iters)
        res["2d_step_s"] = s
        res["2d_samples_per_s"] = a.batch / s
        print(f"2D part (depth+photometric+ego, seg, pose), {a.precision}, batch {a.batch}: {s:.2f} s/step = "
              f"{a.batch / s:.2f} samples/s", flush=True)
    if not a.skip_3d:
        ops, name = fast_ops()
        res["point_ops"] = name
        for mode in ("predicted", "lidar"):
            cache = CachedOps(ops) if mode == "lidar" else None
            obj = MultiTaskObjective(model, ("det",), mode, ops=ops, cache=cache,
                                     precision=a.precision)
            s = time_steps(obj, params, fb, None, a.iters)
            res[f"3d_{mode}_step_s"] = s
            res[f"3d_{mode}_samples_per_s"] = a.batch / s
            print(f"3D branch (det, {mode} points, {a.num_points} points, {name}), {a.precision}, batch "
                  f"{a.batch}: {s:.2f} s/step = {a.batch / s:.2f} samples/s", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
