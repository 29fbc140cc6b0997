"""Deterministic random test weights (docs/model.md §10).

Pure RNG (no data-dependent calibration), so a seed gives bit-identical weights on any machine.
Every top-level part (backbone_rgb, neck, head_pose, ...) draws from its own generator seeded by
(seed, part name): a model built for a subset of tasks gets exactly the same tensors as the
full model, whatever else is built. He-normal convs, random biases, randomised BN affine and
running statistics (so BN folding is exercised), and the last convs of the sigmoid heads scaled
down so sigmoids do not saturate."""
import math
import zlib

import torch
import torch.nn as nn

HM_SCALE = 0.02    # §10: last conv of the hm / hm_hp heads
DISP_SCALE = 0.2   # last conv of head_depth.dispconv*: see _head_depth
# Last convs of the regression heads: offsets of a few cells (hps), sub-cell (reg, hp_offset).
REG_SCALES = {"wh": 0.2, "reg": 0.05, "hps": 0.5, "hp_offset": 0.05}


def part_generator(seed, part_name):
    return torch.Generator().manual_seed(int(seed) * 1000003 + zlib.crc32(part_name.encode()))


def _uniform(g, shape, lo, hi):
    return torch.rand(shape, generator=g) * (hi - lo) + lo


def _he_(w, g):
    fan_in = w[0].numel()  # (in/groups) * prod(kernel)
    w.copy_(torch.randn(w.shape, generator=g) * math.sqrt(2.0 / fan_in))


def _generic(part, g):
    for _, m in part.named_modules():
        if isinstance(m, (nn.Conv1d, nn.Conv2d, nn.Linear)):
            _he_(m.weight, g)
            if m.bias is not None:
                m.bias.copy_(_uniform(g, m.bias.shape, -0.1, 0.1))
        elif isinstance(m, nn.modules.batchnorm._BatchNorm):
            c = m.num_features
            if m.weight is not None:
                m.weight.copy_(_uniform(g, (c,), 0.5, 1.5))
                m.bias.copy_(torch.randn(c, generator=g) * 0.1)
            if m.running_mean is not None:
                m.running_mean.copy_(torch.randn(c, generator=g) * 0.1)
                m.running_var.copy_(_uniform(g, (c,), 0.5, 2.0))


def _backbone_rgb(net, g):
    # Residual branches: damp the branch's last BN so 22 residual additions of random
    # statistics don't grow the activations by ~2x per block.
    for name, m in net.named_modules():
        if name.endswith(".f.c"):
            m[1].weight.mul_(0.3)


def _neck(neck, g):
    # Fusion weights: some slightly negative so relu(w) is exercised.
    for name, p in neck.named_parameters():
        if ".w_" in name:
            p.copy_(_uniform(g, p.shape, -0.3, 1.5))
    # dw and pw have no nonlinearity between them, so He's relu gain (x2 variance) applies once
    # per node, not twice; without this the 18 chained nodes grow ~x2 each.
    for cell in neck.cells:
        for node_name, _ in cell.NODES:
            getattr(cell, node_name).dw.weight.mul_(math.sqrt(0.5))


def _head_depth(head, g):
    for name, m in head.named_children():
        if name.startswith("dispconv"):
            # x0.2 rather than §10's x0.02: the decoder features here are small (damped
            # residuals), x0.02 would leave depth nearly constant. The bias picks the operating
            # point: sigmoid(-3) ~ 0.047 -> ~1.8 m, a room-sized point cloud for the 3D branch
            # rather than everything at 0.2 m (sigmoid(0)).
            m.conv.weight.mul_(DISP_SCALE)
            m.conv.bias.copy_(-3.0 + _uniform(g, m.conv.bias.shape, -0.1, 0.1))


def _head_pose(hp, g):
    hp.hm[2].weight.mul_(HM_SCALE)
    hp.hm_hp[2].weight.mul_(HM_SCALE)
    for head, sc in REG_SCALES.items():
        getattr(hp, head)[2].weight.mul_(sc)
        getattr(hp, head)[2].bias.mul_(sc)
    # Per-joint offsets spread hm_hp scores across the 0.1 snapping threshold.
    hp.hm_hp[2].bias.copy_(_uniform(g, hp.hm_hp[2].bias.shape, -3.0, 0.5))
    # Boxes a few cells wide, so joints inside boxes (and snapping) actually happen.
    hp.wh[2].bias.add_(6.0)


_PART_TWEAKS = {"backbone_rgb": _backbone_rgb, "neck": _neck, "head_depth": _head_depth,
                "head_pose": _head_pose}


@torch.no_grad()
def init_random(model, seed=0):
    for name, part in model.named_children():
        g = part_generator(seed, name)
        _generic(part, g)
        if name in _PART_TWEAKS:
            _PART_TWEAKS[name](part, g)
    extra = _det3d_init_hook()
    if extra is not None:
        extra(model, part_generator(seed, "det3d"))
    return model


def _det3d_init_hook():
    """Optional det3d.init_random_det3d(model, generator) from the 3D branch's owner."""
    from .det3d_loader import load_det3d
    det3d = load_det3d()
    return getattr(det3d, "init_random_det3d", None) if det3d is not None else None
