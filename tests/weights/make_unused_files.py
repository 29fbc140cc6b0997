"""Weights files for the used-tensor check (tests/weights/test_unused_tensors.cpp), from a random
depth-only export (tools/export.py --random --seed 0 --tasks depth) into --out: base.safetensors
as exported, and one file per fault, each naming the tensor at fault in its file name:
  extra_tensor.safetensors    + head_depth.extra_scale, which no module reads
  unexpected_bias.safetensors + backbone_rgb.stem.0.bias (the stem conv has no bias)
  missing_bias.safetensors    - head_depth.dispconv0.conv.bias (that conv has one)
"""
import argparse
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "weights_format"))
import mmism_weights  # noqa: E402

EXPORT = os.path.join(HERE, "..", "..", "tools", "export.py")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", required=True)
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    base = os.path.join(a.out, "base.safetensors")
    subprocess.run([sys.executable, EXPORT, "--random", "--seed", "0", "--tasks", "depth", "--out", base],
                   check=True, stdout=subprocess.DEVNULL)
    tensors, _, config = mmism_weights.load(base)
    assert "backbone_rgb.stem.0.weight" in tensors and "backbone_rgb.stem.0.bias" not in tensors
    assert "head_depth.dispconv0.conv.bias" in tensors

    def write(name, changed):
        mmism_weights.save(os.path.join(a.out, name), changed, config)

    write("extra_tensor.safetensors", {**tensors, "head_depth.extra_scale": np.ones(4, np.float32)})
    write("unexpected_bias.safetensors", {**tensors, "backbone_rgb.stem.0.bias": np.zeros(32, np.float32)})
    write("missing_bias.safetensors", {k: v for k, v in tensors.items() if k != "head_depth.dispconv0.conv.bias"})
    print("wrote base + 3 faulty weights files to", a.out)


if __name__ == "__main__":
    main()
