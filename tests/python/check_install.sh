#!/usr/bin/env bash
# `import mmism` after installing, from outside the source tree, both ways of docs/python.md:
# `cmake --install` into a prefix (site-packages folder on PYTHONPATH) and `pip install tools`
# (into a --target folder: no network, no system site-packages touched).
#   check_install.sh BUILD_DIR SOURCE_DIR PYTHON WORK_DIR WEIGHTS
set -euo pipefail
build=$(cd "$1" && pwd) src=$(cd "$2" && pwd) py=$3 work=$4 weights=$(realpath "$5")
rm -rf "$work" && mkdir -p "$work" && cd "$work"
check='import mmism, mmism.point_ops, numpy as np, sys
m = mmism.Model(sys.argv[1], threads=1)
assert m.tasks and mmism.point_ops.furthest_point_sample(np.ones((4, 3), np.float32), 2).tolist() == [0, 0]
assert mmism.__file__.startswith(sys.argv[2]), mmism.__file__
print("imported", mmism.__file__)'

cmake --install "$build" --prefix "$work/prefix" > install.log
site=$("$py" -c 'import sys; print(f"lib/python{sys.version_info[0]}.{sys.version_info[1]}/site-packages")')
PYTHONPATH="$work/prefix/$site" "$py" -c "$check" "$weights" "$work/prefix/$site"

# tools/pyproject.toml takes the module from build/python: only that build directory can check it.
if [ "$build" != "$src/build" ]; then echo "pip install tools: skipped ($build is not $src/build)"; exit 0; fi
"$py" -m pip install --quiet --no-build-isolation --no-deps --no-index --target "$work/pip" "$src/tools" > pip.log 2>&1 \
  || { cat pip.log; exit 1; }
PYTHONPATH="$work/pip" "$py" -c "$check" "$weights" "$work/pip"
PYTHONPATH="$work/pip" "$py" -c 'import mmism_ref.point_ops, mmism_weights; print("mmism_ref, mmism_weights ok")'
