"""VoteNet ProposalModule (models/proposal_module.py), sampling "vote_fps", §8.8.
Keys: vote_aggregation.mlp_module.layer{0..2}.*, conv1, bn1, conv2, bn2, conv3.
Output channels (VoteNet decode_scores layout, NH heading bins, NS size clusters, NC classes):
[0:2] objectness, [2:5] centre offset, [5:5+NH] heading scores, [5+NH:5+2NH] heading residuals
(normalised), then NS size scores, 3*NS size residuals (normalised, cluster-major), NC classes."""
import torch.nn as nn
import torch.nn.functional as F

from .pointnet2 import PointnetSAModuleVotes


class ProposalModule(nn.Module):
    def __init__(self, num_class=17, num_heading_bin=12, num_size_cluster=17, mean_size_arr=None,
                 num_proposal=256, sampling="vote_fps", seed_feat_dim=256):
        super().__init__()
        if sampling != "vote_fps":
            raise ValueError(f"ProposalModule: sampling {sampling!r} is not part of the mmism model")
        self.num_class, self.num_heading_bin = num_class, num_heading_bin
        self.num_size_cluster, self.num_proposal = num_size_cluster, num_proposal
        self.mean_size_arr, self.sampling = mean_size_arr, sampling
        self.vote_aggregation = PointnetSAModuleVotes(num_proposal, 0.3, 16,
                                                      [seed_feat_dim, 128, 128, 128])
        self.num_channels = 2 + 3 + num_heading_bin * 2 + num_size_cluster * 4 + num_class
        self.conv1 = nn.Conv1d(128, 128, 1)
        self.conv2 = nn.Conv1d(128, 128, 1)
        self.conv3 = nn.Conv1d(128, self.num_channels, 1)
        self.bn1 = nn.BatchNorm1d(128)
        self.bn2 = nn.BatchNorm1d(128)

    def forward(self, vote_xyz, vote_features):
        """vote_xyz (V, 3), vote_features (C, V) -> aggregated xyz (P, 3), inds (P,),
        scores (P, num_channels)."""
        xyz, feats, inds = self.vote_aggregation(vote_xyz, vote_features)
        x = feats.unsqueeze(0)
        x = F.relu(self.bn1(self.conv1(x)))
        x = F.relu(self.bn2(self.conv2(x)))
        x = self.conv3(x)[0]
        return xyz, inds, x.t().contiguous()
