"""The 3D branch in training: the reference modules (backbone_pc, fusion, vgen, pnet) run with
gradients on points made exactly as docs/model.md §8.1-8.4 (mmism_ref.det3d.make_points), but
with the xyz computed by torch from the depth tensor, so the detector's loss reaches the depth
head through the point coordinates (`--det-points predicted`). Outputs VoteNet's end_points
(batched over frames) together with the VoteNet targets of docs/training.md §2."""
import math

import numpy as np
import torch
import torch.nn.functional as F

from mmism_ref import det3d
from .point_ops_hook import use_point_ops

MAX_NUM_OBJ = 64  # VoteNet's padding of the per-frame box lists
FAR_AWAY = 1e6    # padded GT centres: never the nearest box of a proposal


def make_points_torch(depth, rgb_uint8, K, frame, cfg):
    """§8.1-8.4 with gradients: depth (H, W) tensor -> (N, 3+d) float32 tensor (None when no
    pixel is valid). The pixel choice, colour and the height's percentile use detached values;
    x, y, z follow d̂ (float64 arithmetic as §8.2, then float32)."""
    d = depth.detach().cpu().numpy().astype(np.float32)
    lo, hi = np.float32(cfg["min_depth"]), np.float32(cfg["max_depth"])
    with np.errstate(invalid="ignore"):
        vv, uu = np.nonzero((d > lo) & (d < hi))
    m, n = vv.shape[0], int(cfg["num_points"])
    if m == 0 or n <= 0:
        return None
    pick = (np.arange(n, dtype=np.int64) * m) // n
    vv, uu = vv[pick], uu[pick]
    fx, fy, cx, cy = (float(v) for v in np.asarray(K, np.float32).reshape(4))
    dev = depth.device
    vt, ut = torch.from_numpy(vv).to(dev), torch.from_numpy(uu).to(dev)
    z = depth[vt, ut].double()
    x = ((ut.double() - cx) * z) / fx
    y = ((vt.double() - cy) * z) / fy
    R = torch.from_numpy(frame.R).to(dev)
    t = torch.from_numpy(frame.t).to(dev)
    w = [((R[i, 0] * x + R[i, 1] * y) + R[i, 2] * z) + t[i] for i in range(3)]
    a, b = w[0] - t[0], w[1] - t[1]
    xyz = torch.stack([frame.c * a - frame.s * b, frame.s * a + frame.c * b, w[2]], 1).float()
    cols = [xyz]
    if cfg["use_color"]:
        rgb = np.asarray(rgb_uint8, np.uint8)
        cols.append(torch.from_numpy(rgb[vv, uu].astype(np.float32) / np.float32(255.0)
                                     - np.float32(0.5)).to(dev))
    if cfg["use_height"]:
        p = det3d.numpy_linear_percentile(xyz[:, 2].detach().double().cpu().numpy(), 0.99)
        cols.append((xyz[:, 2:3].double() - p).float())
    return torch.cat(cols, 1)


def sample_semantics_torch(seed_xyz, seg_prob, K, frame):
    """§8.6 with gradients into seg_prob (1, C, 48, 64): bilinear sampling at the seeds'
    projections (the coordinates come from the reference's own float64 rule)."""
    s = seed_xyz.detach().double().cpu().numpy()
    fx, fy, cx, cy = (float(v) for v in np.asarray(K, np.float32).reshape(4))
    wx, wy, wz = frame.upright_to_world(s[:, 0], s[:, 1], s[:, 2])
    x, y, z = frame.world_to_camera(wx, wy, wz)
    with np.errstate(divide="ignore", invalid="ignore"):
        gx = ((fx * x) / z + cx + 0.5) / 4.0 - 0.5
        gy = ((fy * y) / z + cy + 0.5) / 4.0 - 0.5
    H, W = seg_prob.shape[-2:]
    gx = np.clip(np.nan_to_num(gx, nan=0.0, posinf=W - 1, neginf=0.0), 0.0, W - 1)
    gy = np.clip(np.nan_to_num(gy, nan=0.0, posinf=H - 1, neginf=0.0), 0.0, H - 1)
    grid = torch.from_numpy(np.stack([(gx + 0.5) * 2 / W - 1, (gy + 0.5) * 2 / H - 1], 1))
    grid = grid.float().view(1, 1, -1, 2).to(seg_prob.device)
    return F.grid_sample(seg_prob, grid, mode="bilinear", padding_mode="border",
                         align_corners=False)[0, :, 0, :]  # (C, S)


def angle_to_class(angle, num_heading_bin):
    """VoteNet angle2class: bin centred on k·2π/NH, residual in [-π/NH, π/NH)."""
    per = 2 * math.pi / num_heading_bin
    shifted = (angle % (2 * math.pi) + per / 2) % (2 * math.pi)
    cls = int(shifted / per)
    return cls, shifted - (cls * per + per / 2)


def votenet_targets(points_xyz, boxes, frame, cfg):
    """Frame boxes (arkit.frame_boxes: world, known classes) -> VoteNet labels in the upright
    frame, and one vote per point (centre - point) for points inside a box (first box wins),
    as ARKitScenes' prepare_votes.py."""
    classes = list(cfg["det_class_names"])
    mean = np.asarray(cfg["det_mean_sizes"], np.float32)
    nh = int(cfg["num_heading_bin"])
    t = {"center_label": np.full((MAX_NUM_OBJ, 3), FAR_AWAY, np.float32),
         "box_label_mask": np.zeros(MAX_NUM_OBJ, np.float32),
         "heading_class_label": np.zeros(MAX_NUM_OBJ, np.int64),
         "heading_residual_label": np.zeros(MAX_NUM_OBJ, np.float32),
         "size_class_label": np.zeros(MAX_NUM_OBJ, np.int64),
         "size_residual_label": np.zeros((MAX_NUM_OBJ, 3), np.float32),
         "sem_cls_label": np.zeros(MAX_NUM_OBJ, np.int64)}
    n = points_xyz.shape[0]
    vote = np.zeros((n, 3), np.float32)
    vmask = np.zeros(n, np.float32)
    p = points_xyz.astype(np.float64)
    for k, (label, centroid, lengths, axes) in enumerate(boxes[:MAX_NUM_OBJ]):
        c, size, h = det3d.world_box_to_upright(centroid, axes.reshape(-1), lengths, frame)
        cls = classes.index(label)
        hc, hr = angle_to_class(h, nh)
        t["center_label"][k] = c
        t["box_label_mask"][k] = 1
        t["heading_class_label"][k], t["heading_residual_label"][k] = hc, hr
        t["size_class_label"][k] = cls
        t["size_residual_label"][k] = size - mean[cls]
        t["sem_cls_label"][k] = cls
        co, si = math.cos(h), math.sin(h)  # the inclusive test of §8.9 decoding, per point
        dx, dy, dz = p[:, 0] - c[0], p[:, 1] - c[1], p[:, 2] - c[2]
        lx, ly = co * dx + si * dy, co * dy - si * dx
        ins = ((np.abs(lx) <= size[0] / 2) & (np.abs(ly) <= size[1] / 2)
               & (np.abs(dz) <= size[2] / 2) & (vmask == 0))
        vote[ins] = (c - p[ins]).astype(np.float32)
        vmask[ins] = 1
    t["vote_label"], t["vote_label_mask"] = vote, vmask
    return t


def decode_scores(scores, agg_xyz, nh, ns):
    """VoteNet decode_scores on the (P, 2+3+2NH+4NS+NC) proposal scores -> end_points entries."""
    o = 5 + 2 * nh
    return {"objectness_scores": scores[:, 0:2], "center": agg_xyz + scores[:, 2:5],
            "heading_scores": scores[:, 5:5 + nh],
            "heading_residuals_normalized": scores[:, 5 + nh:o],
            "size_scores": scores[:, o:o + ns],
            "size_residuals_normalized": scores[:, o + ns:o + 4 * ns].reshape(-1, ns, 3),
            "sem_cls_scores": scores[:, o + 4 * ns:]}


def det_end_points(model, frames, depth, seg_prob, ops, cache=None):
    """frames: list of dicts (rgb uint8, K, pose, boxes, image_id) of the batch; depth (B,1,H,W)
    predicted or lidar depth tensor; seg_prob (B,150,48,64) or None. -> batched end_points
    (with targets) over the frames that have points, or None when none has."""
    cfg = model.cfg
    mods = model.det3d_modules()
    per = []
    for b, fr in enumerate(frames):
        frame = det3d.UprightFrame(fr["pose"])
        pts = make_points_torch(depth[b, 0], fr["rgb"], fr["K"], frame, cfg)
        if pts is None:
            continue
        bops = cache.bind(fr["image_id"]) if cache is not None else ops
        with use_point_ops(bops):
            bb = mods["backbone_pc"](pts)
        seed_xyz, seed_feat = bb["seed_xyz"], bb["fp2_features"]
        if cfg["semantic_fusion"]:
            sem = sample_semantics_torch(seed_xyz, seg_prob[b:b + 1], fr["K"], frame)
            seed_feat = mods["fusion"](seed_feat, sem)
        vote_xyz, vote_feat = mods["vgen"](seed_xyz, seed_feat)
        with use_point_ops(ops):
            agg_xyz, _, scores = mods["pnet"](vote_xyz, vote_feat)
        ep = decode_scores(scores, agg_xyz, int(cfg["num_heading_bin"]), len(cfg["det_mean_sizes"]))
        ep.update({"seed_xyz": seed_xyz, "seed_inds": bb["sa1_inds"][bb["sa2_inds"]],
                   "vote_xyz": vote_xyz, "aggregated_vote_xyz": agg_xyz})
        tg = votenet_targets(pts[:, :3].detach().cpu().numpy(), fr["boxes"], frame, cfg)
        ep.update({k: torch.from_numpy(v).to(pts.device) for k, v in tg.items()})
        per.append(ep)
    if not per:
        return None
    return {k: torch.stack([ep[k] for ep in per]) for k in per[0]}
