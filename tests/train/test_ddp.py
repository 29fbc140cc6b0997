"""torchrun with 2 gloo processes (batch 1 each) gives the loss curve of 1 process whose step
takes the same 2 samples as two micro-batches (--accum 2). BatchNorm cannot be synchronised on
CPU (SyncBatchNorm is CUDA-only), so each replica normalises its own micro-batch — which is
exactly what --accum does in one process."""
import os
import shutil
import tempfile
import unittest

import common

# fp32: in bf16 the two runs' last-bit differences in the summed gradients move bf16 roundings
ARGS = ["--tasks", "seg", "--size", "64x64", "--batch", "1", "--max-steps", "4", "--threads", "1",
        "--precision", "fp32", "--no-progress"]


class DDP(unittest.TestCase):
    def test_two_processes_match_one_with_accumulation(self):
        tmp = tempfile.mkdtemp(prefix="mmism_train_ddp_")
        try:
            data = common.synth_scenes(os.path.join(tmp, "scenes"), scenes=1, frames=8)
            one, two = os.path.join(tmp, "one"), os.path.join(tmp, "two")
            # torchrun sets OMP_NUM_THREADS=1, which changes torch's kernels' rounding: the
            # single process gets the same environment.
            common.run_train([data, "--out", one, "--accum", "2"] + ARGS, env={"OMP_NUM_THREADS": "1"})
            common.run_train(["--nproc", "2", data, "--out", two] + ARGS, env={"OMP_NUM_THREADS": "1"})
            a = [r["loss"]["seg"] for r in common.read_log(one)]
            b = [r["loss"]["seg"] for r in common.read_log(two)]
            self.assertEqual(len(a), 4)
            self.assertEqual(len(b), 4)
            for x, y in zip(a, b):
                self.assertAlmostEqual(x, y, delta=1e-4 * abs(x), msg=f"{a} vs {b}")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    unittest.main()
