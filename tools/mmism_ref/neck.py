"""BiFPN neck (docs/model.md §3): lateral 1x1 conv+BN, then 3 cells over P2..P5, 64 channels."""
import torch
import torch.nn as nn
import torch.nn.functional as F

FUSE_EPS = 1e-4
CH = 64


def swish(x):
    return x * torch.sigmoid(x)


def up(x, ref):
    return F.interpolate(x, size=ref.shape[-2:], mode="nearest")


def down(x):
    # -inf padding in max_pool2d: padding never wins the max.
    return F.max_pool2d(x, 3, stride=2, padding=1)


class Node(nn.Module):
    """Separable conv node: bn(pw(dw(x))) — applied to swish(fuse(...))."""

    def __init__(self):
        super().__init__()
        self.dw = nn.Conv2d(CH, CH, 3, padding=1, groups=CH, bias=False)
        self.pw = nn.Conv2d(CH, CH, 1, bias=True)
        self.bn = nn.BatchNorm2d(CH, eps=1e-3)

    def forward(self, x):
        return self.bn(self.pw(self.dw(x)))


def fuse(w, xs):
    """Fast normalised fusion: sum_i relu(w)_i x_i / (sum_j relu(w)_j + 1e-4)."""
    w = F.relu(w)
    denom = w.sum() + FUSE_EPS
    acc = w[0] * xs[0]
    for i in range(1, len(xs)):
        acc = acc + w[i] * xs[i]
    return acc / denom


class BiFPNCell(nn.Module):
    NODES = (("up4", 2), ("up3", 2), ("up2", 2), ("down3", 3), ("down4", 3), ("down5", 2))

    def __init__(self):
        super().__init__()
        for name, n in self.NODES:
            setattr(self, name, Node())
            self.register_parameter("w_" + name, nn.Parameter(torch.ones(n)))

    def _node(self, name, xs):
        return getattr(self, name)(swish(fuse(getattr(self, "w_" + name), xs)))

    def forward(self, p2, p3, p4, p5):
        t4 = self._node("up4", [p4, up(p5, p4)])
        t3 = self._node("up3", [p3, up(t4, p3)])
        o2 = self._node("up2", [p2, up(t3, p2)])
        o3 = self._node("down3", [p3, t3, down(o2)])
        o4 = self._node("down4", [p4, t4, down(o3)])
        o5 = self._node("down5", [p5, down(o4)])
        return o2, o3, o4, o5


class BiFPN(nn.Module):
    def __init__(self, in_channels=(32, 64, 160, 400), num_cells=3):
        super().__init__()
        self.lateral = nn.ModuleList(
            [nn.Sequential(nn.Conv2d(c, CH, 1, bias=True), nn.BatchNorm2d(CH, eps=1e-3))
             for c in in_channels])
        self.cells = nn.ModuleList([BiFPNCell() for _ in range(num_cells)])

    def forward(self, c2, c3, c4, c5):
        p = [lat(c) for lat, c in zip(self.lateral, (c2, c3, c4, c5))]
        for cell in self.cells:
            p = cell(*p)
        return tuple(p)
