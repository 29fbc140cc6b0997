"""mmism_train.losses against hand-computed values and independent loop re-derivations."""
import math
import os
import unittest

import common  # noqa: F401  (sys.path, threads)
import numpy as np
import torch

from mmism_train import losses as L


def ssim_loop(x, y, c1=1e-4, c2=9e-4):
    """(1-SSIM)/2 of two (H, W) arrays, written per pixel with explicit reflection indices."""
    h, w = x.shape

    def refl(i, n):
        return -i if i < 0 else (2 * (n - 1) - i if i >= n else i)

    out = np.zeros_like(x, dtype=np.float64)
    for r in range(h):
        for c in range(w):
            px = [x[refl(r + a, h), refl(c + b, w)] for a in (-1, 0, 1) for b in (-1, 0, 1)]
            py = [y[refl(r + a, h), refl(c + b, w)] for a in (-1, 0, 1) for b in (-1, 0, 1)]
            mx, my = np.mean(px), np.mean(py)
            sx = np.mean(np.square(px)) - mx * mx
            sy = np.mean(np.square(py)) - my * my
            sxy = np.mean(np.multiply(px, py)) - mx * my
            s = ((2 * mx * my + c1) * (2 * sxy + c2)) / ((mx * mx + my * my + c1) * (sx + sy + c2))
            out[r, c] = min(1.0, max(0.0, (1 - s) / 2))
    return out


class FocalLoss(unittest.TestCase):
    def test_hand_computed(self):
        pred = torch.tensor([0.5, 0.2, 0.9, 0.3]).view(1, 1, 2, 2)
        gt = torch.tensor([1.0, 0.5, 0.0, 1.0]).view(1, 1, 2, 2)
        pos = math.log(0.5) * 0.25 + math.log(0.3) * 0.49
        neg = math.log(0.8) * 0.04 * 0.5 ** 4 + math.log(0.1) * 0.81
        self.assertAlmostEqual(float(L.centernet_focal_loss(pred, gt)), -(pos + neg) / 2, places=6)

    def test_no_positive_is_negative_term_only(self):
        pred = torch.tensor([0.25]).view(1, 1, 1, 1)
        gt = torch.zeros(1, 1, 1, 1)
        self.assertAlmostEqual(float(L.centernet_focal_loss(pred, gt)),
                               -math.log(0.75) * 0.0625, places=6)

    def test_loop(self):
        g = torch.Generator().manual_seed(0)
        pred = torch.rand(2, 3, 5, 6, generator=g).clamp(1e-4, 1 - 1e-4)
        gt = torch.rand(2, 3, 5, 6, generator=g) ** 3
        gt[0, 1, 2, 3] = gt[1, 2, 4, 5] = gt[1, 0, 0, 0] = 1.0
        s, npos = 0.0, 0
        for p, t in zip(pred.flatten().tolist(), gt.flatten().tolist()):
            if t == 1.0:
                s += math.log(p) * (1 - p) ** 2
                npos += 1
            else:
                s += math.log(1 - p) * p ** 2 * (1 - t) ** 4
        self.assertAlmostEqual(float(L.centernet_focal_loss(pred, gt)), -s / npos, places=4)


class RegL1(unittest.TestCase):
    def test_hand_computed(self):
        out = torch.arange(8.0).view(1, 2, 2, 2)        # channel 0: 0..3, channel 1: 4..7
        ind = torch.tensor([[3, 0]])
        mask = torch.tensor([[1, 0]])
        target = torch.tensor([[[1.0, 9.0], [100.0, 100.0]]])
        # selected: (3, 7) vs (1, 9) -> |2| + |2| over 2 values
        self.assertAlmostEqual(float(L.reg_l1_loss(out, mask, ind, target)), 4 / (2 + 1e-4), places=6)

    def test_per_channel_mask_loop(self):
        g = torch.Generator().manual_seed(1)
        out = torch.randn(2, 4, 3, 5, generator=g)
        ind = torch.randint(0, 15, (2, 6), generator=g)
        mask = (torch.rand(2, 6, 4, generator=g) > 0.4).float()
        target = torch.randn(2, 6, 4, generator=g)
        s, n = 0.0, 0.0
        for b in range(2):
            for k in range(6):
                r, c = divmod(int(ind[b, k]), 5)
                for ch in range(4):
                    s += abs(float(out[b, ch, r, c]) - float(target[b, k, ch])) * float(mask[b, k, ch])
                    n += float(mask[b, k, ch])
        self.assertAlmostEqual(float(L.reg_l1_loss(out, mask, ind, target)), s / (n + 1e-4), places=4)


class Photometric(unittest.TestCase):
    def test_identical_is_zero(self):
        x = torch.rand(1, 3, 6, 7)
        self.assertLess(float(L.ssim(x, x).abs().max()), 1e-5)
        self.assertLess(float(L.photometric_loss(x, x).abs().max()), 1e-5)

    def test_constant_images(self):
        a, b = 0.2, 0.6
        x, y = (torch.full((1, 3, 4, 5), v, dtype=torch.float64) for v in (a, b))
        s = (2 * a * b + 1e-4) / (a * a + b * b + 1e-4)  # sigma terms cancel (C2 / C2)
        want_ssim = (1 - s) / 2
        self.assertTrue(torch.allclose(L.ssim(x, y), torch.full_like(x, want_ssim), atol=1e-6))
        pe = L.photometric_loss(x, y)
        self.assertEqual(tuple(pe.shape), (1, 1, 4, 5))
        self.assertAlmostEqual(float(pe[0, 0, 1, 1]), 0.85 * want_ssim + 0.15 * 0.4, places=5)

    def test_ssim_loop(self):
        g = torch.Generator().manual_seed(2)
        x, y = torch.rand(1, 1, 5, 6, generator=g, dtype=torch.float64), torch.rand(
            1, 1, 5, 6, generator=g, dtype=torch.float64)
        want = ssim_loop(x[0, 0].numpy(), y[0, 0].numpy())
        np.testing.assert_allclose(L.ssim(x, y)[0, 0].numpy(), want, atol=1e-10)

    def test_ssim_matches_avg_pool_form(self):
        """Against Monodepth2's own form of the module: torch's avg_pool2d on padded maps."""
        g = torch.Generator().manual_seed(5)
        x, y = torch.rand(2, 3, 19, 26, generator=g), torch.rand(2, 3, 19, 26, generator=g)
        xp, yp = (torch.nn.functional.pad(t, (1, 1, 1, 1), mode="reflect") for t in (x, y))
        pool = torch.nn.AvgPool2d(3, 1)
        mx, my = pool(xp), pool(yp)
        sx, sy, sxy = pool(xp ** 2) - mx ** 2, pool(yp ** 2) - my ** 2, pool(xp * yp) - mx * my
        n = (2 * mx * my + 1e-4) * (2 * sxy + 9e-4)
        d = (mx ** 2 + my ** 2 + 1e-4) * (sx + sy + 9e-4)
        want = torch.clamp((1 - n / d) / 2, 0, 1)
        np.testing.assert_allclose(L.ssim(x, y).numpy(), want.numpy(), atol=2e-5)
        self.assertTrue(torch.allclose(L.box3(xp), pool(xp), atol=1e-6))

    def test_photometric_loss_gradient(self):
        """The chunked function with its hand-written backward against torch's autograd through
        ssim() and the L1 term, and against finite differences; images of 3 targets in 2
        leading groups, so chunks straddle targets."""
        g = torch.Generator().manual_seed(8)
        x = torch.rand(2, 3, 3, 7, 9, generator=g, dtype=torch.float64, requires_grad=True)
        y = torch.rand(3, 3, 7, 9, generator=g, dtype=torch.float64)
        w = torch.rand(2, 3, 1, 7, 9, generator=g, dtype=torch.float64)
        got = L.photometric_loss(x, y)
        want = 0.85 * L.ssim(x, y.expand_as(x)).mean(-3, keepdim=True) + \
            0.15 * (y - x).abs().mean(-3, keepdim=True)
        torch.testing.assert_close(got, want, rtol=1e-12, atol=1e-14)
        g_got, = torch.autograd.grad((got * w).sum(), x)
        g_want, = torch.autograd.grad((want * w).sum(), x)
        torch.testing.assert_close(g_got, g_want, rtol=1e-10, atol=1e-13)
        self.assertTrue(torch.autograd.gradcheck(lambda t: L.photometric_loss(t, y), (x,)))

    def test_photometric_loss_target_without_gradient(self):
        with self.assertRaises(ValueError):
            L.photometric_loss(torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 4, requires_grad=True))


class Smooth(unittest.TestCase):
    def test_ramp_on_flat_image(self):
        disp = torch.arange(5.0).view(1, 1, 1, 5).expand(1, 1, 3, 5)
        img = torch.zeros(1, 3, 3, 5)
        self.assertAlmostEqual(float(L.smooth_loss(disp, img)), 1.0, places=6)

    def test_edge_weighting_loop(self):
        g = torch.Generator().manual_seed(3)
        disp = torch.rand(1, 1, 4, 5, generator=g, dtype=torch.float64)
        img = torch.rand(1, 3, 4, 5, generator=g, dtype=torch.float64)
        d, im = disp[0, 0].numpy(), img[0].numpy()
        sx = np.mean([abs(d[r, c] - d[r, c + 1]) * math.exp(-np.mean(np.abs(im[:, r, c] - im[:, r, c + 1])))
                      for r in range(4) for c in range(4)])
        sy = np.mean([abs(d[r, c] - d[r + 1, c]) * math.exp(-np.mean(np.abs(im[:, r, c] - im[:, r + 1, c])))
                      for r in range(3) for c in range(5)])
        self.assertAlmostEqual(float(L.smooth_loss(disp, img)), sx + sy, places=10)


NH, NS, NC = 12, 17, 17
MEAN = np.random.default_rng(4).uniform(0.3, 2.0, (NS, 3)).astype(np.float32)


def zero_end_points(b, s, k, k2, n):
    f = torch.zeros
    return {
        "seed_xyz": f(b, s, 3), "seed_inds": torch.zeros(b, s, dtype=torch.long),
        "vote_xyz": f(b, s, 3), "vote_label": f(b, n, 3), "vote_label_mask": f(b, n),
        "aggregated_vote_xyz": f(b, k, 3), "objectness_scores": f(b, k, 2), "center": f(b, k, 3),
        "heading_scores": f(b, k, NH), "heading_residuals_normalized": f(b, k, NH),
        "size_scores": f(b, k, NS), "size_residuals_normalized": f(b, k, NS, 3),
        "sem_cls_scores": f(b, k, NC), "center_label": f(b, k2, 3), "box_label_mask": f(b, k2),
        "heading_class_label": torch.zeros(b, k2, dtype=torch.long),
        "heading_residual_label": f(b, k2), "size_class_label": torch.zeros(b, k2, dtype=torch.long),
        "size_residual_label": f(b, k2, 3), "sem_cls_label": torch.zeros(b, k2, dtype=torch.long)}


class VoteNetLoss(unittest.TestCase):
    def test_hand_computed(self):
        ep = zero_end_points(1, 1, 2, 1, 4)
        ep["center_label"][0, 0] = torch.tensor([1.0, 2.0, 0.5])
        ep["box_label_mask"][0, 0] = 1
        ep["aggregated_vote_xyz"][0] = torch.tensor([[1.0, 2.0, 0.5], [5.0, 5.0, 5.0]])
        ep["center"][0] = ep["aggregated_vote_xyz"][0]
        ep["seed_inds"][0, 0] = 2
        ep["seed_xyz"][0, 0] = torch.tensor([0.5, 1.5, 0.5])
        ep["vote_label_mask"][0, 2] = 1
        ep["vote_label"][0, 2] = torch.tensor([0.5, 0.5, 0.0])          # seed + label = centre
        ep["vote_xyz"][0, 0] = torch.tensor([1.1, 2.2, 0.2])             # off by (.1, .2, -.3)
        loss, ep = L.votenet_loss(ep, NH, NS, NC, MEAN)
        ln2 = math.log(2)
        self.assertAlmostEqual(float(ep["vote_loss"]), 0.6, places=5)
        self.assertAlmostEqual(float(ep["objectness_loss"]), (0.8 * ln2 + 0.2 * ln2) / 2, places=5)
        self.assertAlmostEqual(float(ep["center_loss"]), 0.0, places=5)
        self.assertEqual(ep["objectness_label"].tolist(), [[1, 0]])
        want = 10 * (0.6 + 0.5 * 0.5 * ln2 + 0.1 * math.log(NH) + 0.1 * math.log(NS)
                     + 0.1 * math.log(NC))
        self.assertAlmostEqual(float(loss), want, places=4)
        self.assertAlmostEqual(float(ep["pos_ratio"]), 0.5)
        self.assertAlmostEqual(float(ep["neg_ratio"]), 0.5)

    def test_loop(self):
        rng = np.random.default_rng(5)
        b, s, k, k2, n = 2, 6, 8, 3, 20
        ep = {key: torch.from_numpy(rng.normal(size=tuple(v.shape)).astype(np.float32))
              if v.dtype == torch.float32 else v for key, v in zero_end_points(b, s, k, k2, n).items()}
        ep["seed_inds"] = torch.from_numpy(rng.integers(0, n, (b, s)))
        ep["vote_label_mask"] = torch.from_numpy((rng.random((b, n)) > 0.3).astype(np.float32))
        ep["box_label_mask"] = torch.tensor([[1.0, 1.0, 0.0], [1.0, 1.0, 1.0]])
        ep["aggregated_vote_xyz"] = ep["center_label"][:, rng.integers(0, k2, k)] + torch.from_numpy(
            rng.normal(0, 0.4, (b, k, 3)).astype(np.float32))
        ep["heading_class_label"] = torch.from_numpy(rng.integers(0, NH, (b, k2)))
        ep["size_class_label"] = torch.from_numpy(rng.integers(0, NS, (b, k2)))
        ep["sem_cls_label"] = torch.from_numpy(rng.integers(0, NC, (b, k2)))
        ep["size_residual_label"] = ep["size_residual_label"] * 0.1
        want = self.loop_loss({k_: v.double().numpy() for k_, v in ep.items()})
        loss, _ = L.votenet_loss(dict(ep), NH, NS, NC, MEAN)
        self.assertAlmostEqual(float(loss), want, places=3)

    @staticmethod
    def loop_loss(e):
        def ce(scores, label, w=None):
            z = scores - scores.max()
            lp = z[label] - math.log(np.exp(z).sum())
            return -lp * (1.0 if w is None else w[label])

        def hub(x):
            a = abs(x)
            return 0.5 * a * a if a <= 1 else a - 0.5

        b, s = e["seed_xyz"].shape[:2]
        k, k2 = e["center"].shape[1], e["center_label"].shape[1]
        vl = vm = 0.0
        for i in range(b):
            for j in range(s):
                p = int(e["seed_inds"][i, j])
                m = e["vote_label_mask"][i, p]
                target = e["seed_xyz"][i, j] + e["vote_label"][i, p]
                vl += m * np.abs(e["vote_xyz"][i, j] - target).sum()
                vm += m
        vote = vl / (vm + 1e-6)
        ol = om = 0.0
        pos = np.zeros((b, k))
        assign = np.zeros((b, k), dtype=int)
        for i in range(b):
            for j in range(k):
                d2 = [((e["aggregated_vote_xyz"][i, j] - e["center_label"][i, q]) ** 2).sum()
                      for q in range(k2)]
                assign[i, j] = int(np.argmin(d2))
                d = math.sqrt(min(d2) + 1e-6)
                lab = 1 if d < 0.3 else 0
                m = 1.0 if (d < 0.3 or d > 0.6) else 0.0
                pos[i, j] = lab
                ol += m * ce(e["objectness_scores"][i, j], lab, (0.2, 0.8))
                om += m
        obj = ol / (om + 1e-6)
        c1 = c2 = m2 = 0.0
        hc = hr = sc = sr = sem = 0.0
        for i in range(b):
            for j in range(k):
                c1 += pos[i, j] * min(((e["center"][i, j] - e["center_label"][i, q]) ** 2).sum()
                                      for q in range(k2))
                a = assign[i, j]
                hcl, scl = int(e["heading_class_label"][i, a]), int(e["size_class_label"][i, a])
                hc += pos[i, j] * ce(e["heading_scores"][i, j], hcl)
                hr += pos[i, j] * hub(e["heading_residuals_normalized"][i, j, hcl]
                                      - e["heading_residual_label"][i, a] / (math.pi / NH))
                sc += pos[i, j] * ce(e["size_scores"][i, j], scl)
                sr += pos[i, j] * np.mean([hub(e["size_residuals_normalized"][i, j, scl, c]
                                               - e["size_residual_label"][i, a, c] / MEAN[scl, c])
                                           for c in range(3)])
                sem += pos[i, j] * ce(e["sem_cls_scores"][i, j], int(e["sem_cls_label"][i, a]))
            for q in range(k2):
                c2 += e["box_label_mask"][i, q] * min(
                    ((e["center"][i, j] - e["center_label"][i, q]) ** 2).sum() for j in range(k))
                m2 += e["box_label_mask"][i, q]
        npos = pos.sum() + 1e-6
        center = c1 / npos + c2 / (m2 + 1e-6)
        box = center + 0.1 * hc / npos + hr / npos + 0.1 * sc / npos + sr / npos
        return 10 * (vote + 0.5 * obj + box + 0.1 * sem / npos)


class PixelCrossEntropy(unittest.TestCase):
    def test_matches_torch_cross_entropy(self):
        from mmism_train.objective import pixel_cross_entropy
        g = torch.Generator().manual_seed(6)
        z = torch.randn(1, 150, 9, 11, generator=g, requires_grad=True)
        lab = torch.randint(0, 150, (1, 9, 11), generator=g)
        lab[0, :2] = 255  # ignored pixels
        want = torch.nn.functional.cross_entropy(z, lab, ignore_index=255)
        got = pixel_cross_entropy(z, lab)
        self.assertAlmostEqual(float(got), float(want), places=5)
        gw, = torch.autograd.grad(want, z)
        gg, = torch.autograd.grad(got, z)
        self.assertTrue(torch.allclose(gg, gw, atol=1e-7))

    def test_seg_loss_is_cross_entropy_of_upsampled_logits(self):
        """seg_loss upsamples channels-last: same loss and gradient as NCHW upsampling."""
        from mmism_train.objective import seg_loss
        F = torch.nn.functional
        g = torch.Generator().manual_seed(7)
        z = torch.randn(2, 150, 6, 8, generator=g, requires_grad=True)
        labs = torch.randint(0, 150, (2, 24, 32), generator=g)
        labs[1, 3:] = 255
        want = torch.stack([F.cross_entropy(F.interpolate(z[b:b + 1], size=(24, 32), mode="bilinear",
                                                          align_corners=False), labs[b:b + 1],
                                            ignore_index=255) for b in range(2)]).mean()
        got = seg_loss(z, [{"seg_hard": labs[b].numpy()} for b in range(2)], (24, 32))
        self.assertAlmostEqual(float(got), float(want), places=5)
        gw, = torch.autograd.grad(want, z)
        gg, = torch.autograd.grad(got, z)
        self.assertTrue(torch.allclose(gg, gw, atol=1e-7))


class FusedPhotometric(unittest.TestCase):
    """The C++ photometric error (mmism.train_ops, taken for float32 CPU images) against the torch
    code of photometric.PhotometricError and against float64 autograd of the plain composition."""

    def setUp(self):
        from mmism_train import photometric as P
        self.P = P
        P._FUSED = None
        self.ops = P.fused_ops()
        if self.ops is None:
            if os.environ.get("MMISM_POINT_OPS_PATH"):  # ctest: the binding is part of the build
                self.fail("mmism.train_ops is not importable from $MMISM_POINT_OPS_PATH")
            self.skipTest("the Python binding is not built")

    def tearDown(self):
        self.P._FUSED = None

    def both_paths(self, x, y, w):
        res = []
        for fused in (False, None):  # False: the torch code; None: look the binding up again
            self.P._FUSED = fused
            x_ = x.detach().clone().requires_grad_(True)
            out = L.photometric_loss(x_, y)
            g, = torch.autograd.grad((out * w).sum(), x_)
            res.append((out, g))
        self.assertIsNotNone(self.P._FUSED or None, "the fused path was not taken")
        return res

    def test_matches_the_torch_code(self):
        g = torch.Generator().manual_seed(3)
        for shape, b in (((2, 3, 3, 7, 9), 3), ((2, 2, 3, 24, 32), 2), ((5, 1, 2, 2), 1)):
            x = torch.rand(*shape, generator=g)
            y = torch.rand(b, *shape[-3:], generator=g)
            y[..., :3, :3] = x.reshape(-1, *shape[-3:])[0, ..., :3, :3]  # equal pixels: sign 0
            w = torch.rand(*shape[:-3], 1, *shape[-2:], generator=g)
            (o_t, g_t), (o_f, g_f) = self.both_paths(x, y, w)
            torch.testing.assert_close(o_f, o_t, rtol=1e-6, atol=1e-7)
            torch.testing.assert_close(g_f, g_t, rtol=1e-6, atol=1e-6 * float(g_t.abs().max()))

    def test_matches_float64_autograd(self):
        g = torch.Generator().manual_seed(4)
        x64 = torch.rand(3, 3, 11, 13, generator=g, dtype=torch.float64, requires_grad=True)
        y64 = torch.rand(3, 3, 11, 13, generator=g, dtype=torch.float64)
        w = torch.rand(3, 1, 11, 13, generator=g, dtype=torch.float64)
        want = 0.85 * L.ssim(x64, y64).mean(1, keepdim=True) + 0.15 * (y64 - x64).abs().mean(1, keepdim=True)
        g_want, = torch.autograd.grad((want * w).sum(), x64)
        x = x64.detach().float().requires_grad_(True)
        got = L.photometric_loss(x, y64.float())
        g_got, = torch.autograd.grad((got * w.float()).sum(), x)
        np.testing.assert_allclose(got.detach().numpy(), want.detach().numpy(), atol=2e-6)
        np.testing.assert_allclose(g_got.numpy(), g_want.numpy(), atol=2e-5 * float(g_want.abs().max()))

    def test_threads_give_the_same_result(self):
        g = torch.Generator().manual_seed(5)
        x, y = torch.rand(6, 3, 16, 20, generator=g), torch.rand(2, 3, 16, 20, generator=g)
        gin = torch.rand(6, 1, 16, 20, generator=g)
        outs = []
        for threads in (1, 2):
            out, gx = torch.empty(6, 1, 16, 20), torch.empty(6, 3, 16, 20)
            self.ops.photometric_error(x.numpy(), y.numpy(), out.numpy(), threads)
            self.ops.photometric_error_backward(x.numpy(), y.numpy(), gin.numpy(), gx.numpy(), threads)
            outs.append((out, gx))
        self.assertTrue(torch.equal(outs[0][0], outs[1][0]) and torch.equal(outs[0][1], outs[1][1]))

    def test_bad_arrays_are_named(self):
        x, y, out = np.zeros((4, 3, 8, 8), np.float32), np.zeros((2, 3, 8, 8), np.float32), \
            np.zeros((4, 1, 8, 8), np.float32)
        cases = [((x, np.zeros((3, 3, 8, 8), np.float32), out), "not a multiple of 3 targets"),
                 ((x, np.zeros((2, 3, 8, 9), np.float32), out), "differ in (C, H, W)"),
                 ((x.astype(np.float64), y, out), "photometric_error x: expected a float32"),
                 ((x, y, np.zeros((4, 1, 8, 8), np.float64)), "photometric_error out: expected a writable"),
                 ((x, y, out[:, :, ::2]), "photometric_error out: expected a writable"),
                 ((x[:, :, :1], y[:, :, :1], out[:, :, :1]), "at least 2 x 2 pixels")]
        ro = out.copy()
        ro.flags.writeable = False
        cases.append(((x, y, ro), "photometric_error out: expected a writable"))
        for args, msg in cases:
            with self.assertRaises(ValueError) as e:
                self.ops.photometric_error(*args)
            self.assertIn(msg, str(e.exception))
        with self.assertRaises(ValueError) as e:
            self.ops.photometric_error_backward(x, y, out[:2], np.zeros((4, 3, 8, 8), np.float32))
        self.assertIn("photometric_error_backward g: expected a float32", str(e.exception))


if __name__ == "__main__":
    unittest.main()
