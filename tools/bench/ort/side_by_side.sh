#!/bin/sh
# RegNetX-400MF trunk at 192x256: ONNX Runtime vs mmism, 1 and 2 threads, interleaved for ROUNDS
# rounds so machine noise hits both alike. Compare the ratios, not the absolute times.
#   tools/bench/ort/side_by_side.sh BUILD_DIR [ROUNDS]
# Needs: npm install here (ONNXRUNTIME_NODE_INSTALL=skip npm install), the ONNX file
# (export_onnx.py) and BUILD_DIR/tools/bench/bench_net2d.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?usage: side_by_side.sh BUILD_DIR [ROUNDS]}
rounds=${2:-3}
weights=${MMISM_WEIGHTS:-$build/golden/net2d/net2d_f32.safetensors}
[ -f "$here/regnet_x_400mf_trunk.onnx" ] || /usr/bin/python3 "$here/export_onnx.py" --weights "$weights"
i=0
while [ "$i" -lt "$rounds" ]; do
  node "$here/bench_ort.js" "$here/regnet_x_400mf_trunk.onnx" 2 | grep '^ORT'
  MMISM_WEIGHTS=$weights "$build/tools/bench/bench_net2d" --benchmark_filter='BM_RegNetTrunk' \
    --benchmark_min_time=2 2>/dev/null | grep '^BM_' | sed 's/^/mmism /'
  i=$((i + 1))
done
