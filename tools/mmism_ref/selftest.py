"""The deterministic self-test frame stored by `export.py --selftest` and its reference outputs."""
import math

import numpy as np
import torch

from .preprocess import preprocess

# Reference outputs stored as selftest.<dump name>, per task (det: every tensor det3d returns).
SELFTEST_OUTPUTS = {
    "depth": ("backbone_rgb.c5", "backbone_spd.s5", "head_depth.disp0", "head_depth.depth"),
    "seg": ("backbone_rgb.c5", "neck.p5", "head_seg.logits", "head_seg.labels"),
    "pose": ("backbone_rgb.c5", "neck.p5", "head_pose.hm", "head_pose.wh", "head_pose.reg",
             "head_pose.hps", "head_pose.hm_hp", "head_pose.hp_offset", "head_pose.detections",
             "head_pose.joint_scores"),
    "ego": ("ego.features", "head_egomotion.pose"),
}


def selftest_frame(seed, cfg):
    """-> dict rgb (H,W,3) uint8, depth (H,W) float32 metres (with holes), K (4,) float32
    fx,fy,cx,cy, pose (4,4) float64 camera->world. A smooth room-like scene plus noise."""
    H, W = cfg["input_height"], cfg["input_width"]
    rng = np.random.default_rng(int(seed) + 7919)
    v, u = np.mgrid[0:H, 0:W].astype(np.float32)
    rgb = np.empty((H, W, 3), np.float32)
    rgb[..., 0] = 128 + 80 * np.sin(u / 23.0 + rng.uniform(0, 6))
    rgb[..., 1] = 128 + 80 * np.cos(v / 17.0 + rng.uniform(0, 6))
    rgb[..., 2] = 128 + 60 * np.sin((u + v) / 31.0)
    for _ in range(6):  # a few flat-coloured "objects"
        x0, y0 = rng.integers(0, W - 40), rng.integers(0, H - 40)
        w, h = rng.integers(20, 80), rng.integers(20, 60)
        rgb[y0:y0 + h, x0:x0 + w] = rng.uniform(0, 255, 3)
    rgb += rng.normal(0, 12, rgb.shape)
    rgb = np.clip(np.round(rgb), 0, 255).astype(np.uint8)
    # Depth: a floor/wall-like ramp 1..6 m, a box in front, 10% dropouts, a few out-of-range.
    depth = (1.0 + 5.0 * (1.0 - v / H) ** 2 + 0.3 * np.sin(u / 40.0)).astype(np.float32)
    depth[60:140, 90:170] = 1.4
    depth[rng.random((H, W)) < 0.1] = 0.0
    depth[rng.random((H, W)) < 0.01] = 12.0
    K = np.array([211.5, 211.5, 127.5, 95.5], np.float32)
    yaw, pitch = math.radians(30.0), math.radians(10.0)
    z_c = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw),
                    -math.sin(pitch)])
    x_c = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    y_c = np.cross(z_c, x_c)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = x_c, y_c, z_c
    pose[:3, 3] = [0.5, -0.3, 1.4]
    return {"rgb": rgb, "depth": depth, "K": K, "pose": pose}


@torch.no_grad()
def selftest_tensors(model, seed):
    """Runs the model (eval) on the self-test frame: {selftest.<name>: float32 ndarray}.
    Ego-motion uses the frame as both previous and current frame (verify runs it twice)."""
    cfg = model.cfg
    fr = selftest_frame(seed, cfg)
    rgb, sparse = preprocess(fr["rgb"], fr["depth"], cfg)
    was_training = model.training
    model.eval()
    tasks = tuple(model.tasks)
    out = model(rgb, sparse, tasks=tasks, K=torch.from_numpy(fr["K"]),
                pose=torch.from_numpy(fr["pose"]), rgb_uint8=torch.from_numpy(fr["rgb"]))
    if "ego" in tasks:
        out["head_egomotion.pose"] = model.egomotion(out["ego.features"], out["ego.features"])
    model.train(was_training)
    names = set()
    for t in tasks:
        names |= set(SELFTEST_OUTPUTS.get(t, ()))
    if "det" in tasks:
        # every tensor det3d returned (non-tensor entries such as world box lists are skipped)
        names |= {k for k, v in out.items() if torch.is_tensor(v) and k.startswith(
            ("det.", "backbone_pc.", "fusion.", "vgen.", "pnet."))}
    res = {
        "selftest.rgb": fr["rgb"].astype(np.float32),
        "selftest.sparse": sparse.numpy().astype(np.float32),
        "selftest.K": fr["K"].astype(np.float32),
        "selftest.pose": fr["pose"].astype(np.float32),
    }
    for n in sorted(names):
        res["selftest." + n] = out[n].detach().cpu().to(torch.float32).numpy()
    return res
