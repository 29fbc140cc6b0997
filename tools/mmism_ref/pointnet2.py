"""PointNet++ set abstraction / feature propagation and VoteNet's Pointnet2Backbone (§8.5).

Module structure and state_dict names follow facebookresearch/votenet
(pointnet2/pointnet2_modules.py, pointnet2/pytorch_utils.py, models/backbone_module.py):
SharedMLP = Sequential of `layer{i}` each with `conv` (1x1 Conv2d, bias=False because of BN)
and `bn.bn` (BatchNorm2d inside VoteNet's _BNBase wrapper) + ReLU. Batch-free tensors:
xyz (N, 3), features (C, N); modules add the batch dimension only around the convolutions.
"""
import torch
import torch.nn as nn
import torch.nn.functional as F

from . import point_ops


class _BNWrap(nn.Module):
    """VoteNet's _BNBase: a Sequential holding one `bn`, hence the `bn.bn.*` key names."""

    def __init__(self, channels):
        super().__init__()
        self.bn = nn.BatchNorm2d(channels)

    def forward(self, x):
        return self.bn(x)


class _ConvBNReLU2d(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, kernel_size=1, bias=False)
        self.bn = _BNWrap(cout)

    def forward(self, x):
        return F.relu(self.bn(self.conv(x)))


class SharedMLP(nn.Module):
    """Keys: layer{i}.conv.weight, layer{i}.bn.bn.{weight,bias,running_mean,running_var}."""

    def __init__(self, spec):
        super().__init__()
        self.num_layers = len(spec) - 1
        for i in range(self.num_layers):
            self.add_module(f"layer{i}", _ConvBNReLU2d(spec[i], spec[i + 1]))

    def forward(self, x):  # (1, C, M, S)
        for i in range(self.num_layers):
            x = getattr(self, f"layer{i}")(x)
        return x


class PointnetSAModuleVotes(nn.Module):
    """FPS (or given inds) -> ball query -> [grouped xyz - centre) / radius || features]
    -> shared MLP -> max over the nsample axis. mlp[0] excludes the 3 xyz channels (as VoteNet)."""

    def __init__(self, npoint, radius, nsample, mlp, use_xyz=True, normalize_xyz=True):
        super().__init__()
        self.npoint, self.radius, self.nsample = npoint, radius, nsample
        self.use_xyz, self.normalize_xyz = use_xyz, normalize_xyz
        spec = list(mlp)
        if use_xyz:
            spec[0] += 3
        self.mlp_module = SharedMLP(spec)

    def forward(self, xyz, features=None, inds=None):
        """xyz (N, 3), features (C, N) or None -> new_xyz (npoint, 3), (mlp[-1], npoint), inds."""
        if inds is None:
            inds = point_ops.furthest_point_sample(xyz, self.npoint)
        new_xyz = point_ops.gather_points(xyz, inds)
        idx = point_ops.ball_query(self.radius, self.nsample, xyz, new_xyz)
        grouped_xyz = point_ops.group(xyz.t().contiguous(), idx)        # (3, M, S)
        grouped_xyz = grouped_xyz - new_xyz.t().unsqueeze(-1)
        if self.normalize_xyz:
            grouped_xyz = grouped_xyz / torch.tensor(self.radius, dtype=torch.float32)
        if features is not None:
            grouped = point_ops.group(features, idx)
            x = torch.cat([grouped_xyz, grouped], dim=0) if self.use_xyz else grouped
        else:
            if not self.use_xyz:
                raise ValueError("PointnetSAModuleVotes: no features and use_xyz=False")
            x = grouped_xyz
        x = self.mlp_module(x.unsqueeze(0))                              # (1, C', M, S)
        # max, not amax: the same values; its backward is one scatter (amax's took a third of
        # a 3D training step) and gives a group's gradient to one of tied maxima (ball-query
        # padding repeats a point; amax splits it among the copies: the same weight gradient)
        x = x.max(dim=3).values[0]                                       # (C', M)
        return new_xyz, x, inds


class PointnetFPModule(nn.Module):
    """3-NN inverse-distance interpolation of known features onto unknown points, concat the
    unknown points' own features after the interpolated ones, shared MLP. Keys mlp.layer{i}.*."""

    def __init__(self, mlp):
        super().__init__()
        self.mlp = SharedMLP(mlp)

    def forward(self, unknown, known, unknown_feats, known_feats):
        dist, idx = point_ops.three_nn(unknown, known)
        weight = point_ops.interpolation_weights(dist)
        x = point_ops.three_interpolate(known_feats, idx, weight)        # (C2, n)
        if unknown_feats is not None:
            x = torch.cat([x, unknown_feats], dim=0)
        x = self.mlp(x.unsqueeze(0).unsqueeze(-1))                       # (1, C, n, 1)
        return x[0, :, :, 0]


class Pointnet2Backbone(nn.Module):
    """VoteNet's backbone: sa1..sa4 and fp1 (sa4->sa3), fp2 (sa3->sa2). Seeds = sa2 points."""

    def __init__(self, input_feature_dim=4):
        super().__init__()
        self.sa1 = PointnetSAModuleVotes(2048, 0.2, 64, [input_feature_dim, 64, 64, 128])
        self.sa2 = PointnetSAModuleVotes(1024, 0.4, 32, [128, 128, 128, 256])
        self.sa3 = PointnetSAModuleVotes(512, 0.8, 16, [256, 128, 128, 256])
        self.sa4 = PointnetSAModuleVotes(256, 1.2, 16, [256, 128, 128, 256])
        self.fp1 = PointnetFPModule([256 + 256, 256, 256])
        self.fp2 = PointnetFPModule([256 + 256, 256, 256])

    def forward(self, points):
        """points (N, 3+d) float32 -> dict of sa{k}_xyz/inds/features, fp2_features, seed_xyz."""
        xyz = points[:, 0:3].contiguous()
        feats = points[:, 3:].t().contiguous() if points.shape[1] > 3 else None
        out = {}
        for k in (1, 2, 3, 4):
            xyz, feats, inds = getattr(self, f"sa{k}")(xyz, feats)
            out[f"sa{k}_xyz"], out[f"sa{k}_features"], out[f"sa{k}_inds"] = xyz, feats, inds
        f = self.fp1(out["sa3_xyz"], out["sa4_xyz"], out["sa3_features"], out["sa4_features"])
        f = self.fp2(out["sa2_xyz"], out["sa3_xyz"], out["sa2_features"], f)
        out["fp2_features"] = f
        out["seed_xyz"] = out["sa2_xyz"]
        return out
