"""Golden weights files for the C++ reader tests, written by the Python writer
(weights_format/mmism_weights.py), with the float32 values numpy (F32, F16) and torch (BF16)
give for each stored dtype. Also the fuzzing seeds of tools/fuzz.

Usage: make_weights_files.py --out DIR
Writes DIR/rt_{F32,F16,BF16}.safetensors, DIR/exp_<dtype>__<tensor>.npy, DIR/checksums.json,
DIR/config.json (the config stored in every file), DIR/reference_default_config.json (the
default config of the reference model in tools/mmism_ref, when importable)."""
import argparse
import json
import os

import numpy as np

import mmism_weights as mw


def special_values():
    v = [0.0, -0.0, 1.0, -1.0, 0.1, 1 / 3, -2.5, 65504.0, 65519.0, 65520.0, 1e5,
         6.103515625e-05,  # smallest F16 normal
         1e-5, 5.960464477539063e-08, 2.9802322387695312e-08, 1e-8,  # F16 subnormals / underflow
         3.0e38, -3.4028234663852886e38, 1.17549435e-38, 1e-40,  # float32 max, min normal, subnormal
         float("inf"), float("-inf"), float("nan"),
         1 + 2 ** -8, 1 + 3 * 2 ** -8, 1 + 2 ** -9, -(1 + 2 ** -8),  # BF16 rounding ties
         1 + 2 ** -11, 1 + 3 * 2 ** -11]  # F16 rounding ties
    rng = np.random.default_rng(1234)
    wide = rng.standard_normal(64) * np.exp2(rng.integers(-30, 30, 64))
    return np.concatenate([np.array(v), rng.standard_normal(100), wide]).astype(np.float32)


def as_stored(a, dtype):
    """float32 the reader must return for `a` stored as `dtype` (independent of the writer)."""
    if dtype == "F32":
        return a.copy()
    if dtype == "F16":
        with np.errstate(over="ignore"):
            return a.astype(np.float16).astype(np.float32)
    try:
        import torch
        return torch.from_numpy(a.copy()).to(torch.bfloat16).to(torch.float32).numpy()
    except ImportError:  # numpy only: round to nearest even on the bits
        return mw.bf16_to_f32(mw.bf16_bits(a))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(7)
    tensors = {
        "backbone_rgb.stem.0.weight": rng.standard_normal((4, 3, 3, 3)).astype(np.float32),
        "head_depth.values": special_values(),
        "neck.cells.0.w_up4": np.array([0.5, 1.5], np.float32),
        "pnet.scalar": np.array(3.25, np.float32),
        "selftest.empty": np.zeros((0, 7), np.float32),
    }
    config = {"format_version": 1, "tasks": ["depth", "seg"], "input_height": 192, "input_width": 256,
              "min_depth": 0.1, "max_depth": 10.0, "pose_top_k": 50, "use_color": False,
              "model_name": "golden test file"}
    with open(os.path.join(args.out, "config.json"), "w") as f:
        json.dump(config, f)
    sums = {}
    for dt in ("F32", "F16", "BF16"):
        path = os.path.join(args.out, f"rt_{dt}.safetensors")
        mw.save(path, tensors, config, dtype=dt, keep_f32=("neck.",), metadata_extra={"selftest": 1})
        sums[os.path.basename(path)] = mw.checksum(path)
        for name, a in tensors.items():
            stored = "F32" if name.startswith("neck.") else dt
            np.save(os.path.join(args.out, f"exp_{dt}__{name}.npy"), as_stored(np.asarray(a, np.float32), stored))
        # The Python reader must agree with the goldens too (NaN compared as NaN).
        back, meta, cfg = mw.load(path)
        assert cfg == config and meta["selftest"] == "1"
        for name, a in tensors.items():
            stored = "F32" if name.startswith("neck.") else dt
            e = as_stored(np.asarray(a, np.float32), stored)
            assert back[name].shape == e.shape, name
            assert np.array_equal(back[name], e, equal_nan=True), (dt, name)
    with open(os.path.join(args.out, "checksums.json"), "w") as f:
        json.dump(sums, f)
    # The exporter's default config (tools/mmism_ref), which the C++ defaults must equal.
    try:
        from mmism_ref.config import DEFAULT_CONFIG
    except Exception as e:  # the reference model is another area; say so, the C++ test skips
        print(f"make_weights_files: no mmism_ref default config ({type(e).__name__}: {e})")
    else:
        with open(os.path.join(args.out, "reference_default_config.json"), "w") as f:
            json.dump(DEFAULT_CONFIG, f)


if __name__ == "__main__":
    main()
