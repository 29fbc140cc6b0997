"""Reliability of `mmism run` (issue 12), on one synthetic scene (stdlib only).

  --mmism BIN --weights FILE (every task) --work DIR

Weights with a NaN tensor are refused naming it (exit 2); a frame without a pose in a scene
with a trajectory fails unless --allow-missing-pose (then marked in meta and summary); a kill
between temp write and rename (MMISM_FAULT) leaves a temp file that the next run removes;
--resume redoes exactly the frames whose outputs were corrupted; another weights file into the
same --out is refused (exit 2) unless --overwrite; a held scene lock stops a second writer;
summary.json is written when poses.json cannot be (ENOSPC, MMISM_FAULT); an unwritable --out
is exit 2.
"""
import fcntl
import json
import os
import shutil
import struct

from cli_common import check, finish, parse_cli_args, run, synth_one_scene

def load_json(path):
    with open(path) as f:
        return json.load(f)


def with_first_f32(src, dst, value):
    """A copy of the weights file with element 0 of its first F32 tensor set to `value`."""
    with open(src, "rb") as f:
        data = bytearray(f.read())
    n = struct.unpack("<Q", data[:8])[0]
    header = json.loads(data[8:8 + n])
    name = sorted(k for k, v in header.items() if k != "__metadata__" and v["dtype"] == "F32"
                  and v["data_offsets"][1] > v["data_offsets"][0] and not k.startswith("selftest"))[0]
    begin = 8 + n + header[name]["data_offsets"][0]
    data[begin:begin + 4] = struct.pack("<f", value)
    with open(dst, "wb") as f:
        f.write(data)
    return name


def listing(d):
    return sorted(os.path.join(r, f)[len(d):] for r, _, fs in os.walk(d) for f in fs)


def main():
    a = parse_cli_args()
    M, W = a.mmism, a.weights
    scene, vid, ids = synth_one_scene(M, a.work, frames=4, seed=5)
    fdir = os.path.join(scene, vid + "_frames")
    base = ["--no-progress", "--tasks", "depth,seg,pose,ego"]

    # --- 2. NaN in the weights: refused at load, naming the tensor ------------------------------
    nan_w = os.path.join(a.work, "nan.safetensors")
    bad_tensor = with_first_f32(W, nan_w, float("nan"))
    p = run([M, "run", "--weights", nan_w, "--out", os.path.join(a.work, "out_nan"), scene], expect=2)
    check(f"tensor '{bad_tensor}'" in p.stderr and "NaN" in p.stderr, f"NaN weights named: {p.stderr.strip()}")
    check(not os.path.exists(os.path.join(a.work, "out_nan", vid)), "NaN weights: nothing written")

    # --- 3. a frame without a pose in a posed scene --------------------------------------------
    traj = os.path.join(fdir, "lowres_wide.traj")
    with open(traj) as f:
        lines = f.read().splitlines()
    missing_ts = ids[2].split("_")[-1]
    kept = [l for l in lines if abs(float(l.split()[0]) - float(missing_ts)) > 0.01]
    check(len(kept) == len(lines) - 1, "removed the pose of one frame")
    posed = os.path.join(a.work, "posed")
    shutil.copytree(scene, os.path.join(posed, vid))
    with open(os.path.join(posed, vid, vid + "_frames", "lowres_wide.traj"), "w") as f:
        f.write("\n".join(kept) + "\n")
    out_p = os.path.join(a.work, "out_pose")
    p = run([M, "run", "--weights", W, "--out", out_p] + base + [posed], expect=1)
    s = load_json(os.path.join(out_p, vid, "summary.json"))
    reasons = [f["reason"] for f in s["failed"] if f["image_id"] == ids[2]]
    check(len(reasons) == 1 and "no pose" in reasons[0], f"pose-less frame failed with a reason: {reasons}")
    check(s["frames_done"] == 3, "the other frames are done")
    p = run([M, "run", "--weights", W, "--out", out_p, "--resume", "--allow-missing-pose"] + base + [posed], expect=0)
    s = load_json(os.path.join(out_p, vid, "summary.json"))
    check(s["frames_without_pose"] == [ids[2]], f"summary marks the pose-less frame: {s['frames_without_pose']}")
    meta = load_json(os.path.join(out_p, vid, "meta", ids[2] + ".json"))
    check(meta.get("pose_missing") is True and meta["input_pose"] is None, "meta marks the pose-less frame")
    check("pose_missing" not in load_json(os.path.join(out_p, vid, "meta", ids[1] + ".json")), "posed frames unmarked")

    # --- 6. kill between temp write and rename, then resume --------------------------------------
    out = os.path.join(a.work, "out")
    p = run([M, "run", "--weights", W, "--out", out] + base + [scene],
            env={"MMISM_FAULT": f"abort_after_temp_write:meta/{ids[1]}"})
    check(p.returncode not in (0, 1, 2), f"the fault hook aborted the run (exit {p.returncode})")
    temps = [f for f in listing(out) if ".tmp" in f]
    check(len(temps) == 1 and ids[1] in temps[0], f"one stale temp file left: {temps}")
    run([M, "run", "--weights", W, "--out", out, "--resume"] + base + [scene], expect=0)
    check(not [f for f in listing(out) if ".tmp" in f], "--resume removed the stale temp file")
    s = load_json(os.path.join(out, vid, "summary.json"))
    check(s["frames_resumed"] == 1 and s["frames_done"] == 4, f"resume after the kill: {s['frames_resumed']} resumed")

    # --- 6. resume over deliberately corrupted outputs redoes exactly those frames ---------------
    o = os.path.join(out, vid)
    open(os.path.join(o, "depth", ids[0] + ".png"), "wb").close()            # 0-byte PNG
    with open(os.path.join(o, "seg", ids[1] + ".png"), "r+b") as f:          # truncated PNG
        f.truncate(40)
    with open(os.path.join(o, "vis", ids[3] + ".jpg"), "wb") as f:           # not an image
        f.write(b"garbage")
    stamp = {i: os.stat(os.path.join(o, "meta", i + ".json")).st_mtime_ns for i in ids}
    run([M, "run", "--weights", W, "--out", out, "--resume"] + base + [scene], expect=0)
    s = load_json(os.path.join(out, vid, "summary.json"))
    redone = [i for i in ids if os.stat(os.path.join(o, "meta", i + ".json")).st_mtime_ns != stamp[i]]
    check(redone == [ids[0], ids[1], ids[3]], f"resume redid exactly the corrupted frames: {redone}")
    check(s["frames_resumed"] == 1, "one frame resumed")
    check(os.path.getsize(os.path.join(o, "depth", ids[0] + ".png")) > 100, "the 0-byte PNG was rewritten")

    # --- 6. other weights into the same --out ------------------------------------------------------
    other = os.path.join(a.work, "other.safetensors")
    with_first_f32(W, other, 0.125)
    p = run([M, "run", "--weights", other, "--out", out, "--resume"] + base + [scene], expect=2)
    check("--overwrite" in p.stderr, f"other weights refused: {p.stderr.strip()}")
    run([M, "run", "--weights", other, "--out", out, "--overwrite"] + base + [scene], expect=0)
    rec = load_json(os.path.join(out, "mmism_output.json"))
    s = load_json(os.path.join(out, vid, "summary.json"))
    check(rec["weights_checksum"] == s["weights_checksum"], "--overwrite records the new weights")
    checks = {load_json(os.path.join(o, "meta", i + ".json"))["weights_checksum"] for i in ids}
    check(checks == {s["weights_checksum"]}, "after --overwrite every frame is from the new weights")

    # --- 6. a second writer of the same scene is stopped by the lock --------------------------------
    with open(os.path.join(o, ".mmism.lock"), "a+") as lk:
        fcntl.flock(lk, fcntl.LOCK_EX | fcntl.LOCK_NB)
        p = run([M, "run", "--weights", other, "--out", out, "--resume"] + base + [scene], expect=1)
        check("another mmism run" in p.stderr, f"lock held: {p.stderr.strip()}")

    # --- 6. ENOSPC on poses.json: summary.json still written, the failure in it -----------------
    out_f = os.path.join(a.work, "out_full")
    p = run([M, "run", "--weights", W, "--out", out_f] + base + [scene], expect=1,
            env={"MMISM_FAULT": "fail_write:poses.json"})
    s = load_json(os.path.join(out_f, vid, "summary.json"))
    check(len(s["write_errors"]) == 1 and "poses.json" in s["write_errors"][0], f"summary names the failed write")
    check(os.path.exists(os.path.join(out_f, vid, "egomotion.traj")), "egomotion.traj still written")
    check(not os.path.exists(os.path.join(out_f, vid, "poses.json")), "no poses.json")

    # --- 6. unwritable --out: exit 2 before any frame --------------------------------------------
    p = run([M, "run", "--weights", W, "--out", "/proc"] + base + [scene], expect=2)
    check("/proc" in p.stderr, f"unwritable --out named: {p.stderr.strip()}")

    finish("cli_reliability")


if __name__ == "__main__":
    main()
