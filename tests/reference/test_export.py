"""tools/export.py: round trip, --tasks subsets, --fp16, checkpoint forms, key errors, self-test."""
import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
import unittest

import common
import numpy as np
import torch

import export
import mmism_weights
from mmism_ref import DEFAULT_CONFIG, MMISM, init_random, preprocess, prefixes_for_tasks
from mmism_ref.det3d_loader import load_det3d
from mmism_ref.selftest import selftest_tensors
from mmism_ref.weights_io import load_model

HAVE_DET = load_det3d() is not None
ALL = ["depth", "seg", "pose", "det", "ego"] if HAVE_DET else ["depth", "seg", "pose", "ego"]


def run_export(args):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = export.main(args)
    return rc, err.getvalue()


def weights_of(model):
    return {k: v.detach().numpy() for k, v in model.state_dict().items()
            if not k.endswith("num_batches_tracked")}


class Export(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = cls.tmp.name
        cls.model = MMISM(dict(DEFAULT_CONFIG, tasks=ALL))
        init_random(cls.model, 3)
        cls.ref = weights_of(cls.model)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def path(self, name):
        return os.path.join(self.dir, name)

    def test_random_round_trip(self):
        out = self.path("rand.safetensors")
        rc, err = run_export(["--random", "--seed", "3", "--out", out])
        self.assertEqual(rc, 0, err)
        t, meta, cfg = mmism_weights.load(out)
        self.assertEqual(meta["format"], "mmism")
        self.assertEqual(meta["format_version"], "1")
        self.assertEqual(meta["random_init"], "true")  # random weights say so
        self.assertEqual(set(t), set(self.ref))
        for k, v in self.ref.items():
            self.assertEqual(t[k].shape, v.shape, k)
            self.assertTrue(np.array_equal(t[k], v), k)
        want = dict(DEFAULT_CONFIG, tasks=ALL)
        self.assertEqual(cfg, json.loads(json.dumps(want)))
        self.assertFalse(any("num_batches_tracked" in k for k in t))

    def test_fp16(self):
        out = self.path("fp16.safetensors")
        rc, err = run_export(["--random", "--seed", "3", "--fp16", "--tasks", "depth",
                              "--selftest", "--out", out])
        self.assertEqual(rc, 0, err)
        with open(out, "rb") as f:
            n = int.from_bytes(f.read(8), "little")
            header = json.loads(f.read(n))
        for k, e in header.items():
            if k == "__metadata__":
                continue
            self.assertEqual(e["dtype"], "F32" if k.startswith("selftest.") else "F16", k)
        t, _, _ = mmism_weights.load(out)
        for k in ("head_depth.upconv4_0.conv.weight", "backbone_rgb.stem.1.running_var"):
            self.assertTrue(np.array_equal(t[k], self.ref[k].astype(np.float16).astype(np.float32)))
        # self-test outputs come from the rounded weights the file holds
        m = MMISM(dict(DEFAULT_CONFIG, tasks=["depth"]))
        m.load_state_dict({k: torch.from_numpy(v) for k, v in t.items()
                           if not k.startswith("selftest.")}, strict=False)
        m.eval()
        with torch.no_grad():
            rgb = t["selftest.rgb"].astype(np.uint8)
            x, _ = preprocess(rgb, None, DEFAULT_CONFIG)
            o = m(x, torch.from_numpy(t["selftest.sparse"]), tasks=("depth",))
        np.testing.assert_array_equal(o["head_depth.depth"].numpy(), t["selftest.head_depth.depth"])

    def test_tasks_subsets(self):
        for tasks, parts in (("depth", {"backbone_rgb", "backbone_spd", "head_depth"}),
                             ("seg", {"backbone_rgb", "neck", "head_seg"}),
                             ("pose", {"backbone_rgb", "neck", "head_pose"}),
                             ("ego", {"backbone_rgb", "backbone_spd", "head_egomotion"}),
                             ("seg,depth", {"backbone_rgb", "backbone_spd", "neck", "head_depth",
                                            "head_seg"})):
            out = self.path(f"sub_{tasks}.safetensors")
            rc, err = run_export(["--random", "--seed", "3", "--tasks", tasks, "--out", out])
            self.assertEqual(rc, 0, err)
            t, _, cfg = mmism_weights.load(out)
            self.assertEqual({k.split(".")[0] for k in t}, parts, tasks)
            self.assertEqual(cfg["tasks"], [x for x in ALL if x in tasks.split(",")])
            prefixes = prefixes_for_tasks(cfg["tasks"], cfg)
            self.assertEqual(set(t), {k for k in self.ref if k.startswith(prefixes)}, tasks)
            for k in t:
                self.assertTrue(np.array_equal(t[k], self.ref[k]), k)

    @unittest.skipUnless(HAVE_DET, "det3d.py absent")
    def test_det_without_fusion(self):
        cfgf = self.path("nofusion.json")
        with open(cfgf, "w") as f:
            json.dump({"semantic_fusion": False}, f)
        out = self.path("det_nf.safetensors")
        rc, err = run_export(["--random", "--tasks", "det", "--config", cfgf, "--out", out])
        self.assertEqual(rc, 0, err)
        t, _, cfg = mmism_weights.load(out)
        self.assertFalse(cfg["semantic_fusion"])
        self.assertEqual({k.split(".")[0] for k in t},
                         {"backbone_rgb", "backbone_spd", "head_depth", "backbone_pc", "vgen",
                          "pnet"})

    def test_checkpoint_forms(self):
        sd = self.model.state_dict()  # includes num_batches_tracked (dropped by the exporter)
        forms = {"plain": sd, "state_dict": {"state_dict": sd, "epoch": 3},
                 "model": {"model": sd}, "dataparallel": {"module." + k: v for k, v in sd.items()}}
        for name, obj in forms.items():
            ck = self.path(f"ck_{name}.pt")
            torch.save(obj, ck)
            out = self.path(f"ck_{name}.safetensors")
            rc, err = run_export([ck, "--out", out])
            self.assertEqual(rc, 0, f"{name}: {err}")
            t, meta, cfg = mmism_weights.load(out)
            self.assertNotIn("random_init", meta, name)  # trained weights: no flag
            self.assertEqual(cfg["tasks"], ALL, name)
            self.assertEqual(set(t), set(self.ref), name)
            for k in t:
                self.assertTrue(np.array_equal(t[k], self.ref[k]), k)

    def test_checkpoint_task_detection_and_subset(self):
        sd = {k: v for k, v in self.model.state_dict().items()
              if k.startswith(("backbone_rgb.", "backbone_spd.", "head_depth."))}
        ck = self.path("ck_depth.pt")
        torch.save(sd, ck)
        out = self.path("ck_depth.safetensors")
        rc, err = run_export([ck, "--out", out])
        self.assertEqual(rc, 0, err)
        _, _, cfg = mmism_weights.load(out)
        self.assertEqual(cfg["tasks"], ["depth"])
        # full checkpoint, subset export: keys of other tasks are fine, just not written
        full = self.path("ck_full.pt")
        torch.save(self.model.state_dict(), full)
        rc, err = run_export([full, "--tasks", "pose", "--out", out])
        self.assertEqual(rc, 0, err)
        t, _, _ = mmism_weights.load(out)
        self.assertEqual({k.split(".")[0] for k in t}, {"backbone_rgb", "neck", "head_pose"})

    def test_key_errors(self):
        sd = dict(self.model.state_dict())
        cases = {}
        m = dict(sd)
        del m["neck.cells.1.up3.pw.bias"]
        cases["missing"] = (m, "neck.cells.1.up3.pw.bias")
        m = dict(sd)
        m["head_seg.extra.weight"] = torch.zeros(3)
        cases["unexpected"] = (m, "head_seg.extra.weight")
        m = dict(sd)
        m["head_pose.hm.2.weight"] = torch.zeros(2, 64, 1, 1)
        cases["shape"] = (m, "head_pose.hm.2.weight")
        for name, (obj, key) in cases.items():
            ck = self.path(f"bad_{name}.pt")
            torch.save(obj, ck)
            out = self.path(f"bad_{name}.safetensors")
            rc, err = run_export([ck, "--out", out])
            self.assertEqual(rc, 2, name)
            self.assertIn(key, err, name)
            self.assertIn({"missing": "missing keys", "unexpected": "unexpected keys",
                           "shape": "wrong shapes"}[name], err)
            self.assertFalse(os.path.exists(out), name)
        # several problems at once are all listed
        m = dict(sd)
        del m["head_depth.dispconv0.conv.bias"]
        m["head_depth.upconv0_1.conv.weight"] = torch.zeros(1)
        m["bogus"] = torch.zeros(1)
        ck = self.path("bad_all.pt")
        torch.save(m, ck)
        rc, err = run_export([ck, "--out", self.path("bad_all.safetensors")])
        self.assertEqual(rc, 2)
        for key in ("head_depth.dispconv0.conv.bias", "head_depth.upconv0_1.conv.weight", "bogus"):
            self.assertIn(key, err)

    def test_usage_errors(self):
        self.assertEqual(run_export(["--random", "--tasks", "depth,flying", "--out",
                                     self.path("x.safetensors")])[0], 2)
        with open(self.path("junk.pt"), "wb") as f:
            f.write(b"not a checkpoint")
        rc, err = run_export([self.path("junk.pt"), "--out", self.path("x.safetensors")])
        self.assertEqual(rc, 2)
        self.assertIn("junk.pt", err)

    def test_selftest_contents_and_determinism(self):
        a, b = self.path("st_a.safetensors"), self.path("st_b.safetensors")
        tasks = ",".join(ALL)
        for p in (a, b):
            rc, err = run_export(["--random", "--seed", "9", "--selftest", "--tasks", tasks,
                                  "--out", p])
            self.assertEqual(rc, 0, err)
        with open(a, "rb") as fa, open(b, "rb") as fb:
            self.assertEqual(fa.read(), fb.read(), "export is not deterministic")
        t, meta, _ = mmism_weights.load(a)
        self.assertEqual(meta.get("selftest"), "1")
        want = {"selftest.rgb": (192, 256, 3), "selftest.sparse": (1, 2, 48, 64),
                "selftest.K": (4,), "selftest.pose": (4, 4),
                "selftest.head_depth.depth": (1, 1, 192, 256),
                "selftest.head_seg.logits": (1, 150, 48, 64),
                "selftest.head_seg.labels": (1, 192, 256),
                "selftest.head_pose.hm": (1, 1, 48, 64),
                "selftest.head_pose.detections": (100, 40),
                "selftest.head_egomotion.pose": (1, 6)}
        for k, s in want.items():
            self.assertIn(k, t)
            self.assertEqual(t[k].shape, s, k)
        rgb = t["selftest.rgb"]
        self.assertTrue(np.array_equal(rgb, np.round(rgb)) and rgb.min() >= 0 and rgb.max() <= 255)
        if HAVE_DET:
            self.assertIn("selftest.det.boxes", t)
            self.assertIn("selftest.pnet.scores", t)
        # the stored outputs are what the model loaded from the file computes on the frame
        m, _, st = load_model(a)
        again = selftest_tensors(m, 9)
        self.assertEqual(set(again), set(st))
        for k, v in st.items():
            np.testing.assert_array_equal(again[k], v, k)
        x, _ = preprocess(rgb.astype(np.uint8), None, DEFAULT_CONFIG)
        with torch.no_grad():
            o = m(x, torch.from_numpy(t["selftest.sparse"]), tasks=("depth", "seg", "pose"))
        for k in ("head_depth.depth", "head_seg.logits", "head_pose.hm", "head_pose.detections"):
            np.testing.assert_array_equal(o[k].numpy(), t["selftest." + k], k)

    def test_cli_wrapper(self):
        out = self.path("cli.safetensors")
        tool = os.path.join(common.SRC, "tools", "export")
        r = subprocess.run([tool, "--random", "--tasks", "seg", "--out", out],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(out))
        r = subprocess.run([tool, "--out", out], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)


if __name__ == "__main__":
    unittest.main()
