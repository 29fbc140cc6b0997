"""state_dict key names and shapes follow docs/model.md (spot checks of every key family),
and forward() returns the `mmism dump` names with the documented shapes."""
import unittest

import common  # noqa: F401
import torch

from mmism_ref import DEFAULT_CONFIG, MMISM, init_random, preprocess
from mmism_ref.det3d_loader import load_det3d

SPOT = {
    # §1 RGB backbone (torchvision names)
    "backbone_rgb.stem.0.weight": (32, 3, 3, 3),
    "backbone_rgb.stem.1.running_var": (32,),
    "backbone_rgb.trunk_output.block1.block1-0.f.b.0.weight": (32, 16, 3, 3),
    "backbone_rgb.trunk_output.block1.block1-0.proj.0.weight": (32, 32, 1, 1),
    "backbone_rgb.trunk_output.block2.block2-1.f.a.1.weight": (64,),
    "backbone_rgb.trunk_output.block3.block3-6.f.c.0.weight": (160, 160, 1, 1),
    "backbone_rgb.trunk_output.block4.block4-11.f.b.0.weight": (400, 16, 3, 3),
    # §2 sparse-depth backbone
    "backbone_spd.stage1.0.0.weight": (16, 2, 3, 3),
    "backbone_spd.stage1.0.1.weight": (16,),
    "backbone_spd.stage1.0.1.running_mean": (16,),
    "backbone_spd.stage2.0.0.weight": (32, 16, 3, 3),
    "backbone_spd.stage4.1.0.weight": (128, 128, 3, 3),
    "backbone_spd.stage4.1.1.running_var": (128,),
    # §3 BiFPN
    "neck.lateral.0.0.weight": (64, 32, 1, 1),
    "neck.lateral.0.0.bias": (64,),
    "neck.lateral.0.1.running_var": (64,),
    "neck.lateral.1.0.weight": (64, 64, 1, 1),
    "neck.lateral.2.0.weight": (64, 160, 1, 1),
    "neck.lateral.3.0.weight": (64, 400, 1, 1),
    "neck.cells.0.up4.dw.weight": (64, 1, 3, 3),
    "neck.cells.0.up4.pw.weight": (64, 64, 1, 1),
    "neck.cells.0.up4.pw.bias": (64,),
    "neck.cells.0.up4.bn.running_var": (64,),
    "neck.cells.1.down3.bn.weight": (64,),
    "neck.cells.2.down5.dw.weight": (64, 1, 3, 3),
    "neck.cells.0.w_up4": (2,), "neck.cells.0.w_up3": (2,), "neck.cells.0.w_up2": (2,),
    "neck.cells.2.w_down3": (3,), "neck.cells.2.w_down4": (3,), "neck.cells.2.w_down5": (2,),
    # §4 depth head
    "head_depth.upconv4_0.conv.weight": (256, 528, 3, 3),
    "head_depth.upconv4_0.conv.bias": (256,),
    "head_depth.upconv4_1.conv.weight": (256, 256 + 224, 3, 3),
    "head_depth.upconv3_0.conv.weight": (128, 256, 3, 3),
    "head_depth.upconv3_1.conv.weight": (128, 128 + 96, 3, 3),
    "head_depth.upconv1_1.conv.weight": (32, 32 + 32, 3, 3),
    "head_depth.upconv0_0.conv.weight": (16, 32, 3, 3),
    "head_depth.upconv0_1.conv.weight": (16, 16, 3, 3),
    "head_depth.dispconv0.conv.weight": (1, 16, 3, 3),
    "head_depth.dispconv0.conv.bias": (1,),
    "head_depth.dispconv3.conv.weight": (1, 128, 3, 3),
    # §5 ego-motion
    "head_egomotion.squeeze.weight": (256, 528, 1, 1),
    "head_egomotion.squeeze.bias": (256,),
    "head_egomotion.pose0.weight": (256, 512, 3, 3),
    "head_egomotion.pose1.weight": (256, 256, 3, 3),
    "head_egomotion.pose2.weight": (6, 256, 1, 1),
    "head_egomotion.pose2.bias": (6,),
    # §6 segmentation
    "head_seg.conv.0.0.weight": (64, 64, 3, 3),
    "head_seg.conv.0.1.running_var": (64,),
    "head_seg.conv.1.0.weight": (64, 64, 3, 3),
    "head_seg.conv.1.1.bias": (64,),
    "head_seg.cls.weight": (150, 64, 1, 1),
    "head_seg.cls.bias": (150,),
    # §7 pose
    "head_pose.hm.0.weight": (64, 64, 3, 3), "head_pose.hm.0.bias": (64,),
    "head_pose.hm.2.weight": (1, 64, 1, 1), "head_pose.hm.2.bias": (1,),
    "head_pose.wh.2.weight": (2, 64, 1, 1), "head_pose.reg.2.weight": (2, 64, 1, 1),
    "head_pose.hps.2.weight": (34, 64, 1, 1), "head_pose.hm_hp.2.weight": (17, 64, 1, 1),
    "head_pose.hp_offset.0.weight": (64, 64, 3, 3), "head_pose.hp_offset.2.bias": (2,),
}
ABSENT = ["backbone_rgb.fc.weight", "backbone_rgb.trunk_output.block4.block4-12.f.a.0.weight",
          "neck.cells.3.up4.dw.weight", "neck.cells.0.up4.dw.bias", "head_depth.dispconv4.conv.weight",
          "backbone_spd.stage1.0.0.bias", "head_seg.conv.0.0.bias"]
# §8 keys (3D branch, written by det3d.py): names only
SPOT_3D = ["backbone_pc.sa1.mlp_module.layer0.conv.weight",
           "backbone_pc.sa1.mlp_module.layer0.bn.bn.weight",
           "backbone_pc.sa4.mlp_module.layer2.conv.weight",
           "backbone_pc.fp1.mlp.layer0.conv.weight", "backbone_pc.fp2.mlp.layer1.bn.bn.running_var",
           "fusion.conv.weight", "fusion.bn.running_var",
           "vgen.conv1.weight", "vgen.conv3.weight", "vgen.bn1.weight", "vgen.bn2.running_mean",
           "pnet.vote_aggregation.mlp_module.layer0.conv.weight", "pnet.conv1.weight",
           "pnet.bn1.weight", "pnet.conv2.weight", "pnet.bn2.running_var", "pnet.conv3.weight"]
KNOWN_PREFIXES = ("backbone_rgb.", "backbone_spd.", "neck.", "head_depth.", "head_seg.",
                  "head_pose.", "head_egomotion.", "backbone_pc.", "fusion.", "vgen.", "pnet.")


class Keys(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.model = MMISM(DEFAULT_CONFIG)
        cls.sd = cls.model.state_dict()

    def test_spot_keys_and_shapes(self):
        for k, shape in SPOT.items():
            self.assertIn(k, self.sd)
            self.assertEqual(tuple(self.sd[k].shape), shape, k)

    def test_absent_keys(self):
        for k in ABSENT:
            self.assertNotIn(k, self.sd)

    def test_all_keys_have_known_prefixes(self):
        for k in self.sd:
            self.assertTrue(k.startswith(KNOWN_PREFIXES), k)

    def test_counts(self):
        n_rgb = sum(1 for k in self.sd if k.startswith("backbone_rgb.")
                    and not k.endswith("num_batches_tracked"))
        import torchvision
        ref = torchvision.models.regnet_x_400mf().state_dict()
        self.assertEqual(n_rgb, sum(1 for k in ref if not k.startswith("fc.")
                                    and not k.endswith("num_batches_tracked")))
        self.assertEqual(sum(1 for k in self.sd if k.startswith("neck.cells.0.w_")), 6)

    @unittest.skipIf(load_det3d() is None, "det3d.py absent")
    def test_3d_keys(self):
        for k in SPOT_3D:
            self.assertIn(k, self.sd)
        self.assertEqual(self.sd["pnet.conv3.weight"].shape[0], 2 + 3 + 2 * 12 + 4 * 17 + 17)
        self.assertEqual(tuple(self.sd["fusion.conv.weight"].shape[:2]), (256, 256 + 150))

    @unittest.skipIf(load_det3d() is None, "det3d.py absent")
    def test_no_fusion_without_semantic_fusion(self):
        m = MMISM(dict(DEFAULT_CONFIG, semantic_fusion=False, tasks=["det"]))
        sd = m.state_dict()
        self.assertFalse(any(k.startswith(("fusion.", "neck.", "head_seg.")) for k in sd))
        self.assertTrue(any(k.startswith("head_depth.") for k in sd))

    def test_subset_model(self):
        m = MMISM(dict(DEFAULT_CONFIG, tasks=["depth"]))
        prefixes = {k.split(".")[0] for k in m.state_dict()}
        self.assertEqual(prefixes, {"backbone_rgb", "backbone_spd", "head_depth"})
        m = MMISM(dict(DEFAULT_CONFIG, tasks=["pose"]))
        self.assertEqual({k.split(".")[0] for k in m.state_dict()},
                         {"backbone_rgb", "neck", "head_pose"})


class Outputs(unittest.TestCase):
    def test_dump_names_and_shapes(self):
        m = MMISM(dict(DEFAULT_CONFIG, tasks=["depth", "seg", "pose", "ego"]))
        init_random(m, 2)
        m.eval()
        rgb, depth = common.random_frame(2)
        x, sp = preprocess(rgb, depth, DEFAULT_CONFIG)
        with torch.no_grad():
            o = m(x, sp, tasks=("depth", "seg", "pose", "ego"))
            o2 = m(x, sp, tasks=("ego",), prev_features=o["ego.features"])
        want = {
            "backbone_rgb.c1": (1, 32, 96, 128), "backbone_rgb.c5": (1, 400, 6, 8),
            "backbone_spd.s2": (1, 16, 48, 64), "backbone_spd.s3": (1, 32, 24, 32),
            "backbone_spd.s4": (1, 64, 12, 16), "backbone_spd.s5": (1, 128, 6, 8),
            "neck.p2": (1, 64, 48, 64), "neck.p3": (1, 64, 24, 32), "neck.p4": (1, 64, 12, 16),
            "neck.p5": (1, 64, 6, 8),
            "head_depth.disp0": (1, 1, 192, 256), "head_depth.depth": (1, 1, 192, 256),
            "head_seg.logits": (1, 150, 48, 64), "head_seg.prob": (1, 150, 48, 64),
            "head_seg.labels": (1, 192, 256),
            "head_pose.hm": (1, 1, 48, 64), "head_pose.wh": (1, 2, 48, 64),
            "head_pose.reg": (1, 2, 48, 64), "head_pose.hps": (1, 34, 48, 64),
            "head_pose.hm_hp": (1, 17, 48, 64), "head_pose.hp_offset": (1, 2, 48, 64),
            "head_pose.detections": (100, 40), "head_pose.joint_scores": (100, 17),
            "ego.features": (1, 528, 6, 8),
        }
        for k, s in want.items():
            self.assertIn(k, o)
            self.assertEqual(tuple(o[k].shape), s, k)
        self.assertNotIn("head_depth.disp1", o)  # eval: scale 0 only
        self.assertEqual(o["head_seg.labels"].dtype, torch.int32)
        self.assertEqual(tuple(o2["head_egomotion.pose"].shape), (1, 6))
        self.assertNotIn("neck.p2", o2)  # ego alone skips the neck
        d = o["head_depth.depth"]
        self.assertTrue(bool((d > 0.1).all() and (d < 10).all()))
        # not saturated: real spread in the random-weight outputs
        self.assertGreater(float(d.max() - d.min()), 0.1)
        self.assertTrue(torch.allclose(o["head_seg.prob"].sum(1), torch.ones(1, 48, 64), atol=1e-5))

    def test_depth_only_skips_neck(self):
        m = MMISM(dict(DEFAULT_CONFIG, tasks=["depth", "seg"]))
        m.eval()
        rgb, depth = common.random_frame(3)
        x, sp = preprocess(rgb, depth, DEFAULT_CONFIG)
        with torch.no_grad():
            o = m(x, sp, tasks=("depth",))
        self.assertNotIn("neck.p2", o)
        self.assertNotIn("head_seg.logits", o)
        with self.assertRaises(ValueError):
            m(x, sp, tasks=("pose",))


if __name__ == "__main__":
    unittest.main()
