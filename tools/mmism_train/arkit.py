"""ARKitScenes scene reading with the rules of the C++ reader (src/io/scene*.cpp, docs/data.md):
3DOD (`<id>/<id>_frames/lowres_wide`) and raw (`<id>/lowres_wide`) layouts, `.pincam` lookup
(ts, ts-0.001, ts+0.001), `.traj` (world->camera angle-axis) inverted to camera->world and
matched by timestamp (exact ms, else interpolated between neighbours within 0.005 s, else the
one neighbour), RGB resized to 256x192 (INTER_AREA shrinking, bilinear enlarging) with K
scaled centre-to-centre, depth resized nearest with the floor((x + 0.5)·src/dst) rule, and
the per-frame box rule (> 20 points of the depth back-projected at every second pixel).
Every problem raises FrameError / SceneError naming the file."""
import json
import math
import os
import re

import cv2
import numpy as np

MATCH_WINDOW = 0.005  # s, tenFpsDataLoader.py (strict <)
BOX_MIN_POINTS = 20   # data_prepare_online.py: pts_cnt > 20


class FrameError(Exception):
    """One frame cannot be used (missing or corrupt file); the message names the file."""


class SceneError(Exception):
    """A scene or root folder cannot be used."""


_TS = re.compile(r"^[+-]?(\d*)(?:\.(\d*))?$")


def parse_ts_ms(ts):
    """'305.244' -> 305244 exactly (rounded half up past 3 decimals), None if not a number."""
    m = _TS.match(ts)
    if not m or (not m.group(1) and not m.group(2)):
        return None
    frac = (m.group(2) or "")
    ms = int(m.group(1) or 0) * 1000 + int((frac[:3]).ljust(3, "0"))
    if len(frac) > 3 and frac[3] >= "5":
        ms += 1
    return -ms if ts.startswith("-") else ms


def format_ts_ms(ms):
    sign = "-" if ms < 0 else ""
    return f"{sign}{abs(ms) // 1000}.{abs(ms) % 1000:03d}"


def normalize_label(label):
    return label.replace(" ", "_").replace("-", "_").replace("/", "_")


class Scene:
    def __init__(self, video_id, path, frames_dir, frames, annotation, traj):
        self.video_id, self.dir, self.frames_dir = video_id, path, frames_dir
        self.frames = frames          # [(ts string, ms)] sorted by time
        self.annotation = annotation  # path or None
        self.traj = traj              # path or None

    def frame_path(self, subdir, ts, ext):
        return os.path.join(self.frames_dir, subdir, f"{self.video_id}_{ts}{ext}")


def _try_scene(d):
    folder = os.path.basename(os.path.normpath(os.path.abspath(d)))
    if os.path.isdir(os.path.join(d, folder + "_frames", "lowres_wide")):
        frames_dir, hint = os.path.join(d, folder + "_frames"), folder
    elif os.path.isdir(os.path.join(d, "lowres_wide")):
        frames_dir, hint = d, folder
    else:
        subs = sorted(n for n in os.listdir(d) if n.endswith("_frames") and len(n) > 7
                      and os.path.isdir(os.path.join(d, n, "lowres_wide")))
        if not subs:
            return None
        frames_dir, hint = os.path.join(d, subs[0]), subs[0][:-7]
    cands = []
    rgb_dir = os.path.join(frames_dir, "lowres_wide")
    for name in os.listdir(rgb_dir):
        if not name.endswith(".png") or not os.path.isfile(os.path.join(rgb_dir, name)):
            continue
        stem = name[:-4]
        us = stem.rfind("_")
        if us <= 0 or us + 1 >= len(stem):
            continue
        ms = parse_ts_ms(stem[us + 1:])
        if ms is not None:
            cands.append((stem[:us], stem[us + 1:], ms, name))
    vid = hint
    if cands and all(c[0] != vid for c in cands):
        vid = min(cands, key=lambda c: c[3])[0]  # renamed folder: first file's prefix
    frames = sorted(((c[1], c[2]) for c in cands if c[0] == vid), key=lambda f: (f[1], f[0]))
    ann = os.path.join(d, vid + "_3dod_annotation.json")
    traj = os.path.join(frames_dir, "lowres_wide.traj")
    return Scene(vid, d, frames_dir, frames, ann if os.path.isfile(ann) else None,
                 traj if os.path.isfile(traj) else None)


def find_scenes(path):
    """One scene folder or a folder of scene folders -> scenes sorted by video id."""
    if not os.path.isdir(path):
        raise SceneError(f"{path}: {'not a folder' if os.path.exists(path) else 'no such folder'}")
    one = _try_scene(path)
    if one is not None:
        if not one.frames:
            raise SceneError(f"{one.frames_dir}/lowres_wide: no frames (<id>_<ts>.png) found")
        return [one]
    scenes = [s for s in (_try_scene(os.path.join(path, n)) for n in sorted(os.listdir(path))
                          if os.path.isdir(os.path.join(path, n))) if s is not None and s.frames]
    if not scenes:
        raise SceneError(f"{path}: no scenes found (expected <id>/<id>_frames/lowres_wide/ or "
                         "<id>/lowres_wide/ with <id>_<ts>.png frames, or a folder of such scenes)")
    return sorted(scenes, key=lambda s: s.video_id)


# ---- trajectory -----------------------------------------------------------------------------

def _rodrigues(aa):
    angle = float(np.linalg.norm(aa))
    k = np.array([[0, -aa[2], aa[1]], [aa[2], 0, -aa[0]], [-aa[1], aa[0], 0]], dtype=np.float64)
    if angle < 1e-12:
        return np.eye(3) + k
    k /= angle
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def _quat(R):
    """Rotation matrix -> unit quaternion (w, x, y, z)."""
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def _quat_to_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _slerp(qa, qb, w):
    d = float(np.dot(qa, qb))
    if d < 0:
        qb, d = -qb, -d
    if d > 1 - 1e-12:
        q = qa + w * (qb - qa)
    else:
        th = math.acos(d)
        q = (math.sin((1 - w) * th) * qa + math.sin(w * th) * qb) / math.sin(th)
    return q / np.linalg.norm(q)


class Trajectory:
    """`.traj` -> camera->world poses; bad lines are kept aside and only fail the frames whose
    pose they could have been (as the C++ Trajectory)."""

    def __init__(self, path=None):
        self.path, self.times, self.poses, self.bad = path, [], [], []
        if path is None:
            return
        try:
            with open(path) as f:
                lines = f.read().splitlines()
        except OSError as e:
            raise FrameError(f"{path}: cannot open trajectory file ({e.strerror})")
        good = []
        for no, line in enumerate(lines, 1):
            tok = line.split()
            if not tok:
                continue
            vals = []
            for t in tok:
                try:
                    vals.append(float(t))
                except ValueError:
                    vals.append(None)
            t0 = vals[0] if vals[0] is not None and math.isfinite(vals[0]) else None
            if len(tok) != 7:
                reason = f"expected 7 numbers (ts rx ry rz tx ty tz), found {len(tok)}"
            elif any(v is None for v in vals):
                reason = "not a number"
            elif not all(math.isfinite(v) for v in vals):
                reason = "NaN or infinite value"
            else:
                R_wc = _rodrigues(np.array(vals[1:4]))
                M = np.eye(4)
                M[:3, :3] = R_wc.T
                M[:3, 3] = -R_wc.T @ np.array(vals[4:7])
                good.append((vals[0], M))
                continue
            self.bad.append((no, t0, reason))
        good.sort(key=lambda g: g[0])
        self.times = [g[0] for g in good]
        self.poses = [g[1] for g in good]

    def _bad_error(self, b, ms):
        return FrameError(f"{self.path}:{b[0]}: bad trajectory line ({b[2]}) for the frame at ts "
                          f"{format_ts_ms(ms)}")

    def lookup(self, ms):
        """Camera->world 4x4 float64 for the frame at `ms` milliseconds, or None."""
        t = ms / 1000.0
        for ti, p in zip(self.times, self.poses):
            if abs(ti - t) < MATCH_WINDOW and round(ti * 1000) == ms:
                return p.copy()
        for b in self.bad:
            if b[1] is not None and round(b[1] * 1000) == ms:
                raise self._bad_error(b, ms)
        hi = next((i for i, ti in enumerate(self.times) if ti > t), len(self.times))
        has_hi = hi < len(self.times) and self.times[hi] - t < MATCH_WINDOW
        has_lo = hi > 0 and t - self.times[hi - 1] < MATCH_WINDOW
        if has_lo and has_hi:
            a, b = self.poses[hi - 1], self.poses[hi]
            span = self.times[hi] - self.times[hi - 1]
            w = (t - self.times[hi - 1]) / span if span > 0 else 0.0
            M = np.eye(4)
            M[:3, :3] = _quat_to_matrix(_slerp(_quat(a[:3, :3]), _quat(b[:3, :3]), w))
            M[:3, 3] = (1 - w) * a[:3, 3] + w * b[:3, 3]
            return M
        if has_lo or has_hi:
            return self.poses[hi if has_hi else hi - 1].copy()
        for b in self.bad:
            if b[1] is None or abs(b[1] - t) < MATCH_WINDOW:
                raise self._bad_error(b, ms)
        return None


# ---- one frame ------------------------------------------------------------------------------

def parse_pincam(path):
    try:
        with open(path) as f:
            tok = f.read().split()
    except OSError as e:
        raise FrameError(f"{path}: cannot open intrinsics file ({e.strerror})")
    try:
        v = [float(t) for t in tok]
    except ValueError:
        raise FrameError(f"{path}: not a number in intrinsics")
    if len(v) != 6:
        raise FrameError(f"{path}: expected 6 numbers (width height fx fy cx cy), found {len(v)}")
    if not all(math.isfinite(x) for x in v):
        raise FrameError(f"{path}: NaN or infinite value in intrinsics")
    if v[0] < 1 or v[1] < 1 or v[0] != int(v[0]) or v[1] != int(v[1]):
        raise FrameError(f"{path}: width and height must be positive integers")
    if v[2] <= 0 or v[3] <= 0:
        raise FrameError(f"{path}: focal lengths must be positive")
    return v


def read_pincam(scene, ts, ms):
    for cand in (ts, format_ts_ms(ms - 1), format_ts_ms(ms + 1)):
        p = scene.frame_path("lowres_wide_intrinsics", cand, ".pincam")
        if os.path.isfile(p):
            return parse_pincam(p)
    raise FrameError(scene.frame_path("lowres_wide_intrinsics", ts, ".pincam")
                     + ": missing intrinsics (also tried ts-0.001 and ts+0.001)")


def read_image(path, what):
    if not os.path.isfile(path):
        raise FrameError(f"{path}: missing {what}")
    m = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if m is None:
        raise FrameError(f"{path}: cannot decode {what} (corrupt or not an image)")
    return m


def resize_rgb(rgb, w, h):
    if rgb.shape[1] == w and rgb.shape[0] == h:
        return rgb
    shrink = w <= rgb.shape[1] and h <= rgb.shape[0]
    return cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def resize_nearest(m, w, h):
    """Label-like maps: source pixel floor((x + 0.5)·src/dst) (PIL's rule, as src/io)."""
    if m.shape[1] == w and m.shape[0] == h:
        return m
    ys = np.minimum(m.shape[0] - 1, np.floor((np.arange(h) + 0.5) * m.shape[0] / h).astype(int))
    xs = np.minimum(m.shape[1] - 1, np.floor((np.arange(w) + 0.5) * m.shape[1] / w).astype(int))
    return m[ys][:, xs]


def read_rgb(path, w, h):
    bgr = read_image(path, "RGB image")
    if bgr.dtype != np.uint8 or bgr.ndim != 3 or bgr.shape[2] not in (3, 4):
        raise FrameError(f"{path}: wrong format for an RGB image, expected 8-bit 3-channel")
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGRA2RGB if bgr.shape[2] == 4 else cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(resize_rgb(rgb, w, h))


def read_depth(path, w, h):
    """16-bit PNG millimetres -> (h, w) float32 metres (0 = invalid)."""
    m = read_image(path, "depth image")
    if m.dtype != np.uint16 or m.ndim != 2:
        raise FrameError(f"{path}: wrong bit depth for a depth image, expected 16-bit "
                         "single-channel (millimetres)")
    return resize_nearest(m, w, h).astype(np.float32) / np.float32(1000.0)


def load_frame(scene, ts, ms, traj, w=256, h=192):
    """-> dict rgb (h,w,3) uint8, depth (h,w) float32 metres or None, K (4,) float32 fx fy cx cy
    scaled to w x h, pose (4,4) float64 camera->world or None, image_id."""
    rgb = read_rgb(scene.frame_path("lowres_wide", ts, ".png"), w, h)
    pw, ph, fx, fy, cx, cy = read_pincam(scene, ts, ms)
    sx, sy = w / pw, h / ph
    K = np.array([fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5], np.float32)
    dpath = scene.frame_path("lowres_depth", ts, ".png")
    depth = read_depth(dpath, w, h) if os.path.isfile(dpath) else None
    return {"image_id": f"{scene.video_id}_{ts}", "rgb": rgb, "depth": depth, "K": K,
            "pose": traj.lookup(ms)}


# ---- boxes ----------------------------------------------------------------------------------

def read_annotation(path):
    """-> [(label, centroid (3,), lengths (3,), axes (3,3) rows)]; missing/empty data = none."""
    if path is None:
        return []
    try:
        with open(path) as f:
            j = json.load(f)
    except (OSError, ValueError) as e:
        raise SceneError(f"{path}: malformed JSON: {e}")
    if not isinstance(j, dict):
        raise SceneError(f'{path}: expected a JSON object with a "data" list')
    data = j.get("data") or []
    if not isinstance(data, list):
        raise SceneError(f'{path}: "data" is not a list')
    boxes = []
    for i, b in enumerate(data):
        try:
            obb = b["segments"]["obbAligned"]
            c = np.array(obb["centroid"], np.float64).reshape(3)
            ln = np.array(obb["axesLengths"], np.float64).reshape(3)
            ax = np.array(obb["normalizedAxes"], np.float64).reshape(3, 3)
            label = normalize_label(str(b["label"]))
        except (KeyError, TypeError, ValueError) as e:
            raise SceneError(f"{path}: data[{i}]: not an obbAligned box ({e})")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(ln)) and np.all(np.isfinite(ax))):
            raise SceneError(f"{path}: data[{i}]: NaN or infinity")
        boxes.append((label, c, ln, ax))
    return boxes


def world_points_every_second_pixel(depth, K, pose):
    """lowres_depth back-projected at u, v = 0, 2, 4, ... (depth > 0) into world coordinates."""
    d = depth[0::2, 0::2].astype(np.float64)
    v, u = np.mgrid[0:depth.shape[0]:2, 0:depth.shape[1]:2].astype(np.float64)
    ok = d > 0
    z = d[ok]
    x = (u[ok] - K[2]) * z / K[0]
    y = (v[ok] - K[3]) * z / K[1]
    cam = np.stack([x, y, z], 1)
    return cam @ pose[:3, :3].T + pose[:3, 3]


def points_in_box(pts, centroid, lengths, axes):
    """Points inside (faces included) per box axis: |(p - c)·axis_i| <= length_i / 2."""
    local = (pts - centroid) @ axes.T
    return np.all(np.abs(local) <= lengths / 2, axis=1)


def frame_boxes(boxes, depth, K, pose, classes):
    """The per-frame box rule: known-class scene boxes holding > 20 back-projected points."""
    if depth is None or pose is None:
        return []
    pts = world_points_every_second_pixel(depth, K, pose)
    return [b for b in boxes if b[0] in classes
            and int(points_in_box(pts, b[1], b[2], b[3]).sum()) > BOX_MIN_POINTS]
