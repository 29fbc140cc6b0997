"""One training step's loss as a module (so DistributedDataParallel wraps exactly one forward):
L = 0.05·L_depth + L_seg + L_det + L_pose over the tasks trained (docs/training.md §2).
Frame batches train depth/ego, seg and det; COCO batches train pose only."""
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from .datasets import SEG_IGNORE
from .depth_loss import axisangle_to_matrix, depth_loss, invert_rigid
from .det_train import det_end_points
from .losses import centernet_focal_loss, reg_l1_loss, votenet_loss

TASK_WEIGHTS = {"depth": 0.05, "seg": 1.0, "det": 1.0, "pose": 1.0}
POSE_WEIGHTS = {"hm": 1.0, "wh": 0.1, "reg": 1.0, "hps": 1.0, "hm_hp": 1.0, "hp_offset": 1.0}
KD_TEMPERATURE = 1.0
PRECISIONS = ("fp32", "bf16")


def native_bf16(device):
    """Whether `device` computes bfloat16 in hardware: a CUDA device that supports it, or a CPU
    with AVX512-BF16 or AMX (elsewhere oneDNN emulates bf16, slower than float32)."""
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    try:
        with open("/proc/cpuinfo") as f:
            flags = f.read()
    except OSError:
        return False
    return "avx512_bf16" in flags or "amx_bf16" in flags


def resolve_precision(name, device):
    """--precision auto|fp32|bf16 -> fp32 or bf16 (auto: bf16 where native_bf16)."""
    if name == "auto":
        return "bf16" if native_bf16(device) else "fp32"
    if name == "bf16" and device.type == "cuda" and not torch.cuda.is_bf16_supported():
        raise ValueError("--precision bf16: this GPU has no bfloat16; use --precision fp32")
    return name


def normalize(rgb_uint8, cfg):
    """(B,H,W,3) uint8 tensor -> (B,3,H,W) normalised as mmism_ref.preprocess."""
    x = rgb_uint8.permute(0, 3, 1, 2).float() / 255.0
    mean = torch.tensor(cfg["rgb_mean"], dtype=torch.float32, device=x.device).view(1, 3, 1, 1)
    std = torch.tensor(cfg["rgb_std"], dtype=torch.float32, device=x.device).view(1, 3, 1, 1)
    return (x - mean) / std


def to_device(batch, device):
    """Tensors of a collated batch onto the model's device (the sample dicts stay numpy)."""
    if batch is None:
        return None
    return {k: v.to(device) if torch.is_tensor(v) else v for k, v in batch.items()}


def sparse_grid(depth, cfg):
    """(B,H,W) metres -> (B,2,H/4,W/4): D[4r+2][4c+2]; 0, NaN, <0, > max_depth missing (§0)."""
    s = depth[:, 2::4, 2::4]
    valid = torch.isfinite(s) & (s > 0) & (s <= np.float32(cfg["max_depth"]))
    return torch.stack([torch.where(valid, s, torch.zeros_like(s)), valid.float()], 1)


def collate_frames(samples):
    st = lambda k: torch.from_numpy(np.stack([s[k] for s in samples]))  # noqa: E731
    return {"rgb": st("rgb"), "depth": st("depth"), "K": st("K"),
            "has_depth": torch.tensor([s["has_depth"] for s in samples]),
            "nbr_rgb": torch.from_numpy(np.stack([np.stack(s["nbr_rgb"]) for s in samples])),
            "nbr_depth": torch.from_numpy(np.stack([np.stack(s["nbr_depth"]) for s in samples])),
            "nbr_valid": st("nbr_valid"), "samples": samples}


def collate_coco(samples):
    return {k: torch.from_numpy(np.stack([s[k] for s in samples])) for k in samples[0]}


def pixel_cross_entropy(logits, labels):
    """F.cross_entropy(logits (B,C,H,W), labels (B,H,W), ignore_index=255), computed with the
    classes contiguous: torch's CPU log_softmax over dim 1 of an NCHW map is strided and took a
    third of a 2D training step (150 classes x 256 x 192). Channels-last logits need no copy."""
    c = logits.shape[1]
    flat = logits.permute(0, 2, 3, 1).reshape(-1, c)
    return F.cross_entropy(flat, labels.reshape(-1), ignore_index=SEG_IGNORE)


def seg_loss(logits, samples, size):
    """Hard teacher labels: cross-entropy of the upsampled logits (ignore 255); soft (npy):
    T²·KL(p_teacher^(1/T) ‖ softmax(z/T)) at the teacher's resolution. Mean over samples.
    The logits are upsampled channels-last: 2.5x faster than NCHW, and the classes come out
    contiguous for the cross-entropy."""
    terms = []
    logits_cl = logits.contiguous(memory_format=torch.channels_last)
    for b, s in enumerate(samples):
        if "seg_hard" in s:
            lab = torch.from_numpy(s["seg_hard"])[None].to(logits.device)
            if (lab != SEG_IGNORE).any():
                up = F.interpolate(logits_cl[b:b + 1], size=size, mode="bilinear",
                                   align_corners=False)
                terms.append(pixel_cross_entropy(up, lab))
        elif "seg_soft" in s:
            p = torch.from_numpy(s["seg_soft"])[None].to(logits.device).clamp_min(0)
            z = logits[b:b + 1]
            if p.shape[-2:] != z.shape[-2:]:
                p = F.interpolate(p, size=z.shape[-2:], mode="bilinear", align_corners=False)
            T = KD_TEMPERATURE
            pt = p ** (1 / T)
            pt = pt / pt.sum(1, keepdim=True).clamp_min(1e-12)
            logq = F.log_softmax(z / T, 1)
            kl = (pt * (torch.log(pt.clamp_min(1e-12)) - logq)).sum(1).mean()
            terms.append(T * T * kl)
    return torch.stack(terms).mean() if terms else None


def pose_loss(heads, t):
    """CenterNet multi_pose loss with its default weights."""
    sig = lambda x: torch.clamp(torch.sigmoid(x), 1e-4, 1 - 1e-4)  # noqa: E731
    parts = {"pose_hm": centernet_focal_loss(sig(heads["hm"]), t["hm"]),
             "pose_hm_hp": centernet_focal_loss(sig(heads["hm_hp"]), t["hm_hp"]),
             "pose_wh": reg_l1_loss(heads["wh"], t["reg_mask"], t["ind"], t["wh"]),
             "pose_reg": reg_l1_loss(heads["reg"], t["reg_mask"], t["ind"], t["reg"]),
             "pose_hps": reg_l1_loss(heads["hps"], t["hps_mask"], t["ind"], t["hps"]),
             "pose_hp_offset": reg_l1_loss(heads["hp_offset"], t["hp_mask"], t["hp_ind"],
                                           t["hp_offset"])}
    total = sum(POSE_WEIGHTS[k[5:]] * v for k, v in parts.items())
    return total, parts


def as_float32(x):
    """Floating tensors (also inside a dict) back to float32: the losses and the pose / warp
    geometry always run in float32."""
    if isinstance(x, dict):
        return {k: as_float32(v) for k, v in x.items()}
    return x.float() if torch.is_tensor(x) and x.is_floating_point() else x


class MultiTaskObjective(nn.Module):
    """forward(frames batch or None, coco batch or None) -> (total, {name: detached value}).
    precision "bf16": the networks run under bfloat16 autocast (convolutions and matrix
    products in bf16), every output goes back to float32 before the losses; "fp32": exactly
    float32 throughout."""

    def __init__(self, model, tasks, det_points="predicted", dense_lidar=False, ops=None,
                 cache=None, precision="fp32"):
        super().__init__()
        if precision not in PRECISIONS:
            raise ValueError(f"precision {precision!r} (known: {', '.join(PRECISIONS)})")
        self.model, self.tasks = model, tuple(tasks)
        self.det_points, self.dense_lidar = det_points, dense_lidar
        self.ops, self.cache = ops, cache
        self.precision = precision

    def _net(self, fn, *args, **kwargs):
        """fn(*args, **kwargs) of the networks in the chosen precision; outputs in float32."""
        if self.precision == "fp32":
            return fn(*args, **kwargs)
        device = next(self.model.parameters()).device.type
        with torch.autocast(device, dtype=torch.bfloat16):
            out = fn(*args, **kwargs)
        return as_float32(out)

    def forward(self, frames=None, coco=None):
        cfg = self.model.cfg
        device = next(self.model.parameters()).device
        frames, coco = to_device(frames, device), to_device(coco, device)
        losses = {}
        if frames is not None:
            losses.update(self._frame_losses(frames, cfg))
        if coco is not None and "pose" in self.tasks:
            rgb = normalize(coco["rgb"], cfg)
            h, w = rgb.shape[-2:]
            sparse = torch.zeros(rgb.shape[0], 2, h // 4, w // 4, device=rgb.device)
            out = self._net(self.model, rgb, sparse, tasks=("pose",), decode=False)
            heads = {k: out[f"head_pose.{k}"] for k in POSE_WEIGHTS}
            losses["pose"], parts = pose_loss(heads, coco)
            losses.update(parts)
        total = sum(TASK_WEIGHTS[t] * losses[t] for t in TASK_WEIGHTS if t in losses)
        if not torch.is_tensor(total):
            # nothing to learn from in this batch; a zero that still touches the graph for DDP
            total = sum(p.sum() * 0 for p in self.model.parameters() if p.requires_grad)
        # one device-to-host copy for all logged values (one sync per step on a GPU)
        names = list(losses)
        values = torch.stack([losses[k].detach().float() for k in names]).tolist() if names else []
        return total, dict(zip(names, values))

    def _frame_losses(self, fb, cfg):
        want_depth = "depth" in self.tasks
        want_seg = "seg" in self.tasks
        want_det = "det" in self.tasks
        fusion = want_det and cfg["semantic_fusion"]
        run = []
        if want_depth or (want_det and self.det_points == "predicted"):
            run.append("depth")
        if want_seg or fusion:
            run.append("seg")
        if want_depth:
            run.append("ego")
        if not run:
            return {}
        rgb = normalize(fb["rgb"], cfg)
        sparse = sparse_grid(fb["depth"], cfg)
        scales = (0, 1, 2, 3) if want_depth else (0,)
        out = self._net(self.model, rgb, sparse, tasks=tuple(run), depth_scales=scales,
                        decode=False)
        losses = {}
        if want_depth:
            losses["depth"], parts = self._depth(fb, out, sparse, cfg)
            losses.update(parts)
        if want_seg:
            s = seg_loss(out["head_seg.logits"], fb["samples"], rgb.shape[-2:])
            if s is not None:
                losses["seg"] = s
        if want_det:
            depth = out["head_depth.depth"] if self.det_points == "predicted" else fb["depth"][:, None]
            ep = self._net(det_end_points, self.model, fb["samples"], depth,
                           out.get("head_seg.prob"), self.ops, self.cache)
            if ep is not None:
                n = len(cfg["det_mean_sizes"])
                losses["det"], _ = votenet_loss(ep, int(cfg["num_heading_bin"]), n,
                                                len(cfg["det_class_names"]), cfg["det_mean_sizes"])
        return losses

    def _depth(self, fb, out, sparse, cfg):
        b = fb["rgb"].shape[0]
        nbr = fb["nbr_rgb"].reshape(b * 2, *fb["nbr_rgb"].shape[2:])
        nd = fb["nbr_depth"].reshape(b * 2, *fb["nbr_depth"].shape[2:])
        nout = self._net(self.model, normalize(nbr, cfg), sparse_grid(nd, cfg), tasks=("ego",))
        f_t = out["ego.features"]
        f_n = nout["ego.features"].view(b, 2, *f_t.shape[1:])
        T_prev = invert_rigid(axisangle_to_matrix(self._net(self.model.egomotion, f_n[:, 0], f_t)))
        T_next = axisangle_to_matrix(self._net(self.model.egomotion, f_t, f_n[:, 1]))
        disps = {s: out[f"head_depth.disp{s}"] for s in (0, 1, 2, 3)}
        rgb01 = fb["rgb"].permute(0, 3, 1, 2).float() / 255.0
        nbr01 = fb["nbr_rgb"].permute(0, 1, 4, 2, 3).float() / 255.0
        dense = None
        if self.dense_lidar:
            d = fb["depth"]
            dense = (d, (d > 0) & (d <= np.float32(cfg["max_depth"])))
        return depth_loss(disps, rgb01, nbr01, fb["nbr_valid"], fb["K"],
                          torch.stack([T_prev, T_next], 1), sparse, cfg, dense)
