"""Fast point ops for the trainer's 3D branch, injected without touching mmism_ref.

The reference `mmism_ref/pointnet2.py` calls `point_ops.furthest_point_sample / ball_query /
three_nn` through its module global `point_ops`. `use_point_ops(ops)` swaps that global for an
object with the same functions for the duration of a `with` block; `group` keeps the
reference's forward with a faster backward (`_Group`); everything else (gather_points,
interpolation weights) stays the reference's own code.

`fast_ops()` prefers the C++ kernels through the Python binding `mmism.point_ops` (numpy in
and out, the reference's semantics and argument order; its folder comes from
$MMISM_POINT_OPS_PATH, default build/python) and falls back to mmism_ref.point_ops with a
one-line warning. `CachedOps` records the index results of one frame and replays them on the
next visit, for `--det-points lidar` where a frame's points never change.
"""
import contextlib

import numpy as np
import torch

from mmism_ref import point_ops as ref_ops
from mmism_ref import pointnet2
from .binding import import_binding

_FAST = None
INDEX_OPS = ("furthest_point_sample", "ball_query", "three_nn")


class _Group(torch.autograd.Function):
    """ref_ops.group (features (C, N), idx (M, S) -> (C, M, S)) with its backward summed over
    rows of a (N, C) map: autograd's index_add along dim 1 of (C, N) is strided and took a
    sixth of a 3D training step (set abstraction 2's 128 x 32768 grouped features)."""

    @staticmethod
    def forward(ctx, features, idx):
        ctx.save_for_backward(idx)
        ctx.n = features.shape[1]
        return ref_ops.group(features, idx)

    @staticmethod
    def backward(ctx, g):
        idx, = ctx.saved_tensors
        c = g.shape[0]
        rows = g.reshape(c, -1).t().contiguous()  # (M*S, C)
        gf = rows.new_zeros(ctx.n, c).index_add_(0, idx.reshape(-1), rows)
        return gf.t(), None


class _Delegate:
    """The reference module with some functions replaced."""

    def __init__(self, **overrides):
        self._overrides = {"group": _Group.apply, **overrides}

    def __getattr__(self, name):
        if name in self._overrides:
            return self._overrides[name]
        return getattr(ref_ops, name)


def _np(x):
    return np.ascontiguousarray(x.detach().cpu().numpy(), np.float32)


def _binding_ops(mod):
    """numpy in and out; results go back to the device of the points."""
    def fps(xyz, npoint):
        i = mod.furthest_point_sample(_np(xyz), int(npoint))
        return torch.from_numpy(np.asarray(i, np.int64)).to(xyz.device)

    def ball_query(radius, nsample, xyz, new_xyz):
        i = mod.ball_query(float(radius), int(nsample), _np(xyz), _np(new_xyz))
        return torch.from_numpy(np.asarray(i, np.int64)).to(xyz.device)

    def three_nn(unknown, known):
        d, i = mod.three_nn(_np(unknown), _np(known))
        return (torch.from_numpy(np.asarray(d, np.float32)).to(unknown.device),
                torch.from_numpy(np.asarray(i, np.int64)).to(unknown.device))

    return {"furthest_point_sample": fps, "ball_query": ball_query, "three_nn": three_nn}


def _detached_reference():
    """The reference ops (CPU) on detached coordinates (indices never carry gradients)."""
    def fps(xyz, n):
        return ref_ops.furthest_point_sample(xyz.detach().cpu(), n).to(xyz.device)

    def ball_query(r, s, xyz, new):
        return ref_ops.ball_query(r, s, xyz.detach().cpu(), new.detach().cpu()).to(xyz.device)

    def three_nn(u, k):
        d, i = ref_ops.three_nn(u.detach().cpu(), k.detach().cpu())
        return d.to(u.device), i.to(u.device)

    return {"furthest_point_sample": fps, "ball_query": ball_query, "three_nn": three_nn}


def fast_ops(quiet=False):
    """-> (ops dict, name of the implementation). Cached after the first call."""
    global _FAST
    if _FAST is None:
        mod = import_binding("point_ops", "the slow mmism_ref.point_ops", quiet)
        _FAST = (_binding_ops(mod), "mmism.point_ops") if mod else (
            _detached_reference(), "mmism_ref.point_ops")
    return _FAST


class CachedOps:
    """Per-frame record/replay of the index ops, in call order. Only valid while the points fed
    to the wrapped code are the same on every visit of a key (lidar points, frozen inputs).
    About 1.5 MB per frame: at most `max_frames` are kept (the oldest are dropped)."""

    def __init__(self, ops, max_frames=1024):
        self.ops, self.store, self.max_frames = ops, {}, max_frames

    def bind(self, key):
        if key in self.store:
            replay = iter(self.store[key])
            return {n: (lambda *a, **k: next(replay)) for n in INDEX_OPS}
        if len(self.store) >= self.max_frames:
            self.store.pop(next(iter(self.store)))
        record = self.store[key] = []

        def wrap(fn):
            def call(*a, **k):
                r = fn(*a, **k)
                record.append(r)
                return r
            return call
        return {n: wrap(self.ops[n]) for n in INDEX_OPS}


@contextlib.contextmanager
def use_point_ops(ops):
    """Within the block, mmism_ref.pointnet2 calls `ops` for FPS, ball query and three-NN."""
    saved = pointnet2.point_ops
    pointnet2.point_ops = _Delegate(**ops)
    try:
        yield
    finally:
        pointnet2.point_ops = saved
