#!/bin/sh
# Checks that the ISA variants of the kernels are self-contained (tools/cmake/isa_variant.sh):
#   check_isa_variants.sh NM OBJDUMP READELF RUNTIME_LIB VARIANT.o...   (each named ..._ISA.o)
# For every variant object:
#  - its global symbols are exactly its entry points, each a function with the suffix ".ISA",
#    and every COMDAT group's signature has that suffix (no group merges across variants);
#  - the symbols it leaves undefined are no Eigen or kernel code (which the linker could resolve
#    to another variant's copy): in namespace mmism only functions of the runtime library;
#  - its instructions fit its level: no ymm/zmm register in the SSE variant, no zmm or mask
#    register in the AVX2 one (and the AVX-512 one does use zmm, so the flags took effect).
# Exit status 1 names every violation.
#   check_isa_variants.sh --self-test NM OBJDUMP READELF RUNTIME_LIB RAW_AVX512.o
# checks that the check catches a leak: an AVX-512 object as it leaves the compiler (weak
# Eigen symbols global, plain names), passed off as an SSE variant, must fail on both counts.
set -u
if [ "${1:-}" = --self-test ]; then
  shift
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  cp "$5" "$tmp/leak_sse.o"
  log=$(sh "$0" "$1" "$2" "$3" "$4" "$tmp/leak_sse.o" 2>&1) && { echo "self-test: a leaking object passed" >&2; exit 1; }
  for want in "global symbols other than .sse entry points" "AVX register in the SSE variant"; do
    echo "$log" | grep -q "$want" || { echo "self-test: not reported: $want" >&2; exit 1; }
  done
  echo "check_isa_variants: self-test passed (a leaking object is caught)"
  exit 0
fi
nm=$1 objdump=$2 readelf=$3 runtime=$4
shift 4
status=0
fail() { echo "check_isa_variants: $*" >&2; status=1; }
runtime_defs=$("$nm" --defined-only --extern-only --format=posix "$runtime" 2>/dev/null \
  | awk '$2 == "T" || $2 == "W" {print $1}' | sort -u)
for obj in "$@"; do
  isa=${obj##*_}
  isa=${isa%.o}
  [ -f "$obj" ] || { fail "$obj: missing"; continue; }
  bad=$("$nm" --defined-only --extern-only --format=posix "$obj" \
        | awk -v s=".$isa" '$2 != "T" || substr($1, length($1) - length(s) + 1) != s {print $1, $2}')
  [ -z "$bad" ] || fail "$obj: global symbols other than .$isa entry points: $bad"
  groups=$("$readelf" -g -W "$obj" | sed -n 's/^COMDAT group section .*\[\(.*\)\] contains .*/\1/p' \
           | grep -v "\.$isa\$")
  [ -z "$groups" ] || fail "$obj: COMDAT groups other variants could share: $groups"
  entries=$("$nm" --defined-only --extern-only "$obj" | wc -l)
  [ "$entries" -gt 0 ] || fail "$obj: no entry points"
  for sym in $("$nm" --undefined-only --format=posix "$obj" | awk '{print $1}'); do
    case $sym in
      _ZN5Eigen*|_ZNK5Eigen*|_ZZN5Eigen*) fail "$obj: leaves Eigen code undefined: $sym" ;;
      _ZN5mmism*|_ZNK5mmism*)
        echo "$runtime_defs" | grep -qx "$sym" || fail "$obj: leaves $sym undefined (not a runtime function)" ;;
    esac
  done
  asm=$("$objdump" -d --no-show-raw-insn "$obj")
  case $isa in
    sse) echo "$asm" | grep -q '%[yz]mm' && fail "$obj: AVX register in the SSE variant" ;;
    avx2) echo "$asm" | grep -qE '%zmm|%k[0-7]' && fail "$obj: AVX-512 register in the AVX2 variant" ;;
    avx512) echo "$asm" | grep -q '%zmm' || fail "$obj: the AVX-512 variant uses no zmm register" ;;
    *) fail "$obj: unknown ISA '$isa'" ;;
  esac
done
[ $status = 0 ] && echo "check_isa_variants: $# variants self-contained"
exit $status
