"""Write and read mmism weights files (safetensors + mmism metadata) with numpy only.

The reader applies the same validation as the C++ reader (src/weights/weights_file.cpp, rules in
weights_format/SPEC.md) and raises WeightsError (a ValueError) naming the file, the tensor where
there is one, and the problem.
"""
import json
import os
import struct

import numpy as np

_DTYPES = {"F32": np.dtype("<f4"), "F16": np.dtype("<f2"), "BF16": np.dtype("<u2")}
_DTYPE_SIZE = {"F32": 4, "F16": 2, "BF16": 2}
HEADER_CAP = 100 * 1024 * 1024
MAX_DIM = 2**31 - 1
MAX_JSON_NESTING = 32  # objects and arrays open at once, as the C++ reader
FORMAT = "mmism"
FORMAT_VERSION = "1"


class WeightsError(ValueError):
    pass


def bf16_bits(a):
    """float32 array -> uint16 bfloat16 bits, round to nearest even; NaN -> 0x7FC0 (as torch)."""
    bits = np.ascontiguousarray(a, dtype="<f4").view("<u4").astype(np.uint64)
    rounded = ((bits + 0x7FFF + ((bits >> 16) & 1)) >> 16).astype("<u2")
    rounded[np.isnan(np.asarray(a, dtype=np.float32))] = 0x7FC0
    return rounded


def bf16_to_f32(bits):
    """uint16 bfloat16 bits -> float32 (exact)."""
    return (np.asarray(bits, dtype="<u2").astype("<u4") << 16).view("<f4")


def save(path, tensors, config, dtype="F32", keep_f32=(), metadata_extra=None):
    """tensors: {name: array-like}; config: dict; dtype F32/F16/BF16 for all tensors except
    names starting with any prefix in keep_f32 (always F32). Written atomically."""
    if dtype not in _DTYPES:
        raise ValueError(f"unknown dtype {dtype!r} (F32, F16 or BF16)")
    header = {}
    blobs = []
    offset = 0
    for name in sorted(tensors):
        if not isinstance(name, str) or not name or name == "__metadata__":
            raise ValueError(f"bad tensor name {name!r}")
        a = np.asarray(tensors[name], dtype=np.float32)
        dt = "F32" if any(name.startswith(p) for p in keep_f32) else dtype
        if dt == "BF16":
            b = bf16_bits(a).tobytes()
        else:
            with np.errstate(over="ignore"):  # F16: overflow to inf is the conversion's rule
                b = np.ascontiguousarray(a, dtype=_DTYPES[dt]).tobytes()
        header[name] = {"dtype": dt, "shape": [int(d) for d in a.shape], "data_offsets": [offset, offset + len(b)]}
        blobs.append(b)
        offset += len(b)
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION,
            "config": json.dumps(config, allow_nan=False)}
    if metadata_extra:
        meta.update({str(k): str(v) for k, v in metadata_extra.items()})
    header["__metadata__"] = meta
    h = json.dumps(header, separators=(",", ":"), allow_nan=False).encode("utf-8")
    h += b" " * ((8 - len(h) % 8) % 8)  # keeps the data section 8-byte aligned
    tmp = str(path) + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)
    os.replace(tmp, path)


def _strict_json(text, src, what):
    """json.loads that rejects duplicate keys and NaN/Infinity (not JSON), like the C++ reader."""
    def pairs(items):
        d = {}
        for k, v in items:
            if k in d:
                raise WeightsError(f"{src}: {what} has the key '{k}' twice")
            d[k] = v
        return d

    def constant(c):
        raise WeightsError(f"{src}: {what} is not valid JSON ({c} is not a JSON value)")

    def number(t):
        v = float(t)
        if v in (float("inf"), float("-inf")):  # the C++ parser rejects numbers beyond double
            raise WeightsError(f"{src}: {what} is not valid JSON (number overflow: {t})")
        return v

    def check(v, depth):
        # Lone surrogates ("\ud800") are not Unicode: the C++ parser rejects them, so does this.
        if isinstance(v, str):
            v.encode("utf-8")
        elif isinstance(v, (dict, list)):
            if depth + 1 > MAX_JSON_NESTING:
                raise WeightsError(f"{src}: {what} nests deeper than {MAX_JSON_NESTING} levels")
            for k, x in (v.items() if isinstance(v, dict) else enumerate(v)):
                if isinstance(k, str):
                    k.encode("utf-8")
                check(x, depth + 1)

    try:
        out = json.loads(text, object_pairs_hook=pairs, parse_constant=constant, parse_float=number)
        check(out, 0)
        return out
    except WeightsError:
        raise
    except RecursionError:
        raise WeightsError(f"{src}: {what} nests deeper than {MAX_JSON_NESTING} levels") from None
    except ValueError as e:  # UnicodeEncodeError is a ValueError
        raise WeightsError(f"{src}: {what} is not valid JSON ({e})") from None


def _uint(v):
    # Integers of 64 bits or more are not integers to the C++ JSON parser (it reads them as floats).
    return isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**64


def _parse_entry(src, name, e):
    def fail(msg):
        raise WeightsError(f"{src}: tensor '{name}': {msg}")
    if not name:
        raise WeightsError(f"{src}: empty tensor name in header")
    if not isinstance(e, dict):
        fail("header entry is not an object")
    for k in e:
        if k not in ("dtype", "shape", "data_offsets"):
            fail(f"unknown field '{k}'")
    if "dtype" not in e:
        fail("missing 'dtype'")
    if not isinstance(e["dtype"], str):
        fail("'dtype' is not a string")
    if e["dtype"] not in _DTYPES:
        fail(f"unknown dtype '{e['dtype']}' (expected F32, F16 or BF16)")
    if "shape" not in e:
        fail("missing 'shape'")
    if not isinstance(e["shape"], list):
        fail("'shape' is not an array")
    nonzero = 1
    for d in e["shape"]:
        if not _uint(d):
            fail("'shape' holds a value that is not a non-negative integer")
        if d > MAX_DIM:
            fail(f"dimension {d} too large")
    for d in e["shape"]:
        if d:
            nonzero *= d
            if nonzero >= 2**63:  # checked like the C++ reader, zeros or not
                fail("shape element count overflows")
    numel = 0 if 0 in e["shape"] else nonzero
    if numel * _DTYPE_SIZE[e["dtype"]] >= 2**64:
        fail("shape byte size overflows")
    if "data_offsets" not in e:
        fail("missing 'data_offsets'")
    off = e["data_offsets"]
    if not isinstance(off, list) or len(off) != 2:
        fail("'data_offsets' is not an array [begin, end]")
    if not (_uint(off[0]) and _uint(off[1])):
        fail("'data_offsets' holds a value that is not a non-negative integer")
    begin, end = off
    if begin > end:
        fail(f"data_offsets begin {begin} > end {end}")
    nbytes = numel * _DTYPE_SIZE[e["dtype"]]
    if end - begin != nbytes:
        fail(f"shape {e['shape']} x {e['dtype']} needs {nbytes} bytes but data_offsets span {end - begin}")
    return e["dtype"], list(e["shape"]), begin, end


def parse(data, src="<memory>"):
    """Validates a whole weights file held in `data` (bytes). Returns (entries, metadata, config):
    entries {name: (dtype, shape, begin, end)}, offsets relative to the data section, which
    starts at 8 + header length."""
    if len(data) < 8:
        raise WeightsError(f"{src}: file too short ({len(data)} bytes; a weights file starts with an 8-byte header length)")
    (n,) = struct.unpack("<Q", data[:8])
    if n > HEADER_CAP:
        raise WeightsError(f"{src}: header length {n} exceeds the 100 MB cap")
    if n > len(data) - 8:
        raise WeightsError(f"{src}: header length {n} exceeds the file size {len(data)} (truncated file?)")
    try:
        text = bytes(data[8:8 + n]).decode("utf-8")
    except UnicodeDecodeError as e:
        raise WeightsError(f"{src}: header is not valid JSON (not UTF-8: {e})") from None
    header = _strict_json(text, src, "header")
    if not isinstance(header, dict):
        raise WeightsError(f"{src}: header is not a JSON object")
    if "__metadata__" not in header:
        raise WeightsError(f"{src}: header has no __metadata__ (not an mmism weights file)")
    meta = header["__metadata__"]
    if not isinstance(meta, dict):
        raise WeightsError(f"{src}: __metadata__ is not an object")
    for k, v in meta.items():
        if not isinstance(v, str):
            raise WeightsError(f"{src}: __metadata__ value '{k}' is not a string")
    if "format" not in meta:
        raise WeightsError(f"{src}: __metadata__ has no 'format' (not an mmism weights file)")
    if meta["format"] != FORMAT:
        raise WeightsError(f"{src}: __metadata__ format is '{meta['format']}', expected 'mmism'")
    if "format_version" not in meta:
        raise WeightsError(f"{src}: __metadata__ has no 'format_version'")
    if meta["format_version"] != FORMAT_VERSION:
        raise WeightsError(f"{src}: unsupported format_version '{meta['format_version']}' (this reader knows version 1)")
    if "config" not in meta:
        raise WeightsError(f"{src}: __metadata__ has no 'config'")
    config = _strict_json(meta["config"], src, "config")
    if not isinstance(config, dict):
        raise WeightsError(f"{src}: config is not a JSON object")

    data_size = len(data) - 8 - n
    entries = {}
    for name, e in header.items():
        if name == "__metadata__":
            continue
        dt, shape, begin, end = _parse_entry(src, name, e)
        if end > data_size:
            raise WeightsError(f"{src}: tensor '{name}': data_offsets end {end} beyond the data section "
                               f"({data_size} bytes; truncated file?)")
        entries[name] = (dt, shape, begin, end)
    pos = 0
    for name, (dt, shape, begin, end) in sorted(entries.items(), key=lambda kv: (kv[1][2], kv[1][3])):
        if begin < pos:
            raise WeightsError(f"{src}: tensor '{name}': data overlaps the previous tensor")
        if begin > pos:
            raise WeightsError(f"{src}: tensor '{name}': gap in the data section before this tensor "
                               f"(offset {pos} to {begin})")
        pos = end
    if pos != data_size:
        raise WeightsError(f"{src}: data section is {data_size} bytes but tensors cover {pos} "
                           "(trailing bytes or truncated file)")
    return entries, meta, config


def load(path):
    """Returns (tensors {name: float32 ndarray}, metadata dict, config dict). Validates the file
    like the C++ reader; raises WeightsError."""
    with open(path, "rb") as f:
        data = f.read()
    entries, meta, config = parse(data, str(path))
    (n,) = struct.unpack("<Q", data[:8])
    base = 8 + n
    out = {}
    for name, (dt, shape, begin, end) in entries.items():
        raw = np.frombuffer(data, dtype=_DTYPES[dt], count=(end - begin) // _DTYPE_SIZE[dt], offset=base + begin)
        a = bf16_to_f32(raw) if dt == "BF16" else raw.astype(np.float32)
        out[name] = a.reshape(shape)
    return out, meta, config


def checksum(path):
    """FNV-1a 64 of the whole file as 16 hex digits (what `mmism info` and summary.json show).
    Pure Python, about 1 s per 5 MB: meant for tests and small files."""
    h = 0xCBF29CE484222325
    with open(path, "rb") as f:
        data = f.read()
    for c in data:
        h = ((h ^ c) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"
