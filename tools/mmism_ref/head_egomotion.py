"""Ego-motion head (docs/model.md §5), Monodepth2 PoseDecoder layout for two frames."""
import torch
import torch.nn as nn
import torch.nn.functional as F


class EgoMotionHead(nn.Module):
    def __init__(self, in_ch=528, ch=256):
        super().__init__()
        self.squeeze = nn.Conv2d(in_ch, ch, 1, bias=True)
        self.pose0 = nn.Conv2d(2 * ch, ch, 3, padding=1, bias=True)
        self.pose1 = nn.Conv2d(ch, ch, 3, padding=1, bias=True)
        self.pose2 = nn.Conv2d(ch, 6, 1, bias=True)

    def forward(self, f_a, f_b):
        """f_a = F_t, f_b = F_{t+1} (C5||S5, 528ch). Returns (B, 6): axis-angle[3], translation[3]
        of T_{t -> t+1}."""
        x = torch.cat([F.relu(self.squeeze(f_a)), F.relu(self.squeeze(f_b))], 1)
        x = F.relu(self.pose0(x))
        x = F.relu(self.pose1(x))
        x = self.pose2(x)
        return 0.01 * x.mean(3).mean(2)


def axisangle_to_matrix(vec6):
    """(6,) axis-angle + translation -> 4x4 float64 matrix M = [R t; 0 1] (Rodrigues)."""
    v = torch.as_tensor(vec6, dtype=torch.float64).reshape(6)
    aa, t = v[:3], v[3:]
    angle = torch.linalg.norm(aa)
    M = torch.eye(4, dtype=torch.float64)
    if angle > 0:
        k = aa / angle
        Kx = torch.tensor([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]],
                          dtype=torch.float64)
        M[:3, :3] = torch.eye(3, dtype=torch.float64) + torch.sin(angle) * Kx + \
            (1 - torch.cos(angle)) * (Kx @ Kx)
    M[:3, 3] = t
    return M
