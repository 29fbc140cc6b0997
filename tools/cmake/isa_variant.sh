#!/bin/sh
# One ISA variant of the kernels as a single self-contained object (tools/cmake/isa_dispatch.cmake).
#   isa_variant.sh ISA OUT.o ENTRIES LD NM OBJCOPY READELF OBJECT...
# The same inline function or Eigen template compiled in the AVX-512 and in the SSE objects is a
# weak symbol of one mangled name: the linker would keep one copy for all variants (SIGILL on an
# older CPU, or the fast path running SSE code). So: partial-link the variant's objects (ld -r),
# give every symbol it defines the suffix ".ISA" (GCC's clone notation: c++filt shows
# "[clone .avx2]"), and the same suffix to every COMDAT group's signature (a group whose
# signature is no defined symbol, e.g. the C5 group of a constructor's C1/C2 pair, would
# otherwise be merged with the other variants' and the baseline's, and all but one discarded);
# then make every symbol local except the entry points -- the strong
# functions of src/kernels -- which the dispatch stubs (isa_stubs.sh) call. ENTRIES gets the
# entry points' plain names, one a line. A strong data symbol is an error: it would be one
# object per ISA.
set -eu
isa=$1 out=$2 entries=$3 ld=$4 nm=$5 objcopy=$6 readelf=$7
shift 7
tmp=$out.tmp
"$ld" -r -o "$tmp.o" "$@"
"$nm" --defined-only --extern-only --format=posix "$tmp.o" | awk '{print $1, $2}' > "$tmp.syms"
data=$(awk '$2 ~ /^[DBRGSC]$/ {print $1}' "$tmp.syms")
if [ -n "$data" ]; then
  echo "isa_variant.sh: src/kernels defines global data, which would exist once per ISA: $data" >&2
  exit 1
fi
{ awk '{print $1}' "$tmp.syms"
  "$readelf" -g -W "$tmp.o" | sed -n 's/^COMDAT group section .*\[\(.*\)\] contains .*/\1/p'
} | LC_ALL=C sort -u | awk -v s=".$isa" '{print $1, $1 s}' > "$tmp.map"
awk '$2 == "T" {print $1}' "$tmp.syms" | LC_ALL=C sort > "$entries"
sed "s/\$/.$isa/" "$entries" > "$tmp.keep"
"$objcopy" --redefine-syms="$tmp.map" "$tmp.o" "$tmp.renamed.o"
"$objcopy" --keep-global-symbols="$tmp.keep" "$tmp.renamed.o" "$out"
rm -f "$tmp.o" "$tmp.renamed.o" "$tmp.syms" "$tmp.map" "$tmp.keep"
