"""`mmism bench --contend busy|twin` starts its competitor, reports the contended frame times
beside the uncontended ones, and stops the competitor before it exits (stdlib only).

  --mmism BIN --weights FILE --work DIR

No timing is checked (timings belong in `mmism bench`, not in tests): only that the contended
numbers are there and no competitor outlives the bench. The weights are copied to a path of this
test's own, so a leftover competitor is recognised by its command line.
"""
import json
import os
import shutil

from cli_common import check, finish, parse_cli_args, run


def processes_naming(needle):
    """pids whose command line contains `needle` (zombies have none)."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                if needle.encode() in f.read():
                    found.append(int(pid))
        except OSError:
            pass
    return found


def main():
    a = parse_cli_args()
    weights = os.path.join(a.work, "contend_weights.safetensors")
    shutil.copyfile(a.weights, weights)
    for kind in ("busy", "twin"):
        out = os.path.join(a.work, kind + ".json")
        p = run([a.mmism, "bench", "--weights", weights, "--iters", "1", "--warmup", "0", "--threads", "1",
                 "--contend", kind, "--json", out], expect=0)
        check(f"contended ({kind})" in p.stdout, f"{kind}: contended line printed")
        with open(out) as f:
            runs = json.load(f)["runs"]
        c = runs[0].get("contended", {})
        check(c.get("competitor") == kind and c.get("frame_ms_median", 0) > 0 and c.get("frame_ms_p90", 0) > 0,
              f"{kind}: contended median and p90 in the JSON: {c}")
        check(not processes_naming(weights), f"{kind}: no competitor left running: {processes_naming(weights)}")
    p = run([a.mmism, "bench", "--weights", weights, "--contend", "sideways"], expect=2)
    check("sideways" in p.stderr, f"unknown competitor is a usage error: {p.stderr.strip()}")
    finish("cli_bench_contend")


if __name__ == "__main__":
    main()
