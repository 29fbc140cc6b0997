"""Sparse-depth backbone (docs/model.md §2): 4 stages of two ConvBNReLU, S2..S5."""
import torch.nn as nn

from .layers import conv_bn_relu


class SparseDepthBackbone(nn.Module):
    def __init__(self):
        super().__init__()
        self.stage1 = nn.Sequential(conv_bn_relu(2, 16, 3, 1), conv_bn_relu(16, 16, 3, 1))
        self.stage2 = nn.Sequential(conv_bn_relu(16, 32, 3, 2), conv_bn_relu(32, 32, 3, 1))
        self.stage3 = nn.Sequential(conv_bn_relu(32, 64, 3, 2), conv_bn_relu(64, 64, 3, 1))
        self.stage4 = nn.Sequential(conv_bn_relu(64, 128, 3, 2), conv_bn_relu(128, 128, 3, 1))

    def forward(self, sparse):
        s2 = self.stage1(sparse)
        s3 = self.stage2(s2)
        s4 = self.stage3(s3)
        s5 = self.stage4(s4)
        return s2, s3, s4, s5
