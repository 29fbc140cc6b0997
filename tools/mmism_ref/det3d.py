"""The 3D detection branch of the MMISM reference model (docs/model.md §8).

PRECISION AND SEMANTIC DECISIONS (a C++ port must do exactly this):
  Inputs: depth float32; K = float32(fx, fy, cx, cy); pose float64 camera->world (or None).
  §8.1 valid pixel: float32 d > float32(min_depth) and d < float32(max_depth) (NaN/inf invalid).
       Raster order (v outer, u inner). Back-projection in float64 from float32 d and K:
       x = ((u - cx) * d) / fx, y = ((v - cy) * d) / fy, z = d.
  §8.2 float64: w_i = ((R[i][0]*x + R[i][1]*y) + R[i][2]*z) + t[i]; f = R column 2;
       heading = atan2(f_y, f_x); zRot = pi/2 - heading; c = cos(zRot), s = sin(zRot);
       a = w_x - t_x, b = w_y - t_y; p_u = (c*a - s*b, s*a + c*b, w_z); then cast to float32.
       No pose: R = [[1,0,0],[0,0,1],[0,-1,0]], t = 0 (then zRot = 0).
  §8.3 point i (0 <= i < N) takes valid pixel (i*M)//N, integer arithmetic. M = 0 -> no boxes,
       only det.points (0 x (3+d)), det.boxes (0 x 9), det.world_boxes [] are returned.
  §8.4 colour = float32(rgb) / 255.0f - 0.5f (float32 ops); height: z64 = float64 of the float32 z
       of the N sampled points; p = numpy-1.24 linear percentile at q = 0.99 (percent):
       vi = (0.99/100) * (N-1), i0 = floor(vi), g = vi - i0, a = sorted[i0], b = sorted[min(i0+1,N-1)],
       p = a + (b-a)*g if g < 0.5 else b - (b-a)*(1-g); height = float32(z64 - p).
       `points` given instead: used as is (float32, must be finite, shape N x (3+d)).
  §8.5 point ops: see point_ops.py (float32, ((dx*dx + dy*dy) + dz*dz), no FMA). sa{k}_inds are
       indices into the previous level's points (sa1 into det.points). normalize_xyz divides by
       float32(radius). FP weights r = 1/(sqrt(d2) + 1e-8f), w = r/((r0+r1)+r2).
  §8.6 seeds (sa2 xyz, float32) -> float64: a = c*ux + s*uy, b = -s*ux + c*uy,
       w = (a + t_x, b + t_y, uz); q = w - t; p_c_j = (R[0][j]*q0 + R[1][j]*q1) + R[2][j]*q2;
       u = (fx*x)/z + cx, v = (fy*y)/z + cy; gx = (u+0.5)/4 - 0.5, gy = (v+0.5)/4 - 0.5;
       non-finite -> NaN becomes 0, +-inf clamps; clamp gx to [0, 63], gy to [0, 47];
       x0 = floor(gx), x1 = min(x0+1, 63), wx = gx - x0 (same for y); value (float64) =
       (1-wy)*((1-wx)*P[y0,x0] + wx*P[y0,x1]) + wy*((1-wx)*P[y1,x0] + wx*P[y1,x1]), cast to float32.
       Equals F.grid_sample(border, align_corners=False) to float rounding. fusion input =
       [fp2_features (256) || sem (150)]. Keys: fusion.conv.weight (256x406x1, no bias),
       fusion.bn.{weight,bias,running_mean,running_var}.
  §8.7 vote features / their L2 norm over channels (no epsilon).
  §8.9 decoding in float64 from the float32 scores s (P x 114), NH = 12, NS = NC = 17:
       objectness = e1/(e0+e1), e_k = exp(s_k - max(s0,s1)); centre = agg_xyz + s[2:5];
       hb = argmax s[5:5+NH] (first max), h = hb*(2pi/NH) + s[5+NH+hb]*(pi/NH),
       wrapped: h = fmod(h + pi, 2pi); if h <= 0: h += 2pi; h -= pi   -> (-pi, pi];
       sc = argmax s[5+2NH : 5+2NH+NS]; size = float64(float32 mean[sc]) * (1 + s[5+2NH+NS+3sc : +3]);
       class = argmax s[5+2NH+4NS :]. Points inside (float64 of det.points xyz): d = p - centre,
       lx = c*dx + s*dy, ly = c*dy - s*dx (c, s = cos h, sin h), lz = dz;
       |lx| <= size_x*0.5 and |ly| <= size_y*0.5 and |lz| <= size_z*0.5 (inclusive).
       Keep count >= det_min_points_in_box and objectness > float64(float32(det_objectness_threshold)).
       NMS: order by objectness desc, ties -> lower proposal index; greedy; only same class
       suppresses; bounds = min/max over the 8 corners x = cx + (c*lx - s*ly), y = cy + (s*lx + c*ly),
       z = cz + lz, (lx,ly,lz) = (+-size_x*0.5, +-size_y*0.5, +-size_z*0.5);
       inter = (ix*iy)*iz with i = max(0, min(hi) - max(lo)); vol = ((dx)*(dy))*(dz);
       IoU = inter / ((volA + volB) - inter); suppress IoU > float64(float32(det_nms_iou)).
       det.boxes = float32 K x 9 (centre, size, heading, class, objectness), keep order.
       World: centroid = upright->world of the float64 centre (as §8.6); axis rows
       a0 = (cos h, sin h, 0), a1 = (-sin h, cos h, 0), a2 = (0,0,1) rotated by
       (x, y, z) -> (c*x + s*y, -s*x + c*y, z) with c, s = cos zRot, sin zRot; lengths = size.
"""
import math

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from .pointnet2 import Pointnet2Backbone
from .proposal import ProposalModule
from .voting import VotingModule

FALLBACK_R_CW = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
SEG_H, SEG_W = 48, 64
NUM_SEG_CLASSES = 150
SEED_FEAT_DIM = 256

_DEFAULT_MEAN_SIZES = [
    [.505, .999, 1.014], [.687, .782, 1.695], [.362, .966, 1.357], [.572, .744, .160],
    [2.134, 1.549, .637], [.449, .498, .188], [.663, .619, .875], [.625, .412, .726],
    [.788, 1.689, .581], [.619, .633, .714], [.644, .584, .899], [.669, 1.489, 1.187],
    [.411, .613, .481], [.549, .498, .902], [.599, .962, .619], [.055, .907, .579],
    [1.003, 1.603, .814]]
_DEFAULT_CLASSES = ["cabinet", "refrigerator", "shelf", "stove", "bed", "sink", "washer",
                    "toilet", "bathtub", "oven", "dishwasher", "fireplace", "stool", "chair",
                    "table", "tv_monitor", "sofa"]


def _cfg(cfg, key, default):
    return cfg[key] if key in cfg else default


def point_feature_dim(cfg):
    return (3 if _cfg(cfg, "use_color", True) else 0) + (1 if _cfg(cfg, "use_height", True) else 0)


class SemanticFusion(nn.Module):
    """§8.6: Conv1d(256+150, 256, 1, bias=False) + BatchNorm1d(256) + ReLU over [seed ‖ sem]."""

    def __init__(self, seed_dim=SEED_FEAT_DIM, sem_dim=NUM_SEG_CLASSES):
        super().__init__()
        self.conv = nn.Conv1d(seed_dim + sem_dim, seed_dim, 1, bias=False)
        self.bn = nn.BatchNorm1d(seed_dim)

    def forward(self, seed_features, sem):  # (256, S), (150, S) -> (256, S)
        x = torch.cat([seed_features, sem], dim=0).unsqueeze(0)
        return F.relu(self.bn(self.conv(x)))[0]


def build_det3d_modules(cfg):
    """{"backbone_pc", "fusion" (only with semantic_fusion), "vgen", "pnet"} -> nn.Modules."""
    mean_sizes = np.asarray(_cfg(cfg, "det_mean_sizes", _DEFAULT_MEAN_SIZES), dtype=np.float32)
    classes = _cfg(cfg, "det_class_names", _DEFAULT_CLASSES)
    if mean_sizes.ndim != 2 or mean_sizes.shape[1] != 3:
        raise ValueError(f"config det_mean_sizes: expected K x 3, got shape {mean_sizes.shape}")
    mods = {"backbone_pc": Pointnet2Backbone(input_feature_dim=point_feature_dim(cfg))}
    if _cfg(cfg, "semantic_fusion", True):
        mods["fusion"] = SemanticFusion(SEED_FEAT_DIM, NUM_SEG_CLASSES)
    mods["vgen"] = VotingModule(vote_factor=1, seed_feature_dim=SEED_FEAT_DIM)
    mods["pnet"] = ProposalModule(num_class=len(classes),
                                  num_heading_bin=int(_cfg(cfg, "num_heading_bin", 12)),
                                  num_size_cluster=mean_sizes.shape[0], mean_size_arr=mean_sizes,
                                  num_proposal=int(_cfg(cfg, "num_proposal", 256)),
                                  sampling="vote_fps", seed_feat_dim=SEED_FEAT_DIM)
    return mods


@torch.no_grad()
def init_random_det3d(model, generator=None):
    """Hook called by init_random.init_random after the generic He/BN randomisation: damp the
    regression rows of the last convs so random-weight boxes stay object-sized (positive sizes,
    centres near their votes) while objectness and classes stay spread. Uses no randomness."""
    vgen = getattr(model, "vgen", None)
    if vgen is not None:
        vgen.conv3.weight[0:3].mul_(0.1)
        vgen.conv3.bias[0:3].mul_(0.1)
    pnet = getattr(model, "pnet", None)
    if pnet is not None:
        nh, ns = pnet.num_heading_bin, pnet.num_size_cluster
        o = 5 + 2 * nh
        for lo, hi in ((2, 5), (o + ns, o + 4 * ns)):  # centre offsets, size residuals
            pnet.conv3.weight[lo:hi].mul_(0.05)
            pnet.conv3.bias[lo:hi].mul_(0.05)
        # Vote features are L2-normalised (~1/16 per channel): rescale the aggregation's input
        # weights on them so proposals differ from each other instead of echoing biases.
        w0 = pnet.vote_aggregation.mlp_module.layer0.conv.weight
        w0[:, 3:].mul_(math.sqrt(w0.shape[1] - 3))
        # ReLU outputs share a large positive common mode; zero-mean rows of the last conv make
        # the scores follow per-proposal differences (varied classes, headings, objectness).
        for conv in (pnet.conv1, pnet.conv2, pnet.conv3):
            conv.weight.sub_(conv.weight.mean(dim=1, keepdim=True))


# ---------------------------------------------------------------------------------------------
# Geometry (float64 numpy)

class UprightFrame:
    """Camera -> world (pose) -> upright frame of §8.2, and the inverses."""

    def __init__(self, pose=None):
        if pose is None:
            self.R = FALLBACK_R_CW.copy()
            self.t = np.zeros(3)
        else:
            p = np.asarray(pose.detach().cpu().numpy() if isinstance(pose, torch.Tensor) else pose,
                           dtype=np.float64)
            if p.shape != (4, 4) or not np.all(np.isfinite(p)):
                raise ValueError(f"det3d pose: expected a finite 4x4 camera->world matrix, got {p.shape}")
            self.R = p[:3, :3].copy()
            self.t = p[:3, 3].copy()
        heading = math.atan2(self.R[1, 2], self.R[0, 2])
        self.z_rot = math.pi / 2 - heading
        self.c = math.cos(self.z_rot)
        self.s = math.sin(self.z_rot)

    def camera_to_upright(self, x, y, z):
        R, t = self.R, self.t
        w = [((R[i, 0] * x + R[i, 1] * y) + R[i, 2] * z) + t[i] for i in range(3)]
        a = w[0] - t[0]
        b = w[1] - t[1]
        return self.c * a - self.s * b, self.s * a + self.c * b, w[2]

    def upright_to_world(self, ux, uy, uz):
        a = self.c * ux + self.s * uy
        b = -self.s * ux + self.c * uy
        return a + self.t[0], b + self.t[1], uz

    def world_to_camera(self, wx, wy, wz):
        R, t = self.R, self.t
        q = (wx - t[0], wy - t[1], wz - t[2])
        return tuple((R[0, j] * q[0] + R[1, j] * q[1]) + R[2, j] * q[2] for j in range(3))

    def rotate_to_world(self, v):
        """A direction in the upright frame -> world."""
        return np.array([self.c * v[0] + self.s * v[1], -self.s * v[0] + self.c * v[1], v[2]])

    def rotate_to_upright(self, v):
        return np.array([self.c * v[0] - self.s * v[1], self.s * v[0] + self.c * v[1], v[2]])


def numpy_linear_percentile(values64, q):
    """numpy 1.24 np.percentile(values, q) with method 'linear', written out (see header)."""
    v = np.sort(np.asarray(values64, dtype=np.float64))
    n = v.shape[0]
    vi = (q / 100.0) * (n - 1)
    i0 = int(math.floor(vi))
    g = vi - i0
    a = v[i0]
    b = v[min(i0 + 1, n - 1)]
    diff = b - a
    return a + diff * g if g < 0.5 else b - diff * (1.0 - g)


def _as_numpy(x, dtype):
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    return np.asarray(x).astype(dtype, copy=False)


def make_points(depth, rgb_uint8, K, frame, cfg):
    """§8.1-8.4: (N, 3+d) float32 points in the upright frame (0 rows when nothing is valid)."""
    d = _as_numpy(depth, np.float32)
    if d.ndim == 4:
        d = d[0, 0]
    if d.ndim != 2:
        raise ValueError(f"det3d depth: expected (1,1,H,W) or (H,W), got {d.shape}")
    H, W = d.shape
    fx, fy, cx, cy = (float(v) for v in _as_numpy(K, np.float32).reshape(-1)[:4])
    use_color = _cfg(cfg, "use_color", True)
    use_height = _cfg(cfg, "use_height", True)
    dim = 3 + point_feature_dim(cfg)
    n = int(_cfg(cfg, "num_points", 20000))
    lo = np.float32(_cfg(cfg, "min_depth", 0.1))
    hi = np.float32(_cfg(cfg, "max_depth", 10.0))
    with np.errstate(invalid="ignore"):
        valid = (d > lo) & (d < hi)
    vv, uu = np.nonzero(valid)  # raster order
    m = vv.shape[0]
    if m == 0 or n <= 0:
        return np.zeros((0, dim), dtype=np.float32)
    pick = (np.arange(n, dtype=np.int64) * m) // n
    vv, uu = vv[pick], uu[pick]
    z = d[vv, uu].astype(np.float64)
    x = ((uu.astype(np.float64) - cx) * z) / fx
    y = ((vv.astype(np.float64) - cy) * z) / fy
    px, py, pz = frame.camera_to_upright(x, y, z)
    cols = [np.stack([px, py, pz], axis=1).astype(np.float32)]
    if use_color:
        rgb = _as_numpy(rgb_uint8, np.uint8)
        if rgb.shape != (H, W, 3):
            raise ValueError(f"det3d rgb: expected ({H},{W},3) uint8, got {rgb.shape}")
        cols.append(rgb[vv, uu].astype(np.float32) / np.float32(255.0) - np.float32(0.5))
    if use_height:
        z64 = cols[0][:, 2].astype(np.float64)
        p = numpy_linear_percentile(z64, 0.99)
        cols.append((z64 - p).astype(np.float32)[:, None])
    return np.ascontiguousarray(np.concatenate(cols, axis=1), dtype=np.float32)


def sample_semantics(seed_xyz, seg_prob, K, frame):
    """§8.6: (S, 3) upright seeds -> (150, S) float32 class probabilities (header for rules)."""
    p = _as_numpy(seg_prob, np.float32)
    if p.ndim == 4:
        p = p[0]
    if p.ndim != 3 or p.shape[1:] != (SEG_H, SEG_W):
        raise ValueError(f"det3d seg_prob: expected (1,C,{SEG_H},{SEG_W}), got {p.shape}")
    fx, fy, cx, cy = (float(v) for v in _as_numpy(K, np.float32).reshape(-1)[:4])
    s = _as_numpy(seed_xyz, np.float32).astype(np.float64)
    wx, wy, wz = frame.upright_to_world(s[:, 0], s[:, 1], s[:, 2])
    x, y, z = frame.world_to_camera(wx, wy, wz)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (fx * x) / z + cx
        v = (fy * y) / z + cy
    gx = (u + 0.5) / 4.0 - 0.5
    gy = (v + 0.5) / 4.0 - 0.5
    gx = np.clip(np.nan_to_num(gx, nan=0.0, posinf=SEG_W - 1, neginf=0.0), 0.0, SEG_W - 1)
    gy = np.clip(np.nan_to_num(gy, nan=0.0, posinf=SEG_H - 1, neginf=0.0), 0.0, SEG_H - 1)
    x0 = np.floor(gx).astype(np.int64)
    y0 = np.floor(gy).astype(np.int64)
    x1 = np.minimum(x0 + 1, SEG_W - 1)
    y1 = np.minimum(y0 + 1, SEG_H - 1)
    ax = gx - x0
    ay = gy - y0
    P = p.astype(np.float64)
    top = (1.0 - ax) * P[:, y0, x0] + ax * P[:, y0, x1]
    bot = (1.0 - ax) * P[:, y1, x0] + ax * P[:, y1, x1]
    return ((1.0 - ay) * top + ay * bot).astype(np.float32)


def decode_proposals(scores, agg_xyz, mean_sizes, num_heading_bin):
    """§8.9 decoding -> dict of float64/int arrays per proposal (header for rules)."""
    s = _as_numpy(scores, np.float32).astype(np.float64)
    nh, ns = num_heading_bin, mean_sizes.shape[0]
    mx = np.maximum(s[:, 0], s[:, 1])
    e0, e1 = np.exp(s[:, 0] - mx), np.exp(s[:, 1] - mx)
    obj = e1 / (e0 + e1)
    centre = _as_numpy(agg_xyz, np.float32).astype(np.float64) + s[:, 2:5]
    rows = np.arange(s.shape[0])
    hb = np.argmax(s[:, 5:5 + nh], axis=1)
    hres = s[rows, 5 + nh + hb]
    h = hb * (2.0 * math.pi / nh) + hres * (math.pi / nh)
    h = np.fmod(h + math.pi, 2.0 * math.pi)
    h = np.where(h <= 0.0, h + 2.0 * math.pi, h) - math.pi
    o = 5 + 2 * nh
    sc = np.argmax(s[:, o:o + ns], axis=1)
    res = np.stack([s[rows, o + ns + 3 * sc + k] for k in range(3)], axis=1)
    size = mean_sizes.astype(np.float32).astype(np.float64)[sc] * (1.0 + res)
    cls = np.argmax(s[:, o + 4 * ns:], axis=1)
    return {"objectness": obj, "centre": centre, "size": size, "heading": h, "class": cls}


def count_points_in_boxes(xyz64, centre, size, heading):
    """Inclusive oriented-box test in float64 -> (P,) counts."""
    counts = np.zeros(centre.shape[0], dtype=np.int64)
    for i in range(centre.shape[0]):
        c, s = math.cos(heading[i]), math.sin(heading[i])
        dx = xyz64[:, 0] - centre[i, 0]
        dy = xyz64[:, 1] - centre[i, 1]
        dz = xyz64[:, 2] - centre[i, 2]
        lx = c * dx + s * dy
        ly = c * dy - s * dx
        inside = ((np.abs(lx) <= size[i, 0] * 0.5) & (np.abs(ly) <= size[i, 1] * 0.5)
                  & (np.abs(dz) <= size[i, 2] * 0.5))
        counts[i] = int(np.count_nonzero(inside))
    return counts


def box_bounds(centre, size, heading):
    """Axis-aligned (lo, hi) of the 8 oriented corners, per box: (P, 3), (P, 3)."""
    lo = np.full((centre.shape[0], 3), np.inf)
    hi = np.full((centre.shape[0], 3), -np.inf)
    c, s = np.cos(heading), np.sin(heading)
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            for sz in (-1.0, 1.0):
                lx, ly, lz = sx * size[:, 0] * 0.5, sy * size[:, 1] * 0.5, sz * size[:, 2] * 0.5
                corner = np.stack([centre[:, 0] + (c * lx - s * ly),
                                   centre[:, 1] + (s * lx + c * ly),
                                   centre[:, 2] + lz], axis=1)
                lo = np.minimum(lo, corner)
                hi = np.maximum(hi, corner)
    return lo, hi


def aabb_iou(lo_a, hi_a, lo_b, hi_b):
    i = [max(0.0, min(hi_a[k], hi_b[k]) - max(lo_a[k], lo_b[k])) for k in range(3)]
    inter = (i[0] * i[1]) * i[2]
    va = ((hi_a[0] - lo_a[0]) * (hi_a[1] - lo_a[1])) * (hi_a[2] - lo_a[2])
    vb = ((hi_b[0] - lo_b[0]) * (hi_b[1] - lo_b[1])) * (hi_b[2] - lo_b[2])
    with np.errstate(divide="ignore", invalid="ignore"):
        return inter / ((va + vb) - inter)


def nms_same_class(candidates, obj, cls, lo, hi, iou_thr):
    """Greedy per-class NMS over candidate indices -> kept indices, highest objectness first."""
    cand = np.asarray(candidates, dtype=np.int64)
    order = cand[np.lexsort((cand, -obj[cand]))]  # objectness desc, ties -> lower index
    suppressed = np.zeros(order.shape[0], dtype=bool)
    keep = []
    for a in range(order.shape[0]):
        if suppressed[a]:
            continue
        i = order[a]
        keep.append(int(i))
        for b in range(a + 1, order.shape[0]):
            j = order[b]
            if not suppressed[b] and cls[j] == cls[i] and aabb_iou(lo[i], hi[i], lo[j], hi[j]) > iou_thr:
                suppressed[b] = True
    return keep


def box_to_world(centre, size, heading, frame):
    """Upright box -> ARKitScenes annotation fields (centroid, normalizedAxes rows, lengths)."""
    wc = frame.upright_to_world(centre[0], centre[1], centre[2])
    ch, sh = math.cos(heading), math.sin(heading)
    axes = [frame.rotate_to_world(a) for a in ((ch, sh, 0.0), (-sh, ch, 0.0), (0.0, 0.0, 1.0))]
    return ([float(v) for v in wc], [float(v) for a in axes for v in a], [float(v) for v in size])


def world_box_to_upright(centroid, normalized_axes, lengths, frame):
    """ARKitScenes box -> (centre (3,), size (3,), heading) in the upright frame. The box's
    vertical axis must be axis 2 (yaw-only boxes, as docs/data.md)."""
    w = np.asarray(centroid, dtype=np.float64) - np.array([frame.t[0], frame.t[1], 0.0])
    centre = frame.rotate_to_upright(w)
    ax0 = frame.rotate_to_upright(np.asarray(normalized_axes, dtype=np.float64).reshape(3, 3)[0])
    return centre, np.asarray(lengths, dtype=np.float64), math.atan2(ax0[1], ax0[0])


# ---------------------------------------------------------------------------------------------

def _empty_result(dim):
    return {"det.points": torch.zeros((0, dim), dtype=torch.float32),
            "det.boxes": torch.zeros((0, 9), dtype=torch.float32),
            "det.world_boxes": []}


@torch.no_grad()
def det3d_forward(mods, depth, rgb_uint8, K, pose, seg_prob, cfg, points=None):
    """The whole §8 branch. Returns `mmism dump` names -> batch-free tensors (xyz K x 3,
    features C x K, inds int32 K, pnet.scores P x 114, det.boxes K x 9) and det.world_boxes,
    plus debug extras pnet.aggregated_xyz, pnet.aggregated_inds, det.proposal_boxes (P x 9,
    all decoded proposals), det.proposal_counts (P points inside)."""
    frame = UprightFrame(pose)
    dim = 3 + point_feature_dim(cfg)
    if points is not None:
        pts = _as_numpy(points, np.float32)
        if pts.ndim != 2 or pts.shape[1] != dim:
            raise ValueError(f"det3d points: expected (N, {dim}) float32, got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("det3d points: non-finite values")
        pts = np.ascontiguousarray(pts)
    else:
        pts = make_points(depth, rgb_uint8, K, frame, cfg)
    if pts.shape[0] == 0:
        return _empty_result(dim)

    out = {"det.points": torch.from_numpy(pts.copy())}
    bb = mods["backbone_pc"](torch.from_numpy(pts))
    for k in (1, 2, 3, 4):
        out[f"backbone_pc.sa{k}_xyz"] = bb[f"sa{k}_xyz"]
        out[f"backbone_pc.sa{k}_inds"] = bb[f"sa{k}_inds"].to(torch.int32)
        out[f"backbone_pc.sa{k}_features"] = bb[f"sa{k}_features"]
    out["backbone_pc.fp2_features"] = bb["fp2_features"]
    seed_xyz, seed_feat = bb["seed_xyz"], bb["fp2_features"]

    if _cfg(cfg, "semantic_fusion", True):
        if seg_prob is None:
            raise ValueError("det3d: semantic_fusion is on but no seg_prob was given")
        if "fusion" not in mods:
            raise ValueError("det3d: semantic_fusion is on but the modules have no 'fusion'")
        sem = torch.from_numpy(sample_semantics(seed_xyz, seg_prob, K, frame))
        seed_feat = mods["fusion"](seed_feat, sem)
        out["fusion.features"] = seed_feat

    vote_xyz, vote_feat = mods["vgen"](seed_xyz, seed_feat)
    out["vgen.vote_xyz"], out["vgen.vote_features"] = vote_xyz, vote_feat
    agg_xyz, agg_inds, scores = mods["pnet"](vote_xyz, vote_feat)
    out["pnet.scores"] = scores
    out["pnet.aggregated_xyz"] = agg_xyz
    out["pnet.aggregated_inds"] = agg_inds.to(torch.int32)

    mean_sizes = np.asarray(_cfg(cfg, "det_mean_sizes", _DEFAULT_MEAN_SIZES), dtype=np.float32)
    classes = _cfg(cfg, "det_class_names", _DEFAULT_CLASSES)
    dec = decode_proposals(scores, agg_xyz, mean_sizes, int(_cfg(cfg, "num_heading_bin", 12)))
    counts = count_points_in_boxes(pts[:, 0:3].astype(np.float64), dec["centre"], dec["size"],
                                   dec["heading"])
    obj_thr = float(np.float32(_cfg(cfg, "det_objectness_threshold", 0.05)))
    iou_thr = float(np.float32(_cfg(cfg, "det_nms_iou", 0.25)))
    min_pts = int(_cfg(cfg, "det_min_points_in_box", 5))
    cand = np.nonzero((counts >= min_pts) & (dec["objectness"] > obj_thr))[0]
    lo, hi = box_bounds(dec["centre"], dec["size"], dec["heading"])
    keep = nms_same_class(cand, dec["objectness"], dec["class"], lo, hi, iou_thr)

    def rows(idx):
        idx = np.asarray(idx, dtype=np.int64)
        return np.concatenate([dec["centre"][idx], dec["size"][idx], dec["heading"][idx, None],
                               dec["class"][idx, None].astype(np.float64),
                               dec["objectness"][idx, None]], axis=1).astype(np.float32)

    out["det.proposal_boxes"] = torch.from_numpy(rows(np.arange(scores.shape[0])))
    out["det.proposal_counts"] = torch.from_numpy(counts.astype(np.int32))
    out["det.boxes"] = torch.from_numpy(rows(keep).reshape(-1, 9))
    world = []
    for i in keep:
        centroid, axes, lengths = box_to_world(dec["centre"][i], dec["size"][i], dec["heading"][i], frame)
        label = classes[int(dec["class"][i])] if int(dec["class"][i]) < len(classes) else str(int(dec["class"][i]))
        world.append({"centroid": centroid, "axesLengths": lengths, "normalizedAxes": axes,
                      "label": label, "score": float(dec["objectness"][i])})
    out["det.world_boxes"] = world
    return out
