"""COCO person-keypoint files (any COCO-format json + image folder), letterboxed into the
model's 256x192 input. A broken annotation is reported by file and index and skipped; an image
that cannot be read is reported and its sample skipped by the dataset."""
import json
import os
import sys

import cv2
import numpy as np

from .arkit import FrameError, read_image
from .pose_augment import compose, flip_people

PERSON = 1


def _warn(msg):
    print(f"mmism_train: {msg}", file=sys.stderr)


def letterbox_matrix(w, h, out_w=256, out_h=192):
    """2x3 affine: scale min(out_w/w, out_h/h), centred (pixel centres map onto centres)."""
    s = min(out_w / w, out_h / h)
    ox = (out_w - w * s) / 2
    oy = (out_h - h * s) / 2
    return np.array([[s, 0, ox + 0.5 * s - 0.5], [0, s, oy + 0.5 * s - 0.5]], np.float64)


def _check_annotation(a, num_joints):
    kp = a.get("keypoints")
    if not isinstance(kp, list) or len(kp) != 3 * num_joints:
        return f"keypoints must be a list of {3 * num_joints} numbers"
    bb = a.get("bbox")
    if not isinstance(bb, list) or len(bb) != 4:
        return "bbox must be [x, y, w, h]"
    try:
        vals = np.array(kp + bb, np.float64)
    except (TypeError, ValueError):
        return "keypoints/bbox hold non-numbers"
    if not np.all(np.isfinite(vals)) or bb[2] < 0 or bb[3] < 0:
        return "non-finite values or negative bbox size"
    return None


class CocoKeypoints:
    """Images with at least one usable person annotation: [(image path, [(bbox xyxy, (J,3))])].
    file_name is looked up under `image_dir`, else next to the json, in its <split>/ and images/,
    its parent, the parent's <split>/ (COCO: annotations/person_keypoints_<split>.json next to
    <split>/) and images/."""

    def __init__(self, json_path, image_dir=None, num_joints=17):
        self.json_path, self.num_joints = json_path, num_joints
        try:
            with open(json_path) as f:
                j = json.load(f)
            images = {int(im["id"]): im for im in j["images"]}
            anns = j["annotations"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise FrameError(f"{json_path}: not a COCO keypoint file ({e})")
        dirs = [image_dir] if image_dir else []
        here = os.path.dirname(os.path.abspath(json_path))
        up = os.path.dirname(here)
        split = os.path.splitext(os.path.basename(json_path))[0].replace("person_keypoints_", "")
        dirs += [here, os.path.join(here, split), os.path.join(here, "images"), up,
                 os.path.join(up, split),
                 os.path.join(up, "images")]  # COCO: annotations/../<split>/
        people = {}
        for i, a in enumerate(anns):
            if not isinstance(a, dict) or a.get("category_id", PERSON) != PERSON or a.get("iscrowd", 0):
                continue
            problem = _check_annotation(a, num_joints)
            if problem is None and a.get("image_id") not in images:
                problem = f"image_id {a.get('image_id')!r} is not in images"
            if problem:
                _warn(f"{json_path}: annotations[{i}] (id {a.get('id')}): {problem}; skipped")
                continue
            x, y, w, h = (float(v) for v in a["bbox"])
            kp = np.array(a["keypoints"], np.float64).reshape(num_joints, 3)
            people.setdefault(int(a["image_id"]), []).append(((x, y, x + w, y + h), kp))
        self.items = []
        for iid in sorted(people):
            name = str(images[iid].get("file_name", ""))
            path = next((os.path.join(d, name) for d in dirs if os.path.isfile(os.path.join(d, name))),
                        os.path.join(dirs[0], name))
            self.items.append((path, people[iid]))

    def __len__(self):
        return len(self.items)

    def load(self, i, out_w=256, out_h=192, augment=None):
        """-> rgb (out_h, out_w, 3) uint8 letterboxed, people in letterboxed pixels. augment:
        (2x3 affine on the letterboxed image, mirrored?) of pose_augment.random_affine."""
        path, people = self.items[i]
        rgb = _read_any_size(path)
        A = letterbox_matrix(rgb.shape[1], rgb.shape[0], out_w, out_h)
        if augment is not None:
            A = compose(augment[0], A)
        img = cv2.warpAffine(rgb, A, (out_w, out_h), flags=cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        out = []
        for (x1, y1, x2, y2), kp in people:
            corners = np.array([[x1, y1, 1], [x2, y2, 1]]) @ A.T
            k = kp.copy()
            k[:, :2] = np.concatenate([kp[:, :2], np.ones((len(kp), 1))], 1) @ A.T
            out.append((corners.reshape(-1), k))
        if augment is not None and augment[1]:
            out = flip_people(out, self.num_joints)
        return img, out


def _read_any_size(path):
    bgr = read_image(path, "COCO image")
    if bgr.dtype != np.uint8:
        raise FrameError(f"{path}: wrong format for a COCO image, expected 8-bit")
    if bgr.ndim == 2:
        return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_GRAY2RGB))
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGRA2RGB if bgr.shape[2] == 4
                                             else cv2.COLOR_BGR2RGB))
