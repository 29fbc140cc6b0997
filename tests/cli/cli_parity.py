"""Parity of the `mmism` CLI with the PyTorch reference (tools/mmism_ref MMISM forward) on a
synthetic ARKitScenes frame, same weights file, bounds of docs/model.md §10.

  --mmism BIN --weights FILE --work DIR

1. `mmism synth` one scene; the frame's files are decoded here independently (a small PNG
   reader, the .pincam, the .traj inverted) and checked against `dump`'s input.* tensors.
2. The reference runs on that input (all tasks but ego); `mmism dump` stage tensors compare to
   it: stages 1e-4*max(1,max|ref|), depth 1e-3 relative, labels >= 99.9%, pose detections
   one-to-one, and the model's own det.points.
3. `mmism dump --points` with the reference's points: PointNet++ indices identical, features
   and votes within bounds, boxes one-to-one (class, score +-1e-4, IoU >= 0.99).
4. `mmism run` on the scene: its depth PNG, label PNG and poses.json agree with the reference.
"""
import argparse
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.join(HERE, "..", "..", "tools"), os.path.join(HERE, "..", "..", "weights_format")]
from mmism_ref.preprocess import normalize_rgb, sparse_from_depth  # noqa: E402
from mmism_ref.weights_io import load_model  # noqa: E402

FAILURES = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        FAILURES.append(what)
    return cond


def sh(args, expect=0):
    p = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != expect:
        print("$", " ".join(args), "\n", p.stdout[-2000:], p.stderr[-2000:])
        raise SystemExit(f"exit {p.returncode} != {expect}")
    return p


def read_png(path):
    """Non-interlaced 8/16-bit grey or RGB PNG -> ndarray (H, W) or (H, W, 3)."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat = 8, b""
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, bits, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    assert interlace == 0 and ctype in (0, 2) and bits in (8, 16), (path, ctype, bits)
    ch = 3 if ctype == 2 else 1
    bpp = ch * bits // 8
    stride = w * bpp
    raw = zlib.decompress(idat)
    out = bytearray(h * stride)
    prev = bytearray(stride)
    for y in range(h):
        ftype = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if ftype == 1:
                line[i] = (line[i] + a) & 255
            elif ftype == 2:
                line[i] = (line[i] + b) & 255
            elif ftype == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif ftype == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 255
        out[y * stride:(y + 1) * stride] = line
        prev = line
    arr = np.frombuffer(bytes(out), dtype=">u2" if bits == 16 else np.uint8).reshape(h, w, ch)
    return arr[..., 0].astype(np.int64) if ch == 1 else arr.astype(np.uint8)


def traj_pose(path, ts):
    """camera->world of the .traj line at ts (world->camera angle-axis + translation)."""
    for line in open(path):
        v = [float(x) for x in line.split()]
        if len(v) == 7 and abs(v[0] - ts) < 5e-4:
            aa, t = np.array(v[1:4]), np.array(v[4:7])
            th = np.linalg.norm(aa)
            k = aa / th if th > 0 else np.zeros(3)
            Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            R = np.eye(3) + math.sin(th) * Kx + (1 - math.cos(th)) * Kx @ Kx
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R.T, -R.T @ t
            return T
    return None


# ---- §10 comparisons ---------------------------------------------------------------------------
def cmp_plain(name, ref, ours, rel=1e-4):
    ref, ours = np.asarray(ref, np.float64), np.asarray(ours, np.float64)
    if not check(ref.size == ours.size, f"{name}: size {ours.shape} vs {ref.shape}"):
        return
    d = np.abs(ref.ravel() - ours.ravel()).max() if ref.size else 0.0
    bound = rel * max(1.0, np.abs(ref).max() if ref.size else 0.0)
    check(d <= bound, f"{name}: max|d| {d:.3g} <= {bound:.3g}")


def cmp_depth(name, ref, ours):
    ref, ours = np.asarray(ref, np.float64).ravel(), np.asarray(ours, np.float64).ravel()
    r = (np.abs(ref - ours) / np.abs(ref)).max()
    check(r <= 1e-3, f"{name}: max relative {r:.3g} <= 1e-3")


def cmp_labels(name, ref, ours):
    same = (np.asarray(ref).ravel().astype(np.int64) == np.asarray(ours).ravel().astype(np.int64)).mean()
    check(same >= 0.999, f"{name}: {100 * same:.3f}% equal >= 99.9%")


def cmp_exact(name, ref, ours):
    ref, ours = np.asarray(ref).ravel().astype(np.int64), np.asarray(ours).ravel().astype(np.int64)
    check(ref.shape == ours.shape and np.array_equal(ref, ours),
          f"{name}: identical ({int((ref != ours).sum()) if ref.shape == ours.shape else 'shape'} differ)")


def match_rows(ref, ours, score_col, score_tol, ok, boundary_ties):
    used = [False] * len(ours)
    low = ref[:, score_col].min() if len(ref) else 0
    un_ref = 0
    for r in ref:
        hit = next((j for j, o in enumerate(ours)
                    if not used[j] and abs(r[score_col] - o[score_col]) <= score_tol and ok(r, o)), None)
        if hit is None:
            if not (boundary_ties and r[score_col] <= low + score_tol):
                un_ref += 1
        else:
            used[hit] = True
    un_ours = sum(1 for j, o in enumerate(ours) if not used[j] and
                  not (boundary_ties and o[score_col] <= low + score_tol))
    return un_ref, un_ours


def cmp_pose(name, ref, ours, tol):
    ref, ours = np.asarray(ref, np.float64), np.asarray(ours, np.float64)
    cols = [k for k in range(39) if k != 4]
    ur, uo = match_rows(ref, ours, 4, 1e-4, lambda r, o: np.abs(r[cols] - o[cols]).max() <= tol, True)
    check(ur == 0 and uo == 0, f"{name}: one-to-one (unmatched {ur} ref, {uo} ours of {len(ref)})")


def bev(b):
    c, s = math.cos(b[6]), math.sin(b[6])
    return [(b[0] + c * x - s * y, b[1] + s * x + c * y)
            for x, y in ((b[3] / 2, b[4] / 2), (-b[3] / 2, b[4] / 2), (-b[3] / 2, -b[4] / 2), (b[3] / 2, -b[4] / 2))]


def clip(subject, clipper):
    for i in range(len(clipper)):
        a, b = clipper[i], clipper[(i + 1) % len(clipper)]
        side = lambda p: (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])  # noqa: E731
        out = []
        for j in range(len(subject)):
            p, q = subject[j], subject[(j + 1) % len(subject)]
            sp, sq = side(p), side(q)
            if sp >= 0:
                out.append(p)
            if (sp >= 0) != (sq >= 0):
                t = sp / (sp - sq)
                out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
        subject = out
        if not subject:
            break
    return subject


def area(p):
    return abs(sum(p[i][0] * p[(i + 1) % len(p)][1] - p[i][1] * p[(i + 1) % len(p)][0] for i in range(len(p)))) / 2


def iou3d(a, b):
    inter = area(clip(bev(a), bev(b))) if True else 0
    z = max(0.0, min(a[2] + a[5] / 2, b[2] + b[5] / 2) - max(a[2] - a[5] / 2, b[2] - b[5] / 2))
    inter *= z
    u = a[3] * a[4] * a[5] + b[3] * b[4] * b[5] - inter
    return inter / u if u > 0 else 0.0


def cmp_boxes(name, ref, ours):
    ref, ours = np.asarray(ref, np.float64), np.asarray(ours, np.float64)
    ur, uo = match_rows(ref, ours, 8, 1e-4, lambda r, o: round(r[7]) == round(o[7]) and iou3d(r, o) >= 0.99, False)
    check(ur == 0 and uo == 0 and len(ref) == len(ours),
          f"{name}: {len(ours)} vs {len(ref)} boxes one-to-one (unmatched {ur} ref, {uo} ours)")


def compare(name, ref, ours):
    if name == "head_depth.depth":
        cmp_depth(name, ref, ours)
    elif name == "head_seg.labels":
        cmp_labels(name, ref, ours)
    elif name.endswith("_inds"):
        cmp_exact(name, ref, ours)
    elif name == "head_pose.detections":
        cmp_pose(name, ref, ours, 0.05 * 4)
    elif name == "det.boxes":
        cmp_boxes(name, ref, ours)
    else:
        cmp_plain(name, ref, ours)


NAMES_2D = (["backbone_rgb.c%d" % i for i in range(1, 6)] + ["backbone_spd.s%d" % i for i in range(2, 6)] +
            ["neck.p%d" % i for i in range(2, 6)] +
            ["head_depth.disp0", "head_depth.depth", "head_seg.logits", "head_seg.labels"] +
            ["head_pose." + h for h in ("hm", "wh", "reg", "hps", "hm_hp", "hp_offset")] +
            ["head_pose.detections"])
NAMES_3D = (["backbone_pc.sa%d_%s" % (i, k) for i in range(1, 5) for k in ("xyz", "inds", "features")] +
            ["backbone_pc.fp2_features", "fusion.features", "vgen.vote_xyz", "vgen.vote_features",
             "pnet.scores", "det.boxes"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mmism", required=True)
    ap.add_argument("--weights", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    M = a.mmism
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    root = os.path.join(a.work, "scenes")
    sh([M, "synth", "--out", root, "--scenes", "1", "--frames", "2", "--seed", "11"])
    vid = sorted(os.listdir(root))[0]
    scene = os.path.join(root, vid)
    fdir = os.path.join(scene, vid + "_frames")
    fid = sorted(f[:-4] for f in os.listdir(os.path.join(fdir, "lowres_wide")))[0]
    ts = fid.split("_", 1)[1]

    model, cfg, _ = load_model(a.weights)
    torch.set_num_threads(2)

    # 1. Inputs, decoded independently of the C++ reader.
    rgb = read_png(os.path.join(fdir, "lowres_wide", fid + ".png"))
    depth = read_png(os.path.join(fdir, "lowres_depth", fid + ".png")).astype(np.float32) / np.float32(1000)
    w, h, fx, fy, cx, cy = [float(x) for x in open(os.path.join(fdir, "lowres_wide_intrinsics", fid + ".pincam")).read().split()]
    check((w, h) == (256, 192) and rgb.shape == (192, 256, 3), "synthetic frame is 256x192")
    K = np.array([fx, fy, cx, cy], np.float32)
    pose = traj_pose(os.path.join(fdir, "lowres_wide.traj"), float(ts))
    check(pose is not None, "frame has a pose")

    d1 = os.path.join(a.work, "dump_own")
    inputs = ["input.rgb", "input.sparse", "input.K", "input.pose"]
    sh([M, "dump", "--weights", a.weights, "--scene", scene, "--ts", ts, "--out", d1, "--tensor",
        *inputs, *NAMES_2D, "det.points"])
    ours = lambda d, n: np.load(os.path.join(d, n + ".npy"))  # noqa: E731
    check(np.array_equal(ours(d1, "input.rgb"), rgb.astype(np.float32)), "input.rgb = the PNG's pixels")
    sparse = sparse_from_depth(depth, cfg).numpy()
    check(np.array_equal(ours(d1, "input.sparse"), sparse), "input.sparse = reference sparse_from_depth")
    check(np.array_equal(ours(d1, "input.K"), K), "input.K = the .pincam")
    check(np.abs(ours(d1, "input.pose") - pose).max() < 1e-5, "input.pose = the inverted .traj line")

    # 2. Reference forward on the same input.
    with torch.no_grad():
        ref = model(normalize_rgb(rgb, cfg), torch.from_numpy(sparse), tasks=("depth", "seg", "pose", "det"),
                    K=torch.from_numpy(K), pose=torch.from_numpy(pose), rgb_uint8=torch.from_numpy(rgb))
    for n in NAMES_2D + ["det.points"]:
        compare(n, ref[n].detach().numpy(), ours(d1, n))

    # 3. The 3D branch on the reference's points.
    pts = ref["det.points"].numpy().astype(np.float32)
    pts_path = os.path.join(a.work, "ref_points.npy")
    np.save(pts_path, pts)
    d2 = os.path.join(a.work, "dump_points")
    sh([M, "dump", "--weights", a.weights, "--scene", scene, "--ts", ts, "--points", pts_path, "--out", d2,
        "--tensor", *NAMES_3D])
    with torch.no_grad():
        ref_p = model(normalize_rgb(rgb, cfg), torch.from_numpy(sparse), tasks=("depth", "seg", "det"),
                      K=torch.from_numpy(K), pose=torch.from_numpy(pose), rgb_uint8=torch.from_numpy(rgb),
                      points=torch.from_numpy(pts))
    for n in NAMES_3D:
        compare(n, ref_p[n].detach().numpy(), ours(d2, n))

    # 4. `mmism run` outputs of the same frame.
    out = os.path.join(a.work, "out")
    sh([M, "run", "--weights", a.weights, "--out", out, "--tasks", "depth,seg,pose", "--no-vis",
        "--no-progress", scene])
    mm = read_png(os.path.join(out, vid, "depth", fid + ".png")).astype(np.float64)
    ref_mm = ref["head_depth.depth"].numpy().reshape(192, 256).astype(np.float64) * 1000
    check(np.abs(mm - ref_mm).max() <= 0.5 + 1e-3 * ref_mm.max(), "run depth PNG = reference depth in mm")
    cmp_labels("run seg PNG", ref["head_seg.labels"].numpy(), read_png(os.path.join(out, vid, "seg", fid + ".png")))
    with open(os.path.join(out, vid, "poses.json")) as f:
        people = [p for p in json.load(f) if p["image_id"] == fid]
    det = ref["head_pose.detections"].numpy()
    thr = cfg.get("pose_score_threshold", 0.1)
    want = det[det[:, 4] > thr + 1e-4]
    got = np.array([[p["bbox"][0], p["bbox"][1], p["bbox"][0] + p["bbox"][2], p["bbox"][1] + p["bbox"][3], p["score"]] +
                    [v for k, v in enumerate(p["keypoints"]) if k % 3 != 2] + [0] for p in people]).reshape(-1, 40)
    got_strict = got[got[:, 4] > thr + 1e-4] if len(got) else got
    cmp_pose("run poses.json", want, got_strict, 0.05 * 4)

    if FAILURES:
        print(f"{len(FAILURES)} parity check(s) failed")
        sys.exit(1)
    print("cli parity: all checks passed")


if __name__ == "__main__":
    main()
