"""The CLI tests' helpers: recorded checks, running the CLI, the final verdict — the shared ones
of tests/common/script_checks.py."""
import argparse
import os
import shutil
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "common"))
from script_checks import FAILURES, check, finish, run  # noqa: E402,F401


def parse_cli_args(*extra):
    """The CLI tests' arguments (--mmism, --weights, --work, plus `extra` required ones), with
    --work emptied and created afresh."""
    ap = argparse.ArgumentParser()
    for name in ("--mmism", "--weights", *extra, "--work"):
        ap.add_argument(name, required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    return a


def synth_one_scene(mmism, work, frames, seed):
    """`mmism synth` of one scene under WORK/scenes -> (scene folder, video id, frame ids)."""
    scenes = os.path.join(work, "scenes")
    run([mmism, "synth", "--out", scenes, "--scenes", "1", "--frames", str(frames),
         "--seed", str(seed)], expect=0)
    scene = os.path.join(scenes, sorted(os.listdir(scenes))[0])
    vid = os.path.basename(scene)
    ids = sorted(f[:-4] for f in os.listdir(os.path.join(scene, vid + "_frames", "lowres_wide")))
    return scene, vid, ids
