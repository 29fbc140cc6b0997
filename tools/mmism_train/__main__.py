"""`python -m mmism_train ...` (what tools/train and torchrun -m run)."""
import sys

from mmism_train.train import main

sys.exit(main())
