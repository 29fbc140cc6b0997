"""Validation through the deployed path: export the checkpoint with tools/export, run the C++
`mmism run` on the validation scenes, score with `mmism eval`; the numbers are the C++ ones."""
import json
import os
import subprocess

TOOLS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class ValidationError(Exception):
    pass


def default_cli():
    return os.environ.get("MMISM_CLI") or os.path.join(TOOLS, "..", "build", "mmism")


def _run(cmd, log):
    with open(log, "a") as f:
        f.write("$ " + " ".join(cmd) + "\n")
        f.flush()
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    return r.returncode


def validate(checkpoint, val_roots, out_dir, cli=None, threads=2):
    """-> metrics dict of `mmism eval --json`. Writes out_dir/model.safetensors, out_dir/run/,
    out_dir/metrics.json, out_dir/val.log (every command and its output)."""
    cli = cli or default_cli()
    if not os.path.isfile(cli):
        raise ValidationError(f"{cli}: no mmism command line (build it: ./tools/build)")
    os.makedirs(out_dir, exist_ok=True)
    log = os.path.join(out_dir, "val.log")
    weights = os.path.join(out_dir, "model.safetensors")
    if _run([os.path.join(TOOLS, "export"), checkpoint, "--out", weights], log) != 0:
        raise ValidationError(f"tools/export {checkpoint} failed (see {log})")
    run_dir = os.path.join(out_dir, "run")
    metrics = os.path.join(out_dir, "metrics.json")
    for root in val_roots:
        rc = _run([cli, "run", "--weights", weights, "--out", run_dir, "--threads", str(threads),
                   "--no-vis", "--no-progress", root], log)
        if rc not in (0, 1):  # 1 = some frames failed, named in summary.json
            raise ValidationError(f"mmism run on {root} failed with exit code {rc} (see {log})")
    result = {}
    for root in val_roots:
        if _run([cli, "eval", "--pred", run_dir, "--gt", root, "--json", metrics], log) != 0:
            raise ValidationError(f"mmism eval on {root} failed (see {log})")
        with open(metrics) as f:
            result[root] = json.load(f)
    return result[val_roots[0]] if len(val_roots) == 1 else result
