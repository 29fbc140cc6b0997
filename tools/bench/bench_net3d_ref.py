#!/usr/bin/python3
"""Per-stage times of the 3D branch in the PyTorch reference (tools/mmism_ref/det3d.py), the
counterpart of bench_net3d's BM_Det3D table. Same frame and weights: a case dir written by
tests/net3d/make_goldens.py (default <build>/golden/net3d_golden/room).

    PYTHONPATH=tools:weights_format /usr/bin/python3 tools/bench/bench_net3d_ref.py \
        [--case DIR] [--threads 1,2] [--iters 3]

The stages are D's functions called one by one (det3d_forward's order) with a timer around
each; the sum is the branch."""
import argparse
import os
import time

import numpy as np
import torch
import torch.nn as nn

import mmism_weights
from mmism_ref import det3d, point_ops


def load_case(case):
    tensors, _, cfg = mmism_weights.load(os.path.join(case, "weights.safetensors"))
    mods = nn.ModuleDict(det3d.build_det3d_modules(cfg))
    missing, unexpected = mods.load_state_dict({k: torch.from_numpy(v.copy()) for k, v in tensors.items()},
                                               strict=False)
    missing = [k for k in missing if not k.endswith("num_batches_tracked")]
    if missing or unexpected:
        raise SystemExit(f"weights do not match the modules: missing {missing[:5]}, unexpected {unexpected[:5]}")
    mods.eval()
    inp = {k: np.load(os.path.join(case, f"in.{k}.npy")) for k in ("depth", "rgb", "K", "pose", "seg_prob")}
    return mods, cfg, inp


class Timer:
    def __init__(self):
        self.ms = {}
        self.order = []

    def __call__(self, name, fn, *a):
        t0 = time.perf_counter()
        r = fn(*a)
        dt = (time.perf_counter() - t0) * 1e3
        if name not in self.ms:
            self.order.append(name)
            self.ms[name] = 0.0
        self.ms[name] += dt
        return r


def sa_timed(T, name, sa, xyz, feats):
    inds = T(name + ".fps", point_ops.furthest_point_sample, xyz, sa.npoint)
    new_xyz = point_ops.gather_points(xyz, inds)
    idx = T(name + ".ball_query", point_ops.ball_query, sa.radius, sa.nsample, xyz, new_xyz)

    def group():
        g = point_ops.group(xyz.t().contiguous(), idx) - new_xyz.t().unsqueeze(-1)
        g = g / torch.tensor(sa.radius, dtype=torch.float32)
        return torch.cat([g, point_ops.group(feats, idx)], dim=0) if feats is not None else g

    x = T(name + ".group", group)
    out = T(name + ".mlp", lambda: torch.amax(sa.mlp_module(x.unsqueeze(0)), dim=3)[0])
    return new_xyz, out, inds


@torch.no_grad()
def run_branch(T, mods, cfg, inp):
    frame = det3d.UprightFrame(torch.from_numpy(inp["pose"]))
    K = torch.from_numpy(inp["K"])
    pts = T("det.sampling", det3d.make_points, torch.from_numpy(inp["depth"]), torch.from_numpy(inp["rgb"]), K,
            frame, cfg)
    p = torch.from_numpy(pts)
    bb = mods["backbone_pc"]
    xyz, feats = p[:, 0:3].contiguous(), p[:, 3:].t().contiguous()
    levels = []
    for k in (1, 2, 3, 4):
        xyz, feats, _ = sa_timed(T, f"backbone_pc.sa{k}", getattr(bb, f"sa{k}"), xyz, feats)
        levels.append((xyz, feats))
    f = T("backbone_pc.fp1", bb.fp1, levels[2][0], levels[3][0], levels[2][1], levels[3][1])
    f = T("backbone_pc.fp2", bb.fp2, levels[1][0], levels[2][0], levels[1][1], f)
    seed_xyz = levels[1][0]
    if "fusion" in mods:
        sem = T("fusion.sample", lambda: torch.from_numpy(det3d.sample_semantics(seed_xyz, inp["seg_prob"], K, frame)))
        f = T("fusion.mlp", mods["fusion"], f, sem)
    vote_xyz, vote_feat = T("vgen", mods["vgen"], seed_xyz, f)
    pn = mods["pnet"]
    agg_xyz, agg, _ = sa_timed(T, "pnet.agg", pn.vote_aggregation, vote_xyz, vote_feat)

    def head():
        x = agg.unsqueeze(0)
        x = torch.relu(pn.bn1(pn.conv1(x)))
        x = torch.relu(pn.bn2(pn.conv2(x)))
        return pn.conv3(x)[0].t().contiguous()

    scores = T("pnet.mlp", head)
    mean_sizes = np.asarray(cfg["det_mean_sizes"], dtype=np.float32)
    dec = T("det.decode", det3d.decode_proposals, scores, agg_xyz, mean_sizes, int(cfg["num_heading_bin"]))
    counts = T("det.decode", det3d.count_points_in_boxes, pts[:, 0:3].astype(np.float64), dec["centre"],
               dec["size"], dec["heading"])

    def nms():
        cand = np.nonzero((counts >= cfg["det_min_points_in_box"]) &
                          (dec["objectness"] > float(np.float32(cfg["det_objectness_threshold"]))))[0]
        lo, hi = det3d.box_bounds(dec["centre"], dec["size"], dec["heading"])
        return det3d.nms_same_class(cand, dec["objectness"], dec["class"], lo, hi,
                                    float(np.float32(cfg["det_nms_iou"])))

    return T("det.nms", nms)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", default=os.path.join(here, "..", "..", "build", "golden", "net3d_golden", "room"))
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--iters", type=int, default=3)
    a = ap.parse_args()
    mods, cfg, inp = load_case(a.case)
    results = {}
    for t in [int(x) for x in a.threads.split(",")]:
        torch.set_num_threads(t)
        run_branch(Timer(), mods, cfg, inp)  # warm-up
        T = Timer()
        for _ in range(a.iters):
            keep = run_branch(T, mods, cfg, inp)
        results[t] = ({k: v / a.iters for k, v in T.ms.items()}, T.order, len(keep))
    order = results[min(results)][1]
    print(f"PyTorch reference {torch.__version__}, 3D branch, mean ms over {a.iters} runs ({a.case})")
    print(f"{'stage':34s}" + "".join(f" {str(t) + ' thr':>10s}" for t in results))
    for name in order:
        print(f"{name:34s}" + "".join(f" {results[t][0].get(name, 0):10.2f}" for t in results))
    print(f"{'total':34s}" + "".join(f" {sum(results[t][0].values()):10.2f}" for t in results))
    pops = {t: sum(v for k, v in results[t][0].items() if k.endswith((".fps", ".ball_query", ".group"))) for t in results}
    print(f"{'fps + ball query + grouping':34s}" + "".join(f" {pops[t]:10.2f}" for t in results))
    print("boxes kept:", results[min(results)][2])


if __name__ == "__main__":
    main()
