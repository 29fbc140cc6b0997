"""Build the reference model from an mmism weights file (for golden scripts and checks)."""
import torch

from .model import MMISM


def load_model(path):
    """-> (model in eval mode, config dict, {selftest name: ndarray}). Loads every tensor of
    the file's tasks strictly (missing or unknown weight tensors raise ValueError)."""
    import mmism_weights  # weights_format/ on PYTHONPATH

    tensors, _, cfg = mmism_weights.load(path)
    model = MMISM(cfg)
    if list(model.tasks) != list(cfg.get("tasks", [])):
        raise ValueError(f"{path}: tasks {cfg.get('tasks')} but the reference model can build "
                         f"only {list(model.tasks)} (det3d.py absent?)")
    weights = {k: torch.from_numpy(v.copy()) for k, v in tensors.items()
               if not k.startswith("selftest.")}
    want = {k for k in model.state_dict() if not k.endswith("num_batches_tracked")}
    missing = sorted(want - set(weights))
    unexpected = sorted(set(weights) - want)
    if missing or unexpected:
        raise ValueError(f"{path}: missing tensors {missing[:20]}, unexpected {unexpected[:20]}")
    model.load_state_dict(weights, strict=False)
    model.eval()
    selftest = {k: v for k, v in tensors.items() if k.startswith("selftest.")}
    return model, cfg, selftest
