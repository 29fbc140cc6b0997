"""Model configuration (weights_format/SPEC.md "Config keys") and the task -> tensor-prefix map."""
import copy

# ADE20K-150 (SceneParsing) class order, as mmsegmentation's ADE20KDataset.
ADE20K_CLASSES = [
    'wall', 'building', 'sky', 'floor', 'tree', 'ceiling', 'road', 'bed', 'windowpane', 'grass',
    'cabinet', 'sidewalk', 'person', 'earth', 'door', 'table', 'mountain', 'plant', 'curtain',
    'chair', 'car', 'water', 'painting', 'sofa', 'shelf', 'house', 'sea', 'mirror', 'rug', 'field',
    'armchair', 'seat', 'fence', 'desk', 'rock', 'wardrobe', 'lamp', 'bathtub', 'railing',
    'cushion', 'base', 'box', 'column', 'signboard', 'chest of drawers', 'counter', 'sand', 'sink',
    'skyscraper', 'fireplace', 'refrigerator', 'grandstand', 'path', 'stairs', 'runway', 'case',
    'pool table', 'pillow', 'screen door', 'stairway', 'river', 'bridge', 'bookcase', 'blind',
    'coffee table', 'toilet', 'flower', 'book', 'hill', 'bench', 'countertop', 'stove', 'palm',
    'kitchen island', 'computer', 'swivel chair', 'boat', 'bar', 'arcade machine', 'hovel', 'bus',
    'towel', 'light', 'truck', 'tower', 'chandelier', 'awning', 'streetlight', 'booth',
    'television receiver', 'airplane', 'dirt track', 'apparel', 'pole', 'land', 'bannister',
    'escalator', 'ottoman', 'bottle', 'buffet', 'poster', 'stage', 'van', 'ship', 'fountain',
    'conveyer belt', 'canopy', 'washer', 'plaything', 'swimming pool', 'stool', 'barrel', 'basket',
    'waterfall', 'tent', 'bag', 'minibike', 'cradle', 'oven', 'ball', 'food', 'step', 'tank',
    'trade name', 'microwave', 'pot', 'animal', 'bicycle', 'lake', 'dishwasher', 'screen',
    'blanket', 'sculpture', 'hood', 'sconce', 'vase', 'traffic light', 'tray', 'ashcan', 'fan',
    'pier', 'crt screen', 'plate', 'monitor', 'bulletin board', 'shower', 'radiator', 'glass',
    'clock', 'flag',
]
assert len(ADE20K_CLASSES) == 150

# ARKitScenes 3DOD class order and mean box sizes (dx, dy, dz metres), docs/model.md §8.
ARKIT_CLASSES = [
    'cabinet', 'refrigerator', 'shelf', 'stove', 'bed', 'sink', 'washer', 'toilet', 'bathtub',
    'oven', 'dishwasher', 'fireplace', 'stool', 'chair', 'table', 'tv_monitor', 'sofa',
]
ARKIT_MEAN_SIZES = [
    [0.505, 0.999, 1.014], [0.687, 0.782, 1.695], [0.362, 0.966, 1.357], [0.572, 0.744, 0.160],
    [2.134, 1.549, 0.637], [0.449, 0.498, 0.188], [0.663, 0.619, 0.875], [0.625, 0.412, 0.726],
    [0.788, 1.689, 0.581], [0.619, 0.633, 0.714], [0.644, 0.584, 0.899], [0.669, 1.489, 1.187],
    [0.411, 0.613, 0.481], [0.549, 0.498, 0.902], [0.599, 0.962, 0.619], [0.055, 0.907, 0.579],
    [1.003, 1.603, 0.814],
]

ALL_TASKS = ["depth", "seg", "pose", "det", "ego"]

DEFAULT_CONFIG = {
    "format_version": 1,
    "input_height": 192,
    "input_width": 256,
    "rgb_mean": [0.485, 0.456, 0.406],
    "rgb_std": [0.229, 0.224, 0.225],
    "min_depth": 0.1,
    "max_depth": 10.0,
    "tasks": list(ALL_TASKS),
    "seg_class_names": list(ADE20K_CLASSES),
    "pose_num_joints": 17,
    "pose_top_k": 100,
    "pose_joint_threshold": 0.1,
    "pose_snap_ratio": 0.3,
    "pose_score_threshold": 0.1,
    "output_stride": 4,
    "num_points": 20000,
    "use_color": True,
    "use_height": True,
    "semantic_fusion": True,
    "det_class_names": list(ARKIT_CLASSES),
    "det_mean_sizes": [list(s) for s in ARKIT_MEAN_SIZES],
    "num_heading_bin": 12,
    "num_proposal": 256,
    "det_objectness_threshold": 0.05,
    "det_nms_iou": 0.25,
    "det_min_points_in_box": 5,
}

# SPEC.md "Task -> tensor prefixes" (det is resolved by task_prefixes, it depends on the config).
TASK_PREFIXES = {
    "depth": ("backbone_rgb.", "backbone_spd.", "head_depth."),
    "seg": ("backbone_rgb.", "neck.", "head_seg."),
    "pose": ("backbone_rgb.", "neck.", "head_pose."),
    "ego": ("backbone_rgb.", "backbone_spd.", "head_egomotion."),
}
DET_OWN_PREFIXES = ("backbone_pc.", "fusion.", "vgen.", "pnet.")
# Prefixes that belong to one task only: their presence in a checkpoint means the task is there.
TASK_OWN_PREFIXES = {
    "depth": ("head_depth.",),
    "seg": ("head_seg.",),
    "pose": ("head_pose.",),
    "ego": ("head_egomotion.",),
    "det": ("backbone_pc.", "vgen.", "pnet."),
}


def make_config(overrides=None):
    """A deep copy of DEFAULT_CONFIG with `overrides` applied (unknown keys are an error)."""
    cfg = copy.deepcopy(DEFAULT_CONFIG)
    for k, v in (overrides or {}).items():
        if k not in DEFAULT_CONFIG:
            raise KeyError(f"unknown config key {k!r}")
        cfg[k] = copy.deepcopy(v)
    for t in cfg["tasks"]:
        if t not in ALL_TASKS:
            raise ValueError(f"unknown task {t!r} (known: {', '.join(ALL_TASKS)})")
    return cfg


def task_prefixes(task, cfg=None):
    """Tensor-name prefixes a task needs (sorted, unique)."""
    cfg = cfg or DEFAULT_CONFIG
    if task == "det":
        p = set(TASK_PREFIXES["depth"]) | {"backbone_pc.", "vgen.", "pnet."}
        if cfg.get("semantic_fusion", True):
            p |= set(TASK_PREFIXES["seg"]) | {"fusion."}
        return tuple(sorted(p))
    if task not in TASK_PREFIXES:
        raise ValueError(f"unknown task {task!r} (known: {', '.join(ALL_TASKS)})")
    return tuple(sorted(TASK_PREFIXES[task]))


def prefixes_for_tasks(tasks, cfg=None):
    out = set()
    for t in tasks:
        out |= set(task_prefixes(t, cfg))
    return tuple(sorted(out))


def needed_parts(tasks, cfg=None):
    """Top-level module names (prefix without the dot) the tasks need."""
    return tuple(p[:-1] for p in prefixes_for_tasks(tasks, cfg))
