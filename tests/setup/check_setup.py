"""Checks of the set-up scripts (stdlib only).

  --repo DIR --work DIR

- tools/python-env: torch and numpy load Debian's OpenBLAS even when the process starts with the
  reference BLAS first on LD_LIBRARY_PATH (as it would with the system alternative pointing at
  it), and the system alternative is not in manual mode (nothing switched it);
- tools/setup: the default and `python` groups hold no clang, libFuzzer or cross compiler;
  `--test` adds them; an unknown group is an error;
- tools/build: a nested BUILD_DIR (work/a/b/c) configures.
"""
import argparse
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "common"))
from script_checks import check, finish  # noqa: E402


def loaded_blas(repo, env):
    code = ("import torch, numpy\n"
            "torch.set_num_threads(1)\n"
            "numpy.ones((8, 8)) @ numpy.ones((8, 8))\n"
            "print('\\n'.join(sorted({l.split()[-1] for l in open('/proc/self/maps') if 'blas' in l})))\n")
    p = subprocess.run([os.path.join(repo, "tools", "python-env"), "-c", code], env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    check(p.returncode == 0, f"python-env runs torch + numpy: {p.stderr[-500:]}")
    return p.stdout.split()


def setup_list(repo, *args):
    p = subprocess.run([os.path.join(repo, "tools", "setup"), "--list", *args],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return p.returncode, p.stdout.split()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repo", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)

    # --- OpenBLAS per process -------------------------------------------------------------------
    env = dict(os.environ)
    ref = [d for d in ("/usr/lib/x86_64-linux-gnu/blas", "/usr/lib/aarch64-linux-gnu/blas") if os.path.isdir(d)]
    env["LD_LIBRARY_PATH"] = ":".join(ref + [env["LD_LIBRARY_PATH"]] if env.get("LD_LIBRARY_PATH") else ref)
    libs = loaded_blas(a.repo, env)
    blas = [l for l in libs if os.path.basename(l).startswith("libblas.so")]
    check(blas and all("openblas" in l for l in blas), f"libblas.so.3 comes from OpenBLAS: {libs}")
    check(not any("/blas/" in l for l in libs), f"the reference BLAS is not loaded: {libs}")
    p = subprocess.run(["update-alternatives", "--query", "libblas.so.3-x86_64-linux-gnu"],
                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    if p.returncode == 0:
        check("Status: auto" in p.stdout, "the system BLAS alternative is left in auto mode")

    # --- package groups -------------------------------------------------------------------------
    heavy = {"clang", "libclang-rt-14-dev", "libomp-dev", "g++-aarch64-linux-gnu", "qemu-user-static"}
    for group in ([], ["python"]):
        rc, pkgs = setup_list(a.repo, *group)
        check(rc == 0 and "cmake" in pkgs and not heavy & set(pkgs), f"setup --list {group}: {pkgs}")
    rc, pkgs = setup_list(a.repo, "python")
    check("python3-torch" in pkgs and "libgtest-dev" not in pkgs, f"setup --list python: {pkgs}")
    rc, pkgs = setup_list(a.repo, "--test")
    check(rc == 0 and heavy <= set(pkgs) and "libgtest-dev" in pkgs, f"setup --list --test: {pkgs}")
    env = dict(os.environ, MMISM_WITH_CROSS="0", MMISM_WITH_FUZZ="0")
    p = subprocess.run([os.path.join(a.repo, "tools", "setup"), "--list", "--test"], env=env,
                       stdout=subprocess.PIPE, text=True)
    check(not heavy & set(p.stdout.split()), f"MMISM_WITH_CROSS=0 MMISM_WITH_FUZZ=0: {p.stdout.split()}")
    rc, _ = setup_list(a.repo, "bogus")
    check(rc != 0, "setup --list bogus fails")

    # --- nested BUILD_DIR ---------------------------------------------------------------------------
    nested = os.path.join(a.work, "a", "b", "c")
    env = dict(os.environ, BUILD_DIR=nested,
               CMAKE_ARGS="-DMMISM_BUILD_IO=OFF -DMMISM_BUILD_TESTS=OFF -DMMISM_BUILD_BENCH=OFF")
    p = subprocess.run([os.path.join(a.repo, "tools", "build"), "--target", "help"], env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    check(p.returncode == 0 and os.path.isfile(os.path.join(nested, "CMakeCache.txt")),
          f"tools/build with BUILD_DIR=a/b/c: {p.stdout[-500:]} {p.stderr[-500:]}")

    finish("setup scripts")


if __name__ == "__main__":
    main()
