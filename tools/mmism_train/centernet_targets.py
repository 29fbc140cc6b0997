"""CenterNet multi_pose training targets (src/lib/datasets/sample/multi_pose.py semantics,
re-implemented): Gaussian heat maps with `gaussian_radius` (min_overlap 0.7) and
`draw_umich_gaussian`, box size / centre offset / joint offsets at output stride 4."""
import math

import numpy as np

MAX_OBJS = 32  # CenterNet multi_pose


def gaussian_radius(det_size, min_overlap=0.7):
    """CenterNet's radius (kept as published, including its (b + sqrt) / 2 form)."""
    height, width = det_size
    b1 = height + width
    c1 = width * height * (1 - min_overlap) / (1 + min_overlap)
    r1 = (b1 + math.sqrt(b1 ** 2 - 4 * c1)) / 2
    b2 = 2 * (height + width)
    c2 = (1 - min_overlap) * width * height
    r2 = (b2 + math.sqrt(b2 ** 2 - 16 * c2)) / 2
    a3 = 4 * min_overlap
    b3 = -2 * min_overlap * (height + width)
    c3 = (min_overlap - 1) * width * height
    r3 = (b3 + math.sqrt(b3 ** 2 - 4 * a3 * c3)) / 2
    return min(r1, r2, r3)


def gaussian_2d(diameter, sigma):
    m = (diameter - 1) / 2.0
    y, x = np.ogrid[-m:m + 1, -m:m + 1]
    h = np.exp(-(x * x + y * y) / (2 * sigma * sigma))
    h[h < np.finfo(h.dtype).eps * h.max()] = 0
    return h


def draw_gaussian(heatmap, center, radius):
    """draw_umich_gaussian: element-wise max of the map and a Gaussian (sigma = diameter / 6)."""
    d = 2 * radius + 1
    g = gaussian_2d(d, sigma=d / 6)
    x, y = int(center[0]), int(center[1])
    h, w = heatmap.shape
    left, right = min(x, radius), min(w - x, radius + 1)
    top, bottom = min(y, radius), min(h - y, radius + 1)
    if right <= -left or bottom <= -top:
        return heatmap
    region = heatmap[y - top:y + bottom, x - left:x + right]
    patch = g[radius - top:radius + bottom, radius - left:radius + right]
    np.maximum(region, patch, out=region)
    return heatmap


def multi_pose_targets(people, out_h=48, out_w=64, num_joints=17):
    """people: [(bbox x1 y1 x2 y2, keypoints (J, 3) x y v)] in input pixels (stride 4 applied
    here). -> dict of float32/int64 arrays: hm (1,h,w), hm_hp (J,h,w), wh/reg (M,2), ind,
    reg_mask (M,), hps (M,2J), hps_mask (M,2J), hp_offset (M*J,2), hp_ind, hp_mask (M*J,)."""
    J, M = num_joints, MAX_OBJS
    t = {"hm": np.zeros((1, out_h, out_w), np.float32),
         "hm_hp": np.zeros((J, out_h, out_w), np.float32),
         "wh": np.zeros((M, 2), np.float32), "reg": np.zeros((M, 2), np.float32),
         "ind": np.zeros(M, np.int64), "reg_mask": np.zeros(M, np.float32),
         "hps": np.zeros((M, 2 * J), np.float32), "hps_mask": np.zeros((M, 2 * J), np.float32),
         "hp_offset": np.zeros((M * J, 2), np.float32), "hp_ind": np.zeros(M * J, np.int64),
         "hp_mask": np.zeros(M * J, np.float32)}
    for k, (bbox, kps) in enumerate(people[:M]):
        b = np.asarray(bbox, np.float64) / 4.0
        b[[0, 2]] = np.clip(b[[0, 2]], 0, out_w - 1)
        b[[1, 3]] = np.clip(b[[1, 3]], 0, out_h - 1)
        h, w = b[3] - b[1], b[2] - b[0]
        if h <= 0 or w <= 0:
            continue
        radius = max(0, int(gaussian_radius((math.ceil(h), math.ceil(w)))))
        ct = np.array([(b[0] + b[2]) / 2, (b[1] + b[3]) / 2])
        ci = ct.astype(np.int64)
        t["wh"][k] = (w, h)
        t["ind"][k] = ci[1] * out_w + ci[0]
        t["reg"][k] = ct - ci
        t["reg_mask"][k] = 1
        pts = np.asarray(kps, np.float64).reshape(J, 3)
        if pts[:, 2].sum() == 0:  # a person without labelled joints: centre only, no regression
            t["hm"][0, ci[1], ci[0]] = 0.9999
            t["reg_mask"][k] = 0
        for j in range(J):
            if pts[j, 2] <= 0:
                continue
            p = pts[j, :2] / 4.0
            if not (0 <= p[0] < out_w and 0 <= p[1] < out_h):
                continue
            pi = p.astype(np.int64)
            t["hps"][k, 2 * j:2 * j + 2] = p - ci
            t["hps_mask"][k, 2 * j:2 * j + 2] = 1
            t["hp_offset"][k * J + j] = p - pi
            t["hp_ind"][k * J + j] = pi[1] * out_w + pi[0]
            t["hp_mask"][k * J + j] = 1
            draw_gaussian(t["hm_hp"][j], pi, radius)
        draw_gaussian(t["hm"][0], ci, radius)
    return t
