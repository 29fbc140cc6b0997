"""Weights files for the model API and CLI tests, written by tools/export.py (random weights,
seed 0): random.safetensors (every task, with the self-test vector) and depth_only.safetensors
(--tasks depth), into --out."""
import argparse
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
EXPORT = os.path.join(HERE, "..", "..", "tools", "export.py")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", required=True)
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    jobs = [("random.safetensors", ["--selftest"]), ("depth_only.safetensors", ["--tasks", "depth"])]
    for name, extra in jobs:
        cmd = [sys.executable, EXPORT, "--random", "--seed", "0", "--out", os.path.join(a.out, name)] + extra
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    print("wrote", ", ".join(n for n, _ in jobs), "to", a.out)


if __name__ == "__main__":
    main()
