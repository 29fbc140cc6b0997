#!/usr/bin/env bash
# A native build (-march=native) and a portable one (runtime ISA dispatch, src/kernels/isa.h)
# side by side: `mmism bench --fixed-threads` of each on the same weights, interleaved round by
# round, the portable build at the level it picks and at MMISM_ISA=avx2 and =sse.
#   native_vs_portable.sh NATIVE_MMISM PORTABLE_MMISM WEIGHTS [ITERS (30)] [ROUNDS (1)] [THREADS (2)]
# Prints the median frame at 1 and THREADS threads of every configuration (best round) with its
# ratio to native, then the per-stage milliseconds at THREADS threads. The benches' own output
# and JSON stay in $OUT (default: a new folder under /tmp). Run it alone on the machine (or
# under the bench lock), never beside a build.
set -euo pipefail
[ $# -ge 3 ] || { sed -n 2,9p "$0" >&2; exit 2; }
native=$1 portable=$2 weights=$3 iters=${4:-30} rounds=${5:-1} threads=${6:-2}
out=${OUT:-$(mktemp -d /tmp/native_vs_portable.XXXXXX)}
mkdir -p "$out"
configs=(native portable portable-avx2 portable-sse)
for ((r = 1; r <= rounds; r++)); do
  for c in "${configs[@]}"; do
    case $c in
      native) cmd=(env -u MMISM_ISA "$native") ;;
      portable) cmd=(env -u MMISM_ISA "$portable") ;;
      portable-*) cmd=(env MMISM_ISA="${c#portable-}" "$portable") ;;
    esac
    "${cmd[@]}" bench --weights "$weights" --iters "$iters" --threads "$threads" --fixed-threads \
      --json "$out/$c.$r.json" > "$out/$c.$r.txt"
    echo "round $r: $c: $(grep -m1 '^kernels at' "$out/$c.$r.txt" || echo '(no ISA line)')"
  done
done
/usr/bin/env python3 - "$out" "$rounds" "${configs[@]}" <<'PY'
import json, sys
out, rounds, configs = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
best = {}  # config -> {threads: run with the lowest median over the rounds}
for c in configs:
    for r in range(1, rounds + 1):
        for run in json.load(open(f"{out}/{c}.{r}.json"))["runs"]:
            b = best.setdefault(c, {})
            t = run["threads"]
            if t not in b or run["frame_ms_median"] < b[t]["frame_ms_median"]:
                b[t] = run
threads = sorted(best["native"])
print("\nmedian frame, ms (best of %d round(s)); in brackets: x native" % rounds)
print("%-16s" % "build" + "".join("%22s" % ("%d thread(s)" % t) for t in threads))
for c in configs:
    cells = []
    for t in threads:
        m, n = best[c][t]["frame_ms_median"], best["native"][t]["frame_ms_median"]
        cells.append("%22s" % ("%.1f (%.3f)" % (m, m / n)))
    print("%-16s" % c + "".join(cells))
t = threads[-1]
print("\nstages at %d thread(s), ms per frame" % t)
print("%-28s" % "stage" + "".join("%15s" % c for c in configs))
for s in best["native"][t]["stages"]:
    row = []
    for c in configs:
        ms = {x["name"]: x["ms"] for x in best[c][t]["stages"]}
        row.append("%15.2f" % ms.get(s["name"], float("nan")))
    print("%-28s" % s["name"] + "".join(row))
print("\n(outputs in %s)" % out)
PY
