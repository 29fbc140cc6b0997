"""tools/demo on the shipped model: synthesises the held-out scenes, runs, evaluates, and prints
the metrics with the baseline row; the numbers are those of a trained model (well above what
random weights give: pixel accuracy 0.001, mAP 0, pose AP 0 on the same scenes)."""
import json
import os
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "common"))
from script_checks import check, finish  # noqa: E402

SRC = os.environ["MMISM_SOURCE_DIR"]
tmp = tempfile.mkdtemp(prefix="mmism_demo_")
try:
    env = dict(os.environ, MMISM=os.environ["MMISM_CLI"], MMISM_DEMO_DIR=tmp)
    p = subprocess.run([os.path.join(SRC, "tools", "demo")], env=env, text=True,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=800)
    out = p.stdout
    check(p.returncode == 0, f"tools/demo exit {p.returncode}\n{out[-3000:]}")
    check("baseline lidar-bilinear" in out, "the eval table has no baseline row")
    check("identity  RPE" in out, "the eval table has no ego-motion baseline row")
    check("RANDOM" not in out, "the demo ran random weights")
    m = json.load(open(os.path.join(tmp, "out", "metrics.json")))
    print(json.dumps(m, indent=1)[:4000])
    check(m["depth"]["frames"] == 60, "depth scored on 60 frames")
    # Trained, not random: far above random weights, below what the model card reports.
    check(m["depth"]["abs_rel"] < 0.1, f"depth AbsRel {m['depth']['abs_rel']}")
    check(m["seg"]["accuracy"] > 0.7, f"seg pixel accuracy {m['seg']['accuracy']}")
    n = len([f for d in os.listdir(os.path.join(tmp, "out")) if os.path.isdir(os.path.join(tmp, "out", d))
             for f in os.listdir(os.path.join(tmp, "out", d, "vis"))])
    check(n == 60, f"{n} panels instead of 60")
finally:
    shutil.rmtree(tmp, ignore_errors=True)
finish("demo_end_to_end")
