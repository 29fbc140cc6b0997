"""backbone_rgb is torchvision's regnet_x_400mf: same module type, same stage outputs."""
import unittest

import common  # noqa: F401  (paths, threads)
import torch
import torchvision
from torchvision.models.feature_extraction import create_feature_extractor

from mmism_ref import MMISM, DEFAULT_CONFIG, init_random, preprocess


class BackboneRGB(unittest.TestCase):
    def test_is_torchvision_regnet(self):
        m = MMISM(dict(DEFAULT_CONFIG, tasks=["seg"]))
        self.assertIsInstance(m.backbone_rgb, torchvision.models.RegNet)
        self.assertFalse(hasattr(m.backbone_rgb, "fc"))
        self.assertFalse(hasattr(m.backbone_rgb, "avgpool"))

    def test_stages_equal_torchvision(self):
        m = MMISM(dict(DEFAULT_CONFIG, tasks=["seg"]))
        init_random(m, 5)
        m.eval()
        ref = torchvision.models.regnet_x_400mf()
        missing, unexpected = ref.load_state_dict(m.backbone_rgb.state_dict(), strict=False)
        self.assertEqual(sorted(missing), ["fc.bias", "fc.weight"])
        self.assertEqual(unexpected, [])
        ref.eval()
        nodes = {"stem": "c1", "trunk_output.block1": "c2", "trunk_output.block2": "c3",
                 "trunk_output.block3": "c4", "trunk_output.block4": "c5"}
        fx = create_feature_extractor(ref, return_nodes=nodes)
        rgb, depth = common.random_frame(1)
        x, sp = preprocess(rgb, depth, DEFAULT_CONFIG)
        with torch.no_grad():
            want = fx(x)
            got = m(x, sp, tasks=("seg",))
            # and the whole torchvision net still runs on our trunk output (avgpool+fc of ref)
            logits = ref(x)
        self.assertEqual(tuple(logits.shape), (1, 1000))
        shapes = {"c1": (1, 32, 96, 128), "c2": (1, 32, 48, 64), "c3": (1, 64, 24, 32),
                  "c4": (1, 160, 12, 16), "c5": (1, 400, 6, 8)}
        for k, shape in shapes.items():
            g = got["backbone_rgb." + k]
            self.assertEqual(tuple(g.shape), shape, k)
            self.assertTrue(torch.equal(g, want[k]), f"{k}: max diff {(g - want[k]).abs().max()}")
            self.assertGreater(float(g.abs().max()), 0.0)


if __name__ == "__main__":
    unittest.main()
