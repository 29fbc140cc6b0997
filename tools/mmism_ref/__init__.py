"""PyTorch reference model of mmism (docs/model.md). Public API:

    MMISM(config)            the model; forward(...) returns {mmism dump name: tensor}
    preprocess(rgb, depth, cfg)
    init_random(model, seed)
    DEFAULT_CONFIG, make_config, task_prefixes, prefixes_for_tasks
    multi_pose_decode
    load_model(path)         model, config, selftest tensors from an mmism weights file
"""
from .config import (ADE20K_CLASSES, ALL_TASKS, ARKIT_CLASSES, ARKIT_MEAN_SIZES, DEFAULT_CONFIG,
                     make_config, prefixes_for_tasks, task_prefixes)
from .init_random import init_random
from .model import MMISM
from .pose_decode import multi_pose_decode
from .preprocess import preprocess
from .weights_io import load_model
