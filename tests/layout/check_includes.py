#!/usr/bin/env python3
"""Checks that every #include in the library and the CLI points down the dependency graph, and
that OpenMP is used only through kern::parallel (src/runtime/parallel.h).

Each folder below is one CMake library; it may include its own headers and those of the folders
it depends on (directly or through others), nothing above or beside it. Includes are written from
the one include root, the repository root ("src/kernels/gemm.h", "heads/seg_head.h"), and the
public headers as <mmism/...>. A team of threads is opened only by src/runtime/parallel.h
(kern::parallel, parallel_for, barrier): no "#pragma omp" or <omp.h> anywhere else. The
network folders compose kernels: SIMD intrinsics (<immintrin.h>, <arm_neon.h>, _mm*_ calls,
__m128/__m256/__m512 types) live in src/kernels only. Exit status 1 lists every violation as
file:line: problem.

  check_includes.py --root REPO   check the repository
  check_includes.py --self-test   check that a tree with known faults is caught
"""
import argparse
import os
import re
import sys
import tempfile

# folder -> the folders right below it (the CMake DEPS of its library, plus the public headers).
GRAPH = {
    "include/mmism": [],
    "src/runtime": ["include/mmism"],
    "src/kernels": ["src/runtime"],
    "src/weights": ["src/runtime"],
    "src/geometry": ["src/runtime"],
    "src/layers": ["src/kernels", "src/weights"],  # kernel layers built from weights tensors
    "backbones": ["src/layers"],
    "neck": ["src/layers"],
    # The proposal module's vote aggregation is a PointNet++ set abstraction (backbones/).
    "heads": ["backbones", "src/geometry", "src/layers"],
    "src/model": ["heads", "neck", "backbones", "src/geometry", "src/layers"],
    "src/io": ["src/model"],
    "src/eval": ["src/io"],
    "tools/cli": ["src/eval", "src/io"],
}
SOURCE_SUFFIXES = (".h", ".hpp", ".cpp", ".cc")
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*([<"])([^">]+)[">]')
OPENMP_RE = re.compile(r'^\s*#\s*(pragma\s+omp\b|include\s*<omp\.h>)')
OPENMP_HOME = "src/runtime/parallel.h"
INTRINSICS_RE = re.compile(r'^\s*#\s*include\s*<(immintrin|x86intrin|[a-z]mmintrin|arm_neon)\.h>'
                           r'|\b_mm\d*_\w+\s*\(|\b__m(128|256|512)[di]?\b')
NO_INTRINSICS = ("src/layers", "backbones", "neck", "heads", "src/model")


def below(folder):
    """Every folder `folder` may include from: itself and all it depends on, transitively."""
    seen, todo = set(), [folder]
    while todo:
        f = todo.pop()
        if f not in seen:
            seen.add(f)
            todo.extend(GRAPH[f])
    return seen


def folder_of(path):
    """The graph folder holding repository-relative `path` (the longest matching prefix)."""
    best = None
    for f in GRAPH:
        if path.startswith(f + "/") and (best is None or len(f) > len(best)):
            best = f
    return best


def scanned_files(root):
    tops = sorted({f.split("/")[0] for f in GRAPH} | {"tools/cli"})
    for top in tops:
        base = os.path.join(root, top)
        for dirpath, dirnames, filenames in os.walk(base):
            dirnames.sort()
            rel_dir = os.path.relpath(dirpath, root).replace(os.sep, "/")
            if top == "tools" and not (rel_dir + "/").startswith("tools/cli/"):
                continue
            for name in sorted(filenames):
                if name.endswith(SOURCE_SUFFIXES):
                    yield rel_dir + "/" + name


def check(root):
    """Violations in the tree at `root`, as (file, line, message)."""
    problems = []
    allowed = {f: below(f) for f in GRAPH}
    for rel in scanned_files(root):
        folder = folder_of(rel)
        if folder is None:
            problems.append((rel, 0, "folder is not in the dependency graph (tests/layout/check_includes.py)"))
            continue
        with open(os.path.join(root, rel), encoding="utf-8", errors="replace") as f:
            for lineno, line in enumerate(f, 1):
                if rel != OPENMP_HOME and OPENMP_RE.match(line):
                    problems.append((rel, lineno, f"raw OpenMP: use kern::parallel ({OPENMP_HOME})"))
                    continue
                if folder in NO_INTRINSICS and INTRINSICS_RE.search(line):
                    problems.append((rel, lineno, "SIMD intrinsics outside src/kernels: write a kernel there"))
                    continue
                m = INCLUDE_RE.match(line)
                if not m:
                    continue
                bracket, name = m.groups()
                if bracket == "<":
                    if not name.startswith("mmism/"):
                        continue  # a system or third-party header
                    target = "include/" + name
                elif name.startswith("mmism/"):
                    problems.append((rel, lineno, f'public header "{name}" must be included as <{name}>'))
                    continue
                else:
                    target = name
                if not os.path.isfile(os.path.join(root, target)):
                    problems.append((rel, lineno, f"{name} is not a path from the include root (the repository root)"))
                    continue
                to = folder_of(target)
                if to not in allowed[folder]:
                    problems.append((rel, lineno, f"{folder} may not include {name} ({to or 'outside the graph'} is not below it)"))
    return problems


def self_test():
    """A tree with one fault of each kind (and clean files) must give exactly those faults."""
    files = {
        "include/mmism/mmism.h": "",
        "src/runtime/tensor.h": "#include <vector>\n#include <mmism/mmism.h>\n",
        "src/runtime/bad_public.h": '#include "mmism/mmism.h"\n',
        "src/kernels/gemm.h": '#include "src/runtime/tensor.h"\n',
        "src/kernels/old_root.h": '#include "runtime/tensor.h"\n',
        "src/layers/load.h": '#include "src/kernels/gemm.h"\n',
        "heads/pose_decode.h": '#include "src/layers/load.h"\n  #  include "src/model/network2d.h"\n',
        "src/model/network2d.h": '#include "heads/pose_decode.h"\n',
        "src/kernels/sideways.h": '#include "src/weights/weights_file.h"\n',
        "src/weights/weights_file.h": "",
        "src/unknown/thing.h": "",
        "tools/cli/main.cpp": '#include "src/model/network2d.h"\n',
        "tools/other/ignored.cpp": '#include "nowhere.h"\n',
        "src/runtime/parallel.h": "#include <omp.h>\n#pragma omp barrier\n",
        "heads/seg_head.cpp": '#include "heads/pose_decode.h"\n#pragma omp parallel for\n',
        "neck/bifpn.cpp": '#include <immintrin.h>\nfloat f() { __m512 v = _mm512_setzero_ps(); return 0; }\n',
        "src/kernels/simd.cpp": '#include <immintrin.h>\n__m512 g() { return _mm512_setzero_ps(); }\n',
    }
    expected = {
        ("src/runtime/bad_public.h", 1),
        ("src/kernels/old_root.h", 1),
        ("heads/pose_decode.h", 2),
        ("src/kernels/sideways.h", 1),
        ("src/unknown/thing.h", 0),
        ("heads/seg_head.cpp", 2),
        ("neck/bifpn.cpp", 1),
        ("neck/bifpn.cpp", 2),
    }
    with tempfile.TemporaryDirectory() as root:
        for rel, text in files.items():
            os.makedirs(os.path.dirname(os.path.join(root, rel)), exist_ok=True)
            with open(os.path.join(root, rel), "w") as f:
                f.write(text)
        got = check(root)
    found = {(p[0], p[1]) for p in got}
    if found != expected:
        print("self-test FAILED\n  expected:", sorted(expected), "\n  got:", sorted(got))
        return 1
    print(f"self-test passed: all {len(expected)} planted faults reported, nothing else")
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", help="repository root")
    ap.add_argument("--self-test", action="store_true")
    args = ap.parse_args()
    if args.self_test:
        return self_test()
    if not args.root:
        ap.error("--root or --self-test is required")
    problems = check(args.root)
    for rel, lineno, msg in problems:
        print(f"{rel}:{lineno}: {msg}")
    if problems:
        print(f"{len(problems)} layout problem(s)")
        return 1
    print("every #include points down the dependency graph; OpenMP only in kern::parallel; "
          "intrinsics only in src/kernels")
    return 0


if __name__ == "__main__":
    sys.exit(main())
