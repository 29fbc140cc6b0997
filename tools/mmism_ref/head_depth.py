"""Depth-completion head (docs/model.md §4), Monodepth2 DepthDecoder layout."""
import torch
import torch.nn as nn
import torch.nn.functional as F

ENC_CH = (32, 48, 96, 224, 528)
DEC_CH = (16, 32, 64, 128, 256)


class Conv3x3(nn.Module):
    """Reflection pad 1 + 3x3 conv (padding 0, bias): keys .conv.weight / .conv.bias."""

    def __init__(self, i, o):
        super().__init__()
        self.pad = nn.ReflectionPad2d(1)
        self.conv = nn.Conv2d(i, o, 3, bias=True)

    def forward(self, x):
        return self.conv(self.pad(x))


class ConvBlock(nn.Module):
    """Conv3x3 (reflection padded) + ELU(1). Keys .conv.* directly (no nested Conv3x3)."""

    def __init__(self, i, o):
        super().__init__()
        self.pad = nn.ReflectionPad2d(1)
        self.conv = nn.Conv2d(i, o, 3, bias=True)
        self.nonlin = nn.ELU(alpha=1.0)

    def forward(self, x):
        return self.nonlin(self.conv(self.pad(x)))


class DepthDecoder(nn.Module):
    def __init__(self, enc_ch=ENC_CH, dec_ch=DEC_CH, scales=(0, 1, 2, 3)):
        super().__init__()
        self.scales = tuple(scales)
        for i in range(4, -1, -1):
            cin = enc_ch[4] if i == 4 else dec_ch[i + 1]
            setattr(self, f"upconv{i}_0", ConvBlock(cin, dec_ch[i]))
            cin = dec_ch[i] + (enc_ch[i - 1] if i > 0 else 0)
            setattr(self, f"upconv{i}_1", ConvBlock(cin, dec_ch[i]))
        for s in self.scales:
            setattr(self, f"dispconv{s}", Conv3x3(dec_ch[s], 1))

    def forward(self, feats, scales=None):
        """feats = (E0..E4). Returns {scale: disparity in (0,1)} for the requested scales
        (default: all four; inference needs scale 0 only)."""
        want = self.scales if scales is None else tuple(scales)
        out = {}
        x = feats[4]
        for i in range(4, -1, -1):
            x = getattr(self, f"upconv{i}_0")(x)
            x = F.interpolate(x, scale_factor=2, mode="nearest")
            if i > 0:
                x = torch.cat([x, feats[i - 1]], 1)
            x = getattr(self, f"upconv{i}_1")(x)
            if i in want:
                out[i] = torch.sigmoid(getattr(self, f"dispconv{i}")(x))
            if all(s in out for s in want):
                break  # finer scales not requested: skip the rest of the decoder
        return out


def disp_to_depth(disp, min_depth, max_depth):
    """depth = 1 / (1/max + (1/min - 1/max) * disp)   (Monodepth2)."""
    min_disp = 1.0 / max_depth
    max_disp = 1.0 / min_depth
    return 1.0 / (min_disp + (max_disp - min_disp) * disp)
