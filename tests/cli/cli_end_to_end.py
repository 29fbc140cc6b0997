"""End-to-end test of the `mmism` CLI on synthetic scenes (stdlib + numpy only).

  --mmism BIN --weights FILE (every task, with self-test) --depth-only FILE --work DIR

synth a 2-scene root; `run` every task and check every output file exists and parses;
`--resume` rewrites nothing; a corrupted RGB frame is reported in summary.json and skipped
with the rest done (exit 1); --shard I/N splits the scenes; --every, --save-points; `eval`;
`dump` (float32 / int32 .npy); `verify` passes on the file, fails on a perturbed self-test,
says 2 without one; usage errors exit 2.
"""
import json
import os
import shutil
import struct
import sys
import zlib

import numpy as np

from cli_common import check, finish, parse_cli_args, run

def png_info(path):
    """(width, height, bit depth, colour type) from the IHDR chunk; checks the CRC."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR", f"{path}: no IHDR"
    body = data[16:16 + length]
    crc = struct.unpack(">I", data[16 + length:20 + length])[0]
    assert zlib.crc32(kind + body) & 0xFFFFFFFF == crc, f"{path}: bad IHDR CRC"
    w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
    assert data.endswith(b"IEND\xaeB`\x82"), f"{path}: truncated"
    return w, h, depth, ctype


def check_boxes_json(path):
    with open(path) as f:
        doc = json.load(f)
    ok = isinstance(doc.get("data"), list)
    for b in doc.get("data", []):
        obb = b.get("segments", {}).get("obbAligned", {})
        ok &= isinstance(b.get("uid"), str) and isinstance(b.get("label"), str)
        ok &= isinstance(b.get("score"), (int, float))
        ok &= len(obb.get("centroid", [])) == 3 and len(obb.get("axesLengths", [])) == 3
        ok &= len(obb.get("normalizedAxes", [])) == 9
        if len(obb.get("normalizedAxes", [])) == 9:
            R = np.array(obb["normalizedAxes"]).reshape(3, 3)
            ok &= np.allclose(R @ R.T, np.eye(3), atol=1e-4)
    return ok


def scene_outputs(out):
    """The scene folders of a run's --out (beside its mmism_output.json record)."""
    return sorted(d for d in os.listdir(out) if os.path.isdir(os.path.join(out, d)))


def frame_ids(scene_dir):
    vid = os.path.basename(scene_dir)
    d = os.path.join(scene_dir, vid + "_frames", "lowres_wide")
    return sorted(f[:-4] for f in os.listdir(d) if f.endswith(".png"))


def check_scene_outputs(out, scene_dir, tasks=("depth", "seg", "pose", "det", "ego"), vis=True):
    vid = os.path.basename(scene_dir)
    o = os.path.join(out, vid)
    ids = frame_ids(scene_dir)
    for i in ids:
        if "depth" in tasks:
            p = os.path.join(o, "depth", i + ".png")
            if check(os.path.isfile(p), f"{p} exists"):
                check(png_info(p) == (256, 192, 16, 0), f"{p} is 16-bit grey 256x192")
        if "seg" in tasks:
            p = os.path.join(o, "seg", i + ".png")
            if check(os.path.isfile(p), f"{p} exists"):
                check(png_info(p) == (256, 192, 8, 0), f"{p} is 8-bit grey 256x192")
        if "det" in tasks:
            p = os.path.join(o, "boxes", i + ".json")
            if check(os.path.isfile(p), f"{p} exists"):
                check(check_boxes_json(p), f"{p} follows the annotation schema with score")
        if vis:
            p = os.path.join(o, "vis", i + ".jpg")
            if check(os.path.isfile(p), f"{p} exists"):
                with open(p, "rb") as f:
                    check(f.read(3) == b"\xff\xd8\xff", f"{p} is a JPEG")
    if "pose" in tasks:
        with open(os.path.join(o, "poses.json")) as f:
            poses = json.load(f)
        check(isinstance(poses, list), "poses.json is a list")
        for p in poses:
            check(p["image_id"] in ids and p["category_id"] == 1 and len(p["bbox"]) == 4 and
                  len(p["keypoints"]) == 51 and isinstance(p["score"], float), "COCO result fields")
    if "ego" in tasks:
        with open(os.path.join(o, "egomotion.traj")) as f:
            lines = [l.split() for l in f if l.strip()]
        check(len(lines) == len(ids), "one egomotion.traj line per frame")
        check(all(len(l) == 7 for l in lines), "egomotion.traj has 7 numbers a line")
        check([vid + "_" + l[0] for l in lines] == ids, "egomotion.traj timestamps are the frames'")
    with open(os.path.join(o, "summary.json")) as f:
        s = json.load(f)
    return s


def main():
    a = parse_cli_args("--depth-only")
    M, Wt = a.mmism, a.weights
    scenes = os.path.join(a.work, "scenes")
    run([M, "synth", "--out", scenes, "--scenes", "2", "--frames", "3", "--seed", "3"], expect=0)
    scene_dirs = sorted(os.path.join(scenes, d) for d in os.listdir(scenes))
    check(len(scene_dirs) == 2, "synth made 2 scenes")

    # --- run, every task --------------------------------------------------------------------
    out = os.path.join(a.work, "out")
    p = run([M, "run", "--weights", Wt, "--out", out, "--threads", "2", scenes], expect=0)
    check("fps" in p.stderr, "progress line with fps on stderr")
    for sd in scene_dirs:
        s = check_scene_outputs(out, sd)
        check(s["frames_done"] == 3 and s["frames_failed"] == 0 and s["failed"] == [], "summary: 3 done")
        check(len(s["weights_checksum"]) == 16, "summary: weights checksum")
        check(s["random_init"] is True, "summary: random_init of export.py --random weights")
        check(any(st["name"] == "total" for st in s["stage_ms_mean"]), "summary: stage times")

    # --- resume: nothing redone -------------------------------------------------------------
    def stamps(root):
        r = {}
        # Only the per-frame folders, judged below root: the checkout's own path may contain
        # "/depth" (a worktree named depth) and must not pull in summary.json.
        per_frame = {"meta", "depth", "seg", "boxes", "vis"}
        for dp, _, fs in os.walk(root):
            for f in fs:
                if per_frame & set(os.path.relpath(dp, root).split(os.sep)):
                    st = os.stat(os.path.join(dp, f))
                    r[os.path.join(dp, f)] = (st.st_ino, st.st_mtime_ns)
        return r
    before = stamps(out)
    with open(os.path.join(out, os.path.basename(scene_dirs[0]), "poses.json")) as f:
        poses_before = json.load(f)
    with open(os.path.join(out, os.path.basename(scene_dirs[0]), "egomotion.traj")) as f:
        traj_before = f.read()
    run([M, "run", "--weights", Wt, "--out", out, "--resume", scenes], expect=0)
    check(stamps(out) == before, "--resume rewrote no per-frame output")
    for sd in scene_dirs:
        s = check_scene_outputs(out, sd)
        check(s["frames_resumed"] == 3 and s["frames_done"] == 3, "summary after --resume: 3 resumed")
    with open(os.path.join(out, os.path.basename(scene_dirs[0]), "poses.json")) as f:
        check(json.load(f) == poses_before, "--resume keeps poses.json")
    with open(os.path.join(out, os.path.basename(scene_dirs[0]), "egomotion.traj")) as f:
        check(f.read() == traj_before, "--resume keeps egomotion.traj")

    # --- resume after losing one frame's outputs: exactly that frame is redone ----------------
    vid0 = os.path.basename(scene_dirs[0])
    lost = frame_ids(scene_dirs[0])[2]
    os.remove(os.path.join(out, vid0, "meta", lost + ".json"))
    run([M, "run", "--weights", Wt, "--out", out, "--resume", scenes], expect=0)
    with open(os.path.join(out, vid0, "summary.json")) as f:
        s = json.load(f)
    check(s["frames_resumed"] == 2 and s["frames_done"] == 3, "resume redoes the one incomplete frame")
    with open(os.path.join(out, vid0, "egomotion.traj")) as f:
        traj_after = f.read()
    t0 = np.array([[float(x) for x in l.split()] for l in traj_before.splitlines()])
    t1 = np.array([[float(x) for x in l.split()] for l in traj_after.splitlines()])
    check(t0.shape == t1.shape and np.allclose(t0, t1, atol=1e-5),
          "ego-motion chain after a partial resume equals the uninterrupted one")

    # --- a corrupted frame -------------------------------------------------------------------
    bad_root = os.path.join(a.work, "bad_scenes")
    shutil.copytree(scenes, bad_root)
    bad_scene = os.path.join(bad_root, vid0)
    bad_id = frame_ids(bad_scene)[1]
    with open(os.path.join(bad_scene, vid0 + "_frames", "lowres_wide", bad_id + ".png"), "wb") as f:
        f.write(b"this is not a PNG file at all" * 10)
    out_bad = os.path.join(a.work, "out_bad")
    run([M, "run", "--weights", Wt, "--out", out_bad, "--no-vis", bad_root], expect=1)
    with open(os.path.join(out_bad, vid0, "summary.json")) as f:
        s = json.load(f)
    check(s["frames_done"] == 2 and s["frames_failed"] == 1, "corrupt frame: 2 done, 1 failed")
    check(len(s["failed"]) == 1 and s["failed"][0]["image_id"] == bad_id and
          bad_id + ".png" in s["failed"][0]["reason"], "corrupt frame named with the file in the reason")
    check(not os.path.exists(os.path.join(out_bad, vid0, "depth", bad_id + ".png")), "no output for it")
    with open(os.path.join(out_bad, os.path.basename(scene_dirs[1]), "summary.json")) as f:
        check(json.load(f)["frames_done"] == 3, "the other scene is complete")

    # --- shards, --every, --save-points, tasks subset ------------------------------------------
    out_sh = os.path.join(a.work, "out_shard")
    for i in range(2):
        run([M, "run", "--weights", Wt, "--out", out_sh, "--shard", f"{i}/2", "--tasks", "depth",
             "--no-vis", scenes], expect=0)
        if i == 0:
            check(scene_outputs(out_sh) == [os.path.basename(scene_dirs[0])], "shard 0/2 = the first scene only")
    check(scene_outputs(out_sh) == [os.path.basename(d) for d in scene_dirs], "2 shards cover both scenes")
    for sd in scene_dirs:
        with open(os.path.join(out_sh, os.path.basename(sd), "summary.json")) as f:
            s = json.load(f)
        check(s["frames_done"] == 3 and s["shard"] in ("0/2", "1/2"), "each scene in one shard")
    out_ev = os.path.join(a.work, "out_every")
    run([M, "run", "--weights", Wt, "--out", out_ev, "--every", "2", "--tasks", "depth,det",
         "--save-points", "--no-vis", scene_dirs[0]], expect=0)
    with open(os.path.join(out_ev, vid0, "summary.json")) as f:
        s = json.load(f)
    check(s["frames_selected"] == 2 and s["done"] == [frame_ids(scene_dirs[0])[k] for k in (0, 2)],
          "--every 2 takes frames 0 and 2")
    ply = os.path.join(out_ev, vid0, "points", frame_ids(scene_dirs[0])[0] + ".ply")
    if check(os.path.isfile(ply), "--save-points wrote a PLY"):
        with open(ply, "rb") as f:
            head = f.read(4096)
        check(head.startswith(b"ply\n") and b"binary_little_endian" in head and b"red" in head,
              "PLY header: binary, coloured")

    # --- eval -------------------------------------------------------------------------------
    mj = os.path.join(a.work, "metrics.json")
    run([M, "eval", "--pred", out, "--gt", scenes, "--json", mj], expect=0)
    if check(os.path.isfile(mj), "eval wrote its json"):
        with open(mj) as f:
            json.load(f)

    # --- dump ---------------------------------------------------------------------------------
    dd = os.path.join(a.work, "dump")
    ts = frame_ids(scene_dirs[0])[0].split("_", 1)[1]
    run([M, "dump", "--weights", Wt, "--scene", scene_dirs[0], "--ts", ts, "--tensor",
         "head_depth.depth", "backbone_pc.sa1_inds", "head_seg.labels", "input.rgb", "--out", dd], expect=0)
    d = np.load(os.path.join(dd, "head_depth.depth.npy"))
    check(d.dtype == np.float32 and d.shape == (1, 1, 192, 256), "dump depth float32 [1,1,192,256]")
    i1 = np.load(os.path.join(dd, "backbone_pc.sa1_inds.npy"))
    check(i1.dtype == np.int32 and i1.shape == (2048,), "dump sa1_inds int32 [2048]")
    lab = np.load(os.path.join(dd, "head_seg.labels.npy"))
    check(lab.dtype == np.int32 and lab.size == 192 * 256, "dump labels int32")
    # The same frame from loose files reads the same (no pose: only 2D outputs compare).
    dd2 = os.path.join(a.work, "dump_files")
    fr = os.path.join(scene_dirs[0], vid0 + "_frames")
    fid = frame_ids(scene_dirs[0])[0]
    run([M, "dump", "--weights", Wt, "--rgb", os.path.join(fr, "lowres_wide", fid + ".png"),
         "--depth", os.path.join(fr, "lowres_depth", fid + ".png"),
         "--pincam", os.path.join(fr, "lowres_wide_intrinsics", fid + ".pincam"),
         "--tensor", "head_depth.depth", "--tasks", "depth", "--out", dd2], expect=0)
    check(np.array_equal(np.load(os.path.join(dd2, "head_depth.depth.npy")), d), "dump --rgb/--depth/--pincam = --scene")
    run([M, "dump", "--weights", Wt, "--scene", scene_dirs[0], "--ts", ts, "--tensor", "no.such",
         "--out", dd], expect=2)  # an unknown name is a usage error (tests/cli/cli_usage.py)
    run([M, "dump", "--weights", Wt, "--scene", scene_dirs[0], "--ts", ts, "--tasks", "depth",
         "--tensor", "head_seg.logits", "--out", dd], expect=1)  # a name these tasks do not compute

    # --- verify -----------------------------------------------------------------------------
    p = run([M, "verify", Wt], expect=0)
    check("head_depth.depth" in p.stdout and "det.boxes" in p.stdout, "verify lists per-tensor results")
    run([M, "verify", a.depth_only], expect=2)
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "weights_format"))
    import mmism_weights
    tensors, meta, cfg = mmism_weights.load(Wt)
    tensors["selftest.head_seg.logits"] = tensors["selftest.head_seg.logits"] + 0.01
    bad_w = os.path.join(a.work, "perturbed.safetensors")
    mmism_weights.save(bad_w, tensors, cfg, metadata_extra={"selftest": "1"})
    p = run([M, "verify", bad_w], expect=1)
    check("FAIL" in p.stdout and "head_seg.logits" in p.stdout, "verify names the perturbed tensor")

    # --- usage errors ---------------------------------------------------------------------------
    run([M, "run", "--weights", os.path.join(a.work, "nope.safetensors"), "--out", out, scenes], expect=2)
    run([M, "run", "--weights", Wt, "--out", out, "--shard", "2/2", scenes], expect=2)
    run([M, "run", "--weights", Wt, "--out", out, os.path.join(a.work, "no_such_root")], expect=2)
    run([M, "run", "--weights", a.depth_only, "--out", out, "--tasks", "seg", scenes], expect=2)
    run([M, "run", "--weights", Wt, scenes], expect=2)
    run([M, "frobnicate"], expect=2)

    finish("cli end-to-end")


if __name__ == "__main__":
    main()
