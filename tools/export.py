#!/usr/bin/python3
"""Export a PyTorch checkpoint (or random test weights) of the reference model MMISM to an mmism
weights file (weights_format/SPEC.md).

    export.py [CHECKPOINT] --out FILE [--random --seed S] [--fp16 | --bf16] [--tasks LIST]
              [--selftest] [--config JSON_FILE]

CHECKPOINT: a state_dict, or a dict holding one under 'state_dict' or 'model' (an optional
'config' dict there is merged into the config), or a pickled nn.Module. A 'module.' prefix on
every key (DataParallel) is stripped. num_batches_tracked buffers are dropped.
--tasks: comma list of depth,seg,pose,det,ego; only the tensors those tasks need are written
(default: all tasks with --random; the tasks whose heads are in the checkpoint otherwise).
--selftest: store the deterministic self-test frame (selftest.rgb uint8 values as F32 192x256x3,
selftest.sparse 1x2x48x64, selftest.K fx,fy,cx,cy, selftest.pose 4x4 camera->world) and the
reference outputs selftest.<dump name>, per task present (mmism_ref/selftest.py SELFTEST_OUTPUTS):
  depth: backbone_rgb.c5, backbone_spd.s5, head_depth.disp0, head_depth.depth
  seg:   backbone_rgb.c5, neck.p5, head_seg.logits, head_seg.labels
  pose:  backbone_rgb.c5, neck.p5, head_pose.{hm,wh,reg,hps,hm_hp,hp_offset,detections,joint_scores}
  ego:   ego.features, head_egomotion.pose (the self-test frame as previous AND current frame)
  det:   every tensor det3d returns (det.points, backbone_pc.*, fusion.features, vgen.*,
         pnet.scores, det.boxes, ...)
Always F32; with --fp16/--bf16 they are computed from the rounded weights the file holds.
Exit codes: 0 ok, 2 usage error or unusable checkpoint (missing / unexpected / mis-shaped keys).
"""
import argparse
import json
import os
import sys

import torch

import mmism_weights
from mmism_ref.config import ALL_TASKS, TASK_OWN_PREFIXES, make_config, prefixes_for_tasks
from mmism_ref.det3d_loader import load_det3d
from mmism_ref.init_random import init_random
from mmism_ref.model import MMISM
from mmism_ref.selftest import selftest_tensors


class ExportError(Exception):
    pass


def parse_args(argv):
    p = argparse.ArgumentParser(prog="export", description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint", nargs="?", help="PyTorch checkpoint / state_dict file")
    p.add_argument("--out", required=True, help="weights file to write")
    p.add_argument("--random", action="store_true", help="random test weights (init_random)")
    p.add_argument("--seed", type=int, default=0, help="seed for --random and the self-test frame")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--fp16", action="store_true", help="store tensors as F16")
    g.add_argument("--bf16", action="store_true", help="store tensors as BF16")
    p.add_argument("--tasks", help="comma list of " + ",".join(ALL_TASKS))
    p.add_argument("--selftest", action="store_true", help="store a self-test vector")
    p.add_argument("--config", help="JSON file of config keys overriding the defaults")
    a = p.parse_args(argv)
    if bool(a.checkpoint) == bool(a.random):
        p.error("give exactly one of CHECKPOINT or --random")
    return a


def parse_tasks(text):
    tasks = [t.strip() for t in text.split(",") if t.strip()]
    bad = [t for t in tasks if t not in ALL_TASKS]
    if bad or not tasks:
        raise ExportError(f"--tasks: unknown task(s) {bad} (known: {','.join(ALL_TASKS)})")
    return [t for t in ALL_TASKS if t in tasks]  # canonical order, unique


def load_checkpoint(path):
    """-> (state_dict {name: tensor}, config overrides dict)."""
    try:
        obj = torch.load(path, map_location="cpu")
    except Exception as e:  # noqa: BLE001 - any unreadable file is a usage error
        raise ExportError(f"{path}: cannot read checkpoint: {e}")
    cfg = {}
    if isinstance(obj, torch.nn.Module):
        obj = obj.state_dict()
    if isinstance(obj, dict):
        if isinstance(obj.get("config"), dict):
            cfg = obj["config"]
        for key in ("state_dict", "model"):
            if isinstance(obj.get(key), dict):
                obj = obj[key]
                break
            if isinstance(obj.get(key), torch.nn.Module):
                obj = obj[key].state_dict()
                break
    if not isinstance(obj, dict):
        raise ExportError(f"{path}: not a state_dict or checkpoint dict ({type(obj).__name__})")
    sd = {}
    bad = []
    for k, v in obj.items():
        if not isinstance(k, str) or not torch.is_tensor(v):
            if k == "config":
                continue
            bad.append(str(k))
            continue
        sd[k] = v
    if bad:
        raise ExportError(f"{path}: entries that are not tensors: {', '.join(bad[:20])}")
    if sd and all(k.startswith("module.") for k in sd):
        sd = {k[len("module."):]: v for k, v in sd.items()}
    sd = {k: v for k, v in sd.items() if not k.endswith("num_batches_tracked")}
    return sd, cfg


def tasks_in_checkpoint(sd):
    return [t for t in ALL_TASKS
            if any(k.startswith(TASK_OWN_PREFIXES[t]) for k in sd)]


def check_keys(sd, cfg, tasks, source):
    """Missing / unexpected / mis-shaped keys -> ExportError listing all of them."""
    universe = MMISM(dict(cfg, tasks=list(ALL_TASKS))).state_dict()
    universe = {k: v for k, v in universe.items() if not k.endswith("num_batches_tracked")}
    prefixes = prefixes_for_tasks(tasks, cfg)
    expected = [k for k in universe if k.startswith(prefixes)]
    missing = [k for k in expected if k not in sd]
    unexpected = sorted(k for k in sd if k not in universe)
    shapes = [f"{k}: checkpoint {tuple(sd[k].shape)}, model {tuple(universe[k].shape)}"
              for k in expected if k in sd and tuple(sd[k].shape) != tuple(universe[k].shape)]
    lines = []
    if missing:
        lines.append(f"missing keys ({len(missing)}):")
        lines += ["  " + k for k in missing]
    if unexpected:
        hint = "" if load_det3d() is not None else " (det3d.py absent: 3D keys unknown)"
        lines.append(f"unexpected keys ({len(unexpected)}){hint}:")
        lines += ["  " + k for k in unexpected]
    if shapes:
        lines.append(f"wrong shapes ({len(shapes)}):")
        lines += ["  " + s for s in shapes]
    if lines:
        raise ExportError(f"{source}: checkpoint does not match the model for tasks "
                          f"{','.join(tasks)}\n" + "\n".join(lines))
    return expected


@torch.no_grad()
def round_weights_(model, dtype):
    """Round every float tensor of the model to the file dtype and back (what a reader sees)."""
    tdt = {"F16": torch.float16, "BF16": torch.bfloat16}[dtype]
    for t in list(model.parameters()) + list(model.buffers()):
        if t.is_floating_point():
            t.copy_(t.to(tdt).to(torch.float32))


def export(a):
    overrides = {}
    if a.config:
        try:
            with open(a.config) as f:
                overrides = json.load(f)
        except (OSError, ValueError) as e:
            raise ExportError(f"{a.config}: cannot read config JSON: {e}")
    sd = None
    if a.checkpoint:
        sd, ck_cfg = load_checkpoint(a.checkpoint)
        overrides = dict(ck_cfg, **overrides)
    overrides.pop("tasks", None)
    try:
        cfg = make_config(overrides)
    except (KeyError, ValueError) as e:
        raise ExportError(f"config: {e}")

    have_det3d = load_det3d() is not None
    if a.tasks:
        tasks = parse_tasks(a.tasks)
        if "det" in tasks and not have_det3d:
            raise ExportError("task det requested but tools/mmism_ref/det3d.py is not available")
    elif a.random:
        tasks = [t for t in ALL_TASKS if t != "det" or have_det3d]
        if not have_det3d:
            print("export: det3d.py not available, exporting without det", file=sys.stderr)
    else:
        tasks = tasks_in_checkpoint(sd)
        if not tasks:
            raise ExportError(f"{a.checkpoint}: no task heads found "
                              f"(no key starts with any of {sorted(sum(TASK_OWN_PREFIXES.values(), ()))})")
    cfg["tasks"] = tasks

    model = MMISM(cfg)
    if sd is not None:
        expected = check_keys(sd, cfg, tasks, a.checkpoint)
        model.load_state_dict({k: sd[k].to(torch.float32) for k in expected}, strict=False)
    else:
        init_random(model, a.seed)
    model.eval()

    dtype = "F16" if a.fp16 else "BF16" if a.bf16 else "F32"
    if dtype != "F32":
        round_weights_(model, dtype)
    prefixes = prefixes_for_tasks(tasks, cfg)
    tensors = {k: v.detach().cpu().numpy() for k, v in model.state_dict().items()
               if not k.endswith("num_batches_tracked") and k.startswith(prefixes)}
    extra = {}
    if a.selftest:
        tensors.update(selftest_tensors(model, a.seed))
        extra["selftest"] = "1"
    if a.random:  # so every output made from these weights can say they are untrained
        extra["random_init"] = "true"
    out_dir = os.path.dirname(os.path.abspath(a.out))
    if not os.path.isdir(out_dir):
        raise ExportError(f"--out: directory {out_dir} does not exist")
    mmism_weights.save(a.out, tensors, cfg, dtype=dtype, keep_f32=("selftest.",),
                       metadata_extra=extra or None)
    n_self = sum(1 for k in tensors if k.startswith("selftest."))
    print(f"export: wrote {a.out}: tasks {','.join(tasks)}, {len(tensors) - n_self} weight tensors"
          f" ({dtype}), {n_self} self-test tensors, {os.path.getsize(a.out)} bytes")


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        export(a)
    except ExportError as e:
        print(f"export: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
