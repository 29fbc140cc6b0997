"""The training losses of docs/training.md §2, each a re-implementation (never a copy) of the
published function whose semantics it keeps:

    centernet_focal_loss(pred, gt)          CenterNet  src/lib/models/losses.py  _neg_loss
    reg_l1_loss(output, mask, ind, target)  CenterNet  src/lib/models/losses.py  RegL1Loss
                                            (a (B, K, C) mask gives RegWeightedL1Loss)
    ssim(x, y)                              Monodepth2 layers.py  SSIM
    smooth_loss(disp, img)                  Monodepth2 layers.py  get_smooth_loss
    photometric_loss(pred, target)          Monodepth2 trainer.py compute_reprojection_loss
    votenet_loss(end_points, ...)           VoteNet    models/loss_helper.py  get_loss
    huber_loss, nn_distance                 VoteNet    utils/nn_distance.py
"""
import numpy as np
import torch
import torch.nn.functional as F

from .photometric import PhotometricError, ssim_parts, sum3, target_stats

# VoteNet loss_helper constants (docs/training.md §2).
FAR_THRESHOLD = 0.6
NEAR_THRESHOLD = 0.3
OBJECTNESS_CLS_WEIGHTS = (0.2, 0.8)


def centernet_focal_loss(pred, gt):
    """CenterNet's penalty-reduced focal loss (`_neg_loss`, alpha 2, beta 4). `pred` is already a
    sigmoid clamped to [1e-4, 1 - 1e-4], `gt` the Gaussian heat map (1 at object centres).
    Summed over all elements and divided by the number of positives (gt == 1); with none, the
    negative term alone."""
    pos = gt.eq(1).float()
    neg = gt.lt(1).float()
    pos_loss = (torch.log(pred) * (1 - pred) ** 2 * pos).sum()
    neg_loss = (torch.log(1 - pred) * pred ** 2 * (1 - gt) ** 4 * neg).sum()
    num_pos = pos.sum()
    if num_pos == 0:
        return -neg_loss
    return -(pos_loss + neg_loss) / num_pos


def transpose_and_gather(feat, ind):
    """CenterNet `_transpose_and_gather_feat`: (B, C, H, W), (B, K) flat indices -> (B, K, C)."""
    b, c = feat.shape[:2]
    flat = feat.reshape(b, c, -1).permute(0, 2, 1)
    return flat.gather(1, ind.long().unsqueeze(2).expand(-1, -1, c))


def reg_l1_loss(output, mask, ind, target):
    """CenterNet `RegL1Loss`: L1 between the head output gathered at `ind` (B, K) and `target`
    (B, K, C), over the entries `mask` selects, divided by (number of selected values + 1e-4).
    mask (B, K) applies to every channel (RegL1Loss); (B, K, C) per channel (RegWeightedL1Loss,
    CenterNet's loss for `hps` with its per-joint mask)."""
    pred = transpose_and_gather(output, ind)
    m = mask.float()
    if m.dim() == 2:
        m = m.unsqueeze(2).expand_as(pred)
    loss = F.l1_loss(pred * m, target * m, reduction="sum")
    return loss / (m.sum() + 1e-4)


def box3(x):
    """3x3 mean over the last two dims without padding (= F.avg_pool2d(x, 3, 1)), as two
    separable 3-tap sums of slices: torch's CPU avg_pool2d took 60% of a depth training step."""
    return sum3(x) / 9


def ssim(x, y):
    """Monodepth2 `SSIM`: per-pixel (1 - SSIM) / 2 on 3x3 windows (mean pooling of a 1-pixel
    reflection-padded image), C1 = 0.01², C2 = 0.03², clamped to [0, 1]. Same shape as x."""
    _, _, a1, a2, b1, b2 = ssim_parts(x, *target_stats(y))
    return torch.clamp((1 - (a1 * a2) / (b1 * b2)) / 2, 0, 1)


def photometric_loss(pred, target, stats=None):
    """Monodepth2 `compute_reprojection_loss`: per pixel 0.85·ssim + 0.15·|pred - target|, each
    averaged over channels. pred (..., B, C, H, W) against target (B, C, H, W) -> (..., B, 1,
    H, W); stats = photometric.target_stats(target) when known (one target, many images).
    Gradients reach pred only (photometric.PhotometricError, chunked, hand-derived backward)."""
    if target.requires_grad:
        raise ValueError("photometric_loss: the target images cannot take gradients")
    return PhotometricError.apply(pred, target, *(stats or target_stats(target)))


def smooth_loss(disp, img):
    """Monodepth2 `get_smooth_loss`: mean |∂x disp|·exp(-mean_c |∂x img|) + the same along y.
    The caller normalises disp by its mean first and divides by 2^scale (as Monodepth2)."""
    gdx = (disp[:, :, :, :-1] - disp[:, :, :, 1:]).abs()
    gdy = (disp[:, :, :-1, :] - disp[:, :, 1:, :]).abs()
    gix = (img[:, :, :, :-1] - img[:, :, :, 1:]).abs().mean(1, keepdim=True)
    giy = (img[:, :, :-1, :] - img[:, :, 1:, :]).abs().mean(1, keepdim=True)
    return (gdx * torch.exp(-gix)).mean() + (gdy * torch.exp(-giy)).mean()


def huber_loss(error, delta=1.0):
    """VoteNet `huber_loss`: 0.5·x² for |x| <= delta, delta·(|x| - 0.5·delta) beyond."""
    a = error.abs()
    quadratic = torch.clamp(a, max=delta)
    return 0.5 * quadratic ** 2 + delta * (a - quadratic)


def nn_distance(pc1, pc2, l1=False):
    """VoteNet `nn_distance`: pc1 (B, N, 3), pc2 (B, M, 3) -> dist1 (B, N), idx1, dist2 (B, M),
    idx2: distance of each point to its nearest neighbour in the other set — squared L2, or
    the L1 sum over xyz with l1=True."""
    diff = pc1.unsqueeze(2) - pc2.unsqueeze(1)  # (B, N, M, 3)
    d = diff.abs().sum(-1) if l1 else (diff ** 2).sum(-1)
    dist1, idx1 = d.min(dim=2)
    dist2, idx2 = d.min(dim=1)
    return dist1, idx1, dist2, idx2


def _masked_mean(values, mask):
    return (values * mask).sum() / (mask.sum() + 1e-6)


def vote_loss(end_points):
    """VoteNet `compute_vote_loss`: for seeds on objects, L1 distance of the vote to the nearest
    of the seed's GT votes (vote_label holds G = C/3 of them per point)."""
    seed_xyz = end_points["seed_xyz"]
    b, s = seed_xyz.shape[:2]
    inds = end_points["seed_inds"].long()
    g = end_points["vote_label"].shape[2] // 3
    mask = end_points["vote_label_mask"].gather(1, inds).float()
    gt = end_points["vote_label"].gather(1, inds.unsqueeze(2).expand(-1, -1, 3 * g))
    gt = gt + seed_xyz.repeat(1, 1, g)
    votes = end_points["vote_xyz"].reshape(b * s, -1, 3)
    _, _, dist2, _ = nn_distance(votes, gt.reshape(b * s, g, 3), l1=True)
    return _masked_mean(dist2.min(dim=1)[0].reshape(b, s), mask)


def objectness_loss(end_points):
    """VoteNet `compute_objectness_loss` -> (loss, label, mask, object_assignment): proposals
    within 0.3 m of a GT centre are positive, beyond 0.6 m negative, in between ignored;
    cross-entropy with class weights (0.2, 0.8)."""
    agg = end_points["aggregated_vote_xyz"]
    dist1, ind1, _, _ = nn_distance(agg, end_points["center_label"][:, :, 0:3])
    d = torch.sqrt(dist1 + 1e-6)
    label = (d < NEAR_THRESHOLD).long()
    mask = ((d < NEAR_THRESHOLD) | (d > FAR_THRESHOLD)).float()
    w = torch.tensor(OBJECTNESS_CLS_WEIGHTS, dtype=agg.dtype, device=agg.device)
    ce = F.cross_entropy(end_points["objectness_scores"].transpose(2, 1), label, weight=w,
                         reduction="none")
    return _masked_mean(ce, mask), label, mask, ind1


def box_and_sem_cls_loss(end_points, num_heading_bin, num_size_cluster, num_class, mean_size_arr):
    """VoteNet `compute_box_and_sem_cls_loss` -> (center, heading_cls, heading_reg, size_cls,
    size_reg, sem_cls) losses; every term but the centre chamfer is over positive proposals,
    against the GT box each proposal was assigned to (object_assignment)."""
    assign = end_points["object_assignment"]
    pos = end_points["objectness_label"].float()
    dist1, _, dist2, _ = nn_distance(end_points["center"], end_points["center_label"][:, :, 0:3])
    box_mask = end_points["box_label_mask"].float()
    center = _masked_mean(dist1, pos) + _masked_mean(dist2, box_mask)

    def assigned(key):
        return end_points[key].gather(1, assign)

    def ce(scores, label):
        return _masked_mean(F.cross_entropy(scores.transpose(2, 1), label, reduction="none"), pos)

    h_cls = assigned("heading_class_label").long()
    heading_cls = ce(end_points["heading_scores"], h_cls)
    h_res = assigned("heading_residual_label") / (np.pi / num_heading_bin)
    h_hot = F.one_hot(h_cls, num_heading_bin).to(pos.dtype)
    h_pred = (end_points["heading_residuals_normalized"] * h_hot).sum(-1)
    heading_reg = _masked_mean(huber_loss(h_pred - h_res, 1.0), pos)

    s_cls = assigned("size_class_label").long()
    size_cls = ce(end_points["size_scores"], s_cls)
    s_res = end_points["size_residual_label"].gather(1, assign.unsqueeze(-1).expand(-1, -1, 3))
    s_hot = F.one_hot(s_cls, num_size_cluster).to(pos.dtype).unsqueeze(-1)  # (B, K, NS, 1)
    s_pred = (end_points["size_residuals_normalized"] * s_hot).sum(2)
    mean = torch.as_tensor(np.asarray(mean_size_arr, np.float32), device=pos.device)
    s_mean = (s_hot * mean.view(1, 1, num_size_cluster, 3)).sum(2)
    size_reg = _masked_mean(huber_loss(s_pred - s_res / s_mean, 1.0).mean(-1), pos)

    if end_points["sem_cls_scores"].shape[-1] != num_class:
        raise ValueError(f"votenet_loss: sem_cls_scores has {end_points['sem_cls_scores'].shape[-1]} "
                         f"classes, expected {num_class}")
    sem_cls = ce(end_points["sem_cls_scores"], assigned("sem_cls_label").long())
    return center, heading_cls, heading_reg, size_cls, size_reg, sem_cls


def votenet_loss(end_points, num_heading_bin, num_size_cluster, num_class, mean_size_arr):
    """VoteNet `get_loss` -> (loss, end_points): vote + 0.5·objectness + box + 0.1·sem_cls, ×10,
    box = center + 0.1·heading_cls + heading_reg + 0.1·size_cls + size_reg. Adds VoteNet's keys
    vote_loss, objectness_loss/_label/_mask, object_assignment, pos_ratio, neg_ratio,
    center_loss, heading_cls_loss, heading_reg_loss, size_cls_loss, size_reg_loss,
    sem_cls_loss, box_loss, loss, obj_acc to end_points."""
    ep = end_points
    ep["vote_loss"] = vote_loss(ep)
    obj, label, mask, assign = objectness_loss(ep)
    ep["objectness_loss"], ep["objectness_label"] = obj, label
    ep["objectness_mask"], ep["object_assignment"] = mask, assign
    total = float(label.numel())
    ep["pos_ratio"] = label.float().sum() / total
    ep["neg_ratio"] = mask.sum() / total - ep["pos_ratio"]
    terms = box_and_sem_cls_loss(ep, num_heading_bin, num_size_cluster, num_class, mean_size_arr)
    names = ("center_loss", "heading_cls_loss", "heading_reg_loss", "size_cls_loss",
             "size_reg_loss", "sem_cls_loss")
    for n, v in zip(names, terms):
        ep[n] = v
    center, h_cls, h_reg, s_cls, s_reg, sem = terms
    ep["box_loss"] = center + 0.1 * h_cls + h_reg + 0.1 * s_cls + s_reg
    loss = (ep["vote_loss"] + 0.5 * obj + ep["box_loss"] + 0.1 * sem) * 10
    ep["loss"] = loss
    pred = ep["objectness_scores"].argmax(2)
    ep["obj_acc"] = _masked_mean((pred == label).float(), mask)
    return loss, ep
