"""Human-pose head (docs/model.md §7): CenterNet multi_pose heads on P2'."""
import torch.nn as nn

POSE_HEADS = (("hm", 1), ("wh", 2), ("reg", 2), ("hps", 34), ("hm_hp", 17), ("hp_offset", 2))


class PoseHead(nn.Module):
    def __init__(self, ch=64, head_conv=64, num_joints=17):
        super().__init__()
        outs = dict(POSE_HEADS)
        outs["hps"] = 2 * num_joints
        outs["hm_hp"] = num_joints
        self.names = [n for n, _ in POSE_HEADS]
        for name in self.names:
            setattr(self, name, nn.Sequential(nn.Conv2d(ch, head_conv, 3, padding=1, bias=True),
                                              nn.ReLU(inplace=False),
                                              nn.Conv2d(head_conv, outs[name], 1, bias=True)))

    def forward(self, p2):
        """Raw (pre-sigmoid) head outputs {name: (1, C, 48, 64)}."""
        return {name: getattr(self, name)(p2) for name in self.names}
