"""RGB backbone (docs/model.md §1): torchvision's own regnet_x_400mf, avgpool and fc removed."""
import torchvision


def make_backbone_rgb():
    """torchvision 0.14 RegNetX-400MF itself (not a copy), so its state_dict names are unchanged."""
    net = torchvision.models.regnet_x_400mf()
    del net.avgpool
    del net.fc
    return net


def rgb_features(net, x):
    """(C1, C2, C3, C4, C5) = stem, trunk_output.block1 .. block4 outputs."""
    c1 = net.stem(x)
    t = net.trunk_output
    c2 = t.block1(c1)
    c3 = t.block2(c2)
    c4 = t.block3(c3)
    c5 = t.block4(c4)
    return c1, c2, c3, c4, c5
