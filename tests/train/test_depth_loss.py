"""mmism_train.depth_loss (batched over scales and neighbours) against a one-warp-at-a-time
re-derivation of docs/training.md §2: per scale, warp I_{t-1} and I_{t+1} with a matrix
product, photometric error with Monodepth2's avg_pool2d SSIM, minimum over the warped and
unwarped neighbours, mean over pixels, then mean over scales. Values and gradients."""
import unittest

import common  # noqa: F401  (sys.path, threads)
import torch
import torch.nn.functional as F

from mmism_ref.head_depth import disp_to_depth
from mmism_train import depth_loss as D
from mmism_train.losses import smooth_loss

CFG = {"min_depth": 0.1, "max_depth": 10.0}


def ssim_pool(x, y):
    xp, yp = (F.pad(t, (1, 1, 1, 1), mode="reflect") for t in (x, y))
    pool = lambda t: F.avg_pool2d(t, 3, 1)  # noqa: E731
    mx, my = pool(xp), pool(yp)
    sx, sy, sxy = pool(xp * xp) - mx * mx, pool(yp * yp) - my * my, pool(xp * yp) - mx * my
    n = (2 * mx * my + 1e-4) * (2 * sxy + 9e-4)
    d = (mx * mx + my * my + 1e-4) * (sx + sy + 9e-4)
    return torch.clamp((1 - n / d) / 2, 0, 1)


def warp_matmul(src, depth, K, T):
    b, _, h, w = src.shape
    v, u = torch.meshgrid(torch.arange(h, dtype=src.dtype), torch.arange(w, dtype=src.dtype),
                          indexing="ij")
    fx, fy, cx, cy = (K[:, i].view(b, 1, 1) for i in range(4))
    d = depth[:, 0]
    X = torch.stack([(u - cx) / fx * d, (v - cy) / fy * d, d], 1).view(b, 3, -1)
    Y = T[:, :3, :3] @ X + T[:, :3, 3:]
    z = Y[:, 2].clamp_min(1e-3)
    pu = (fx.view(b, 1) * Y[:, 0] / z + cx.view(b, 1)).view(b, h, w)
    pv = (fy.view(b, 1) * Y[:, 1] / z + cy.view(b, 1)).view(b, h, w)
    grid = torch.stack([2 * pu / (w - 1) - 1, 2 * pv / (h - 1) - 1], 3)
    return F.grid_sample(src, grid, mode="bilinear", padding_mode="border", align_corners=True)


def depth_loss_one_by_one(disps, rgb01, nbr01, nbr_valid, K, T_nbr, sparse):
    H, W = rgb01.shape[-2:]
    have = nbr_valid.sum(1) > 0
    photo, smooth = [], []
    for s in sorted(disps):
        depth = disp_to_depth(F.interpolate(disps[s], size=(H, W), mode="bilinear",
                                            align_corners=False), 0.1, 10.0)
        if s == 0:
            full = depth
        errs = []
        for n in range(2):
            for img in (warp_matmul(nbr01[:, n], depth, K, T_nbr[:, n]), nbr01[:, n]):
                e = 0.85 * ssim_pool(img, rgb01).mean(1, keepdim=True) + \
                    0.15 * (rgb01 - img).abs().mean(1, keepdim=True)
                errs.append(torch.where((nbr_valid[:, n] > 0).view(-1, 1, 1, 1), e,
                                        torch.full_like(e, 1e4)))
        photo.append(torch.cat(errs, 1).min(1)[0][have].mean())
        d = disps[s]
        norm = d / (d.mean(2, keepdim=True).mean(3, keepdim=True) + 1e-7)
        smooth.append(smooth_loss(norm, F.interpolate(rgb01, size=d.shape[-2:], mode="area")) / 2 ** s)
    valid = sparse[:, 1] > 0
    l_sparse = ((full[:, 0, 2::4, 2::4] - sparse[:, 0]) ** 2)[valid].mean()
    l_photo, l_smooth = torch.stack(photo).mean(), torch.stack(smooth).mean()
    return l_sparse + l_photo + 1e-3 * l_smooth, l_photo


def inputs(dtype, b=3, h=24, w=32):
    g = torch.Generator().manual_seed(4)
    r = lambda *s: torch.rand(*s, generator=g, dtype=dtype)  # noqa: E731
    disps = {s: r(b, 1, h >> s, w >> s).requires_grad_() for s in range(4)}
    rgb01 = r(b, 3, h, w)
    # neighbours: shifted copies plus noise, so the warp matters
    nbr01 = torch.stack([rgb01.roll(1, 3), rgb01.roll(-2, 2)], 1) * 0.9 + 0.1 * r(b, 2, 3, h, w)
    nbr_valid = torch.tensor([[1.0, 1.0], [0.0, 1.0], [0.0, 0.0]], dtype=dtype)[:b]
    K = torch.tensor([[30.0, 31.0, 15.5, 11.5]], dtype=dtype).repeat(b, 1)
    vec = (r(b * 2, 6) - 0.5) * torch.tensor([0.1, 0.1, 0.1, 0.3, 0.3, 0.3], dtype=dtype)
    T_nbr = D.axisangle_to_matrix(vec.requires_grad_()).view(b, 2, 4, 4)
    sd = r(b, h // 4, w // 4) * 5
    sparse = torch.stack([sd, (sd > 1).to(dtype)], 1)
    return disps, rgb01, nbr01, nbr_valid, K, T_nbr, sparse, vec


class BatchedDepthLoss(unittest.TestCase):
    def check(self, dtype, rtol):
        disps, rgb01, nbr01, nbr_valid, K, T_nbr, sparse, vec = inputs(dtype)
        got, parts = D.depth_loss(disps, rgb01, nbr01, nbr_valid, K, T_nbr, sparse, CFG)
        want, want_photo = depth_loss_one_by_one(disps, rgb01, nbr01, nbr_valid, K, T_nbr, sparse)
        self.assertGreater(float(want_photo), 0.01)
        torch.testing.assert_close(parts["depth_photo"], want_photo, rtol=rtol, atol=0)
        torch.testing.assert_close(got, want, rtol=rtol, atol=0)
        wrt = [disps[s] for s in range(4)] + [vec]
        g_got = torch.autograd.grad(got, wrt, retain_graph=True)
        g_want = torch.autograd.grad(want, wrt)
        for a, b in zip(g_got, g_want):
            self.assertGreater(float(b.abs().max()), 0)
            torch.testing.assert_close(a, b, rtol=rtol, atol=rtol * float(b.abs().max()))

    def test_float64_matches_one_by_one(self):
        self.check(torch.float64, 1e-9)

    def test_float32_matches_one_by_one(self):
        self.check(torch.float32, 2e-4)

    def test_no_neighbour_at_all(self):
        disps, rgb01, nbr01, nbr_valid, K, T_nbr, sparse, _ = inputs(torch.float64)
        _, parts = D.depth_loss(disps, rgb01, nbr01, nbr_valid * 0, K, T_nbr, sparse, CFG)
        self.assertEqual(float(parts["depth_photo"]), 0.0)


if __name__ == "__main__":
    unittest.main()
