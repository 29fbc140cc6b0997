#!/usr/bin/env bash
# Installs the build into a temporary prefix and, as an app would, builds tests/package/consumer
# against it with find_package(mmism) alone: a C++ consumer (mmism::mmism + mmism::io) run on a
# scene made by the installed `mmism synth`, and a C consumer of the C API.
# The consumer may not find what the public headers do not need: Eigen3 and nlohmann_json
# never, OpenMP and OpenCV only for the static libraries (SHARED=1: the shared ones).
set -euo pipefail
build=$1 src=$2 weights=$3 shared=${4:-0}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() {  # run LOG CMD...: quiet unless it fails
  local log=$work/$1.log
  shift
  "$@" > "$log" 2>&1 || { cat "$log"; exit 1; }
}
run install cmake --install "$build" --prefix "$work/prefix"
[ -x "$work/prefix/bin/mmism" ] || { echo "cmake --install did not install bin/mmism"; exit 1; }
run synth "$work/prefix/bin/mmism" synth --out "$work/scenes" --scenes 1 --frames 2 --seed 3
scene=$(find "$work/scenes" -mindepth 1 -maxdepth 1 -type d | head -n 1)
hidden=(-DCMAKE_DISABLE_FIND_PACKAGE_Eigen3=ON -DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON)
if [ "$shared" = 1 ]; then
  hidden+=(-DCMAKE_DISABLE_FIND_PACKAGE_OpenMP=ON -DCMAKE_DISABLE_FIND_PACKAGE_OpenCV=ON)
  # The shared libraries export the public API and nothing of the insides.
  # (the name each symbol defines: no address, type, "vtable for" or parameter list)
  leaked=$(nm -DC --defined-only "$work"/prefix/lib*/libmmism*.so |
           sed -E 's/^[0-9a-f]+ [A-Za-z] //; s/^(typeinfo name for|typeinfo for|vtable for) //; s/\(.*//' |
           grep -oE '^mmism::[A-Za-z_0-9]+' | sort -u |
           grep -vxE 'mmism::(Model|State|Tasks|Error|version|ArkitScene|FrameData)' || true)
  [ -z "$leaked" ] || { echo "internal symbols exported: $leaked"; exit 1; }
fi
run configure cmake -S "$src/tests/package/consumer" -B "$work/b" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release "${hidden[@]}"
run build cmake --build "$work/b"
out=$("$work/b/consumer" "$weights" "$scene")
echo "$out"
[ "$(grep -c ' boxes, depth at the centre ' <<< "$out")" = 2 ]
grep -q "tasks depth,seg,pose,det,ego$" <<< "$out"
out_c=$("$work/b/consumer_c" "$weights")
echo "$out_c"
[ "$out_c" = "c: depth yes, labels yes" ]
