"""Trainer of the MMISM reference model (tools/mmism_ref) with the paper's multi-task recipe
(docs/training.md). Modules: losses, arkit (scene reading), coco, targets, datasets,
point_ops_hook, det_train, train (the command line), validate, curves."""
