"""The 3D branch of the reference model (tools/mmism_ref/det3d.py, docs/model.md §8):
geometry, sampling, features, semantic sampling, decoding, NMS, state_dict names, and the whole
branch with random weights on a synthetic room."""
import math
import sys
import unittest

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from mmism_ref import det3d

H, W = 192, 256
K = torch.tensor([212.0, 211.5, 127.3, 95.8])
ROOM_LO = np.array([-2.0, -2.5, 0.0])
ROOM_HI = np.array([2.0, 2.5, 2.6])
TABLE_LO = np.array([-0.3, 0.8, 0.0])
TABLE_HI = np.array([0.5, 1.6, 0.7])


def camera_pose(pos, yaw, pitch_down, roll=0.0):
    """camera->world 4x4 for a camera at pos looking along yaw (CCW from +x), pitched down."""
    fh = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    f = math.cos(pitch_down) * fh + math.sin(pitch_down) * np.array([0, 0, -1.0])
    r = np.cross(f, [0, 0, 1.0])
    r /= np.linalg.norm(r)
    d = np.cross(f, r)
    # roll about the forward axis
    cr, sr = math.cos(roll), math.sin(roll)
    r, d = cr * r + sr * d, -sr * r + cr * d
    T = np.eye(4)
    T[:3, :3] = np.stack([r, d, f], axis=1)
    T[:3, 3] = pos
    return T


def room_depth(pose):
    """Ray-cast a box room with a table: (H, W) float32 depth (camera z) in metres."""
    fx, fy, cx, cy = (float(v) for v in K)
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    dirs_c = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], axis=-1)
    dirs = dirs_c @ pose[:3, :3].T
    o = pose[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        # inside the room: the exit distance
        t1 = (ROOM_LO - o) / dirs
        t2 = (ROOM_HI - o) / dirs
        t_room = np.nanmin(np.where(np.maximum(t1, t2) > 0, np.maximum(t1, t2), np.inf), axis=-1)
        # the table: slab entry distance
        a = (TABLE_LO - o) / dirs
        b = (TABLE_HI - o) / dirs
        tin = np.max(np.minimum(a, b), axis=-1)
        tout = np.min(np.maximum(a, b), axis=-1)
        hit = (tin <= tout) & (tin > 0)
    t = np.where(hit, np.minimum(tin, t_room), t_room)
    return t.astype(np.float32)


def randomise(mods, seed=0):
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in mods.modules():
            if isinstance(m, (nn.Conv1d, nn.Conv2d)):
                m.weight.copy_(torch.randn(m.weight.shape, generator=g) * math.sqrt(2.0 / m.weight[0].numel()))
                if m.bias is not None:
                    m.bias.copy_((torch.rand(m.bias.shape, generator=g) - 0.5) * 0.2)
            elif isinstance(m, nn.modules.batchnorm._BatchNorm):
                c = m.num_features
                m.weight.copy_(torch.rand(c, generator=g) + 0.5)
                m.bias.copy_(torch.randn(c, generator=g) * 0.1)
                m.running_mean.copy_(torch.randn(c, generator=g) * 0.1)
                m.running_var.copy_(torch.rand(c, generator=g) * 1.5 + 0.5)
    det3d.init_random_det3d(mods)
    return mods.eval()


def make_modules(cfg, seed=0):
    return randomise(nn.ModuleDict(det3d.build_det3d_modules(cfg)), seed)


def seg_prob(seed=1):
    g = torch.Generator().manual_seed(seed)
    return torch.softmax(torch.randn(1, 150, 48, 64, generator=g) * 2, dim=1)


def rgb_image(seed=2):
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (H, W, 3), generator=g, dtype=torch.uint8)


POSE = camera_pose(np.array([0.3, -1.6, 1.4]), math.radians(75), math.radians(25), math.radians(4))


class StateDictNames(unittest.TestCase):
    def expected(self, d, fusion=True):
        keys = set()

        def conv_bn(prefix, bn_inner):
            keys.add(prefix + "conv.weight")
            for s in ("weight", "bias", "running_mean", "running_var", "num_batches_tracked"):
                keys.add(prefix + ("bn.bn." if bn_inner else "bn.") + s)

        for k in (1, 2, 3, 4):
            for i in range(3):
                conv_bn(f"backbone_pc.sa{k}.mlp_module.layer{i}.", True)
        for k in (1, 2):
            for i in range(2):
                conv_bn(f"backbone_pc.fp{k}.mlp.layer{i}.", True)
        for i in range(3):
            conv_bn(f"pnet.vote_aggregation.mlp_module.layer{i}.", True)
        if fusion:
            conv_bn("fusion.", False)
        for mod in ("vgen", "pnet"):
            for c in (1, 2, 3):
                keys |= {f"{mod}.conv{c}.weight", f"{mod}.conv{c}.bias"}
            for b in (1, 2):
                keys |= {f"{mod}.bn{b}.{s}" for s in
                         ("weight", "bias", "running_mean", "running_var", "num_batches_tracked")}
        return keys

    def test_names_and_shapes(self):
        sd = nn.ModuleDict(det3d.build_det3d_modules({})).state_dict()
        self.assertEqual(set(sd), self.expected(4))
        shapes = {"backbone_pc.sa1.mlp_module.layer0.conv.weight": (64, 7, 1, 1),
                  "backbone_pc.sa2.mlp_module.layer0.conv.weight": (128, 131, 1, 1),
                  "backbone_pc.sa3.mlp_module.layer0.conv.weight": (128, 259, 1, 1),
                  "backbone_pc.sa4.mlp_module.layer2.conv.weight": (256, 128, 1, 1),
                  "backbone_pc.fp1.mlp.layer0.conv.weight": (256, 512, 1, 1),
                  "backbone_pc.fp2.mlp.layer1.bn.bn.running_var": (256,),
                  "fusion.conv.weight": (256, 406, 1),
                  "vgen.conv3.weight": (259, 256, 1),
                  "pnet.vote_aggregation.mlp_module.layer0.conv.weight": (128, 259, 1, 1),
                  "pnet.conv3.weight": (114, 128, 1), "pnet.conv3.bias": (114,)}
        for k, s in shapes.items():
            self.assertEqual(tuple(sd[k].shape), s, k)

    def test_switches(self):
        cfg = {"use_color": False, "use_height": False, "semantic_fusion": False}
        sd = nn.ModuleDict(det3d.build_det3d_modules(cfg)).state_dict()
        self.assertEqual(set(sd), self.expected(0, fusion=False))
        self.assertEqual(tuple(sd["backbone_pc.sa1.mlp_module.layer0.conv.weight"].shape), (64, 3, 1, 1))


class Geometry(unittest.TestCase):
    def test_no_pose_fallback(self):
        fr = det3d.UprightFrame(None)
        self.assertEqual(fr.z_rot, 0.0)
        for pc, pu in (((0, 0, 1), (0, 1, 0)), ((0, 1, 0), (0, 0, -1)), ((1, 0, 0), (1, 0, 0))):
            np.testing.assert_allclose(fr.camera_to_upright(*map(float, pc)), pu, atol=1e-15)

    def test_pose_frame(self):
        fr = det3d.UprightFrame(torch.tensor(POSE))
        # the camera's forward direction is +y in the upright frame, heights are world z
        f = POSE[:3, 2]
        p = fr.camera_to_upright(0.0, 0.0, 2.0)
        self.assertAlmostEqual(p[0], 0.0, places=12)
        self.assertGreater(p[1], 0.0)
        self.assertAlmostEqual(p[2], POSE[2, 3] + 2.0 * f[2], places=12)
        # round trip camera -> upright -> world -> camera
        w = fr.upright_to_world(*p)
        np.testing.assert_allclose(w, POSE[:3, :3] @ [0, 0, 2.0] + POSE[:3, 3], atol=1e-12)
        np.testing.assert_allclose(fr.world_to_camera(*w), [0, 0, 2.0], atol=1e-12)

    def test_world_box_round_trip(self):
        fr = det3d.UprightFrame(torch.tensor(POSE))
        yaw = 0.7
        R = np.array([[math.cos(yaw), math.sin(yaw), 0], [-math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
        centroid, lengths = [1.2, -0.4, 0.45], [0.6, 1.1, 0.9]
        c, s, h = det3d.world_box_to_upright(centroid, R.reshape(-1), lengths, fr)
        wc, axes, wl = det3d.box_to_world(c, s, h, fr)
        np.testing.assert_allclose(wc, centroid, atol=1e-12)
        np.testing.assert_allclose(np.reshape(axes, (3, 3)), R, atol=1e-12)
        np.testing.assert_allclose(wl, lengths, atol=1e-15)
        # corners agree: ARKitScenes R^T (±l/2) + c in world vs the upright box mapped to world
        lo, hi = det3d.box_bounds(c[None], s[None], np.array([h]))
        ch, sh = math.cos(h), math.sin(h)
        for sx in (-1, 1):
            for sy in (-1, 1):
                lw = R.T @ (np.array([sx, sy, 1]) * np.array(lengths) / 2) + centroid
                lu = c + [ch * sx * s[0] / 2 - sh * sy * s[1] / 2, sh * sx * s[0] / 2 + ch * sy * s[1] / 2, s[2] / 2]
                np.testing.assert_allclose(fr.upright_to_world(*lu), lw, atol=1e-12)
                self.assertTrue(np.all(lu >= lo[0] - 1e-12) and np.all(lu <= hi[0] + 1e-12))

    def test_percentile_is_numpy(self):
        rng = np.random.default_rng(0)
        for n in (1, 2, 3, 101, 1000, 20000):
            z = rng.uniform(-1, 3, n).astype(np.float32).astype(np.float64)
            z[: n // 3] = z[0]  # duplicates
            self.assertEqual(det3d.numpy_linear_percentile(z, 0.99), np.percentile(z, 0.99))


class Points(unittest.TestCase):
    def test_make_points_room(self):
        cfg = {"num_points": 20000}
        depth = room_depth(POSE)
        fr = det3d.UprightFrame(torch.tensor(POSE))
        rgb = rgb_image()
        pts = det3d.make_points(torch.from_numpy(depth)[None, None], rgb, K, fr, cfg)
        self.assertEqual(pts.shape, (20000, 7))
        self.assertEqual(pts.dtype, np.float32)
        # independent implementation with matrices
        v, u = np.nonzero((depth > np.float32(0.1)) & (depth < np.float32(10)))
        pick = (np.arange(20000) * len(v)) // 20000
        v, u = v[pick], u[pick]
        z = depth[v, u].astype(np.float64)
        k = K.numpy().astype(np.float64)
        pc = np.stack([(u - k[2]) * z / k[0], (v - k[3]) * z / k[1], z], axis=1)
        pw = pc @ POSE[:3, :3].T + POSE[:3, 3]
        zr = fr.z_rot
        Rz = np.array([[math.cos(zr), -math.sin(zr), 0], [math.sin(zr), math.cos(zr), 0], [0, 0, 1]])
        pu = (pw - [POSE[0, 3], POSE[1, 3], 0]) @ Rz.T
        np.testing.assert_allclose(pts[:, :3], pu, atol=2e-6)
        self.assertLess(abs(float(pts[:, 2].min())), 1e-4)          # the floor is at height 0
        self.assertLess(float(pts[:, 2].max()), 2.6 + 1e-4)
        col = rgb.numpy()[v, u].astype(np.float32) / np.float32(255) - np.float32(0.5)
        np.testing.assert_array_equal(pts[:, 3:6], col)
        zz = pts[:, 2].astype(np.float64)
        np.testing.assert_array_equal(pts[:, 6], (zz - np.percentile(zz, 0.99)).astype(np.float32))

    def test_sampling_and_invalid_pixels(self):
        depth = np.zeros((H, W), dtype=np.float32)
        depth[3, 4], depth[3, 10], depth[50, 2], depth[100, 100], depth[191, 255] = 1, 2, 3, 4, 5
        depth[0, 0], depth[0, 1], depth[0, 2] = np.nan, np.inf, -np.inf
        depth[1, 0], depth[1, 1] = np.float32(0.1), np.float32(10.0)  # bounds are exclusive
        depth[1, 2] = 11.0
        cfg = {"num_points": 12, "use_color": False, "use_height": False}
        pts = det3d.make_points(torch.from_numpy(depth), None, K, det3d.UprightFrame(None), cfg)
        # fallback frame: upright y = camera z = depth
        expected = [[1, 2, 3, 4, 5][(i * 5) // 12] for i in range(12)]
        self.assertEqual(pts[:, 1].tolist(), expected)

    def test_zero_valid_pixels(self):
        mods = make_modules({})
        for fill in (0.0, np.nan, 50.0, 0.05):
            depth = torch.full((1, 1, H, W), fill)
            out = det3d.det3d_forward(mods, depth, rgb_image(), K, torch.tensor(POSE), seg_prob(), {})
            self.assertEqual(tuple(out["det.boxes"].shape), (0, 9))
            self.assertEqual(tuple(out["det.points"].shape), (0, 7))
            self.assertEqual(out["det.world_boxes"], [])


class Semantics(unittest.TestCase):
    def test_against_grid_sample(self):
        rng = np.random.default_rng(3)
        fr = det3d.UprightFrame(torch.tensor(POSE))
        pc = np.stack([rng.uniform(-3, 3, 500), rng.uniform(-2, 2, 500), rng.uniform(0.2, 4, 500)], 1)
        seeds = np.stack(fr.camera_to_upright(pc[:, 0], pc[:, 1], pc[:, 2]), 1).astype(np.float32)
        prob = seg_prob()
        got = det3d.sample_semantics(torch.from_numpy(seeds), prob, K, fr)
        # reference: project with matrices, torch grid_sample (border, align_corners=False)
        s = seeds.astype(np.float64)
        zr = fr.z_rot
        Rz = np.array([[math.cos(zr), -math.sin(zr), 0], [math.sin(zr), math.cos(zr), 0], [0, 0, 1]])
        pw = s @ Rz + [POSE[0, 3], POSE[1, 3], 0]
        c = (pw - POSE[:3, 3]) @ POSE[:3, :3]
        k = K.numpy().astype(np.float64)
        u = k[0] * c[:, 0] / c[:, 2] + k[2]
        v = k[1] * c[:, 1] / c[:, 2] + k[3]
        self.assertTrue(np.any(u < 0) and np.any(u > 256) and np.any((u > 0) & (u < 256)))
        gx, gy = (u + 0.5) / 4 - 0.5, (v + 0.5) / 4 - 0.5
        grid = torch.tensor(np.stack([(2 * gx + 1) / 64 - 1, (2 * gy + 1) / 48 - 1], -1),
                            dtype=torch.float64)[None, None]
        ref = F.grid_sample(prob.double(), grid, mode="bilinear", padding_mode="border",
                            align_corners=False)[0, :, 0].numpy()
        self.assertEqual(got.shape, (150, 500))
        self.assertLess(np.abs(got - ref).max(), 1e-6)


class Decoding(unittest.TestCase):
    NH, NS = 12, 17

    def row(self, obj=(0.0, 1.0), off=(0.1, -0.2, 0.3), hb=0, hres=0.0, sc=0, sres=(0, 0, 0), cls=0):
        s = np.zeros(114, dtype=np.float32)
        s[0:2] = obj
        s[2:5] = off
        s[5 + hb] = 5.0
        s[5 + self.NH + hb] = hres
        o = 5 + 2 * self.NH
        s[o + sc] = 5.0
        s[o + self.NS + 3 * sc: o + self.NS + 3 * sc + 3] = sres
        s[o + 4 * self.NS + cls] = 5.0
        return s

    def test_decode(self):
        means = np.asarray(det3d._DEFAULT_MEAN_SIZES, dtype=np.float32)
        rows = np.stack([self.row(hb=11, hres=1.0, sc=4, sres=(0.5, -0.5, 0), cls=16),
                         self.row(hb=6, hres=0.0, cls=3), self.row(hb=6, hres=-2.0),
                         self.row(obj=(2.0, -1.0), hb=1, hres=0.5)])
        agg = np.array([[1, 2, 3]] * 4, dtype=np.float32)
        d = det3d.decode_proposals(torch.from_numpy(rows), torch.from_numpy(agg), means, 12)
        np.testing.assert_allclose(d["heading"], [-math.pi / 12, math.pi, 5 * math.pi / 6, math.pi / 6 + math.pi / 24],
                                   atol=1e-12)
        self.assertEqual(d["heading"][1], math.pi)  # +pi stays (interval (-pi, pi])
        np.testing.assert_allclose(d["size"][0], means[4].astype(np.float64) * [1.5, 0.5, 1.0], rtol=1e-12)
        self.assertEqual(d["class"].tolist(), [16, 3, 0, 0])
        np.testing.assert_allclose(d["centre"][0], [1.1, 1.8, 3.3], atol=1e-6)
        np.testing.assert_allclose(d["objectness"], [1 / (1 + math.exp(-1))] * 3 + [1 / (1 + math.exp(3))],
                                   rtol=1e-12)

    def test_points_in_box_inclusive(self):
        h = math.pi / 2  # box x-axis along upright +y
        centre, size = np.array([[1.0, 1.0, 1.0]]), np.array([[2.0, 1.0, 0.5]])
        pts = np.array([[1.0, 2.0, 1.0], [1.5, 1.0, 1.25], [1.0, 2.01, 1.0], [1.51, 1.0, 1.0],
                        [0.5, 0.0, 0.75], [1.0, 1.0, 1.3]])
        n = det3d.count_points_in_boxes(pts, centre, size, np.array([h]))
        # faces count; h = pi/2 is not exact in float, so test points exactly on faces use cos ~ 6e-17
        self.assertEqual(int(n[0]), 3)

    def test_iou_and_nms(self):
        c = np.array([[0, 0, 0], [0.5, 0, 0], [0, 0, 0], [3, 0, 0], [0.1, 0, 0], [0.05, 0, 0]], float)
        s = np.ones((6, 3))
        h = np.zeros(6)
        lo, hi = det3d.box_bounds(c, s, h)
        self.assertAlmostEqual(det3d.aabb_iou(lo[0], hi[0], lo[1], hi[1]), 0.5 / 1.5, places=12)
        obj = np.array([0.9, 0.8, 0.7, 0.6, 0.9, 0.95])
        cls = np.array([0, 0, 1, 0, 0, 2])
        keep = det3d.nms_same_class(np.arange(6), obj, cls, lo, hi, 0.25)
        # 5 (cls 2) first; 0 and 4 tie at 0.9 -> 0 (lower index) kept, 4 suppressed; 1 (IoU 1/3)
        # suppressed by 0; 2 is another class; 3 does not overlap.
        self.assertEqual(keep, [5, 0, 2, 3])
        # rotated box: bounds of the oriented corners
        lo, hi = det3d.box_bounds(np.zeros((1, 3)), np.array([[2.0, 1.0, 1.0]]), np.array([math.pi / 4]))
        e = (2.0 + 1.0) / 2 / math.sqrt(2)
        np.testing.assert_allclose(hi[0], [e, e, 0.5], atol=1e-12)


class FullBranch(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.mods = make_modules({})
        cls.depth = torch.from_numpy(room_depth(POSE))[None, None]
        cls.rgb, cls.prob = rgb_image(), seg_prob()
        cls.out = det3d.det3d_forward(cls.mods, cls.depth, cls.rgb, K, torch.tensor(POSE), cls.prob, {})

    def test_shapes_and_links(self):
        o = self.out
        shapes = {"det.points": (20000, 7), "backbone_pc.sa1_xyz": (2048, 3), "backbone_pc.sa1_features": (128, 2048),
                  "backbone_pc.sa2_xyz": (1024, 3), "backbone_pc.sa2_features": (256, 1024),
                  "backbone_pc.sa3_xyz": (512, 3), "backbone_pc.sa4_xyz": (256, 3),
                  "backbone_pc.sa4_features": (256, 256), "backbone_pc.fp2_features": (256, 1024),
                  "fusion.features": (256, 1024), "vgen.vote_xyz": (1024, 3),
                  "vgen.vote_features": (256, 1024), "pnet.scores": (256, 114)}
        for k, s in shapes.items():
            self.assertEqual(tuple(o[k].shape), s, k)
            self.assertTrue(torch.isfinite(o[k]).all(), k)
        self.assertEqual(o["backbone_pc.sa1_inds"].dtype, torch.int32)
        prev = o["det.points"][:, :3]
        for k in (1, 2, 3, 4):
            inds = o[f"backbone_pc.sa{k}_inds"].long()
            self.assertEqual(inds[0].item(), 0)
            self.assertEqual(len(set(inds.tolist())), inds.shape[0])  # FPS never repeats here
            self.assertTrue(torch.equal(o[f"backbone_pc.sa{k}_xyz"], prev[inds]))
            prev = o[f"backbone_pc.sa{k}_xyz"]
        norms = o["vgen.vote_features"].norm(dim=0)
        self.assertLess((norms - 1).abs().max().item(), 1e-5)
        self.assertGreater(o["fusion.features"].abs().sum().item(), 0)

    def test_boxes(self):
        o = self.out
        b = o["det.boxes"].numpy().astype(np.float64)
        self.assertGreater(b.shape[0], 0, "random weights should leave some boxes on the room")
        self.assertLess(b.shape[0], 256)
        self.assertEqual(len(o["det.world_boxes"]), b.shape[0])
        self.assertTrue(np.all(np.diff(b[:, 8]) <= 0))
        self.assertTrue(np.all(b[:, 8] > 0.05))
        self.assertTrue(np.all((b[:, 6] > -math.pi) & (b[:, 6] <= math.pi + 1e-6)))
        pts = o["det.points"][:, :3].numpy().astype(np.float64)
        cnt = det3d.count_points_in_boxes(pts, b[:, 0:3], b[:, 3:6], b[:, 6])
        self.assertTrue(np.all(cnt >= 5))
        lo, hi = det3d.box_bounds(b[:, 0:3], b[:, 3:6], b[:, 6])
        for i in range(b.shape[0]):
            for j in range(i + 1, b.shape[0]):
                if b[i, 7] == b[j, 7]:
                    self.assertLessEqual(det3d.aabb_iou(lo[i], hi[i], lo[j], hi[j]), 0.25 + 1e-6)
        # suppression really happened among candidates
        pc = o["det.proposal_counts"].numpy()
        pb = o["det.proposal_boxes"].numpy()
        ncand = int(np.sum((pc >= 5) & (pb[:, 8] > np.float32(0.05))))
        self.assertGreater(ncand, b.shape[0])
        # world boxes: ARKitScenes fields, consistent with the upright boxes
        fr = det3d.UprightFrame(torch.tensor(POSE))
        for i, wb in enumerate(o["det.world_boxes"]):
            c, s, h = det3d.world_box_to_upright(wb["centroid"], wb["normalizedAxes"], wb["axesLengths"], fr)
            np.testing.assert_allclose(c, b[i, 0:3], atol=1e-5)
            np.testing.assert_allclose(s, b[i, 3:6], atol=1e-5)
            self.assertLess(abs(math.remainder(h - b[i, 6], 2 * math.pi)), 1e-5)
            self.assertIn(wb["label"], det3d._DEFAULT_CLASSES)
            R = np.reshape(wb["normalizedAxes"], (3, 3))
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
            np.testing.assert_allclose(R[2], [0, 0, 1], atol=1e-12)

    def test_points_override_and_determinism(self):
        again = det3d.det3d_forward(self.mods, None, None, K, torch.tensor(POSE), self.prob, {},
                                    points=self.out["det.points"])
        for k, v in self.out.items():
            if isinstance(v, torch.Tensor):
                self.assertTrue(torch.equal(v, again[k]), k)
        self.assertEqual(self.out["det.world_boxes"], again["det.world_boxes"])

    def test_fusion_uses_seed_semantics(self):
        o = self.out
        fr = det3d.UprightFrame(torch.tensor(POSE))
        sem = torch.from_numpy(det3d.sample_semantics(o["backbone_pc.sa2_xyz"], self.prob, K, fr))
        with torch.no_grad():
            fused = self.mods["fusion"](o["backbone_pc.fp2_features"], sem)
        self.assertTrue(torch.equal(fused, o["fusion.features"]))
        with self.assertRaises(ValueError):
            det3d.det3d_forward(self.mods, self.depth, self.rgb, K, torch.tensor(POSE), None, {})

    def test_few_points(self):
        for n in (1, 50):
            pts = torch.rand(n, 7) * 2
            out = det3d.det3d_forward(self.mods, None, None, K, None, self.prob, {}, points=pts)
            self.assertEqual(tuple(out["backbone_pc.sa1_xyz"].shape), (2048, 3))
            self.assertTrue(torch.isfinite(out["pnet.scores"]).all())
        with self.assertRaises(ValueError):
            det3d.det3d_forward(self.mods, None, None, K, None, self.prob, {}, points=torch.rand(10, 5))
        bad = torch.rand(10, 7)
        bad[3, 1] = float("nan")
        with self.assertRaises(ValueError):
            det3d.det3d_forward(self.mods, None, None, K, None, self.prob, {}, points=bad)

    def test_no_pose_and_switches(self):
        out = det3d.det3d_forward(self.mods, self.depth, self.rgb, K, None, self.prob, {})
        self.assertEqual(tuple(out["pnet.scores"].shape), (256, 114))
        # fallback frame: upright y = camera depth, upright z = -camera y
        self.assertGreater(float(out["det.points"][:, 1].min()), 0.1)
        cfg = {"use_color": False, "use_height": False, "semantic_fusion": False, "num_points": 5000}
        mods = make_modules(cfg, seed=3)
        out = det3d.det3d_forward(mods, self.depth, None, K, None, None, cfg)
        self.assertEqual(tuple(out["det.points"].shape), (5000, 3))
        self.assertNotIn("fusion.features", out)
        self.assertEqual(out["det.boxes"].shape[1], 9)


if __name__ == "__main__":
    r = unittest.main(exit=False, verbosity=2).result
    sys.exit(0 if r.wasSuccessful() else 1)
