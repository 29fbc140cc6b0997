"""--precision: bf16 runs the networks under bfloat16 autocast and hands float32 to the losses;
its losses and gradients stay close to float32's; fp32 is the plain float32 objective."""
import unittest

import common  # noqa: F401  (sys.path, threads)
import numpy as np
import torch

from mmism_ref.config import make_config
from mmism_ref.model import MMISM
from mmism_train.objective import MultiTaskObjective, collate_frames, resolve_precision

TASKS = ("depth", "ego", "seg")


def frames(n=2, h=64, w=64):
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        depth = rng.uniform(0.5, 6.0, (h, w)).astype(np.float32)
        out.append({"image_id": f"f{i}", "rgb": rgb, "depth": depth, "has_depth": True,
                    "K": np.array([60.0, 60.0, 31.5, 31.5], np.float32), "pose": np.eye(4),
                    "seg_hard": rng.integers(0, 150, (h, w)), "boxes": [],
                    "nbr_rgb": [np.roll(rgb, 1, 1), np.roll(rgb, -1, 0)],
                    "nbr_depth": [depth, depth], "nbr_valid": np.ones(2, np.float32)})
    return collate_frames(out)


class Precision(unittest.TestCase):
    def losses_and_grad(self, precision):
        torch.manual_seed(0)
        model = MMISM(make_config({"tasks": list(TASKS)}))
        model.train()
        total, parts = MultiTaskObjective(model, TASKS, precision=precision)(frames())
        total.backward()
        return total, parts, {n: q.grad for n, q in model.named_parameters() if q.grad is not None}

    def test_bf16_is_close_to_fp32(self):
        t32, p32, g32 = self.losses_and_grad("fp32")
        t16, p16, g16 = self.losses_and_grad("bf16")
        self.assertEqual(t16.dtype, torch.float32)
        self.assertNotEqual(float(t16), float(t32))  # bf16 did run
        for k in ("depth_photo", "depth_sparse", "seg"):
            self.assertAlmostEqual(p16[k], p32[k], delta=0.05 * abs(p32[k]), msg=k)
        self.assertEqual(set(g16), set(g32))
        self.assertTrue(all(torch.isfinite(g).all() for g in g16.values()))
        # Only the BatchNorm-free depth decoder is compared: at 64x64 and batch 2 the BN layers
        # make the other gradients chaotic (a 0.1 % change of float32 weights already turns
        # their direction around), whatever the precision.
        a, b = (torch.cat([g[n].flatten() for n in g32 if n.startswith("head_depth.")])
                for g in (g32, g16))
        self.assertGreater(float(torch.nn.functional.cosine_similarity(a, b, dim=0)), 0.99)

    def test_resolve(self):
        cpu = torch.device("cpu")
        self.assertEqual(resolve_precision("fp32", cpu), "fp32")
        self.assertEqual(resolve_precision("bf16", cpu), "bf16")
        self.assertIn(resolve_precision("auto", cpu), ("fp32", "bf16"))
        with self.assertRaises(ValueError):
            MultiTaskObjective(None, TASKS, precision="fp16")


if __name__ == "__main__":
    unittest.main()
