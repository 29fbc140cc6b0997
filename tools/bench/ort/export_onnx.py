#!/usr/bin/python3
"""Export the RegNetX-400MF trunk (torchvision regnet_x_400mf stem + trunk_output, no avgpool/fc)
at 1x3x192x256 to ONNX for the ONNX Runtime side-by-side timing (bench_ort.js).

    export_onnx.py [--weights FILE] [--out regnet_x_400mf_trunk.onnx]

--weights: an mmism weights file; its backbone_rgb.* tensors are loaded so both sides run the
same weights (values do not change the speed; default: torchvision's random init)."""
import argparse
import os
import sys

import torch
import torchvision

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "weights_format"))


class Trunk(torch.nn.Module):
    def __init__(self, net):
        super().__init__()
        self.stem = net.stem
        self.trunk_output = net.trunk_output

    def forward(self, x):
        return self.trunk_output(self.stem(x))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights")
    ap.add_argument("--out", default=os.path.join(HERE, "regnet_x_400mf_trunk.onnx"))
    a = ap.parse_args()
    net = torchvision.models.regnet_x_400mf().eval()
    if a.weights:
        import mmism_weights
        tensors, _, _ = mmism_weights.load(a.weights)
        sd = {k[len("backbone_rgb."):]: torch.from_numpy(v.copy()) for k, v in tensors.items()
              if k.startswith("backbone_rgb.")}
        missing, unexpected = net.load_state_dict(sd, strict=False)
        missing = [k for k in missing if not k.endswith("num_batches_tracked") and not k.startswith("fc.")]
        if missing or unexpected:
            sys.exit(f"export_onnx: weights do not match regnet_x_400mf: {missing[:5]} {unexpected[:5]}")
    trunk = Trunk(net).eval()
    x = torch.randn(1, 3, 192, 256)
    torch.onnx.export(trunk, x, a.out, input_names=["rgb"], output_names=["c5"], opset_version=13,
                      do_constant_folding=True)
    print("export_onnx: wrote", a.out)


if __name__ == "__main__":
    main()
