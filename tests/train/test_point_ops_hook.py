"""The trainer's point-op injection: mmism_ref.pointnet2 calls the injected ops inside the block
and its own afterwards, the C++ binding (when built) gives the reference's indices, and the
per-frame cache replays a frame's indices without computing them again."""
import unittest

import common  # noqa: F401
import torch

from mmism_ref import point_ops as ref_ops
from mmism_ref import pointnet2
from mmism_train.point_ops_hook import CachedOps, _Group, fast_ops, use_point_ops

_group = _Group.apply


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

    def test_group_gradient_matches_the_reference(self):
        """Inside the block, group has the reference's values and autograd's gradient of the
        reference (index_select), duplicated indices included (ball query pads with them)."""
        g = torch.Generator().manual_seed(1)
        feats = torch.rand(5, 40, generator=g, dtype=torch.float64, requires_grad=True)
        idx = torch.randint(0, 40, (12, 6), generator=g)
        idx[:, 4:] = idx[:, :1]
        w = torch.rand(5, 12, 6, generator=g, dtype=torch.float64)
        want = ref_ops.group(feats, idx)
        g_want, = torch.autograd.grad((want * w).sum(), feats)
        with use_point_ops({}):
            got = pointnet2.point_ops.group(feats, idx)
        self.assertTrue(torch.equal(got, want))
        g_got, = torch.autograd.grad((got * w).sum(), feats)
        torch.testing.assert_close(g_got, g_want, rtol=1e-12, atol=1e-14)
        self.assertTrue(torch.autograd.gradcheck(lambda f: _group(f, idx), (feats,)))

    def test_set_abstraction_max_is_amax(self):
        """The reference's max over each group (torch.max) gives amax's values exactly and,
        with ball-query padding repeating points, the same weight and input gradients."""
        sa = pointnet2.PointnetSAModuleVotes(64, 0.15, 16, [4, 16, 16]).train()
        xyz = self.xyz.clone().requires_grad_()
        inds = ref_ops.furthest_point_sample(xyz.detach(), 64)
        new = ref_ops.gather_points(xyz, inds)
        idx = ref_ops.ball_query(0.15, 16, xyz.detach(), new.detach())
        self.assertTrue((idx[:, -1] == idx[:, 0]).any())  # padded groups exist
        gx = (ref_ops.group(xyz.t().contiguous(), idx) - new.t().unsqueeze(-1)) / \
            torch.tensor(0.15, dtype=torch.float32)
        x = torch.cat([gx, ref_ops.group(self.feats, idx)], 0)
        want = torch.amax(sa.mlp_module(x.unsqueeze(0)), dim=3)[0]
        got = sa(xyz, self.feats, inds)[1]
        self.assertTrue(torch.equal(got, want))
        w = torch.rand(got.shape, generator=torch.Generator().manual_seed(3))
        params = [xyz] + list(sa.parameters())
        for a, b in zip(torch.autograd.grad((got * w).sum(), params),
                        torch.autograd.grad((want * w).sum(), params)):
            torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5 * float(b.abs().max()))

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
