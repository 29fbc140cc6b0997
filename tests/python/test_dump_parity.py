"""Model.run on mmism.read_frame gives exactly what `mmism dump` writes for the same scene frame:
every stage tensor bit for bit (the CLI and the module share the reader and the library)."""
import os
import subprocess

import numpy as np

import mmism

NAMES = ["input.rgb", "input.sparse", "input.K", "input.pose", "backbone_rgb.c1", "backbone_spd.s2",
         "neck.p2", "head_depth.disp0", "head_depth.depth", "head_seg.logits", "head_seg.labels",
         "head_pose.detections", "backbone_pc.sa1_inds", "backbone_pc.fp2_features", "vgen.vote_xyz",
         "vgen.vote_features", "pnet.scores", "det.boxes", "det.points", "fusion.features"]
# Must be among what dump wrote: the 2D heads, the point branch and the inputs.
REQUIRED = {"input.rgb", "input.pose", "head_depth.depth", "head_seg.labels", "backbone_pc.sa1_inds"}


def is_index(name):  # written as int32 by dump (tools/cli/cmd_dump.cpp)
    return name.endswith("_inds") or name == "head_seg.labels"


def test_run_equals_dump(cli, weights, scene, work):
    ts = mmism.list_frames(scene)[1]
    out = os.path.join(work, "dump_parity")
    p = subprocess.run([cli, "dump", "--weights", weights, "--scene", scene, "--ts", ts, "--threads", "2",
                        "--out", out, "--tensor", *NAMES], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.returncode in (0, 1), p.stderr
    dumped = {n: np.load(os.path.join(out, n + ".npy")) for n in NAMES if os.path.isfile(os.path.join(out, n + ".npy"))}
    assert REQUIRED <= set(dumped), p.stderr

    m = mmism.Model(weights, threads=2)
    s = m.new_state()
    r = m.run(mmism.read_frame(scene, ts), state=s)
    for name, want in dumped.items():
        got = s.tensor(name)
        assert got.shape == want.shape, name
        if is_index(name):
            assert want.dtype == np.int32
            got = np.rint(got).astype(np.int32)
        else:
            assert want.dtype == np.float32
        assert got.tobytes() == want.tobytes(), f"{name} differs from `mmism dump`"
    assert r.depth.tobytes() == dumped["head_depth.depth"].reshape(r.depth.shape).tobytes()
    np.testing.assert_array_equal(r.labels, dumped["head_seg.labels"].reshape(r.labels.shape))
    np.testing.assert_array_equal(mmism.read_frame(scene, ts).rgb, dumped["input.rgb"].reshape(192, 256, 3))
