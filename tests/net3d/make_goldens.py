#!/usr/bin/python3
"""Golden tensors of the 3D branch for the C++ tests (tests/net3d), from the PyTorch reference
tools/mmism_ref/det3d.py with random weights (mmism_ref.init_random, incl. det3d's hook) written
to a weights file by weights_format/mmism_weights.py.

    make_goldens.py --out DIR

DIR/<case>/: weights.safetensors, inputs (depth, rgb, K, pose, seg_prob) and every dump tensor
of det3d_forward as .npy (index tensors int32), world boxes as det.world_boxes.npy (K x 15:
centroid 3, axes 9, lengths 3). Cases:
  room    ray-cast room with furniture, pose with roll, NaN/inf/negative/zero depth pixels,
          20000 points, colour + height + semantic fusion
  sparse  same weights, no pose, only ~25% valid pixels (M < N: repeated pixels)
  plain   no colour, no height, no fusion (d = 0), 4000 points, its own weights
"""
import argparse
import math
import os
import sys

import numpy as np
import torch
import torch.nn as nn

import mmism_weights
from mmism_ref import det3d
from mmism_ref.config import make_config
from mmism_ref.init_random import init_random

H, W = 192, 256
K = np.array([212.0, 211.5, 127.3, 95.8], dtype=np.float32)
ROOM_LO = np.array([-2.2, -2.6, 0.0])
ROOM_HI = np.array([2.4, 2.9, 2.6])
# axis-aligned furniture (lo, hi): a table, a cabinet, a low bed
BOXES = [(np.array([-0.4, 0.9, 0.0]), np.array([0.5, 1.7, 0.72])),
         (np.array([1.7, 0.2, 0.0]), np.array([2.4, 1.4, 1.1])),
         (np.array([-2.2, 1.2, 0.0]), np.array([-0.9, 2.9, 0.55]))]


def camera_pose(pos, yaw, pitch_down, roll):
    fh = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    f = math.cos(pitch_down) * fh + math.sin(pitch_down) * np.array([0, 0, -1.0])
    r = np.cross(f, [0, 0, 1.0])
    r /= np.linalg.norm(r)
    d = np.cross(f, r)
    cr, sr = math.cos(roll), math.sin(roll)
    r, d = cr * r + sr * d, -sr * r + cr * d
    T = np.eye(4)
    T[:3, :3] = np.stack([r, d, f], axis=1)
    T[:3, 3] = pos
    return T


def room_depth(pose):
    fx, fy, cx, cy = (float(v) for v in K)
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    dirs = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], axis=-1) @ pose[:3, :3].T
    o = pose[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (ROOM_LO - o) / dirs, (ROOM_HI - o) / dirs
        tmax = np.maximum(t1, t2)
        t = np.nanmin(np.where(tmax > 0, tmax, np.inf), axis=-1)
        for lo, hi in BOXES:
            a, b = (lo - o) / dirs, (hi - o) / dirs
            tin = np.max(np.minimum(a, b), axis=-1)
            tout = np.min(np.maximum(a, b), axis=-1)
            hit = (tin <= tout) & (tin > 0)
            t = np.where(hit, np.minimum(tin, t), t)
    return t.astype(np.float32)  # camera z because dirs have unit z in the camera frame


def random_modules(cfg, seed):
    mods = nn.ModuleDict(det3d.build_det3d_modules(cfg))
    init_random(mods, seed)  # He/BN randomisation + det3d.init_random_det3d
    return mods.eval()


def save_weights(path, mods, cfg):
    tensors = {k: v.detach().numpy() for k, v in mods.state_dict().items()
               if not k.endswith("num_batches_tracked")}
    mmism_weights.save(path, tensors, cfg)


def save_point_op_refs(d, out):
    """Ball-query and three-NN indices of point_ops on the golden point sets (the dumps carry
    FPS indices only), for the C++ op tests."""
    from mmism_ref import point_ops
    levels = [("det.points", "backbone_pc.sa1_xyz", 0.2, 64), ("backbone_pc.sa1_xyz", "backbone_pc.sa2_xyz", 0.4, 32),
              ("backbone_pc.sa2_xyz", "backbone_pc.sa3_xyz", 0.8, 16), ("backbone_pc.sa3_xyz", "backbone_pc.sa4_xyz", 1.2, 16),
              ("vgen.vote_xyz", "pnet.aggregated_xyz", 0.3, 16)]
    for k, (src, ctr, r, ns) in enumerate(levels):
        xyz = out[src][:, 0:3].contiguous()
        idx = point_ops.ball_query(r, ns, xyz, out[ctr].contiguous())
        np.save(os.path.join(d, f"ref.ball{k + 1}.npy"), idx.numpy().astype(np.int32))
    for k, (unk, kn) in enumerate([("backbone_pc.sa3_xyz", "backbone_pc.sa4_xyz"),
                                   ("backbone_pc.sa2_xyz", "backbone_pc.sa3_xyz")]):
        dist, idx = point_ops.three_nn(out[unk].contiguous(), out[kn].contiguous())
        np.save(os.path.join(d, f"ref.three_nn{k + 1}_idx.npy"), idx.numpy().astype(np.int32))
        np.save(os.path.join(d, f"ref.three_nn{k + 1}_dist.npy"), dist.numpy())


def save_case(out_dir, name, mods, cfg, depth, rgb, pose, seg):
    d = os.path.join(out_dir, name)
    os.makedirs(d, exist_ok=True)
    save_weights(os.path.join(d, "weights.safetensors"), mods, cfg)
    np.save(os.path.join(d, "in.depth.npy"), depth)
    np.save(os.path.join(d, "in.rgb.npy"), rgb)
    np.save(os.path.join(d, "in.K.npy"), K)
    np.save(os.path.join(d, "in.pose.npy"), np.eye(4) if pose is None else pose)
    np.save(os.path.join(d, "in.has_pose.npy"), np.array([0 if pose is None else 1], dtype=np.int32))
    if seg is not None:
        np.save(os.path.join(d, "in.seg_prob.npy"), seg)
    out = det3d.det3d_forward(mods, torch.from_numpy(depth), torch.from_numpy(rgb),
                              torch.from_numpy(K), None if pose is None else torch.from_numpy(pose),
                              None if seg is None else torch.from_numpy(seg), cfg)
    for k, v in out.items():
        if k == "det.world_boxes":
            rows = [b["centroid"] + b["normalizedAxes"] + b["axesLengths"] for b in v]
            np.save(os.path.join(d, k + ".npy"), np.asarray(rows, dtype=np.float64).reshape(-1, 15))
            continue
        a = v.detach().numpy()
        if a.dtype == np.int64:
            a = a.astype(np.int32)
        np.save(os.path.join(d, k + ".npy"), np.ascontiguousarray(a))
    if out["det.points"].shape[0] > 0:
        save_point_op_refs(d, out)
    nb = out["det.boxes"].shape[0]
    npc = int((out["det.proposal_counts"].numpy() >= cfg["det_min_points_in_box"]).sum()) if "det.proposal_counts" in out else 0
    print(f"make_goldens: {name}: {out['det.points'].shape[0]} points, {npc} proposals with enough "
          f"points, {nb} boxes kept", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    torch.set_num_threads(2)
    g = np.random.default_rng(a.seed)

    cfg = make_config({"tasks": ["det"]})
    mods = random_modules(cfg, a.seed)
    rgb = g.integers(0, 256, (H, W, 3), dtype=np.uint8)
    seg_logits = torch.from_numpy(g.standard_normal((1, 150, 48, 64)).astype(np.float32) * 2)
    seg = torch.softmax(seg_logits, dim=1).numpy()

    pose = camera_pose(np.array([0.2, -1.9, 1.45]), math.radians(80), math.radians(22), math.radians(5))
    depth = room_depth(pose)
    depth[10, 10:20] = np.nan
    depth[20, 30:40] = np.inf
    depth[30, 50:60] = -np.inf
    depth[40, 0:256] = 0.0
    depth[50, 70:80] = -1.0
    depth[60, 90:95] = 10.0   # == max_depth: invalid (strict)
    depth[61, 90:95] = 0.1    # == min_depth: invalid
    save_case(a.out, "room", mods, cfg, depth, rgb, pose, seg)

    # No pose (fallback frame), a quarter of the pixels valid: M < N repeats pixels.
    depth2 = room_depth(camera_pose(np.array([0.0, -1.5, 1.2]), math.radians(95), math.radians(10), 0.0))
    depth2 = np.where(np.isfinite(depth2), depth2, 3.0).astype(np.float32)
    mask = np.zeros((H, W), dtype=bool)
    mask[:, : W // 4] = True
    depth2[~mask] = 0.0
    save_case(a.out, "sparse", mods, cfg, depth2, rgb, None, seg)

    cfg3 = make_config({"tasks": ["det"], "use_color": False, "use_height": False,
                        "semantic_fusion": False, "num_points": 4000})
    mods3 = random_modules(cfg3, a.seed + 1)
    save_case(a.out, "plain", mods3, cfg3, depth, rgb, pose, None)


if __name__ == "__main__":
    main()
