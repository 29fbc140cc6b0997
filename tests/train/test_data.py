"""Data reading: the C++ reader's rules (pose interpolation, .pincam fallback, K scaling on
resize, the per-frame box rule) and bad input — an empty folder, a corrupt frame, a COCO file
with a broken annotation — each named in a clear message, training going on where it can."""
import contextlib
import io
import json
import math
import os
import shutil
import tempfile
import unittest

import common
import cv2
import numpy as np

from mmism_ref.config import make_config
from mmism_train import arkit
from mmism_train import train as T
from mmism_train.coco import CocoKeypoints
from mmism_train.datasets import CocoDataset, DataError, FrameDataset

CFG = make_config()


def capture(fn, *a):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        r = fn(*a)
    return r, err.getvalue()


class Reader(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="mmism_train_data_")
        cls.data = common.synth_scenes(os.path.join(cls.tmp, "scenes"), scenes=2, frames=4)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_traj_exact_interpolated_and_bad_lines(self):
        p = os.path.join(self.tmp, "t.traj")
        with open(p, "w") as f:
            f.write("10.000 0 0 0 1 2 3\n10.004 0 0 0.2 2 2 3\n20.000 0 0 nan 0 0 0\n")
        tr = arkit.Trajectory(p)
        np.testing.assert_allclose(tr.lookup(10000)[:3, 3], [-1, -2, -3])  # camera->world
        mid = tr.lookup(10002)  # between the two within 0.005 s: slerp + centre lerp
        a, b = tr.lookup(10000), tr.lookup(10004)
        np.testing.assert_allclose(mid[:3, 3], (a[:3, 3] + b[:3, 3]) / 2, atol=1e-12)
        ang = math.degrees(math.acos((np.trace(mid[:3, :3]) - 1) / 2))
        self.assertAlmostEqual(ang, math.degrees(0.1), places=6)
        self.assertIsNone(tr.lookup(15000))
        with self.assertRaisesRegex(arkit.FrameError, r"t\.traj:3: bad trajectory line"):
            tr.lookup(20000)

    def test_pincam_fallback_and_resize_scaling(self):
        s = arkit.find_scenes(self.data)[0]
        ts, ms = s.frames[0]
        # a 512x384 copy of the frame with its .pincam at ts - 0.001 only
        big = os.path.join(self.tmp, "big", s.video_id)
        shutil.copytree(s.dir, big)
        b = arkit.find_scenes(big)[0]
        rgb = cv2.imread(b.frame_path("lowres_wide", ts, ".png"))
        cv2.imwrite(b.frame_path("lowres_wide", ts, ".png"), cv2.resize(rgb, (512, 384)))
        w, h, fx, fy, cx, cy = arkit.parse_pincam(b.frame_path("lowres_wide_intrinsics", ts, ".pincam"))
        os.remove(b.frame_path("lowres_wide_intrinsics", ts, ".pincam"))
        with open(b.frame_path("lowres_wide_intrinsics", arkit.format_ts_ms(ms - 1), ".pincam"), "w") as f:
            f.write(f"512 384 {2 * fx} {2 * fy} {2 * cx + 0.5} {2 * cy + 0.5}\n")
        fr = arkit.load_frame(b, ts, ms, arkit.Trajectory(b.traj))
        self.assertEqual(fr["rgb"].shape, (192, 256, 3))
        np.testing.assert_allclose(fr["K"], [fx, fy, cx, cy], rtol=1e-6)

    def test_frame_box_rule_counts_more_than_20_points(self):
        depth = np.full((192, 256), 2.0, np.float32)
        K = np.array([200, 200, 127.5, 95.5], np.float32)
        pose = np.eye(4)
        box = ("chair", np.array([0, 0, 2.0]), np.array([0.2, 0.2, 0.2]), np.eye(3))
        pts = arkit.world_points_every_second_pixel(depth, K, pose)
        n = int(arkit.points_in_box(pts, box[1], box[2], box[3]).sum())
        self.assertGreater(n, 20)
        self.assertEqual(arkit.frame_boxes([box], depth, K, pose, {"chair"}), [box])
        self.assertEqual(arkit.frame_boxes([box], depth, K, pose, {"table"}), [])
        tiny = ("chair", box[1], np.array([0.02, 0.02, 0.2]), np.eye(3))
        self.assertEqual(arkit.frame_boxes([tiny], depth, K, pose, {"chair"}), [])

    def test_empty_folder_is_an_error_before_step_one(self):
        empty = os.path.join(self.tmp, "empty")
        os.makedirs(empty, exist_ok=True)
        rc, err = capture(T.main, [empty, "--out", os.path.join(self.tmp, "o"), "--tasks", "seg"])
        self.assertEqual(rc, 2)
        self.assertIn(empty, err)
        self.assertIn("no scenes found", err)

    def test_corrupt_frame_is_named_and_skipped(self):
        bad = os.path.join(self.tmp, "corrupt")
        shutil.copytree(self.data, bad)
        s = arkit.find_scenes(bad)[0]
        victim = s.frame_path("lowres_wide", s.frames[1][0], ".png")
        with open(victim, "wb") as f:
            f.write(b"\x89PNG not really")
        ds = FrameDataset([bad], CFG, 64, 64)
        samples, err = capture(lambda: [ds.load(i) for i in range(len(ds))])
        self.assertIsNone(samples[1])
        self.assertEqual(sum(x is None for x in samples), 1)
        self.assertIn(victim, err)
        self.assertIn("cannot decode", err)
        rc, err = capture(T.main, [bad, "--out", os.path.join(self.tmp, "oc"), "--tasks", "seg",
                                   "--size", "64x64", "--batch", "2", "--max-steps", "4",
                                   "--threads", "1", "--no-progress"])
        self.assertEqual(rc, 0, err)
        self.assertIn(victim, err)
        self.assertEqual(err.count(victim), 1, "reported once")

    def test_coco_broken_annotation_is_named_and_skipped(self):
        d = os.path.join(self.tmp, "coco")
        path = common.write_coco(os.path.join(d, "person_keypoints_val.json"), os.path.join(d, "val"), 3)
        with open(path) as f:
            j = json.load(f)
        j["annotations"][0]["keypoints"] = j["annotations"][0]["keypoints"][:-3]
        j["annotations"][1]["bbox"] = [1, 2, "x", 4]
        with open(path, "w") as f:
            json.dump(j, f)
        ds, err = capture(CocoDataset, [path])
        self.assertIn(f"{path}: annotations[0]", err)
        self.assertIn(f"{path}: annotations[1]", err)
        self.assertEqual(len(ds), 2)  # image 0 lost its only person; images 1 and 2 remain
        t = ds.load(0)
        self.assertEqual(t["rgb"].shape, (192, 256, 3))
        self.assertEqual(float(t["hm"].max()), 1.0)

    def test_coco_letterbox_keeps_keypoints_on_the_image(self):
        d = os.path.join(self.tmp, "coco2")
        path = common.write_coco(os.path.join(d, "person_keypoints_a.json"), os.path.join(d, "a"), 1)
        c = CocoKeypoints(path)
        img, people = c.load(0)
        (box, kp), = people
        # 320x240 -> scale 0.8, no padding (same aspect as 256x192)
        with open(path) as f:
            a = json.load(f)["annotations"][0]
        self.assertAlmostEqual(box[0], a["bbox"][0] * 0.8 + 0.5 * 0.8 - 0.5, places=6)
        self.assertAlmostEqual(kp[3, 1], a["keypoints"][3 * 3 + 1] * 0.8 - 0.1, places=6)

    def test_pose_augment_moves_image_and_joints_together(self):
        """A bright dot at each labelled joint: after the random affine (flip included) the dot
        is where the joint's new coordinates say, and left/right joints swap on a flip."""
        import cv2
        from mmism_train.pose_augment import random_affine
        d = os.path.join(self.tmp, "coco3")
        path = common.write_coco(os.path.join(d, "person_keypoints_b.json"), os.path.join(d, "b"), 1)
        c = CocoKeypoints(path)
        (box0, kp0), = c.load(0)[1]
        img_path = c.items[0][0]
        im = np.zeros_like(cv2.imread(img_path))
        with open(path) as f:
            raw = np.array(json.load(f)["annotations"][0]["keypoints"], float).reshape(17, 3)
        j = 5  # left shoulder: a single dot
        cv2.circle(im, (int(round(raw[j, 0])), int(round(raw[j, 1]))), 3, (255, 255, 255), -1)
        cv2.imwrite(img_path, im)
        flips = set()
        for seed in range(12):
            aug = random_affine(np.random.default_rng(seed), 256, 192)
            img, ((box, kp),) = c.load(0, augment=aug)
            flips.add(aug[1])
            k = 6 if aug[1] else 5  # a mirrored left shoulder is the right one
            x, y = kp[k, :2]
            if not (4 <= x < 252 and 4 <= y < 188):
                continue
            ys, xs = np.nonzero(img[..., 0] > 100)
            self.assertLess(abs(xs.mean() - x), 1.0, (seed, aug))
            self.assertLess(abs(ys.mean() - y), 1.0, (seed, aug))
            self.assertLessEqual(box[0], box[2])
        self.assertEqual(flips, {True, False})

    def test_coco_without_any_person_is_an_error(self):
        path = os.path.join(self.tmp, "nobody.json")
        with open(path, "w") as f:
            json.dump({"images": [], "annotations": []}, f)
        with self.assertRaisesRegex(DataError, "nobody.json: no image with a usable person"):
            CocoDataset([path])


if __name__ == "__main__":
    unittest.main()
