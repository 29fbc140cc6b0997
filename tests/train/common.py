"""Shared helpers of the trainer tests (run by /usr/bin/python3 from ctest)."""
import os
import sys

import torch

SRC = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
for p in (os.path.join(SRC, "tools"), os.path.join(SRC, "weights_format")):
    if p not in sys.path:
        sys.path.insert(0, p)

torch.set_num_threads(1)  # ctest runs tests side by side on 2 cores
