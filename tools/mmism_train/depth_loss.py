"""L_depth of docs/training.md §2: sparse-depth term + Monodepth2 photometric loss through the
ego-motion head (min over warped and unwarped neighbours = auto-mask) + edge-aware smoothness.

Ego-motion convention: head_egomotion(F_a, F_b) is T_{a->b} for a earlier than b (the C++
trajectory chaining reads it so). The warp of I_{t-1} needs T_{t->t-1} = inverse of
ego(F_{t-1}, F_t); that of I_{t+1} uses ego(F_t, F_{t+1}) directly (Monodepth2's `invert`)."""
import torch
import torch.nn.functional as F

from mmism_ref.head_depth import disp_to_depth
from .losses import photometric_loss, smooth_loss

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
    X' = T X, u' = fx x'/z' + cx. Bilinear, border padding, pixel centres at integers."""
    b, _, h, w = src.shape
    v, u = torch.meshgrid(torch.arange(h, dtype=depth.dtype, device=depth.device),
                          torch.arange(w, dtype=depth.dtype, device=depth.device), indexing="ij")
    fx, fy, cx, cy = (K[:, i].view(b, 1, 1) for i in range(4))
    d = depth[:, 0]
    X = torch.stack([(u - cx) / fx * d, (v - cy) / fy * d, d], 1).view(b, 3, -1)
    Y = T[:, :3, :3] @ X + T[:, :3, 3:]
    z = Y[:, 2].clamp_min(1e-3)
    pu = (fx.view(b, 1) * Y[:, 0] / z + cx.view(b, 1)).view(b, h, w)
    pv = (fy.view(b, 1) * Y[:, 1] / z + cy.view(b, 1)).view(b, h, w)
    grid = torch.stack([2 * pu / (w - 1) - 1, 2 * pv / (h - 1) - 1], 3)
    return F.grid_sample(src, grid, mode="bilinear", padding_mode="border", align_corners=True)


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
    have = nbr_valid.sum(1) > 0
    scales = sorted(disps)
    photo, smooth = [], []
    full_depth = None
    for s in scales:
        disp = F.interpolate(disps[s], size=(H, W), mode="bilinear", align_corners=False)
        depth = disp_to_depth(disp, cfg["min_depth"], cfg["max_depth"])
        if s == 0:
            full_depth = depth
        if have.any():
            errs = []
            for n in range(2):
                ok = (nbr_valid[:, n] > 0).view(-1, 1, 1, 1)
                warped = warp(nbr01[:, n], depth, K, T_nbr[:, n])
                for img in (warped, nbr01[:, n]):  # warped, then unwarped (auto-mask)
                    e = photometric_loss(img, rgb01)
                    errs.append(torch.where(ok, e, torch.full_like(e, NO_NEIGHBOUR)))
            best = torch.cat(errs, 1).min(1)[0]
            photo.append(best[have].mean())
        d = disps[s]
        norm = d / (d.mean(2, keepdim=True).mean(3, keepdim=True) + 1e-7)
        img = F.interpolate(rgb01, size=d.shape[-2:], mode="area")
        smooth.append(smooth_loss(norm, img) / (2 ** s))
    l_sparse = sparse_term(full_depth, sparse, dense)
    l_photo = torch.stack(photo).mean() if photo else l_sparse * 0
    l_smooth = torch.stack(smooth).mean()
    total = l_sparse + l_photo + SMOOTH_WEIGHT * l_smooth
    return total, {"depth_sparse": l_sparse, "depth_photo": l_photo, "depth_smooth": l_smooth}
