"""L_depth of docs/training.md §2: sparse-depth term + Monodepth2 photometric loss through the
ego-motion head (min over warped and unwarped neighbours = auto-mask) + edge-aware smoothness.

Ego-motion convention: head_egomotion(F_a, F_b) is T_{a->b} for a earlier than b (the C++
trajectory chaining reads it so). The warp of I_{t-1} needs T_{t->t-1} = inverse of
ego(F_{t-1}, F_t); that of I_{t+1} uses ego(F_t, F_{t+1}) directly (Monodepth2's `invert`)."""
import torch
import torch.nn.functional as F

from mmism_ref.head_depth import disp_to_depth
from .losses import photometric_loss, smooth_loss
from .photometric import target_stats

SMOOTH_WEIGHT = 1e-3
NO_NEIGHBOUR = 1e4  # photometric error of a missing neighbour: never the minimum


def axisangle_to_matrix(vec6):
    """(B, 6) axis-angle + translation -> (B, 4, 4), differentiable (Rodrigues)."""
    aa, t = vec6[:, :3], vec6[:, 3:]
    angle = aa.norm(dim=1, keepdim=True).clamp_min(1e-7)
    k = aa / angle
    z = torch.zeros_like(angle[:, 0])
    K = torch.stack([z, -k[:, 2], k[:, 1], k[:, 2], z, -k[:, 0], -k[:, 1], k[:, 0], z], 1)
    K = K.view(-1, 3, 3)
    s, c = torch.sin(angle).view(-1, 1, 1), torch.cos(angle).view(-1, 1, 1)
    R = torch.eye(3, dtype=vec6.dtype, device=vec6.device).expand_as(K) + s * K + (1 - c) * (K @ K)
    M = torch.eye(4, dtype=vec6.dtype, device=vec6.device).repeat(vec6.shape[0], 1, 1)
    M[:, :3, :3] = R
    M[:, :3, 3] = t
    return M


def invert_rigid(M):
    R, t = M[:, :3, :3], M[:, :3, 3:]
    out = torch.eye(4, dtype=M.dtype, device=M.device).repeat(M.shape[0], 1, 1)
    out[:, :3, :3] = R.transpose(1, 2)
    out[:, :3, 3:] = -R.transpose(1, 2) @ t
    return out


def warp(src, depth, K, T):
    """Sample `src` (B,3,H,W) at the projections of frame t's pixels: X = d·K⁻¹[u v 1],
    X' = T X, u' = fx x'/z' + cx. Bilinear, border padding, pixel centres at integers.
    T X is written out per row: torch's bmm of (3,3) by (3,H·W) was 9 % of a 2D step."""
    b, _, h, w = src.shape
    v, u = torch.meshgrid(torch.arange(h, dtype=depth.dtype, device=depth.device),
                          torch.arange(w, dtype=depth.dtype, device=depth.device), indexing="ij")
    fx, fy, cx, cy = (K[:, i].view(b, 1, 1) for i in range(4))
    d = depth[:, 0]
    X = ((u - cx) / fx * d, (v - cy) / fy * d, d)
    T = T[:, :3].reshape(b, 3, 4, 1, 1)
    x, y, z = (T[:, i, 0] * X[0] + T[:, i, 1] * X[1] + T[:, i, 2] * X[2] + T[:, i, 3]
               for i in range(3))
    z = z.clamp_min(1e-3)
    pu = fx * x / z + cx
    pv = fy * y / z + cy
    grid = torch.stack([2 * pu / (w - 1) - 1, 2 * pv / (h - 1) - 1], 3)
    return F.grid_sample(src, grid, mode="bilinear", padding_mode="border", align_corners=True)


def photometric_term(depths, rgb01, nbr01, nbr_valid, K, T_nbr):
    """Per scale: the per-pixel minimum over the warped and the unwarped neighbours (auto-mask;
    a missing neighbour never wins), mean over the pixels of frames with a neighbour.
    depths (S,B,1,H,W). All S scales x 2 neighbours are warped in one batch; the unwarped
    errors and the target's SSIM statistics do not depend on the scale and are computed once."""
    S, B = depths.shape[:2]
    missing = (nbr_valid <= 0).t().reshape(2, B, 1, 1, 1)
    nbr = nbr01.transpose(0, 1)  # (2,B,3,H,W)
    stats = target_stats(rgb01)
    unwarped = photometric_loss(nbr, rgb01, stats).masked_fill(missing, NO_NEIGHBOUR)
    src = nbr.expand(S, 2, B, *nbr.shape[2:]).reshape(S * 2 * B, *nbr.shape[2:])
    dep = depths.unsqueeze(1).expand(S, 2, B, *depths.shape[2:]).reshape(S * 2 * B, *depths.shape[2:])
    Ks = K.expand(S * 2, *K.shape).reshape(S * 2 * B, 4)
    Ts = T_nbr.transpose(0, 1).expand(S, 2, B, 4, 4).reshape(S * 2 * B, 4, 4)
    warped = warp(src, dep, Ks, Ts).view(S, 2, B, *nbr.shape[2:])
    warped = photometric_loss(warped, rgb01, stats).masked_fill(missing, NO_NEIGHBOUR)
    # per scale, in the order warped t-1, unwarped t-1, warped t+1, unwarped t+1
    errs = torch.stack([warped[:, 0], unwarped[0].expand_as(warped[:, 0]),
                        warped[:, 1], unwarped[1].expand_as(warped[:, 1])], 2)  # (S,B,4,1,H,W)
    best = errs.min(2)[0][:, :, 0]
    have = nbr_valid.sum(1) > 0
    return [best[s][have].mean() for s in range(S)]


def sparse_term(depth, sparse, dense=None):
    """Mean (d̂ - d)² over valid input-grid cells (pixel (4r+2, 4c+2)), and over the valid
    lowres_depth pixels when `dense` = (depth (B,H,W), valid (B,H,W)) is given."""
    pred = depth[:, 0, 2::4, 2::4]
    valid = sparse[:, 1] > 0
    terms = [((pred - sparse[:, 0]) ** 2)[valid]]
    if dense is not None:
        d, ok = dense
        terms.append(((depth[:, 0] - d) ** 2)[ok])
    sq = torch.cat(terms)
    return sq.mean() if sq.numel() else depth.sum() * 0


def depth_loss(disps, rgb01, nbr01, nbr_valid, K, T_nbr, sparse, cfg, dense=None):
    """disps {scale: (B,1,h,w)}; rgb01 (B,3,H,W) in [0,1]; nbr01 (B,2,3,H,W) frames t-1, t+1;
    nbr_valid (B,2); T_nbr (B,2,4,4) camera t -> neighbour. -> (L_depth, parts dict)."""
    H, W = rgb01.shape[-2:]
    scales = sorted(disps)
    depths, smooth = [], []
    for s in scales:
        disp = F.interpolate(disps[s], size=(H, W), mode="bilinear", align_corners=False)
        depths.append(disp_to_depth(disp, cfg["min_depth"], cfg["max_depth"]))
        d = disps[s]
        norm = d / (d.mean(2, keepdim=True).mean(3, keepdim=True) + 1e-7)
        img = F.interpolate(rgb01, size=d.shape[-2:], mode="area")
        smooth.append(smooth_loss(norm, img) / (2 ** s))
    full_depth = depths[scales.index(0)]
    photo = []
    if (nbr_valid.sum(1) > 0).any():
        photo = photometric_term(torch.stack(depths), rgb01, nbr01, nbr_valid, K, T_nbr)
    l_sparse = sparse_term(full_depth, sparse, dense)
    l_photo = torch.stack(photo).mean() if photo else l_sparse * 0
    l_smooth = torch.stack(smooth).mean()
    total = l_sparse + l_photo + SMOOTH_WEIGHT * l_smooth
    return total, {"depth_sparse": l_sparse, "depth_photo": l_photo, "depth_smooth": l_smooth}
