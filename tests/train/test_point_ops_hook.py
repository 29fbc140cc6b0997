"""The trainer's point-op injection: mmism_ref.pointnet2 calls the injected ops inside the block
and its own afterwards, the C++ binding (when built) gives the reference's indices, and the
per-frame cache replays a frame's indices without computing them again."""
import unittest

import common  # noqa: F401
import torch

from mmism_ref import point_ops as ref_ops
from mmism_ref import pointnet2
from mmism_train.point_ops_hook import CachedOps, fast_ops, use_point_ops


def sa_forward(sa, xyz, feats):
    with torch.no_grad():
        return sa(xyz, feats)


class Hook(unittest.TestCase):
    def setUp(self):
        g = torch.Generator().manual_seed(0)
        self.xyz = torch.rand(600, 3, generator=g) * 2
        self.feats = torch.rand(4, 600, generator=g)
        torch.manual_seed(0)
        self.sa = pointnet2.PointnetSAModuleVotes(64, 0.4, 8, [4, 16, 16]).eval()

    def test_injected_ops_are_called_then_restored(self):
        calls = []

        def fps(xyz, n):
            calls.append("fps")
            return ref_ops.furthest_point_sample(xyz, n)

        with use_point_ops({"furthest_point_sample": fps}):
            sa_forward(self.sa, self.xyz, self.feats)
        self.assertEqual(calls, ["fps"])
        self.assertIs(pointnet2.point_ops, ref_ops)
        sa_forward(self.sa, self.xyz, self.feats)
        self.assertEqual(calls, ["fps"])

    def test_fast_ops_match_the_reference(self):
        ops, name = fast_ops()
        want = sa_forward(self.sa, self.xyz, self.feats)
        with use_point_ops(ops):
            got = sa_forward(self.sa, self.xyz, self.feats)
        self.assertTrue(torch.equal(want[2], got[2]), name)
        self.assertTrue(torch.equal(want[1], got[1]), name)
        d_ref, i_ref = ref_ops.three_nn(self.xyz[:50], self.xyz[50:])
        d, i = ops["three_nn"](self.xyz[:50], self.xyz[50:])
        self.assertTrue(torch.equal(i_ref, i), name)
        self.assertTrue(torch.equal(d_ref, d), name)

    def test_cache_replays_without_computing(self):
        counted = {"n": 0}

        def count(fn):
            def call(*a):
                counted["n"] += 1
                return fn(*a)
            return call

        ops = {n: count(getattr(ref_ops, n)) for n in ("furthest_point_sample", "ball_query", "three_nn")}
        cache = CachedOps(ops, max_frames=1)
        with use_point_ops(cache.bind("frame_a")):
            first = sa_forward(self.sa, self.xyz, self.feats)
        n = counted["n"]
        self.assertEqual(n, 2)  # FPS + ball query
        with use_point_ops(cache.bind("frame_a")):
            again = sa_forward(self.sa, self.xyz, self.feats)
        self.assertEqual(counted["n"], n)
        self.assertTrue(torch.equal(first[1], again[1]))
        cache.bind("frame_b")  # evicts frame_a (max_frames=1)
        self.assertEqual(list(cache.store), ["frame_b"])


if __name__ == "__main__":
    unittest.main()
