"""Write and read mmism weights files (safetensors + mmism metadata) with numpy only."""
import json
import struct

import numpy as np

_DTYPES = {"F32": np.dtype("<f4"), "F16": np.dtype("<f2")}
HEADER_CAP = 100 * 1024 * 1024


def _bf16_bytes(a):
    bits = np.ascontiguousarray(a, dtype="<f4").view("<u4")
    # round to nearest even, as torch does
    rounded = (bits + 0x7FFF + ((bits >> 16) & 1)) >> 16
    return rounded.astype("<u2").tobytes()


def save(path, tensors, config, dtype="F32", keep_f32=(), metadata_extra=None):
    """tensors: {name: array-like}; config: dict; dtype F32/F16/BF16 for all tensors except
    names starting with any prefix in keep_f32 (always F32)."""
    header = {}
    blobs = []
    offset = 0
    for name in sorted(tensors):
        a = np.asarray(tensors[name], dtype=np.float32)
        dt = "F32" if any(name.startswith(p) for p in keep_f32) else dtype
        if dt == "BF16":
            b = _bf16_bytes(a)
        else:
            b = np.ascontiguousarray(a, dtype=_DTYPES[dt]).tobytes()
        header[name] = {"dtype": dt, "shape": list(a.shape), "data_offsets": [offset, offset + len(b)]}
        blobs.append(b)
        offset += len(b)
    meta = {"format": "mmism", "format_version": "1", "config": json.dumps(config)}
    if metadata_extra:
        meta.update({k: str(v) for k, v in metadata_extra.items()})
    header["__metadata__"] = meta
    h = json.dumps(header, separators=(",", ":")).encode("utf-8")
    h += b" " * ((8 - len(h) % 8) % 8)
    tmp = str(path) + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)
    import os
    os.replace(tmp, path)


def load(path):
    """Returns (tensors {name: float32 ndarray}, metadata dict, config dict)."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 8:
        raise ValueError(f"{path}: file too short")
    (n,) = struct.unpack("<Q", data[:8])
    if n > HEADER_CAP or 8 + n > len(data):
        raise ValueError(f"{path}: bad header length {n}")
    header = json.loads(data[8:8 + n].decode("utf-8"))
    meta = header.pop("__metadata__", {})
    base = 8 + n
    out = {}
    for name, e in header.items():
        b, end = e["data_offsets"]
        raw = data[base + b:base + end]
        if e["dtype"] == "BF16":
            a = (np.frombuffer(raw, dtype="<u2").astype("<u4") << 16).view("<f4")
        else:
            a = np.frombuffer(raw, dtype=_DTYPES[e["dtype"]]).astype(np.float32)
        out[name] = a.reshape(e["shape"])
    config = json.loads(meta["config"]) if "config" in meta else {}
    return out, meta, config
