"""preprocess() per docs/model.md §0, and the model in training mode (multi-scale disparities,
ego-motion between two frames, gradients everywhere)."""
import unittest

import common  # noqa: F401
import numpy as np
import torch

from mmism_ref import DEFAULT_CONFIG, MMISM, init_random, preprocess
from mmism_ref.head_egomotion import axisangle_to_matrix


class Preprocess(unittest.TestCase):
    def test_rgb_normalisation(self):
        rgb, _ = common.random_frame(4)
        x, sp = preprocess(rgb, None, DEFAULT_CONFIG)
        self.assertEqual(tuple(x.shape), (1, 3, 192, 256))
        self.assertEqual(x.dtype, torch.float32)
        for c in range(3):
            want = (rgb[..., c].astype(np.float64) / 255 - DEFAULT_CONFIG["rgb_mean"][c]) \
                / DEFAULT_CONFIG["rgb_std"][c]
            np.testing.assert_allclose(x[0, c].numpy(), want, rtol=0, atol=2e-6)
        self.assertEqual(float(sp.abs().sum()), 0.0)

    def test_sparse_sampling_rule(self):
        _, d = common.random_frame(5)
        d = d.copy()
        d[2, 2] = 0.0           # cell (0, 0): no return
        d[6, 10] = np.nan       # cell (1, 2)
        d[10, 6] = -1.0         # cell (2, 1)
        d[14, 14] = 10.5        # cell (3, 3): beyond max_depth
        d[18, 18] = 10.0        # cell (4, 4): exactly max_depth is valid
        d[190, 254] = np.inf    # cell (47, 63)
        d[3, 3] = 99.0          # not a sampled pixel: ignored
        _, sp = preprocess(np.zeros((192, 256, 3), np.uint8), d, DEFAULT_CONFIG)
        self.assertEqual(tuple(sp.shape), (1, 2, 48, 64))
        for r in range(48):
            for c in range(64):
                v = d[4 * r + 2, 4 * c + 2]
                ok = np.isfinite(v) and 0 < v <= 10.0
                self.assertEqual(float(sp[0, 1, r, c]), 1.0 if ok else 0.0, (r, c))
                self.assertEqual(float(sp[0, 0, r, c]), float(v) if ok else 0.0, (r, c))
        self.assertEqual(float(sp[0, 1, 4, 4]), 1.0)
        self.assertEqual(float(sp[0, 1, 3, 3]), 0.0)

    def test_bad_shapes(self):
        with self.assertRaises(ValueError):
            preprocess(np.zeros((100, 256, 3), np.uint8), None, DEFAULT_CONFIG)
        with self.assertRaises(ValueError):
            preprocess(np.zeros((192, 256, 3), np.float32), None, DEFAULT_CONFIG)
        with self.assertRaises(ValueError):
            preprocess(np.zeros((192, 256, 3), np.uint8), np.zeros((10, 10)), DEFAULT_CONFIG)


class Training(unittest.TestCase):
    def test_train_step(self):
        m = MMISM(dict(DEFAULT_CONFIG, tasks=["depth", "seg", "pose", "ego"]))
        init_random(m, 1)
        m.train()
        frames = [preprocess(*common.random_frame(s), DEFAULT_CONFIG) for s in (7, 8)]
        x = torch.cat([f[0] for f in frames])  # batch 2
        sp = torch.cat([f[1] for f in frames])
        o = m(x, sp, tasks=("depth", "seg", "pose", "ego"))
        for s, size in ((0, (192, 256)), (1, (96, 128)), (2, (48, 64)), (3, (24, 32))):
            self.assertEqual(tuple(o[f"head_depth.disp{s}"].shape), (2, 1) + size)
        feats = o["ego.features"]
        pose = m.egomotion(feats[0:1], feats[1:2])
        self.assertEqual(tuple(pose.shape), (1, 6))
        loss = sum(o[f"head_depth.disp{s}"].mean() for s in range(4)) + o["head_seg.logits"].mean() \
            + sum(o[f"head_pose.{h}"].mean() for h in ("hm", "wh", "reg", "hps", "hm_hp",
                                                         "hp_offset")) + pose.sum()
        loss.backward()
        for name, p in m.named_parameters():
            self.assertIsNotNone(p.grad, name)
        # BN running stats move in train mode; eval mode is deterministic
        m.eval()
        with torch.no_grad():
            a = m(x[:1], sp[:1], tasks=("depth",))["head_depth.depth"]
            b = m(x[:1], sp[:1], tasks=("depth",))["head_depth.depth"]
        self.assertTrue(torch.equal(a, b))

    def test_axisangle_matrix(self):
        M = axisangle_to_matrix([0, 0, np.pi / 2, 1, 2, 3])
        np.testing.assert_allclose(M.numpy(), [[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3],
                                               [0, 0, 0, 1]], atol=1e-12)


if __name__ == "__main__":
    unittest.main()
