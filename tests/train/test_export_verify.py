"""A trainer checkpoint converts with tools/export --selftest and passes `mmism verify` (the C++
library against the reference on the stored frame); --val-every validates through tools/export,
`mmism run` and `mmism eval`."""
import os
import shutil
import subprocess
import tempfile
import unittest

import common


class ExportVerify(unittest.TestCase):
    def test_checkpoint_exports_and_verifies(self):
        tmp = tempfile.mkdtemp(prefix="mmism_train_export_")
        try:
            data = common.synth_scenes(os.path.join(tmp, "scenes"), scenes=1, frames=4)
            coco = common.write_coco(os.path.join(tmp, "person_keypoints_x.json"),
                                     os.path.join(tmp, "images"), n_images=2)
            out = os.path.join(tmp, "run")
            common.run_train([data, "--out", out, "--tasks", "depth,seg,pose", "--coco", coco,
                              "--size", "64x64", "--batch", "2", "--max-steps", "2",
                              "--threads", "1", "--no-progress", "--val", data, "--val-every", "1",
                              "--mmism", common.CLI])
            val = [r["val"] for r in common.read_log(out) if "val" in r]
            self.assertEqual(len(val), 1, "one validation after epoch 1")
            self.assertEqual(val[0]["depth"]["frames"], 4, val[0])  # scored by `mmism eval`
            self.assertTrue(os.path.isfile(os.path.join(out, "val", "model.safetensors")))
            weights = os.path.join(tmp, "model.safetensors")
            r = subprocess.run([os.path.join(common.SRC, "tools", "export"),
                                os.path.join(out, "last.pth"), "--out", weights, "--selftest"],
                               capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            r = subprocess.run([common.CLI, "verify", weights], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            r = subprocess.run([common.CLI, "info", weights], capture_output=True, text=True)
            for task in ("depth", "seg", "pose", "ego"):
                self.assertIn(task, r.stdout)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    unittest.main()
