"""VoteNet VotingModule (models/voting_module.py) with the L2 normalisation VoteNet applies
right after it (models/votenet.py), §8.7. Keys: conv1..conv3 (Conv1d with bias), bn1, bn2."""
import torch
import torch.nn as nn
import torch.nn.functional as F


class VotingModule(nn.Module):
    def __init__(self, vote_factor=1, seed_feature_dim=256):
        super().__init__()
        if vote_factor != 1:
            raise ValueError("VotingModule: only vote_factor=1 is part of the mmism model")
        self.vote_factor = vote_factor
        self.in_dim = self.out_dim = seed_feature_dim
        self.conv1 = nn.Conv1d(self.in_dim, self.in_dim, 1)
        self.conv2 = nn.Conv1d(self.in_dim, self.in_dim, 1)
        self.conv3 = nn.Conv1d(self.in_dim, (3 + self.out_dim) * vote_factor, 1)
        self.bn1 = nn.BatchNorm1d(self.in_dim)
        self.bn2 = nn.BatchNorm1d(self.in_dim)

    def forward(self, seed_xyz, seed_features):
        """seed_xyz (S, 3), seed_features (C, S) -> vote_xyz (S, 3), vote_features (C, S),
        the features divided by their L2 norm over channels (no epsilon, as VoteNet)."""
        x = seed_features.unsqueeze(0)
        x = F.relu(self.bn1(self.conv1(x)))
        x = F.relu(self.bn2(self.conv2(x)))
        x = self.conv3(x)[0]                      # (3 + C, S)
        vote_xyz = seed_xyz + x[0:3].t()
        vote_features = seed_features + x[3:]
        norm = torch.norm(vote_features, p=2, dim=0)
        vote_features = vote_features / norm.unsqueeze(0)
        return vote_xyz, vote_features.contiguous()
