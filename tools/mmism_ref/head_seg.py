"""Semantic-segmentation head (docs/model.md §6)."""
import torch
import torch.nn as nn
import torch.nn.functional as F

from .layers import conv_bn_relu


class SegHead(nn.Module):
    def __init__(self, num_classes=150, ch=64):
        super().__init__()
        self.conv = nn.Sequential(conv_bn_relu(ch, ch, 3, 1), conv_bn_relu(ch, ch, 3, 1))
        self.cls = nn.Conv2d(ch, num_classes, 1, bias=True)

    def forward(self, p2, p3, p4, p5):
        """Logits at P2 resolution (48x64)."""
        size = p2.shape[-2:]
        s = p2
        for p in (p3, p4, p5):
            s = s + F.interpolate(p, size=size, mode="bilinear", align_corners=False)
        return self.cls(self.conv(s))


def logits_to_labels(logits, height, width):
    """Bilinear upsample to the input size (align_corners=False), argmax over classes."""
    up = F.interpolate(logits, size=(height, width), mode="bilinear", align_corners=False)
    return up.argmax(dim=1).to(torch.int32)
