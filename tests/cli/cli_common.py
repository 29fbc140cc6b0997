"""Helpers shared by the CLI tests: recorded checks, running the CLI, the final verdict."""
import os
import subprocess
import sys

FAILURES = []


def check(cond, what):
    if not cond:
        FAILURES.append(what)
        print("FAIL:", what, flush=True)
    return cond


def run(args, expect=None, env=None, **kw):
    """Runs args; a different exit code than `expect` is a failure (output printed)."""
    full_env = None
    if env:
        full_env = dict(os.environ)
        full_env.update(env)
    p = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=full_env, **kw)
    if expect is not None and p.returncode != expect:
        print("$", " ".join(args), "\n", p.stdout[-3000:], "\n", p.stderr[-3000:], flush=True)
        check(False, f"exit {p.returncode} != {expect}: {' '.join(args[:3])}")
    return p


def finish(name):
    if FAILURES:
        print(f"{name}: {len(FAILURES)} failure(s)")
        sys.exit(1)
    print(f"{name}: all checks passed")
