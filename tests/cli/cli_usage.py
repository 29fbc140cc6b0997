"""Usage messages of the `mmism` CLI (stdlib only).

  --mmism BIN --weights FILE (every task, with self-test) --depth-only FILE (no self-test) --work DIR

Defaults in every --help; range errors in English; unknown commands, options and tensor names
named with close matches (exit 2); `dump --list` names every tensor with its shape; a file that
is not safetensors says so; "already done" only with --resume; verify's hint names tools/export;
without mmism-io.so beside it, `info` works and `synth` / `run` name the missing or broken plugin.
"""
import argparse
import os
import re
import shutil
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "common"))
from script_checks import check, finish, run  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    for opt in ("--mmism", "--weights", "--depth-only", "--work"):
        ap.add_argument(opt, required=True)
    a = ap.parse_args()
    M, W = a.mmism, a.weights
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    scenes = os.path.join(a.work, "scenes")
    out = os.path.join(a.work, "out")
    run([M, "synth", "--out", scenes, "--scenes", "1", "--frames", "2", "--seed", "5"], 0)
    scene = os.path.join(scenes, sorted(os.listdir(scenes))[0])

    # --- defaults in every --help -----------------------------------------------------------
    defaults = {"run": ["--every", "--threads", "--shard"], "bench": ["--iters", "--warmup", "--threads"],
                "verify": ["--threads"], "dump": ["--threads"], "synth": ["--scenes", "--frames", "--seed"]}
    for cmd, opts in defaults.items():
        text = run([M, cmd, "--help"], 0).stdout
        for opt in opts:
            line = next((l for l in text.splitlines() if l.strip().startswith(opt + " ")), "")
            check(re.search(r"=\S", line), f"{cmd} --help shows the default of {opt}: {line!r}")
    check("--every" in run([M, "run", "--help"], 0).stdout, "run --help lists --every")

    # --- range errors -------------------------------------------------------------------------
    p = run([M, "run", "--weights", W, "--out", out, "--every", "0", scene], 2)
    check("--every must be >= 1, got 0" in p.stderr, f"--every 0 reads like English: {p.stderr!r}")
    p = run([M, "synth", "--out", scenes, "--frames", "-3"], 2)
    check("--frames must be >= 1" in p.stderr, f"--frames -3: {p.stderr!r}")

    # --- unknown commands and options ----------------------------------------------------------
    p = run([M, "runn"], 2)
    check("unknown command 'runn'; did you mean 'run'?" in p.stderr, f"runn: {p.stderr!r}")
    p = run([M, "frobnicate"], 2)
    check("unknown command 'frobnicate'" in p.stderr and "did you mean" not in p.stderr,
          f"frobnicate: {p.stderr!r}")
    p = run([M, "run", "--weights", W, "--out", out, "--evry", "2", scene], 2)
    check("unknown option '--evry'; did you mean '--every'?" in p.stderr, f"--evry: {p.stderr!r}")
    p = run([M, "dump", "--weight", W, "--list"], 2)
    check("did you mean '--weights'?" in p.stderr, f"--weight: {p.stderr!r}")
    p = run([M, "info", W, "extra"], 2)
    check("unexpected argument 'extra'" in p.stderr, f"info FILE extra: {p.stderr!r}")
    check(run([M], 2).stderr.strip() != "", "no command prints the help")

    # --- dump --list and tensor names -----------------------------------------------------------
    p = run([M, "dump", "--weights", W, "--list"], 0)
    listed = dict(l.split(" ", 1) for l in p.stdout.splitlines() if l)
    for name, shape in {"backbone_rgb.c1": "[1, 32, 96, 128]", "neck.p2": "[1, 64, 48, 64]",
                        "head_seg.labels": "[1, 192, 256]", "head_pose.hm": "[1, 1, 48, 64]",
                        "backbone_pc.sa1_inds": "[2048]", "pnet.scores": "[256, 114]"}.items():
        check(listed.get(name) == shape, f"dump --list: {name} {listed.get(name)!r} != {shape}")
    shaped = [n for n, s in listed.items() if s.startswith("[")]
    check(len(shaped) >= 45, f"dump --list: {len(shaped)} tensors with a shape")
    p = run([M, "dump", "--weights", W, "--scene", scene, "--ts", "0", "--list"], 2)
    check("no frame with timestamp" in p.stderr, f"dump --list with a bad --ts: {p.stderr!r}")
    p = run([M, "dump", "--weights", W, "--list", "--tensor", "head_depth.dpth"], 2)
    check("unknown tensor 'head_depth.dpth'; did you mean 'head_depth.depth'" in p.stderr,
          f"mistyped tensor: {p.stderr!r}")
    p = run([M, "dump", "--weights", W, "--rgb", "x.png", "--pincam", "x.pincam", "--tensor", "neck.p9",
             "--out", out], 2)
    check("'neck.p2'" in p.stderr and "--list" in p.stderr, f"neck.p9: {p.stderr!r}")

    # --- not a safetensors file -------------------------------------------------------------------
    fake = os.path.join(a.work, "picture.safetensors")
    with open(fake, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + bytes(100))
    for cmd in (["info", fake], ["verify", fake], ["run", "--weights", fake, "--out", out, scene]):
        p = run([M] + cmd, 2)
        check("not a safetensors file" in p.stderr, f"{cmd[0]} on a PNG: {p.stderr!r}")

    # --- "already done" only with --resume ----------------------------------------------------------
    args = [M, "run", "--weights", W, "--out", out, "--tasks", "depth", "--no-vis", "--no-progress", scene]
    p = run(args, 0)
    check("already done" not in p.stdout + p.stderr, f"no 'already done' without --resume: {p.stdout!r}")
    p = run(args + ["--resume"], 0)
    check("2 already done (--resume)" in p.stdout, f"'already done' with --resume: {p.stdout!r}")

    # --- verify's hint -----------------------------------------------------------------------------
    p = run([M, "verify", a.depth_only], 2)
    check("tools/export" in p.stderr and "--selftest" in p.stderr and "export.py" not in p.stderr,
          f"verify hint names tools/export: {p.stderr!r}")

    # --- the I/O plugin (tools/cli/io_commands.h) --------------------------------------------------
    # The executable alone: the core commands run, the image commands say what is missing.
    lone = os.path.join(a.work, "lone")
    os.makedirs(lone)
    shutil.copy(M, lone)
    L = os.path.join(lone, os.path.basename(M))
    run([L, "info", W], 0)
    p = run([L, "synth", "--out", os.path.join(a.work, "s2")], 2)
    check("cannot load mmism-io.so" in p.stderr and os.path.join(lone, "mmism-io.so") in p.stderr
          and "not there" in p.stderr, f"synth without the plugin: {p.stderr!r}")
    check(not os.path.exists(os.path.join(a.work, "s2")), "synth without the plugin writes nothing")
    with open(os.path.join(lone, "mmism-io.so"), "w") as f:
        f.write("not a shared library\n")
    p = run([L, "run", "--weights", W, "--out", out, scene], 2)
    check("cannot load mmism-io.so" in p.stderr and "mmism-io.so" in p.stderr.split("Tried:")[-1],
          f"run with a broken plugin names it: {p.stderr!r}")

    finish("cli usage")


if __name__ == "__main__":
    main()
