"""`mmism run`'s frame pipeline (reader / model / writer threads) against `--serial` (stdlib only).
At two threads the pipeline runs two frames in flight, one thread each (the default), so every
case below runs that path; `--frames-in-flight 1` (one frame on both threads) is checked too.

  --mmism BIN --weights FILE (every task) --work DIR

On one synthetic scene, every task: the pipelined run writes the same files as the serial one
(byte for byte; meta records and summary.json equal but for timings); a corrupted frame in the
middle fails alone and the rest matches the serial run of the same scene; a write failing in the
writer (MMISM_FAULT=fail_write) fails that frame alone, and the next frame carries no ego-motion
from it; a kill in the writer (MMISM_FAULT=abort_after_temp_write) then --resume ends with the
files of an uninterrupted run; summary.json's `total` counts each stage's GFLOP once (not the
overlapped " cpu" parts).
"""
import json
import os
import shutil

from cli_common import check, finish, parse_cli_args, run, synth_one_scene

TIMING_KEYS = {"timings", "stage_ms_mean", "seconds", "frames_per_second", "scene_dir", "frames_in_flight"}


def load_json(path):
    with open(path) as f:
        return json.load(f)


def without_timings(doc):
    return {k: v for k, v in doc.items() if k not in TIMING_KEYS}


def outputs(scene_out):
    """{relative path: comparable content} of a scene's outputs: bytes, or for meta records and
    summary.json the JSON without its timings and with the --out folder (named in failure
    reasons) as OUT."""
    out_dir = os.path.dirname(scene_out)
    got = {}
    for root, _, files in os.walk(scene_out):
        for name in files:
            path = os.path.join(root, name)
            rel = os.path.relpath(path, scene_out)
            if name == ".mmism.lock":
                continue
            if rel.startswith("meta" + os.sep) or name == "summary.json":
                with open(path) as f:
                    got[rel] = without_timings(json.loads(f.read().replace(out_dir, "OUT")))
            else:
                with open(path, "rb") as f:
                    got[rel] = f.read()
    return got


def same_outputs(a, b, what):
    oa, ob = outputs(a), outputs(b)
    differ = sorted(k for k in set(oa) | set(ob) if oa.get(k) != ob.get(k))
    return check(not differ and oa, f"{what}: same files as the serial run (differ: {differ[:5]})")


def main():
    a = parse_cli_args()
    M, W = a.mmism, a.weights
    scene, vid, ids = synth_one_scene(M, a.work, frames=5, seed=11)
    base = ["run", "--weights", W, "--no-progress", "--threads", "2"]

    def run_into(name, inputs, expect, serial=False, env=None, extra=()):
        out = os.path.join(a.work, name)
        run([M] + base + ["--out", out] + (["--serial"] if serial else []) + list(extra) + [inputs],
            expect=expect, env=env)
        return os.path.join(out, vid)

    # --- the pipelined run writes what the serial one writes -----------------------------------
    serial = run_into("serial", scene, 0, serial=True)
    piped = run_into("piped", scene, 0)
    same_outputs(piped, serial, "pipelined run")
    s = load_json(os.path.join(piped, "summary.json"))
    check(s["done"] == ids, f"summary lists the frames in order: {s['done']}")
    metas = [load_json(os.path.join(piped, "meta", i + ".json")) for i in ids]
    check(metas[0]["ego"] is None and all(m["ego"] is not None for m in metas[1:]),
          "ego-motion on every frame but the first")

    check(s["frames_in_flight"] == 2, f"two frames in flight at two threads: {s['frames_in_flight']}")
    one = run_into("one_in_flight", scene, 0, extra=["--frames-in-flight", "1"])
    same_outputs(one, serial, "one frame in flight")
    check(load_json(os.path.join(one, "summary.json"))["frames_in_flight"] == 1, "--frames-in-flight 1")
    p = run([M] + base + ["--out", os.path.join(a.work, "too_many"), "--frames-in-flight", "3", scene])
    check(p.returncode == 2 and "--frames-in-flight 3 needs at least as many threads" in p.stderr
          and not os.path.exists(os.path.join(a.work, "too_many")),
          f"more frames in flight than threads: a usage error before any output ({p.returncode}: {p.stderr.strip()})")

    # --- summary.json's total: each stage's GFLOP once -------------------------------------------
    stages = {st["name"]: st["gflop"] for st in s["stage_ms_mean"]}
    parts = sum(g for n, g in stages.items() if n != "total" and not n.endswith(" cpu"))
    check(any(n.endswith(" cpu") for n in stages), "the det stages report overlapped ' cpu' parts")
    check(abs(stages.get("total", -1) - parts) <= 1e-6 * max(parts, 1),
          f"total GFLOP {stages.get('total')} is the sum of the stages {parts} (no ' cpu' parts)")

    # --- a corrupted frame in the middle ---------------------------------------------------------
    bad = os.path.join(a.work, "bad_scene", vid)
    shutil.copytree(scene, bad)
    with open(os.path.join(bad, vid + "_frames", "lowres_wide", ids[2] + ".png"), "wb") as f:
        f.write(b"not a png")
    bad_piped = run_into("bad_piped", bad, 1)
    s = load_json(os.path.join(bad_piped, "summary.json"))
    check([f["image_id"] for f in s["failed"]] == [ids[2]] and s["done"] == ids[:2] + ids[3:],
          f"corrupted frame fails alone: failed {s['failed']}")
    same_outputs(bad_piped, run_into("bad_serial", bad, 1, serial=True), "corrupted frame")

    # --- a write failing in the writer stage -------------------------------------------------------
    fault = {"MMISM_FAULT": f"fail_write:depth/{ids[2]}"}
    full = run_into("full_piped", scene, 1, env=fault)
    s = load_json(os.path.join(full, "summary.json"))
    reasons = [f["reason"] for f in s["failed"] if f["image_id"] == ids[2]]
    check(len(s["failed"]) == 1 and reasons and "MMISM_FAULT" in reasons[0],
          f"the failed write fails its frame alone: {s['failed']}")
    check(s["done"] == ids[:2] + ids[3:], "the frames after it are done")
    check(load_json(os.path.join(full, "meta", ids[3] + ".json"))["ego"] is None,
          "the frame after the failed one has no ego-motion from it")
    check(load_json(os.path.join(full, "meta", ids[4] + ".json"))["ego"] is not None,
          "the chain goes on after it")
    same_outputs(full, run_into("full_serial", scene, 1, serial=True, env=fault), "failed write")

    # --- killed in the writer, then --resume --------------------------------------------------------
    killed = os.path.join(a.work, "killed")
    p = run([M] + base + ["--out", killed, scene], env={"MMISM_FAULT": f"abort_after_temp_write:vis/{ids[3]}"})
    check(p.returncode not in (0, 1, 2), f"the fault hook aborted the run (exit {p.returncode})")
    resumed = run_into("killed", scene, 0, extra=["--resume"])
    s = load_json(os.path.join(resumed, "summary.json"))
    check(s["frames_resumed"] == 3, f"the 3 frames written before the kill resumed: {s['frames_resumed']}")
    outs_r, outs_s = outputs(resumed), outputs(serial)
    for o in (outs_r, outs_s):  # the resumed count differs by design
        o["summary.json"] = {k: v for k, v in o["summary.json"].items() if k != "frames_resumed"}
    differ = sorted(k for k in set(outs_r) | set(outs_s) if outs_r.get(k) != outs_s.get(k))
    check(not differ, f"killed + --resume: same files as an uninterrupted run (differ: {differ[:5]})")

    finish("cli_pipeline")


if __name__ == "__main__":
    main()
