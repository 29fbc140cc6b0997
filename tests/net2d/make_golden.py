#!/usr/bin/python3
"""Golden tensors for the 2D network tests (tests/net2d).

Every golden comes from PyTorch: the reference model tools/mmism_ref (random weights written by
tools/export.py, read back from the file so the reference sees exactly the file's values) or
torchvision's own regnet_x_400mf. Nothing here comes from the C++ code.

Writes into --out:
  net2d_f32.safetensors, net2d_f16.safetensors   tasks depth,seg,pose,ego (export.py --random)
  depth_only.safetensors, depth_only/             tasks depth, its reference outputs
  missing_tensor.safetensors                      depth_only without head_depth.upconv2_1.conv.weight
  f32/, f16/                                      inputs (frame0_*, frame1_*) and the reference
                                                  outputs of frame 1 under their dump names
  tv_regnet.safetensors, tv/                      torchvision regnet_x_400mf with random BN
                                                  statistics, its input and C1..C5
  decode/<case>/                                  crafted raw pose-head maps and the reference
                                                  multi_pose_decode of them
"""
import argparse
import os
import subprocess
import sys

import numpy as np
import torch
import torchvision

import mmism_weights
from mmism_ref.model import MMISM
from mmism_ref.pose_decode import multi_pose_decode
from mmism_ref.preprocess import preprocess

import mmism_ref  # noqa: E402

TOOLS = os.path.dirname(os.path.dirname(os.path.abspath(mmism_ref.__file__)))  # tools/
SEED = 11
TASKS = ("depth", "seg", "pose", "ego")


def save(d, name, t):
    os.makedirs(d, exist_ok=True)
    a = t.detach().cpu().numpy() if torch.is_tensor(t) else np.asarray(t)
    if a.dtype in (np.int64, np.int32, np.uint8, np.bool_):
        a = a.astype(np.int32)
    else:
        a = a.astype(np.float32)
    np.save(os.path.join(d, name + ".npy"), np.ascontiguousarray(a))


def export(out, tasks, extra=()):
    subprocess.run([sys.executable, os.path.join(TOOLS, "export.py"), "--random", "--seed", str(SEED),
                    "--tasks", ",".join(tasks), "--out", out, *extra], check=True,
                   stdout=subprocess.DEVNULL)


def model_from_file(path):
    tensors, _, cfg = mmism_weights.load(path)
    model = MMISM(cfg)
    missing, unexpected = model.load_state_dict({k: torch.from_numpy(v.copy()) for k, v in tensors.items()},
                                                strict=False)
    missing = [k for k in missing if not k.endswith("num_batches_tracked")]
    assert not missing and not unexpected, (missing, unexpected)
    return model.eval(), cfg


def frame(rng, cfg):
    """A smooth-ish random image and a sparse LiDAR depth map with holes."""
    H, W = cfg["input_height"], cfg["input_width"]
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    base = np.stack([128 + 100 * np.sin(xx / rng.uniform(9, 31) + c) * np.cos(yy / rng.uniform(9, 31))
                     for c in range(3)], axis=2)
    rgb = np.clip(base + rng.normal(0, 25, (H, W, 3)), 0, 255).astype(np.uint8)
    depth = (1.0 + 3.0 * (xx / W) + rng.uniform(0, 1.5, (H, W))).astype(np.float32)
    depth[rng.uniform(size=(H, W)) < 0.3] = 0.0
    return preprocess(rgb, depth, cfg)


@torch.no_grad()
def reference_outputs(path, d, tasks=TASKS):
    model, cfg = model_from_file(path)
    rng = np.random.default_rng(5)
    rgb0, sp0 = frame(rng, cfg)
    rgb1, sp1 = frame(rng, cfg)
    save(d, "frame0_rgb", rgb0[0])
    save(d, "frame0_sparse", sp0[0])
    save(d, "frame1_rgb", rgb1[0])
    save(d, "frame1_sparse", sp1[0])
    prev = None
    if "ego" in tasks:
        prev = model(rgb0, sp0, tasks=("ego",))["ego.features"]
        save(d, "frame0_ego.features", prev)
    out = model(rgb1, sp1, tasks=tasks, prev_features=prev)
    for k, v in out.items():
        save(d, k, v)
    return out


@torch.no_grad()
def torchvision_regnet(out_dir):
    """torchvision's own regnet_x_400mf: default init, BN affine and statistics randomised."""
    torch.manual_seed(3)
    net = torchvision.models.regnet_x_400mf().eval()
    g = torch.Generator().manual_seed(4)
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            c = m.num_features
            m.weight.copy_(torch.rand(c, generator=g) * 0.5 + 0.5)
            m.bias.copy_(torch.randn(c, generator=g) * 0.1)
            m.running_mean.copy_(torch.randn(c, generator=g) * 0.1)
            m.running_var.copy_(torch.rand(c, generator=g) * 1.5 + 0.5)
    sd = {"backbone_rgb." + k: v.numpy() for k, v in net.state_dict().items()
          if not k.endswith("num_batches_tracked") and not k.startswith("fc.")}
    mmism_weights.save(os.path.join(out_dir, "tv_regnet.safetensors"), sd, {"tasks": []})
    x = torch.randn(1, 3, 192, 256, generator=g)
    d = os.path.join(out_dir, "tv")
    save(d, "input", x[0])
    c1 = net.stem(x)
    c2 = net.trunk_output.block1(c1)
    c3 = net.trunk_output.block2(c2)
    c4 = net.trunk_output.block3(c3)
    c5 = net.trunk_output.block4(c4)
    for i, t in enumerate((c1, c2, c3, c4, c5)):
        save(d, f"c{i + 1}", t)


# ---- crafted pose decoding cases ------------------------------------------------------------

H, W, J = 48, 64, 17


def blank(rng):
    """Raw maps with no peaks above the background (hm logits -12, hm_hp -12)."""
    return {
        "hm": np.full((1, 1, H, W), -12.0, np.float32),
        "wh": rng.uniform(4, 10, (1, 2, H, W)).astype(np.float32),
        "reg": rng.uniform(0, 1, (1, 2, H, W)).astype(np.float32),
        "hps": rng.uniform(-4, 4, (1, 2 * J, H, W)).astype(np.float32),
        "hm_hp": np.full((1, J, H, W), -12.0, np.float32),
        "hp_offset": rng.uniform(0, 1, (1, 2, H, W)).astype(np.float32),
    }


def case_border(rng):
    m = blank(rng)
    for (y, x, v) in [(0, 0, 3.0), (0, W - 1, 2.5), (H - 1, 0, 2.0), (H - 1, W - 1, 1.5), (0, 30, 1.0),
                      (20, 0, 0.5), (H - 1, 40, 0.25), (25, W - 1, 0.1)]:
        m["hm"][0, 0, y, x] = v
    # joint peaks at borders too, some of them at the exact regressed location
    for j in range(J):
        for (y, x) in [(0, 0), (H - 1, W - 1), (0, W - 1), (H - 1, 0)]:
            m["hm_hp"][0, j, y, x] = rng.uniform(-1, 3)
    return m


def case_ties(rng):
    m = blank(rng)
    # plateaus: two and four equal adjacent cells (all kept by the NMS), equal separated peaks,
    # and more tied peaks than K so the cut-off falls inside a tie.
    m["hm"][0, 0, 10, 10:12] = 2.0
    m["hm"][0, 0, 20:22, 30:32] = 2.0
    for i in range(120):  # 120 separate peaks of one value: K = 100 cuts inside the tie
        y, x = 2 + 3 * (i // 20), 3 + 3 * (i % 20)
        if y >= 9:
            y += 20
        m["hm"][0, 0, y, x] = 1.0
    m["hm"][0, 0, 44, 5::3] = 0.5
    for j in range(J):
        m["hm_hp"][0, j, 20, 31:33] = 1.0  # tied (plateau) joint peaks
        m["hm_hp"][0, j, 30, 40] = 1.0
        m["hm_hp"][0, j, 30, 44] = 1.0
        # Two peaks hp_offset puts on one point (11, 10): equal distances, the first in top-K
        # order (the stronger, sigmoid(2)) must win the nearest-peak tie.
        m["hm_hp"][0, j, 10, 9] = 2.0
        m["hm_hp"][0, j, 10, 11] = 1.0
    m["hp_offset"][0, :, 10, 9] = [2.0, 0.0]
    m["hp_offset"][0, :, 10, 11] = [0.0, 0.0]
    # the detection at (10, 10) regresses every joint onto (11, 10), inside its 8x8 box
    m["hps"][0, 0::2, 10, 10] = 1.0
    m["hps"][0, 1::2, 10, 10] = 0.0
    m["wh"][0, :, 10, 10] = 8.0
    return m


def case_joints(rng):
    """Joints inside / outside boxes, below threshold, beyond the 0.3*max(w,h) snapping radius."""
    m = blank(rng)
    centres = [(12, 12), (12, 40), (30, 20), (30, 50), (40, 8)]
    for k, (y, x) in enumerate(centres):
        m["hm"][0, 0, y, x] = 3.0 - 0.3 * k
        m["wh"][0, :, y, x] = [12.0, 16.0]
        m["reg"][0, :, y, x] = [0.25, 0.75]
        for j in range(J):
            dx, dy = rng.uniform(-5, 5), rng.uniform(-7, 7)
            m["hps"][0, 2 * j, y, x] = dx
            m["hps"][0, 2 * j + 1, y, x] = dy
            kind = (j + k) % 5
            px, py = x + dx, y + dy
            if kind == 0:    # peak right at the joint, strong
                ty, tx, v = int(round(py)), int(round(px)), 2.0
            elif kind == 1:  # peak near the joint but below the 0.1 threshold (sigmoid(-2.5)=0.076)
                ty, tx, v = int(round(py)), int(round(px)), -2.5
            elif kind == 2:  # peak outside the box
                ty, tx, v = y + 10, x + 9, 2.0
            elif kind == 3:  # inside the box but farther than 0.3 * 16 = 4.8 cells
                ty, tx, v = int(round(py)) + 5, int(round(px)), 2.0
            else:            # near, moderate score
                ty, tx, v = int(round(py)) + 1, int(round(px)) - 1, 0.0
            ty = min(max(ty, 0), H - 1)
            tx = min(max(tx, 0), W - 1)
            m["hm_hp"][0, j, ty, tx] = max(m["hm_hp"][0, j, ty, tx], v)
    return m


def case_random(rng):
    m = blank(rng)
    m["hm"] = rng.normal(-4, 2, (1, 1, H, W)).astype(np.float32)
    m["hm_hp"] = rng.normal(-4, 2, (1, J, H, W)).astype(np.float32)
    m["hps"] = rng.normal(0, 4, (1, 2 * J, H, W)).astype(np.float32)
    return m


@torch.no_grad()
def decode_cases(out_dir):
    rng = np.random.default_rng(21)
    for name, fn in [("border", case_border), ("ties", case_ties), ("joints", case_joints),
                     ("random", case_random)]:
        m = fn(rng)
        d = os.path.join(out_dir, "decode", name)
        for k, v in m.items():
            save(d, k, v[0])
        t = {k: torch.from_numpy(v) for k, v in m.items()}
        det, js = multi_pose_decode(t["hm"], t["wh"], t["hps"], t["reg"], t["hm_hp"], t["hp_offset"],
                                    K=100, joint_threshold=0.1, snap_ratio=0.3, output_stride=4)
        save(d, "detections", det)
        save(d, "joint_scores", js)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    torch.set_num_threads(1)
    f32 = os.path.join(a.out, "net2d_f32.safetensors")
    f16 = os.path.join(a.out, "net2d_f16.safetensors")
    export(f32, TASKS)
    export(f16, TASKS, ["--fp16"])
    depth_only = os.path.join(a.out, "depth_only.safetensors")
    export(depth_only, ("depth",))
    reference_outputs(depth_only, os.path.join(a.out, "depth_only"), tasks=("depth",))
    # The same file without one tensor: loading must name it.
    tensors, _, cfg = mmism_weights.load(depth_only)
    del tensors["head_depth.upconv2_1.conv.weight"]
    mmism_weights.save(os.path.join(a.out, "missing_tensor.safetensors"), tensors, cfg)
    o32 = reference_outputs(f32, os.path.join(a.out, "f32"))
    o16 = reference_outputs(f16, os.path.join(a.out, "f16"))
    assert set(o32) == set(o16)
    torchvision_regnet(a.out)
    decode_cases(a.out)
    print("net2d goldens written to", a.out)


if __name__ == "__main__":
    main()
