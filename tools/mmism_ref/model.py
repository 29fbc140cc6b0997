"""The reference model MMISM (docs/model.md): attribute names are the state_dict prefixes."""
import copy

import torch
import torch.nn as nn

from .backbone_rgb import make_backbone_rgb, rgb_features
from .backbone_spd import SparseDepthBackbone
from .config import ALL_TASKS, DEFAULT_CONFIG, needed_parts
from .det3d_loader import load_det3d
from .head_depth import DepthDecoder, disp_to_depth
from .head_egomotion import EgoMotionHead
from .head_pose import PoseHead
from .head_seg import SegHead, logits_to_labels
from .neck import BiFPN
from .pose_decode import multi_pose_decode

DET3D_PARTS = ("backbone_pc", "fusion", "vgen", "pnet")


def merged_config(config):
    cfg = copy.deepcopy(DEFAULT_CONFIG)
    cfg.update(copy.deepcopy(config or {}))
    return cfg


class MMISM(nn.Module):
    """Builds the parts of every task in config["tasks"] (default: all five).
    "det" is built only when tools/mmism_ref/det3d.py exists (`self.has_det3d`)."""

    def __init__(self, config=None):
        super().__init__()
        self.cfg = merged_config(config)
        tasks = list(self.cfg["tasks"])
        for t in tasks:
            if t not in ALL_TASKS:
                raise ValueError(f"unknown task {t!r} (known: {', '.join(ALL_TASKS)})")
        self._det3d = load_det3d() if "det" in tasks else None
        if "det" in tasks and self._det3d is None:
            tasks.remove("det")  # 3D branch not available (det3d.py absent)
        self.tasks = tuple(tasks)
        parts = set(needed_parts(self.tasks, self.cfg))
        if "backbone_rgb" in parts:
            self.backbone_rgb = make_backbone_rgb()
        if "backbone_spd" in parts:
            self.backbone_spd = SparseDepthBackbone()
        if "neck" in parts:
            self.neck = BiFPN()
        if "head_depth" in parts:
            self.head_depth = DepthDecoder()
        if "head_seg" in parts:
            self.head_seg = SegHead(num_classes=len(self.cfg["seg_class_names"]))
        if "head_pose" in parts:
            self.head_pose = PoseHead(num_joints=self.cfg["pose_num_joints"])
        if "head_egomotion" in parts:
            self.head_egomotion = EgoMotionHead()
        if "det" in self.tasks:
            mods = self._det3d.build_det3d_modules(self.cfg)
            for name in DET3D_PARTS:
                if name in mods:
                    setattr(self, name, mods[name])

    @property
    def has_det3d(self):
        return "det" in self.tasks

    def det3d_modules(self):
        return {n: getattr(self, n) for n in DET3D_PARTS if hasattr(self, n)}

    def egomotion(self, f_prev, f_cur):
        """(B, 6) axis-angle + translation of T_{prev -> current} (§5: F_t = prev, F_{t+1} = cur)."""
        return self.head_egomotion(f_prev, f_cur)

    def forward(self, rgb, sparse, tasks=("depth", "seg", "pose"), K=None, pose=None,
                rgb_uint8=None, prev_features=None, points=None, depth_scales=None, decode=True):
        """rgb (B,3,H,W) normalised, sparse (B,2,H/4,W/4). Returns {dump name: tensor}, computing
        only what `tasks` need. depth_scales: disparity scales to compute (default (0,1,2,3) in
        train mode, (0,) in eval mode). det needs K (fx,fy,cx,cy), optional pose (4x4 cam->world).
        decode=False leaves out the outputs no loss reads (head_seg.labels, head_pose.detections
        and .joint_scores): the trainer's full-size label arg-max cost 12 % of a 2D step."""
        tasks = tuple(tasks)
        missing = [t for t in tasks if t not in self.tasks]
        if missing:
            raise ValueError(f"tasks {missing} not in this model (has {list(self.tasks)})")
        cfg = self.cfg
        fusion = "det" in tasks and cfg["semantic_fusion"]
        want_depth = "depth" in tasks or "det" in tasks
        want_spd = want_depth or "ego" in tasks
        want_neck = "seg" in tasks or "pose" in tasks or fusion
        want_seg = "seg" in tasks or fusion
        out = {}

        c = rgb_features(self.backbone_rgb, rgb)
        for i, t in enumerate(c):
            out[f"backbone_rgb.c{i + 1}"] = t
        if want_spd:
            s = self.backbone_spd(sparse)
            for i, t in enumerate(s):
                out[f"backbone_spd.s{i + 2}"] = t

        if want_depth:
            enc = [c[0]] + [torch.cat([c[i], s[i - 1]], 1) for i in range(1, 5)]
            scales = depth_scales
            if scales is None:
                scales = (0, 1, 2, 3) if self.training else (0,)
            disps = self.head_depth(enc, scales=scales)
            for k, d in disps.items():
                out[f"head_depth.disp{k}"] = d
            if 0 in disps:
                out["head_depth.depth"] = disp_to_depth(disps[0], cfg["min_depth"],
                                                        cfg["max_depth"])

        if want_neck:
            p = self.neck(c[1], c[2], c[3], c[4])
            for i, t in enumerate(p):
                out[f"neck.p{i + 2}"] = t
            if want_seg:
                logits = self.head_seg(*p)
                out["head_seg.logits"] = logits
                out["head_seg.prob"] = torch.softmax(logits, dim=1)
                if decode:
                    out["head_seg.labels"] = logits_to_labels(logits, rgb.shape[2], rgb.shape[3])
            if "pose" in tasks:
                heads = self.head_pose(p[0])
                for k, v in heads.items():
                    out[f"head_pose.{k}"] = v
                if decode:
                    with torch.no_grad():
                        det, js = multi_pose_decode(
                            heads["hm"][:1].detach(), heads["wh"][:1].detach(),
                            heads["hps"][:1].detach(), heads["reg"][:1].detach(),
                            heads["hm_hp"][:1].detach(), heads["hp_offset"][:1].detach(),
                            K=cfg["pose_top_k"], joint_threshold=cfg["pose_joint_threshold"],
                            snap_ratio=cfg["pose_snap_ratio"], output_stride=cfg["output_stride"])
                    out["head_pose.detections"] = det
                    out["head_pose.joint_scores"] = js

        if "ego" in tasks:
            feat = torch.cat([c[4], s[3]], 1)
            out["ego.features"] = feat
            if prev_features is not None:
                out["head_egomotion.pose"] = self.egomotion(prev_features, feat)

        if "det" in tasks:
            if K is None:
                raise ValueError("task det needs K (fx, fy, cx, cy)")
            if rgb_uint8 is None:
                rgb_uint8 = self.unnormalize(rgb)
            rgb_uint8 = torch.as_tensor(rgb_uint8)
            Kt = torch.as_tensor(K, dtype=torch.float32).reshape(4)
            pose_t = None if pose is None else torch.as_tensor(pose, dtype=torch.float64).reshape(4, 4)
            seg_prob = out["head_seg.prob"] if fusion else None
            out.update(self._det3d.det3d_forward(self.det3d_modules(), out["head_depth.depth"],
                                                 rgb_uint8, Kt, pose_t, seg_prob, cfg,
                                                 points=points))
        return out

    def unnormalize(self, rgb):
        """(1,3,H,W) normalised -> (H,W,3) uint8 (exact inverse of preprocess for uint8 input)."""
        mean = torch.tensor(self.cfg["rgb_mean"]).view(3, 1, 1)
        std = torch.tensor(self.cfg["rgb_std"]).view(3, 1, 1)
        x = (rgb[0].detach() * std + mean) * 255.0
        return x.round().clamp(0, 255).to(torch.uint8).permute(1, 2, 0).contiguous()
