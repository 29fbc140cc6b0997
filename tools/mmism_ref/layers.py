"""Small building blocks shared by the 2D modules."""
import torch.nn as nn


def conv_bn_relu(i, o, k, s):
    """docs/model.md notation ConvBNReLU(i,o,k,s): keys .0 (conv), .1 (BN eps 1e-5)."""
    return nn.Sequential(nn.Conv2d(i, o, k, stride=s, padding=k // 2, bias=False),
                         nn.BatchNorm2d(o, eps=1e-5), nn.ReLU(inplace=False))
