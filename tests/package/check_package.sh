#!/usr/bin/env bash
# Installs the built core into a temporary prefix, builds tests/package/consumer against it with
# find_package(mmism), and runs it on a weights file: `find_package(mmism)` keeps working.
set -euo pipefail
build=$1 src=$2 weights=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log" 2>&1 || { cat "$work/install.log"; exit 1; }
cmake -S "$src/tests/package/consumer" -B "$work/b" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release > "$work/configure.log" 2>&1 || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/b" > "$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
out=$("$work/b/consumer" "$weights")
echo "consumer: $out"
[ "$out" = "depth,seg,pose,det,ego" ]
