"""Frame preprocessing (docs/model.md §0): RGB normalisation and the 4x sub-sampled LiDAR grid."""
import numpy as np
import torch


def normalize_rgb(rgb_uint8, cfg):
    """(H, W, 3) uint8 -> (1, 3, H, W) float32: (x/255 - mean) / std, all in float32."""
    a = np.asarray(rgb_uint8)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"rgb must be an (H, W, 3) uint8 array, got {a.dtype} {a.shape}")
    x = torch.from_numpy(np.ascontiguousarray(a)).permute(2, 0, 1).float().unsqueeze(0) / 255.0
    mean = torch.tensor(cfg["rgb_mean"], dtype=torch.float32).view(1, 3, 1, 1)
    std = torch.tensor(cfg["rgb_std"], dtype=torch.float32).view(1, 3, 1, 1)
    return (x - mean) / std


def sparse_from_depth(depth_m, cfg, stride=4):
    """(H, W) metres -> (1, 2, H/4, W/4): sparse[0][r][c] = D[4r+2][4c+2]; 0, NaN, negative and
    > max_depth are missing (depth 0, validity 0)."""
    H, W = cfg["input_height"], cfg["input_width"]
    h, w = H // stride, W // stride
    out = torch.zeros(1, 2, h, w, dtype=torch.float32)
    if depth_m is None:
        return out
    d = np.asarray(depth_m, dtype=np.float32)
    if d.shape != (H, W):
        raise ValueError(f"depth must be ({H}, {W}), got {d.shape}")
    s = d[stride // 2::stride, stride // 2::stride][:h, :w].copy()
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(s) & (s > 0) & (s <= np.float32(cfg["max_depth"]))
    s[~valid] = 0
    out[0, 0] = torch.from_numpy(s)
    out[0, 1] = torch.from_numpy(valid.astype(np.float32))
    return out


def preprocess(rgb_uint8, depth_m, cfg):
    """-> (rgb (1,3,H,W) normalised, sparse (1,2,H/4,W/4)). Size must be the model input size."""
    H, W = cfg["input_height"], cfg["input_width"]
    a = np.asarray(rgb_uint8)
    if a.shape != (H, W, 3):
        raise ValueError(f"rgb must be ({H}, {W}, 3), got {a.shape}")
    return normalize_rgb(a, cfg), sparse_from_depth(depth_m, cfg)
