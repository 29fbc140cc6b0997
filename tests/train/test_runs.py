"""Short seeded runs on synthetic scenes: each 2D task's loss goes down, --resume continues
bit for bit (also after Ctrl-C, which writes a checkpoint first), the 3D loss reaches the depth head through the back-projected points (and not
with lidar points), and the staged 3D phase lowers the det loss."""
import contextlib
import io
import math
import os
import shutil
import signal
import subprocess
import tempfile
import time
import unittest

import common
import torch

from mmism_train import train as T
from mmism_train.objective import MultiTaskObjective, collate_frames
from mmism_train.point_ops_hook import fast_ops

FROZEN_2D = "backbone_rgb,backbone_spd,neck,head_seg,head_depth"
SMALL = ["--size", "64x64", "--batch", "2", "--threads", "1", "--no-progress"]


def quiet_main(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = T.main(argv)
    return rc, err.getvalue()


def task_losses(out, key):
    return [r["loss"][key] for r in common.read_log(out) if key in r.get("loss", {})]


class Runs(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="mmism_train_runs_")
        cls.data = common.synth_scenes(os.path.join(cls.tmp, "scenes"))
        cls.coco = common.write_coco(os.path.join(cls.tmp, "coco", "person_keypoints_train.json"),
                                     os.path.join(cls.tmp, "coco", "train"))

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def run_task(self, task, steps, extra=(), name=None, data=None):
        out = os.path.join(self.tmp, name or task)
        rc, err = quiet_main([data or self.data, "--out", out, "--tasks", task, "--max-steps", str(steps),
                              "--coco", self.coco] + SMALL + list(extra))
        self.assertEqual(rc, 0, err)
        return out

    def assert_lowered(self, losses, k=5):
        first, last = sum(losses[:k]) / k, sum(losses[-k:]) / k
        self.assertLess(last, 0.8 * first, f"loss did not go down: {losses}")

    def test_2d_tasks_lower_their_loss(self):
        for task, key in (("seg", "seg"), ("pose", "pose"), ("depth", "depth")):
            with self.subTest(task=task):
                out = self.run_task(task, 30)
                self.assert_lowered(task_losses(out, key))
                self.assertTrue(os.path.isfile(os.path.join(out, "curves.png")))
                self.assertTrue(os.path.isfile(os.path.join(out, "ckpt_1.pth")))

    def assert_same_weights(self, whole, part, steps):
        a = torch.load(os.path.join(whole, "last.pth"))
        b = torch.load(os.path.join(part, "last.pth"))
        self.assertEqual(a["global_step"], steps)
        self.assertEqual(b["global_step"], steps)
        for k, v in a["state_dict"].items():
            self.assertTrue(torch.equal(v, b["state_dict"][k]), k)
        self.assertEqual(task_losses(whole, "seg"), task_losses(part, "seg"))

    def test_resume_is_bit_for_bit(self):
        # 20 frames at batch 2: step 15 is in the middle of the second epoch
        whole = self.run_task("seg", 30, name="whole")
        part = self.run_task("seg", 15, name="part")
        rc, err = quiet_main([self.data, "--out", part, "--tasks", "seg", "--max-steps", "30",
                              "--resume"] + SMALL)
        self.assertEqual(rc, 0, err)
        self.assert_same_weights(whole, part, 30)

    def test_ctrl_c_writes_a_checkpoint_and_resume_continues(self):
        whole = self.run_task("seg", 12, name="whole_12")
        out = os.path.join(self.tmp, "interrupted")
        argv = [self.data, "--out", out, "--tasks", "seg", "--max-steps", "12"] + SMALL
        proc = subprocess.Popen([common.TRAIN] + argv, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        log = os.path.join(out, "log.jsonl")
        deadline = time.time() + 300
        while time.time() < deadline and proc.poll() is None:
            if os.path.isfile(log) and len(common.read_log(out)) >= 3:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=300)
        if proc.returncode == 0:
            self.skipTest("the run finished before the interrupt arrived")
        self.assertEqual(proc.returncode, 130, err)
        self.assertIn("interrupted; checkpoint", err)
        ck = torch.load(os.path.join(out, "last.pth"))
        self.assertEqual(ck["global_step"], len(common.read_log(out)))
        self.assertLess(ck["global_step"], 12)
        rc, err = quiet_main(argv + ["--resume"])
        self.assertEqual(rc, 0, err)
        self.assert_same_weights(whole, out, 12)

    def test_det_gradient_reaches_depth_head_and_loss_goes_down(self):
        one = os.path.join(self.tmp, "one_frame")
        common.synth_scenes(one, scenes=1, frames=1, seed=3)
        args = T.parse_args([one, "--out", os.path.join(self.tmp, "det"), "--tasks", "det",
                             "--num-points", "1024"] + SMALL)
        model, _ = T.build_model(args)
        frames, _ = T.build_data(args, model.cfg)
        ops, _ = fast_ops()
        fb = collate_frames([frames.load(0)])
        self.assertTrue(fb["samples"][0]["boxes"], "synthetic frame has no box")
        model.train()
        for mode, reaches in (("predicted", True), ("lidar", False)):
            model.zero_grad(set_to_none=True)
            obj = MultiTaskObjective(model, ("det",), mode, ops=ops)
            total, parts = obj(fb, None)
            self.assertIn("det", parts)
            total.backward()
            g = model.head_depth.dispconv0.conv.weight.grad
            got = g is not None and float(g.abs().sum()) > 0
            self.assertEqual(got, reaches, f"--det-points {mode}")
        # The staged schedule's 3D phase (lidar points, 2D part frozen), overfitting the one
        # frame: the mean det loss of the last 10 of 60 steps against the first 10. VoteNet's
        # total is not monotone early: its box terms only switch on as proposals land within
        # 0.3 m of a centre, and 30 steps spread over the 20 frames of the two scenes are too
        # few (measured: the det loss on four fixed frames rose 104 -> 143 while the vote and
        # objectness terms were learning).
        extra = ["--num-points", "2048", "--batch", "1", "--det-points", "lidar", "--freeze", FROZEN_2D]
        out = self.run_task("det", 60, extra, name="det_run", data=one)
        losses = task_losses(out, "det")
        self.assertEqual(len(losses), 60)
        self.assertTrue(all(math.isfinite(v) for v in losses), losses)
        self.assert_lowered(losses, k=10)

if __name__ == "__main__":
    unittest.main()
