"""The photometric error of losses.photometric_loss (0.85·(1-SSIM)/2 + 0.15·|ΔI|, channel
means) as one autograd function that works through the images a few at a time, with a
hand-derived backward that recomputes the window statistics instead of keeping them.

Why: the depth loss compares 32 warped images (4 scales x 2 neighbours x batch 4) with their
targets. Written as torch operations, each of its ~35 element-wise steps streams maps of all
32 images through memory and autograd keeps every intermediate for the backward pass (the
depth loss took 0.56 s so, 0.41 s with this function). Chunk by chunk the working set stays
in cache and nothing is kept.
Float32 images on the CPU go through the C++ version of the same function when the binding is
built (mmism.train_ops, tools/python/src/photometric_error.cpp: one pass per image: the error and
its gradient for 32 images in 56 instead of ~180 ms); everything else through the torch code below.
Same values as the composition of torch operations (tests/train/test_losses.py)."""
import torch
import torch.nn.functional as F

from .binding import import_binding

SSIM_C1 = 0.01 ** 2
SSIM_C2 = 0.03 ** 2
SSIM_WEIGHT = 0.85
CHUNK = 2  # images per chunk (measured on the depth loss: 1-4 within noise, 8 or more 5-10 % slower)


def sum3(x):
    """3-tap sums along each of the last two dims (valid part only: each dim shrinks by 2)."""
    x = x[..., :-2, :] + x[..., 1:-1, :] + x[..., 2:, :]
    return x[..., :-2] + x[..., 1:-1] + x[..., 2:]


def reflect_pad1(x):
    """1-pixel reflection padding of the last two dims, for any number of leading dims."""
    return F.pad(x.reshape(-1, *x.shape[-3:]), (1, 1, 1, 1), mode="reflect").view(
        *x.shape[:-2], x.shape[-2] + 2, x.shape[-1] + 2)


def target_stats(y):
    """(padded y, window mean, window variance) of the target images y (B,C,H,W)."""
    yp = reflect_pad1(y)
    mu_y, yy = (sum3(torch.stack([yp, yp * yp])) / 9).unbind(0)
    return yp, mu_y, yy - mu_y ** 2


def ssim_parts(x, yp, mu_y, sigma_y):
    """Forward pieces of one chunk: x (n,C,H,W) against targets (n,C,...) -> padded x, the
    window statistics and the four SSIM factors (the same operations as losses.ssim)."""
    xp = reflect_pad1(x)
    mu_x, xx, xy = (sum3(torch.stack([xp, xp * xp, xp * yp])) / 9).unbind(0)
    a1 = 2 * mu_x * mu_y + SSIM_C1
    a2 = 2 * (xy - mu_x * mu_y) + SSIM_C2
    b1 = mu_x ** 2 + mu_y ** 2 + SSIM_C1
    b2 = (xx - mu_x ** 2) + sigma_y + SSIM_C2
    return xp, mu_x, a1, a2, b1, b2


_FUSED = None  # mmism.train_ops once looked up, False when absent (tests set it to choose)


def fused_ops(quiet=False):
    """mmism.train_ops, or None when the binding is not built (said once on stderr)."""
    global _FUSED
    if _FUSED is None:
        _FUSED = import_binding("train_ops", "the torch photometric error", quiet) or False
    return _FUSED or None


def _fused_for(x, y):
    cpu32 = all(t.dtype == torch.float32 and t.device.type == "cpu" for t in (x, y))
    return fused_ops() if cpu32 else None


def _flat_images(x):
    return x.detach().reshape(-1, *x.shape[-3:]).contiguous()


def _chunks(x, y, stats):
    """(slice of x's flattened images, the matching targets and their statistics)."""
    b = y.shape[0]
    flat = x.reshape(-1, *x.shape[-3:])
    for i in range(0, flat.shape[0], CHUNK):
        j = min(i + CHUNK, flat.shape[0])
        idx = torch.arange(i, j) % b
        yield slice(i, j), flat[i:j], y[idx], tuple(s[idx] for s in stats)


class PhotometricError(torch.autograd.Function):
    """forward(x (..., B, C, H, W), y (B, C, H, W), stats = target_stats(y)) -> (..., B, 1, H, W).
    Gradients flow to x only (the target frames are data)."""

    @staticmethod
    def forward(ctx, x, y, yp, mu_y, sigma_y):
        c = x.shape[-3]
        out = x.new_empty(x.numel() // (c * x.shape[-2] * x.shape[-1]), 1, *x.shape[-2:])
        ctx.save_for_backward(x, y, yp, mu_y, sigma_y)
        fused = ctx.fused = _fused_for(x, y)
        if fused:
            fused.photometric_error(_flat_images(x).numpy(), y.detach().contiguous().numpy(),
                                    out.numpy(), torch.get_num_threads())
            return out.view(*x.shape[:-3], 1, *x.shape[-2:])
        for sl, xc, yc, st in _chunks(x, y, (yp, mu_y, sigma_y)):
            _, _, a1, a2, b1, b2 = ssim_parts(xc, *st)
            d = torch.clamp((1 - (a1 * a2) / (b1 * b2)) / 2, 0, 1)
            out[sl] = SSIM_WEIGHT * d.mean(1, keepdim=True) + \
                (1 - SSIM_WEIGHT) * (yc - xc).abs().mean(1, keepdim=True)
        return out.view(*x.shape[:-3], 1, *x.shape[-2:])

    @staticmethod
    def backward(ctx, g):
        x, y, yp, mu_y, sigma_y = ctx.saved_tensors
        c = x.shape[-3]
        gx = torch.empty_like(x).view(-1, *x.shape[-3:])
        gflat = g.reshape(-1, 1, *g.shape[-2:])
        if ctx.fused:
            ctx.fused.photometric_error_backward(
                _flat_images(x).numpy(), y.detach().contiguous().numpy(),
                gflat.detach().contiguous().numpy(), gx.numpy(), torch.get_num_threads())
            return gx.view_as(x), None, None, None, None
        for sl, xc, yc, st in _chunks(x, y, (yp, mu_y, sigma_y)):
            xp, mu_x, a1, a2, b1, b2 = ssim_parts(xc, *st)
            cyp, cmu_y = st[0], st[1]
            num, den = a1 * a2, b1 * b2
            s = num / den
            d = (1 - s) / 2
            gc = gflat[sl]
            # d = clamp((1 - S) / 2): gradient -1/2 where the clamp lets it through
            g_s = (gc * (-SSIM_WEIGHT / (2 * c))) * ((d >= 0) & (d <= 1))
            g_num = g_s / den
            g_den = -g_s * s / den
            g_a1, g_a2 = g_num * a2, g_num * a1
            g_b1, g_b2 = g_den * b2, g_den * b1
            g_mu = 2 * cmu_y * (g_a1 - g_a2) + 2 * mu_x * (g_b1 - g_b2)
            # the window means' adjoint: the same 3x3 sum over the zero-padded gradients
            t_mu, t_xx, t_xy = (sum3(F.pad(torch.stack([g_mu, g_b2, 2 * g_a2]), (2, 2, 2, 2))) / 9
                                ).unbind(0)
            g_xp = t_mu + 2 * xp * t_xx + cyp * t_xy
            g_pad = torch.ops.aten.reflection_pad2d_backward(g_xp, xc, [1, 1, 1, 1])
            gx[sl] = g_pad + (gc * ((1 - SSIM_WEIGHT) / c)) * torch.sign(xc - yc)
        return gx.view_as(x), None, None, None, None
