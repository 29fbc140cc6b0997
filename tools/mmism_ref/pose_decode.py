"""CenterNet multi_pose_decode (xingyizhou/CenterNet src/lib/models/decode.py), batch 1,
single class, with the tie order fixed: top-K is a stable descending sort, so equal scores
come out lower flat index first (torch.topk leaves the tie order unspecified)."""
import torch
import torch.nn.functional as F


def nms_heat(heat, kernel=3):
    """Keep only 3x3 local maxima (plateaus keep every tied cell); others become 0."""
    hmax = F.max_pool2d(heat, kernel, stride=1, padding=(kernel - 1) // 2)
    return heat * (hmax == heat).float()


def topk_stable(values, k):
    """values (..., N) -> (scores, indices) of the k largest, ties -> lower index first."""
    order = torch.sort(values, dim=-1, descending=True, stable=True).indices[..., :k]
    return values.gather(-1, order), order


def multi_pose_decode(hm, wh, hps, reg=None, hm_hp=None, hp_offset=None, K=100,
                      joint_threshold=0.1, snap_ratio=0.3, output_stride=4, apply_sigmoid=True):
    """Raw head outputs (1, C, H, W) -> (detections (K, 40), joint_scores (K, J)).

    detections row: x1, y1, x2, y2, score, J x (x, y), class — box and joints multiplied by
    output_stride (input pixels). joint_scores: the hm_hp peak score of joints snapped to a
    peak, 0 for joints left at the regressed position (our addition for keypoint scores).
    apply_sigmoid: CenterNet's detector applies sigmoid to hm and hm_hp before decoding."""
    assert hm.dim() == 4 and hm.shape[0] == 1 and hm.shape[1] == 1, "batch 1, single class"
    _, _, height, width = hm.shape
    hw = height * width
    num_joints = hps.shape[1] // 2
    K = min(K, hw)
    heat = torch.sigmoid(hm) if apply_sigmoid else hm
    heat = nms_heat(heat).reshape(hw)
    scores, inds = topk_stable(heat, K)
    ys = torch.div(inds, width, rounding_mode="floor").float()
    xs = (inds % width).float()

    kps = hps.reshape(2 * num_joints, hw)[:, inds].t().contiguous()  # K x 2J
    kps[:, 0::2] += xs[:, None]
    kps[:, 1::2] += ys[:, None]
    if reg is not None:
        r = reg.reshape(2, hw)[:, inds]
        cx = xs + r[0]
        cy = ys + r[1]
    else:
        cx = xs + 0.5
        cy = ys + 0.5
    w = wh.reshape(2, hw)[:, inds]
    bboxes = torch.stack([cx - w[0] / 2, cy - w[1] / 2, cx + w[0] / 2, cy + w[1] / 2], dim=1)
    joint_scores = torch.zeros(K, num_joints)

    if hm_hp is not None:
        heat_hp = torch.sigmoid(hm_hp) if apply_sigmoid else hm_hp
        heat_hp = nms_heat(heat_hp).reshape(num_joints, hw)
        hm_score, hm_inds = topk_stable(heat_hp, K)  # J x K
        hm_ys = torch.div(hm_inds, width, rounding_mode="floor").float()
        hm_xs = (hm_inds % width).float()
        if hp_offset is not None:
            off = hp_offset.reshape(2, hw)
            hm_xs = hm_xs + off[0][hm_inds]
            hm_ys = hm_ys + off[1][hm_inds]
        else:
            hm_xs = hm_xs + 0.5
            hm_ys = hm_ys + 0.5
        ok = hm_score > joint_threshold
        hm_score = torch.where(ok, hm_score, torch.full_like(hm_score, -1.0))
        hm_xs = torch.where(ok, hm_xs, torch.full_like(hm_xs, -10000.0))
        hm_ys = torch.where(ok, hm_ys, torch.full_like(hm_ys, -10000.0))

        reg_kps = kps.reshape(K, num_joints, 2).permute(1, 0, 2)  # J x K x 2
        hm_kps = torch.stack([hm_xs, hm_ys], dim=-1)  # J x K(peaks) x 2
        diff = reg_kps[:, :, None, :] - hm_kps[:, None, :, :]  # J x K x K x 2
        dist = (diff ** 2).sum(dim=3) ** 0.5
        min_dist, min_ind = dist.min(dim=2)  # J x K, first minimum on ties
        sel_score = hm_score.gather(1, min_ind)
        sel_x = hm_xs.gather(1, min_ind)
        sel_y = hm_ys.gather(1, min_ind)
        l, t, r_, b = (bboxes[:, i][None, :] for i in range(4))
        keep_regressed = (sel_x < l) | (sel_x > r_) | (sel_y < t) | (sel_y > b) | \
            (sel_score < joint_threshold) | (min_dist > torch.max(b - t, r_ - l) * snap_ratio)
        new_x = torch.where(keep_regressed, reg_kps[..., 0], sel_x)
        new_y = torch.where(keep_regressed, reg_kps[..., 1], sel_y)
        kps = torch.stack([new_x, new_y], dim=-1).permute(1, 0, 2).reshape(K, 2 * num_joints)
        joint_scores = torch.where(keep_regressed, torch.zeros_like(sel_score), sel_score).t()

    s = float(output_stride)
    clses = torch.zeros(K, 1)
    det = torch.cat([bboxes * s, scores[:, None], kps * s, clses], dim=1)
    return det, joint_scores.contiguous()
