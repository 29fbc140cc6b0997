"""Shared helpers of the trainer tests (run by /usr/bin/python3 from ctest)."""
import os
import sys

import torch

SRC = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
for p in (os.path.join(SRC, "tools"), os.path.join(SRC, "weights_format")):
    if p not in sys.path:
        sys.path.insert(0, p)

torch.set_num_threads(1)  # ctest runs tests side by side on 2 cores

import json
import subprocess
import tempfile

CLI = os.environ.get("MMISM_CLI") or os.path.join(SRC, "build", "mmism")
TRAIN = os.path.join(SRC, "tools", "train")


def synth_scenes(out, scenes=2, frames=10, seed=0):
    """Two synthetic ARKitScenes-layout scenes from `mmism synth` (the C++ command line)."""
    subprocess.run([CLI, "synth", "--out", out, "--scenes", str(scenes), "--frames", str(frames),
                    "--seed", str(seed)], check=True, stdout=subprocess.DEVNULL)
    return out


def write_coco(path, image_dir, n_images=4, seed=0):
    """A tiny COCO person-keypoint file with one or two people per 320x240 image."""
    import cv2
    import numpy as np
    rng = np.random.default_rng(seed)
    os.makedirs(image_dir, exist_ok=True)
    images, anns = [], []
    for i in range(n_images):
        img = (rng.random((240, 320, 3)) * 60).astype(np.uint8)
        name = f"img{i}.png"
        for k in range(1 + i % 2):
            x, y, w, h = 40 + 150 * k, 30, 90, 180
            img[y:y + h, x:x + w] = (200, 120 + 40 * k, 60)
            kps = []
            for j in range(17):
                kps += [x + w * (0.2 + 0.6 * ((j * 7) % 17) / 16), y + h * (j + 0.5) / 17, 2]
            anns.append({"id": len(anns) + 1, "image_id": i, "category_id": 1, "iscrowd": 0,
                         "bbox": [x, y, w, h], "keypoints": kps, "num_keypoints": 17,
                         "area": w * h})
        cv2.imwrite(os.path.join(image_dir, name), img)
        images.append({"id": i, "file_name": name, "width": 320, "height": 240})
    with open(path, "w") as f:
        json.dump({"images": images, "annotations": anns,
                   "categories": [{"id": 1, "name": "person"}]}, f)
    return path


def run_train(args, check=True, env=None, timeout=900):
    """tools/train ARGS; a run that outlives `timeout` seconds fails with its output so far."""
    try:
        r = subprocess.run([TRAIN] + list(args), capture_output=True, text=True,
                           env=dict(os.environ, **(env or {})), timeout=timeout)
    except subprocess.TimeoutExpired as e:
        err = e.stderr.decode(errors="replace") if isinstance(e.stderr, bytes) else (e.stderr or "")
        raise AssertionError(f"tools/train {' '.join(args)}: no result after {timeout} s\n{err[-3000:]}")
    if check and r.returncode != 0:
        raise AssertionError(f"tools/train {' '.join(args)} -> {r.returncode}\n{r.stderr[-3000:]}")
    return r


def read_log(out):
    with open(os.path.join(out, "log.jsonl")) as f:
        return [json.loads(line) for line in f if line.strip()]
