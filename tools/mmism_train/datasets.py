"""Training samples: ARKitScenes frames (both layouts, neighbours t-1 / t+1, seg teacher labels,
per-frame boxes) and COCO person-keypoint images. A sample whose files are missing or corrupt
is reported by name (once) and skipped — `load` returns None and the batch goes on without it.
A dataset without any usable sample raises DataError when it is built, before step 1."""
import csv
import os
import sys

import numpy as np

from . import arkit
from .arkit import FrameError, SceneError
from .centernet_targets import multi_pose_targets
from .coco import CocoKeypoints
from .pose_augment import random_affine

NUM_SEG_CLASSES = 150
SEG_IGNORE = 255


class DataError(Exception):
    """No usable training data (the message names the folder or file)."""


def warn(msg):
    print(f"mmism_train: {msg}", file=sys.stderr)


def read_split_csv(path, fold):
    """ARKitScenes' split / metadata csv: the video_ids whose `fold` column equals `fold`."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise DataError(f"{path}: cannot read split csv ({e.strerror})")
    if not rows or "video_id" not in rows[0] or "fold" not in rows[0]:
        raise DataError(f"{path}: split csv needs a header with 'video_id' and 'fold' columns")
    return {str(r["video_id"]).strip() for r in rows if str(r["fold"]).strip() == fold}


class FrameDataset:
    """Every frame of every scene under `roots` (a scene folder or a folder of scenes each),
    optionally only the videos of `split` = (csv path, fold). `teacher_dir`: folder of
    <id>_<ts>.png / .npy teacher labels (default: each scene's <frames>/seg_teacher)."""

    def __init__(self, roots, cfg, width=256, height=192, split=None, teacher_dir=None,
                 neighbours=True):
        self.cfg, self.w, self.h = cfg, width, height
        self.teacher_dir, self.neighbours = teacher_dir, neighbours
        self.classes = set(cfg["det_class_names"])
        self.scenes, self.trajs, self.boxes = [], [], []
        keep = read_split_csv(*split) if split else None
        for root in roots:
            try:
                found = arkit.find_scenes(root)
            except SceneError as e:
                raise DataError(str(e))
            for s in found:
                if keep is not None and s.video_id not in keep:
                    continue
                try:
                    traj = arkit.Trajectory(s.traj)
                    boxes = arkit.read_annotation(s.annotation)
                except (FrameError, SceneError) as e:
                    warn(f"{e}; scene {s.video_id} skipped")
                    continue
                self.scenes.append(s)
                self.trajs.append(traj)
                self.boxes.append(boxes)
        self.items = [(i, j) for i, s in enumerate(self.scenes) for j in range(len(s.frames))
                      if os.path.isfile(s.frame_path("lowres_wide", s.frames[j][0], ".png"))]
        if not self.items:
            where = ", ".join(roots) + (f" (split {split[1]} of {split[0]})" if split else "")
            raise DataError(f"{where}: no usable frame (no scene with lowres_wide/<id>_<ts>.png)")
        self.reported = set()

    def __len__(self):
        return len(self.items)

    def _report(self, err):
        if str(err) not in self.reported:
            self.reported.add(str(err))
            warn(f"{err}; sample skipped")

    def _frame(self, si, fi):
        s = self.scenes[si]
        ts, ms = s.frames[fi]
        return arkit.load_frame(s, ts, ms, self.trajs[si], self.w, self.h)

    def _teacher(self, s, ts):
        base = (os.path.join(self.teacher_dir, f"{s.video_id}_{ts}") if self.teacher_dir
                else s.frame_path("seg_teacher", ts, ""))
        if os.path.isfile(base + ".npy"):
            try:
                p = np.load(base + ".npy").astype(np.float32)
            except (OSError, ValueError) as e:
                raise FrameError(f"{base}.npy: cannot read teacher probabilities ({e})")
            if p.ndim != 3 or p.shape[0] != NUM_SEG_CLASSES or not np.all(np.isfinite(p)):
                raise FrameError(f"{base}.npy: expected finite {NUM_SEG_CLASSES}x48x64 "
                                 f"probabilities, got {p.shape}")
            return {"seg_soft": p}
        if os.path.isfile(base + ".png"):
            m = arkit.read_image(base + ".png", "teacher label image")
            if m.dtype != np.uint8 or m.ndim != 2:
                raise FrameError(f"{base}.png: wrong format for teacher labels, expected 8-bit "
                                 "single-channel ADE20K-150 indices")
            m = arkit.resize_nearest(m, self.w, self.h)
            if np.any((m >= NUM_SEG_CLASSES) & (m != SEG_IGNORE)):
                raise FrameError(f"{base}.png: label above 149 that is not 255 (ignore)")
            return {"seg_hard": m.astype(np.int64)}
        return {}

    def load(self, k, seed=None):
        """-> sample dict, or None after reporting why the frame cannot be used. Frames are not
        augmented (seed is unused)."""
        si, fi = self.items[k]
        s = self.scenes[si]
        try:
            fr = self._frame(si, fi)
            fr.update(self._teacher(s, s.frames[fi][0]))
        except FrameError as e:
            self._report(e)
            return None
        if fr["depth"] is None:
            fr["depth"] = np.zeros((self.h, self.w), np.float32)
            fr["has_depth"] = False
        else:
            fr["has_depth"] = True
        fr["boxes"] = arkit.frame_boxes(self.boxes[si], fr["depth"] if fr["has_depth"] else None,
                                        fr["K"], fr["pose"], self.classes)
        fr["nbr_rgb"], fr["nbr_depth"] = [], []
        fr["nbr_valid"] = np.zeros(2, np.float32)
        for n, fj in enumerate((fi - 1, fi + 1)):
            nb = None
            if self.neighbours and 0 <= fj < len(s.frames):
                try:
                    nb = self._frame(si, fj)
                except FrameError as e:
                    self._report(e)
            fr["nbr_valid"][n] = nb is not None
            fr["nbr_rgb"].append(fr["rgb"] if nb is None else nb["rgb"])
            d = None if nb is None else nb["depth"]
            fr["nbr_depth"].append(np.zeros_like(fr["depth"]) if d is None else d)
        return fr


class CocoDataset:
    """Person keypoints from one or more COCO-format json files, letterboxed into w x h, with
    CenterNet multi_pose targets."""

    def __init__(self, json_paths, image_dir=None, width=256, height=192, num_joints=17,
                 augment=False):
        self.w, self.h, self.j, self.augment = width, height, num_joints, augment
        self.sets = []
        for p in json_paths:
            try:
                self.sets.append(CocoKeypoints(p, image_dir, num_joints))
            except FrameError as e:
                raise DataError(str(e))
        self.items = [(i, k) for i, s in enumerate(self.sets) for k in range(len(s))]
        if not self.items:
            raise DataError(f"{', '.join(json_paths)}: no image with a usable person annotation")
        self.reported = set()

    def __len__(self):
        return len(self.items)

    def load(self, k, seed=None):
        """seed (any numpy seed, e.g. [run seed, epoch, position]) draws the augmentation when
        the dataset augments; the same seed gives the same sample."""
        i, j = self.items[k]
        aug = None
        if self.augment and seed is not None:
            aug = random_affine(np.random.default_rng(seed), self.w, self.h)
        try:
            img, people = self.sets[i].load(j, self.w, self.h, aug)
        except FrameError as e:
            if str(e) not in self.reported:
                self.reported.add(str(e))
                warn(f"{e}; sample skipped")
            return None
        t = multi_pose_targets(people, self.h // 4, self.w // 4, self.j)
        t["rgb"] = img
        return t
