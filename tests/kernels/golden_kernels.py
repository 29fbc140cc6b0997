#!/usr/bin/env python3
"""Golden tensors for the kernel tests (tests/kernels/test_*.cpp), computed with
torch.nn.functional. Inputs are float32; references are computed in float64 from exactly those
float32 values, so the golden is the true result and the bound in the tests covers only our own
float32 rounding.

Files written to --out (all .npy, C order):
  conv_cases.txt  one line per conv case: name in_c out_c kh kw stride pad dilation groups
                  pad_mode(0 zero,1 reflect) act(0 none,1 relu,2 elu,3 silu,4 sigmoid)
                  has_bias has_bn bn_eps in_h in_w
  conv_<name>_{in,w,b,bn,out}.npy   (b only if has_bias; bn = [gamma, beta, mean, var] rows)
  mlp_*        Conv1d + BatchNorm1d + ReLU chain 7 -> 64 -> 64 -> 128
  resize_cases.txt  one line per resize case: in_h in_w out_h out_w
  ... plus one group of files per element-wise / pool / resize / grid-sample / top-k test.
Some inputs are sized above the kernels' 2^15-element parallel threshold so that the 2-thread
runs of the tests really split the work.
"""
import argparse
import os

import numpy as np
import torch
import torch.nn.functional as F

ACTS = {"none": 0, "relu": 1, "elu": 2, "silu": 3, "sigmoid": 4}


def act_ref(x, act):
    if act == "relu":
        return F.relu(x)
    if act == "elu":
        return F.elu(x, alpha=1.0)
    if act == "silu":
        return F.silu(x)
    if act == "sigmoid":
        return torch.sigmoid(x)
    return x


class Writer:
    def __init__(self, out):
        self.out = out
        os.makedirs(out, exist_ok=True)

    def save(self, name, arr, dtype=np.float32):
        a = np.ascontiguousarray(np.asarray(arr, dtype=dtype))
        np.save(os.path.join(self.out, name + ".npy"), a)


def f32(rng, *shape, scale=1.0):
    return (rng.standard_normal(shape) * scale).astype(np.float32)


def conv_cases():
    # name, in_c, out_c, k(h,w), stride, pad, dilation, groups, pad_mode, act, bias, bn, bn_eps, h, w
    return [
        ("basic3x3", 8, 16, (3, 3), 1, 1, 1, 1, "zeros", "none", True, False, 1e-5, 13, 17),
        ("s2_relu_nobias", 8, 12, (3, 3), 2, 1, 1, 1, "zeros", "relu", False, False, 1e-5, 15, 20),
        ("dilation2", 6, 10, (3, 3), 1, 2, 2, 1, "zeros", "none", True, False, 1e-5, 14, 11),
        ("reflect_elu", 5, 7, (3, 3), 1, 1, 1, 1, "reflect", "elu", True, False, 1e-5, 9, 12),
        ("reflect_sigmoid", 16, 1, (3, 3), 1, 1, 1, 1, "reflect", "sigmoid", True, False, 1e-5, 12, 16),
        ("reflect5_s2", 4, 6, (5, 5), 2, 2, 1, 1, "reflect", "none", True, False, 1e-5, 11, 13),
        ("rect_k3x1", 6, 5, (3, 1), 1, 1, 1, 1, "zeros", "none", True, False, 1e-5, 9, 10),
        ("pw_silu", 32, 48, (1, 1), 1, 0, 1, 1, "zeros", "silu", True, False, 1e-5, 10, 14),
        ("pw_s2_bn", 16, 32, (1, 1), 2, 0, 1, 1, "zeros", "none", False, True, 1e-5, 11, 13),
        ("pw_grouped", 8, 12, (1, 1), 1, 0, 1, 2, "zeros", "relu", True, False, 1e-5, 7, 9),
        ("pw_tiny_13oc", 20, 13, (1, 1), 1, 0, 1, 1, "zeros", "sigmoid", True, False, 1e-5, 3, 5),
        ("pw_ragged_elu", 24, 20, (1, 1), 1, 0, 1, 1, "zeros", "elu", True, False, 1e-5, 7, 11),
        ("pw_big_k", 400, 400, (1, 1), 1, 0, 1, 1, "zeros", "relu", False, True, 1e-5, 6, 8),
        ("depthwise", 64, 64, (3, 3), 1, 1, 1, 64, "zeros", "none", False, False, 1e-5, 12, 16),
        ("depthwise_s2_relu", 32, 32, (3, 3), 2, 1, 1, 32, "zeros", "relu", True, False, 1e-5, 13, 15),
        ("depthwise_reflect", 8, 8, (3, 3), 1, 1, 1, 8, "reflect", "none", True, False, 1e-5, 7, 9),
        ("depthwise_wide_relu", 16, 16, (3, 3), 1, 1, 1, 16, "zeros", "relu", True, False, 1e-5, 9, 70),
        ("depthwise_dil2_k5", 8, 8, (5, 5), 1, 4, 2, 8, "zeros", "none", True, False, 1e-5, 12, 41),
        ("depthwise_narrow", 8, 8, (3, 3), 1, 1, 1, 8, "zeros", "none", True, False, 1e-5, 5, 7),
        ("depthwise_mult2", 8, 16, (3, 3), 1, 1, 1, 8, "zeros", "none", True, False, 1e-5, 7, 9),
        ("regnet_g16", 48, 48, (3, 3), 1, 1, 1, 3, "zeros", "relu", False, True, 1e-5, 12, 16),
        ("regnet_g16_s2", 64, 64, (3, 3), 2, 1, 1, 4, "zeros", "relu", False, True, 1e-5, 15, 17),
        ("regnet_g16_s2_even", 32, 32, (3, 3), 2, 1, 1, 2, "zeros", "relu", False, True, 1e-5, 48, 64),
        ("regnet_g16_c400", 400, 400, (3, 3), 1, 1, 1, 25, "zeros", "relu", False, True, 1e-5, 6, 8),
        ("grouped_odd", 12, 18, (3, 3), 1, 1, 1, 3, "zeros", "none", True, False, 1e-5, 9, 11),
        ("stem", 3, 32, (3, 3), 2, 1, 1, 1, "zeros", "relu", False, True, 1e-5, 24, 32),
        ("bn_eps1e-3_bias", 10, 14, (3, 3), 1, 1, 1, 1, "zeros", "relu", True, True, 1e-3, 8, 10),
        ("big_k576", 64, 64, (3, 3), 1, 1, 1, 1, "zeros", "relu", True, False, 1e-5, 48, 64),
        ("big_k4608", 512, 32, (3, 3), 1, 1, 1, 1, "zeros", "relu", True, False, 1e-5, 6, 8),
        ("grouped_dil2_s2", 8, 8, (3, 3), 2, 2, 2, 2, "zeros", "none", True, False, 1e-5, 13, 14),
        ("grouped_reflect_elu", 8, 8, (3, 3), 1, 1, 1, 2, "reflect", "elu", True, False, 1e-5, 7, 10),
        ("grouped_k5_s2_silu", 16, 16, (5, 5), 2, 2, 1, 4, "zeros", "silu", True, False, 1e-5, 10, 9),
        ("stride3_reflect", 6, 8, (3, 3), 3, 1, 1, 1, "reflect", "relu", True, False, 1e-5, 13, 17),
        ("dense_s2_odd", 16, 24, (3, 3), 2, 1, 1, 1, "zeros", "relu", True, True, 1e-5, 25, 31),
        ("reflect_s2_16oc", 8, 16, (3, 3), 2, 1, 1, 1, "reflect", "elu", True, False, 1e-5, 9, 20),
        ("grouped_dil2_32oc", 16, 32, (3, 3), 1, 2, 2, 2, "zeros", "relu", True, False, 1e-5, 11, 13),
        ("tiny_1x1_input", 4, 5, (3, 3), 1, 1, 1, 1, "zeros", "none", True, False, 1e-5, 1, 1),
    ]


def write_convs(w, rng):
    lines = []
    for (name, ci, co, k, s, p, d, g, pm, act, has_b, has_bn, eps, h, wd) in conv_cases():
        x = f32(rng, ci, h, wd)
        fan_in = (ci // g) * k[0] * k[1]
        wt = f32(rng, co, ci // g, k[0], k[1], scale=(2.0 / fan_in) ** 0.5)
        b = f32(rng, co, scale=0.5) if has_b else None
        xt = torch.from_numpy(x).double()[None]
        if pm == "reflect":  # as Monodepth2: ReflectionPad2d then an unpadded conv
            xt = F.pad(xt, (p, p, p, p), mode="reflect")
            pad = 0
        else:
            pad = p
        y = F.conv2d(xt, torch.from_numpy(wt).double(), None if b is None else torch.from_numpy(b).double(),
                     stride=s, padding=pad, dilation=d, groups=g)
        if has_bn:
            gamma = (rng.uniform(0.5, 1.5, co)).astype(np.float32)
            beta = f32(rng, co, scale=0.3)
            mean = f32(rng, co, scale=0.3)
            var = rng.uniform(0.3, 2.0, co).astype(np.float32)
            y = F.batch_norm(y, torch.from_numpy(mean).double(), torch.from_numpy(var).double(),
                             torch.from_numpy(gamma).double(), torch.from_numpy(beta).double(),
                             training=False, eps=eps)
            w.save("conv_%s_bn" % name, np.stack([gamma, beta, mean, var]))
        y = act_ref(y, act)[0]
        w.save("conv_%s_in" % name, x)
        w.save("conv_%s_w" % name, wt)
        if has_b:
            w.save("conv_%s_b" % name, b)
        w.save("conv_%s_out" % name, y.numpy())
        lines.append("%s %d %d %d %d %d %d %d %d %d %d %d %d %.9g %d %d" % (
            name, ci, co, k[0], k[1], s, p, d, g, 1 if pm == "reflect" else 0, ACTS[act],
            int(has_b), int(has_bn), eps, h, wd))
    # Conv1d shared MLP of the point branch: C x N through Conv1d + BatchNorm1d + ReLU.
    n = 300
    x = f32(rng, 7, n)
    layers = [(7, 64), (64, 64), (64, 128)]
    cur = torch.from_numpy(x).double()[None]
    w.save("mlp_in", x)
    for i, (ci, co) in enumerate(layers):
        wt = f32(rng, co, ci, 1, scale=(2.0 / ci) ** 0.5)
        gamma = rng.uniform(0.5, 1.5, co).astype(np.float32)
        beta = f32(rng, co, scale=0.3)
        mean = f32(rng, co, scale=0.3)
        var = rng.uniform(0.3, 2.0, co).astype(np.float32)
        cur = F.conv1d(cur, torch.from_numpy(wt).double())
        cur = F.relu(F.batch_norm(cur, torch.from_numpy(mean).double(), torch.from_numpy(var).double(),
                                  torch.from_numpy(gamma).double(), torch.from_numpy(beta).double(),
                                  training=False, eps=1e-5))
        w.save("mlp_w%d" % i, wt)
        w.save("mlp_bn%d" % i, np.stack([gamma, beta, mean, var]))
    w.save("mlp_out", cur[0].numpy())
    with open(os.path.join(w.out, "conv_cases.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")


def write_elementwise(w, rng):
    # Standalone BatchNorm.
    x = f32(rng, 16, 48, 64, scale=2.0)  # > 2^15 elements: the 2-thread run really splits
    gamma = rng.uniform(0.5, 1.5, 16).astype(np.float32)
    beta = f32(rng, 16, scale=0.3)
    mean = f32(rng, 16, scale=0.5)
    var = rng.uniform(0.3, 2.0, 16).astype(np.float32)
    y = F.batch_norm(torch.from_numpy(x).double()[None], torch.from_numpy(mean).double(),
                     torch.from_numpy(var).double(), torch.from_numpy(gamma).double(),
                     torch.from_numpy(beta).double(), training=False, eps=1e-3)[0]
    w.save("bn_in", x)
    w.save("bn_params", np.stack([gamma, beta, mean, var]))
    w.save("bn_out", y.numpy())

    # Activations over a wide range (|x| up to 20 reaches exp saturation), 3 x 40000.
    x = f32(rng, 3, 200, 200, scale=6.0)
    x.flat[:5] = [0.0, -0.0, 20.0, -20.0, 1e-6]
    w.save("act_in", x)
    xd = torch.from_numpy(x).double()
    for a in ["relu", "elu", "silu", "sigmoid"]:
        w.save("act_%s_out" % a, act_ref(xd, a).numpy())

    # Softmax over 150 channels (ADE20K), large logits.
    x = f32(rng, 150, 16, 24, scale=8.0)
    w.save("softmax_in", x)
    w.save("softmax_out", torch.softmax(torch.from_numpy(x).double(), dim=0).numpy())

    # Concat and add.
    parts = [f32(rng, c, 7, 9) for c in (3, 5, 2)]
    for i, p in enumerate(parts):
        w.save("concat_in%d" % i, p)
    w.save("concat_out", np.concatenate(parts, axis=0))
    a, b = f32(rng, 16, 47, 61), f32(rng, 16, 47, 61)
    w.save("add_a", a)
    w.save("add_b", b)
    w.save("add_out", (torch.from_numpy(a).double() + torch.from_numpy(b).double()).numpy())

    # Channel L2-normalise of C x 1 x N columns (vote features), one all-zero and one tiny column.
    x = f32(rng, 64, 1, 601, scale=3.0)
    x[:, 0, 17] = 0.0
    x[:, 0, 18] *= 1e-7  # norm far below 1: only the 1e-12 floor may apply
    w.save("l2n_in", x)
    w.save("l2n_out", F.normalize(torch.from_numpy(x).double(), p=2.0, dim=0).numpy())

    # Spatial mean, non-zero mean per channel.
    x = f32(rng, 6, 48, 64) + np.arange(6, dtype=np.float32)[:, None, None]
    w.save("mean_in", x)
    w.save("mean_out", torch.from_numpy(x).double().mean(dim=(1, 2)).numpy())


def write_pool(w, rng):
    # k3 s2 p1 on all-negative inputs: a padded zero must never win.
    for name, (c, h, wd) in [("neg_odd", (5, 13, 17)), ("neg_even", (4, 12, 16)), ("neg_big", (16, 48, 64))]:
        x = -np.abs(f32(rng, c, h, wd)) - 0.1
        w.save("pool_%s_in" % name, x)
        w.save("pool_%s_out" % name, F.max_pool2d(torch.from_numpy(x)[None], 3, 2, 1)[0].numpy())
    x = f32(rng, 3, 9, 11)
    w.save("pool_k2_in", x)
    w.save("pool_k2_out", F.max_pool2d(torch.from_numpy(x)[None], 2, 2, 0)[0].numpy())
    x = f32(rng, 2, 10, 10)
    w.save("pool_k3s1_in", x)
    w.save("pool_k3s1_out", F.max_pool2d(torch.from_numpy(x)[None], 3, 1, 1)[0].numpy())


def write_resize(w, rng):
    # Nearest to a size: up, down, exact 2x, non-integer ratios. Float input as torch sees it.
    cases = [((5, 7), (12, 16)), ((12, 16), (5, 7)), ((6, 8), (12, 16)), ((7, 9), (10, 13)),
             ((13, 17), (6, 8)), ((24, 32), (48, 64)), ((3, 5), (3, 5)), ((6, 8), (18, 23)),
             ((48, 64), (192, 256)), ((50, 70), (33, 41))]
    lines = []
    for i, (src, dst) in enumerate(cases):
        x = f32(rng, 3, *src)
        xt = torch.from_numpy(x)[None]
        w.save("nearest%d_in" % i, x)
        w.save("nearest%d_out" % i, F.interpolate(xt, size=dst, mode="nearest")[0].numpy())
        for ac in (False, True):
            w.save("bilinear%d_ac%d_out" % (i, int(ac)),
                   F.interpolate(xt.double(), size=dst, mode="bilinear", align_corners=ac)[0].numpy())
        base = f32(rng, 3, *dst)
        w.save("addbilinear%d_base" % i, base)
        up = F.interpolate(xt.double(), size=dst, mode="bilinear", align_corners=False)[0]
        w.save("addbilinear%d_out" % i, (torch.from_numpy(base).double() + up).numpy())
        lines.append("%d %d %d %d" % (src[0], src[1], dst[0], dst[1]))
    # align_corners=True down to a single pixel.
    x = f32(rng, 2, 5, 6)
    w.save("bilinear_one_in", x)
    w.save("bilinear_one_ac1_out",
           F.interpolate(torch.from_numpy(x).double()[None], size=(1, 1), mode="bilinear",
                         align_corners=True)[0].numpy())
    w.save("bilinear_one_ac0_out",
           F.interpolate(torch.from_numpy(x).double()[None], size=(1, 1), mode="bilinear",
                         align_corners=False)[0].numpy())
    with open(os.path.join(w.out, "resize_cases.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")


def write_grid_sample(w, rng):
    c, h, wd = 4, 9, 13
    x = f32(rng, c, h, wd)
    n = 5000  # x 4 channels > 2^14: the 2-thread run really splits
    px = rng.uniform(-3.0, wd + 2.0, n).astype(np.float32)
    py = rng.uniform(-3.0, h + 2.0, n).astype(np.float32)
    # Exact edges, integer pixel centres and corners.
    special = [(0, 0), (wd - 1, h - 1), (wd - 1, 0), (0, h - 1), (5, 4), (wd - 1, 3.5), (2.5, h - 1),
               (-0.5, -0.5), (wd - 0.5, h - 0.5), (6.25, 7.75)]
    for i, (sx, sy) in enumerate(special):
        px[i], py[i] = sx, sy
    # The grid torch sees: align_corners=True normalisation, computed in float64 so the
    # unnormalised coordinate equals ours.
    gx = 2.0 * px.astype(np.float64) / (wd - 1) - 1.0
    gy = 2.0 * py.astype(np.float64) / (h - 1) - 1.0
    grid = torch.from_numpy(np.stack([gx, gy], axis=-1))[None, None]  # 1 x 1 x n x 2
    y = F.grid_sample(torch.from_numpy(x).double()[None], grid, mode="bilinear",
                      padding_mode="border", align_corners=True)[0, :, 0, :]
    w.save("grid_in", x)
    w.save("grid_x", px)
    w.save("grid_y", py)
    w.save("grid_out", y.numpy())


def write_topk(w, rng):
    # Values on a coarse grid so there are many exact ties; reference = stable descending sort.
    for name, n, k in [("ties", 1000, 100), ("all", 37, 37), ("one", 50, 1), ("flat", 64, 10)]:
        if name == "flat":
            v = np.full(n, 0.25, np.float32)
        else:
            v = (np.round(rng.uniform(0, 1, n) * 20) / 20).astype(np.float32)
        order = np.argsort(-v.astype(np.float64), kind="stable")[:k]
        w.save("topk_%s_in" % name, v)
        w.save("topk_%s_idx" % name, order.astype(np.int32), dtype=np.int32)
        w.save("topk_%s_val" % name, v[order])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(20261212)
    w = Writer(args.out)
    write_convs(w, rng)
    write_elementwise(w, rng)
    write_pool(w, rng)
    write_resize(w, rng)
    write_grid_sample(w, rng)
    write_topk(w, rng)


if __name__ == "__main__":
    main()
