"""Shared helpers of the reference-model tests (run by /usr/bin/python3 from ctest)."""
import os
import sys

import numpy as np
import torch

SRC = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
for p in (os.path.join(SRC, "tools"), os.path.join(SRC, "weights_format")):
    if p not in sys.path:
        sys.path.insert(0, p)

torch.set_num_threads(1)  # ctest runs many tests side by side on 2 cores


def random_frame(seed=0, H=192, W=256):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = rng.uniform(0.3, 8.0, (H, W)).astype(np.float32)
    return rgb, depth
