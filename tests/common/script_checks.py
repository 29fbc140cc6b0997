"""Helpers of the Python test scripts: collect failed checks, run commands, report at the end."""
import os
import subprocess
import sys

FAILURES = []


def check(cond, what):
    """Records `what` as a failure unless `cond` holds; returns `cond`."""
    if not cond:
        FAILURES.append(what)
        print("FAIL:", what, flush=True)
    return cond


def run(args, expect=None, env=None, **kw):
    """Runs a command (text output captured); `env` adds to the inherited environment; with
    `expect`, an other exit code is a failure (the output is printed)."""
    full_env = dict(os.environ, **env) if env else None
    p = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=full_env, **kw)
    if expect is not None and p.returncode != expect:
        print("$", " ".join(args), "\n", p.stdout[-3000:], "\n", p.stderr[-3000:], flush=True)
        check(False, f"exit {p.returncode} != {expect}: {' '.join(args[:4])}")
    return p


def finish(name):
    """Exits 1 if any check failed."""
    if FAILURES:
        print(f"{name}: {len(FAILURES)} check(s) failed")
        sys.exit(1)
    print(f"{name}: all checks passed")
