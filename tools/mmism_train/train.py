"""Train the MMISM reference model (tools/mmism_ref) with the paper's multi-task recipe
(docs/training.md). Run through `tools/train`; multi-GPU / multi-node with torchrun.

    tools/train DATA... --out OUT [--tasks depth,seg,pose,det,ego] [--coco FILE.json ...]
                [--det-points predicted|lidar] [--freeze backbone_rgb,...] [--batch 4]
                [--epochs 100] [--resume] [--val SCENES --val-every N] [--device cpu|cuda]

Exit codes: 0 done, 2 usage error or unusable data, 130 interrupted (checkpoint written).
"""
import argparse
import contextlib
import datetime
import json
import os
import signal
import sys
import time

import torch
import torch.distributed as dist

from mmism_ref.config import ALL_TASKS, make_config
from mmism_ref.model import MMISM
from .curves import plot_curves
from .datasets import CocoDataset, DataError, FrameDataset
from .objective import (PRECISIONS, MultiTaskObjective, collate_coco, collate_frames,
                        resolve_precision)
from .photometric import fused_ops
from .point_ops_hook import CachedOps, fast_ops
from .validate import ValidationError, validate

FRAME_TASKS = ("depth", "seg", "det", "ego")


class TrainError(Exception):
    pass


def parse_args(argv):
    p = argparse.ArgumentParser(prog="train", description=__doc__.split("\n\n")[0])
    p.add_argument("data", nargs="+", help="ARKitScenes scene folder(s) or folder(s) of scenes")
    p.add_argument("--out", required=True, help="output folder (checkpoints, log, curves)")
    p.add_argument("--tasks", default=",".join(ALL_TASKS), help="comma list of " + ",".join(ALL_TASKS))
    p.add_argument("--split-csv", help="ARKitScenes split/metadata csv (video_id, fold columns)")
    p.add_argument("--split", default="Training", help="fold of --split-csv to train on")
    p.add_argument("--seg-teacher", help="folder of <id>_<ts>.png/.npy teacher labels "
                   "(default: <scene>/<id>_frames/seg_teacher)")
    p.add_argument("--coco", action="append", default=[], help="COCO person_keypoints json "
                   "(repeatable; default: <scene>/<id>_frames/person_keypoints.json files)")
    p.add_argument("--coco-images", help="image folder of the --coco files")
    p.add_argument("--no-pose-augment", action="store_true",
                   help="train pose on the letterboxed COCO images as they are (default: "
                        "CenterNet's random scale 0.6-1.3, shift ±10%% and horizontal flip)")
    p.add_argument("--det-points", choices=("predicted", "lidar"), default="predicted")
    p.add_argument("--dense-lidar", action="store_true", help="L_sparse also over every lidar pixel")
    p.add_argument("--freeze", default="", help="comma list of top-level modules to freeze")
    p.add_argument("--init", help="state_dict to start from (partial, e.g. a 2D-trained model)")
    p.add_argument("--reinit", default="",
                   help="comma list of top-level modules that start from their seeded initial "
                        "weights instead of --init's (e.g. a head to train again)")
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--lr-depth", type=float, default=1e-4, help="learning rate of head_depth.*")
    p.add_argument("--batch", type=int, default=4, help="samples per process and micro-batch")
    p.add_argument("--accum", type=int, default=1, help="micro-batches per optimiser step")
    p.add_argument("--epochs", type=int, default=100)
    p.add_argument("--max-steps", type=int, default=0, help="stop after this many steps in all")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    p.add_argument("--precision", choices=("auto",) + PRECISIONS, default="auto",
                   help="bf16: the networks under bfloat16 autocast, losses in float32; auto: "
                        "bf16 where the CPU/GPU has it in hardware, else fp32 (docs/training.md §5)")
    p.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    p.add_argument("--size", default="256x192", help="training input WxH (multiple of 32)")
    p.add_argument("--num-points", type=int, default=20000, help="3D branch points per frame")
    p.add_argument("--cache-frames", type=int, default=1024,
                   help="--det-points lidar: frames whose point-op indices are kept (~1.5 MB each)")
    p.add_argument("--sync-bn", action="store_true", help="SyncBatchNorm across GPUs (CUDA only)")
    p.add_argument("--resume", action="store_true", help="continue from OUT/last.pth")
    p.add_argument("--val", action="append", default=[], help="validation scenes (mmism run)")
    p.add_argument("--val-every", type=int, default=0, help="validate every N epochs (0: never)")
    p.add_argument("--mmism", help="the mmism command line for validation (default build/mmism)")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    tasks = [t.strip() for t in a.tasks.split(",") if t.strip()]
    bad = [t for t in tasks if t not in ALL_TASKS]
    if bad or not tasks:
        p.error(f"--tasks: unknown task(s) {bad} (known: {','.join(ALL_TASKS)})")
    # depth is learnt through the ego-motion head's photometric loss and ego only through it
    if "depth" in tasks or "ego" in tasks:
        tasks += [t for t in ("depth", "ego") if t not in tasks]
    a.tasks = [t for t in ALL_TASKS if t in tasks]
    try:
        w, h = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        p.error("--size must be WxH, e.g. 256x192")
    if w % 32 or h % 32 or w <= 0 or h <= 0:
        p.error("--size: width and height must be positive multiples of 32")
    a.width, a.height = w, h
    if a.batch < 1 or a.accum < 1:
        p.error("--batch and --accum must be >= 1")
    if a.val_every and not a.val:
        p.error("--val-every needs --val SCENES")
    return a


# ---- setup ----------------------------------------------------------------------------------

def top_modules(model, names, flag):
    """The comma list `names` of top-level modules of `model`; an unknown name is an error."""
    out = [n.strip() for n in names.split(",") if n.strip()]
    for n in out:
        if not isinstance(getattr(model, n, None), torch.nn.Module):
            raise TrainError(f"{flag}: no module {n!r} in the model "
                             f"(has {', '.join(k for k, _ in model.named_children())})")
    return out


def build_model(args):
    # det's parts include the depth head and (with semantic fusion) the seg head: the model is
    # built with those tasks so its forward computes them (their losses only if asked for).
    tasks = list(args.tasks)
    if "det" in tasks:
        tasks += [t for t in ("depth", "seg") if t not in tasks]
    cfg = make_config({"tasks": [t for t in ALL_TASKS if t in tasks], "num_points": args.num_points})
    torch.manual_seed(args.seed)
    model = MMISM(cfg)
    if "det" in args.tasks and not model.has_det3d:
        raise TrainError("task det: the 3D branch (tools/mmism_ref/det3d.py) is not available")
    reinit = top_modules(model, args.reinit, "--reinit")
    fresh = {k: v.clone() for k, v in model.state_dict().items() if k.split(".")[0] in reinit}
    if args.init:
        obj = torch.load(args.init, map_location="cpu")
        sd = obj.get("state_dict", obj) if isinstance(obj, dict) else obj
        missing, unexpected = model.load_state_dict(sd, strict=False)
        # Tensors of tasks this stage does not build (e.g. the pose and ego heads in a det-only
        # stage after a 2D stage) ride along unchanged into every checkpoint of this run, so a
        # staged schedule ends in one complete checkpoint.
        model.carried_tensors = {k: sd[k] for k in unexpected}
        print(f"mmism_train: --init {args.init}: {len(sd)} tensors, {len(missing)} left as "
              f"initialised, {len(unexpected)} carried unchanged", file=sys.stderr)
    model.load_state_dict(fresh, strict=False)
    frozen = top_modules(model, args.freeze, "--freeze")
    for n in frozen:
        for q in getattr(model, n).parameters():
            q.requires_grad_(False)
    return model, frozen


def set_train_mode(model, frozen):
    """BatchNorm in train mode except in frozen stages (docs/training.md §4)."""
    model.train()
    for n in frozen:
        getattr(model, n).eval()


def make_optimizer(model, args):
    depth = [q for n, q in model.named_parameters() if q.requires_grad and n.startswith("head_depth.")]
    rest = [q for n, q in model.named_parameters() if q.requires_grad and not n.startswith("head_depth.")]
    groups = [{"params": rest, "lr": args.lr, "name": "default"}]
    if depth:
        groups.append({"params": depth, "lr": args.lr_depth, "name": "head_depth"})
    return torch.optim.Adam(groups)


def find_coco(args, frames):
    if args.coco:
        return args.coco
    if frames is None:
        return []
    return [p for p in (os.path.join(s.frames_dir, "person_keypoints.json") for s in frames.scenes)
            if os.path.isfile(p)]


def build_data(args, cfg):
    frames = coco = None
    if any(t in args.tasks for t in FRAME_TASKS):
        split = (args.split_csv, args.split) if args.split_csv else None
        frames = FrameDataset(args.data, cfg, args.width, args.height, split, args.seg_teacher,
                              neighbours="depth" in args.tasks)
    if "pose" in args.tasks:
        if frames is None:  # pose alone: the positional data may name the COCO files
            args.coco = args.coco or [d for d in args.data if d.endswith(".json")]
        files = find_coco(args, frames)
        if not files:
            raise DataError("task pose needs COCO person keypoints: give --coco "
                            "annotations/person_keypoints_<split>.json")
        coco = CocoDataset(files, args.coco_images, args.width, args.height, cfg["pose_num_joints"],
                           augment=not args.no_pose_augment)
    return frames, coco


# ---- the schedule ---------------------------------------------------------------------------

def epoch_order(n, seed, epoch, salt):
    g = torch.Generator().manual_seed(seed * 1_000_003 + epoch * 7919 + salt)
    return torch.randperm(n, generator=g).tolist()


def micro_batch(ds, order, epoch, step, micro, rank, world, args, collate):
    """The samples of (step, micro-batch, rank), augmentation included: a fixed function of the
    seed, so a resumed or distributed run sees exactly the samples of an uninterrupted
    single-process one."""
    if ds is None:
        return None
    chunk = args.batch * world * args.accum
    start = step * chunk + (micro * world + rank) * args.batch
    samples = [ds.load(order[(start + i) % len(order)], seed=[args.seed, epoch, start + i])
               for i in range(args.batch)]
    samples = [s for s in samples if s is not None]
    return collate(samples) if samples else None


def steps_per_epoch(frames, coco, args, world):
    n = len(frames) if frames is not None else len(coco)
    return max(1, n // (args.batch * world * args.accum))


# ---- checkpoints and logs -------------------------------------------------------------------

def save_checkpoint(path, model, opt, epoch, step, global_step, args):
    tmp = path + ".tmp"
    state = model.state_dict()
    for k, v in getattr(model, "carried_tensors", {}).items():
        state.setdefault(k, v)
    torch.save({"state_dict": state, "config": model.cfg,
                "optimizer": opt.state_dict(), "epoch": epoch, "step": step,
                "global_step": global_step, "tasks": list(args.tasks),
                "args": {k: v for k, v in vars(args).items()}}, tmp)
    os.replace(tmp, path)


def trim_log(path, global_step):
    """On resume: keep the log up to the checkpoint's step (later lines are redone)."""
    if not os.path.isfile(path):
        return
    with open(path) as f:
        rows = [json.loads(line) for line in f if line.strip()]
    with open(path, "w") as f:
        for r in rows:
            if r.get("step", 0) <= global_step:
                f.write(json.dumps(r) + "\n")


def average_parts(parts_list, world):
    """Mean of each loss over the micro-batches (and ranks) that had it."""
    if world > 1:
        gathered = [None] * world
        dist.all_gather_object(gathered, parts_list)
        parts_list = [p for g in gathered for p in g]
    out = {}
    for k in sorted({k for p in parts_list for k in p}):
        vals = [p[k] for p in parts_list if k in p]
        out[k] = sum(vals) / len(vals)
    return out


class StopRequest:
    """Ctrl-C sets a flag that the loop reads between steps (a step is never cut in half, so
    the checkpoint is exact); a second Ctrl-C interrupts at once. All ranks stop together."""

    def __init__(self):
        self.requested = False
        self.saved = signal.signal(signal.SIGINT, self._handler)

    def _handler(self, signum, frame):
        self.requested = True
        signal.signal(signal.SIGINT, self.saved)

    def now(self, world):
        if world <= 1:
            return self.requested
        flag = torch.tensor([1.0 if self.requested else 0.0])
        dist.all_reduce(flag, op=dist.ReduceOp.MAX)
        return bool(flag.item())

    def restore(self):
        signal.signal(signal.SIGINT, self.saved)


# ---- main -----------------------------------------------------------------------------------

def init_distributed(args):
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return 0, 1
    backend = "nccl" if args.device == "cuda" else "gloo"
    # A peer that never arrives is an error after two minutes, not a hang.
    dist.init_process_group(backend, timeout=datetime.timedelta(seconds=120))
    if args.device == "cuda":
        torch.cuda.set_device(int(os.environ.get("LOCAL_RANK", "0")))
    return dist.get_rank(), world


def train(args):
    if args.threads:
        torch.set_num_threads(args.threads)
    rank, world = init_distributed(args)
    device = torch.device("cuda" if args.device == "cuda" else "cpu")
    if args.device == "cuda" and not torch.cuda.is_available():
        raise TrainError("--device cuda: no CUDA device available")
    try:
        args.precision = resolve_precision(args.precision, device)  # the checkpoint records it
    except ValueError as e:
        raise TrainError(str(e))
    model, frozen = build_model(args)
    frames, coco = build_data(args, model.cfg)
    ops = cache = None
    if "depth" in args.tasks and device.type == "cpu":
        fused_ops(quiet=rank != 0)  # look the C++ photometric error up now, not mid-step
    if "det" in args.tasks:
        ops, name = fast_ops(quiet=rank != 0)
        if args.det_points == "lidar":
            cache = CachedOps(ops, args.cache_frames)
    os.makedirs(args.out, exist_ok=True)
    last = os.path.join(args.out, "last.pth")
    log_path = os.path.join(args.out, "log.jsonl")
    opt = make_optimizer(model, args)
    epoch, step, global_step = 0, 0, 0
    if args.resume:
        if not os.path.isfile(last):
            raise TrainError(f"--resume: {last} does not exist")
        ck = torch.load(last, map_location="cpu")
        own = model.state_dict()
        model.load_state_dict({k: v for k, v in ck["state_dict"].items() if k in own})
        model.carried_tensors = {k: v for k, v in ck["state_dict"].items() if k not in own}
        opt.load_state_dict(ck["optimizer"])
        epoch, step, global_step = ck["epoch"], ck["step"], ck["global_step"]
        if rank == 0:
            trim_log(log_path, global_step)
    elif rank == 0 and os.path.exists(log_path):
        os.remove(log_path)
    model.to(device)
    objective = MultiTaskObjective(model, args.tasks, args.det_points, args.dense_lidar, ops, cache,
                                   args.precision)
    runner = objective
    if world > 1:
        if args.sync_bn and args.device == "cuda":
            torch.nn.SyncBatchNorm.convert_sync_batchnorm(model)
        ids = [device.index if device.index is not None else torch.cuda.current_device()] \
            if device.type == "cuda" else None
        runner = torch.nn.parallel.DistributedDataParallel(objective, device_ids=ids,
                                                           find_unused_parameters=True)
    n_steps = steps_per_epoch(frames, coco, args, world)
    log = open(log_path, "a") if rank == 0 else None
    stop = StopRequest()
    try:
        while epoch < args.epochs and not (args.max_steps and global_step >= args.max_steps):
            set_train_mode(model, frozen)
            f_order = epoch_order(len(frames), args.seed, epoch, 1) if frames else None
            c_order = epoch_order(len(coco), args.seed, epoch, 2) if coco else None
            bar = None
            if rank == 0 and not args.no_progress:
                from tqdm import tqdm
                bar = tqdm(total=n_steps, initial=step, desc=f"epoch {epoch}", unit="step",
                           dynamic_ncols=True, file=sys.stderr)
            while step < n_steps:
                if args.max_steps and global_step >= args.max_steps:
                    break
                if stop.now(world):
                    raise KeyboardInterrupt
                t0 = time.perf_counter()
                opt.zero_grad(set_to_none=True)
                parts, count = [], 0
                for m in range(args.accum):
                    fb = micro_batch(frames, f_order, epoch, step, m, rank, world, args, collate_frames)
                    cb = micro_batch(coco, c_order, epoch, step, m, rank, world, args, collate_coco)
                    count += (len(fb["samples"]) if fb else 0) + (cb["rgb"].shape[0] if cb else 0)
                    sync = runner.no_sync() if world > 1 and m < args.accum - 1 else contextlib.nullcontext()
                    with sync:
                        total, p = runner(fb, cb)
                        (total / args.accum).backward()
                    p["total"] = float(total.detach())
                    parts.append(p)
                opt.step()
                step += 1
                global_step += 1
                loss = average_parts(parts, world)
                dt = time.perf_counter() - t0
                rate = count * world / dt
                if rank == 0:
                    log.write(json.dumps({"step": global_step, "epoch": epoch, "loss": loss,
                                          "lr": {g["name"]: g["lr"] for g in opt.param_groups},
                                          "samples_per_s": rate}) + "\n")
                    log.flush()
                    if bar:
                        bar.set_postfix({k: f"{v:.3g}" for k, v in loss.items()
                                         if "_" not in k} | {"samples/s": f"{rate:.2f}"})
                        bar.update(1)
            if bar:
                bar.close()
            if step >= n_steps:
                epoch, step = epoch + 1, 0
                if rank == 0:
                    save_checkpoint(os.path.join(args.out, f"ckpt_{epoch}.pth"), model, opt,
                                    epoch, 0, global_step, args)
                    save_checkpoint(last, model, opt, epoch, 0, global_step, args)
                    plot_curves(log_path, os.path.join(args.out, "curves.png"))
                    if args.val_every and epoch % args.val_every == 0:
                        run_validation(args, last, epoch, log)
        if rank == 0:
            save_checkpoint(last, model, opt, epoch, step, global_step, args)
            plot_curves(log_path, os.path.join(args.out, "curves.png"))
    except KeyboardInterrupt:
        if rank == 0:
            save_checkpoint(last, model, opt, epoch, step, global_step, args)
            print(f"\nmmism_train: interrupted; checkpoint {last} (step {global_step}); "
                  "continue with --resume", file=sys.stderr)
        return 130
    finally:
        stop.restore()
        if log:
            log.close()
        if world > 1:
            # No destroy_process_group(): in torch 1.13 tearing down gloo can deadlock (the
            # Reducer's ~ProcessGroupGloo joins a worker thread that waits for the GIL the
            # main thread holds); seen in CI. All ranks meet here, then leave (see main).
            dist.barrier()
    return 0


def run_validation(args, checkpoint, epoch, log):
    out = os.path.join(args.out, "val")
    try:
        metrics = validate(checkpoint, args.val, out, args.mmism)
    except ValidationError as e:
        print(f"mmism_train: validation after epoch {epoch}: {e}", file=sys.stderr)
        metrics = {"error": str(e)}
    log.write(json.dumps({"epoch": epoch, "val": metrics}) + "\n")
    log.flush()


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        rc = train(args)
    except (TrainError, DataError) as e:
        print(f"train: {e}", file=sys.stderr)
        rc = 2
    if dist.is_available() and dist.is_initialized():
        # a torchrun worker: exit without running the process group's destructors (above)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)
    return rc


if __name__ == "__main__":
    sys.exit(main())
