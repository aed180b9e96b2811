#!/usr/bin/env bash
# Runs dmpc's benchmark suite at two revisions in one session and prints the ratios (issue 14).
#   tools/bench/compare.sh [-r RUNS] [-f FILTER] [-c CPU] BASE [NEW]
# BASE, NEW: git revisions (NEW defaults to the working tree, "."). Both are built with the
# benchmark preset's flags (Release, -O3 -march=native) from *this* tree's harness
# (tests/benchmarks/): only the library headers (include/) differ, so the same code times both
# (a revision whose headers lack an API of this harness is built with its own harness instead;
# the script says which).
# The two binaries then run alternately, one benchmark at a time: for each run i = 1..RUNS
# (default 3) and each benchmark that FILTER selects, base and new run that benchmark back to
# back (ABBA order over i), pinned to CPU (default 1) with taskset, so that the two halves of
# a pair are about a second apart — a shared machine's speed drifts by up to 2× within a minute,
# which a pair of whole-suite runs does not cancel. For each benchmark the medians over the runs
# of med_us, p99_us, mean_us are printed with the NEW/BASE ratio (the median over the runs of
# new_i / base_i), the spread of those ratios, and the ratio of the two sides' smallest values.
# FILTER is a --benchmark_filter regex (default: the solver and step rows of P1–P3);
# DMPC_BENCH_ARGS adds options to every run (default --benchmark_min_time=0.5).
# Needs cmake, Google Benchmark, GoogleTest (the harness is configured with the tests) and python3.
set -euo pipefail
runs=3
extra=${DMPC_BENCH_ARGS:---benchmark_min_time=0.5}
filter='^P[123]/(exact_warm|exact_cold|step)$'
cpu=1
while getopts "r:f:c:" o; do
  case $o in
    r) runs=$OPTARG ;;
    f) filter=$OPTARG ;;
    c) cpu=$OPTARG ;;
    *) exit 2 ;;
  esac
done
shift $((OPTIND - 1))
[ $# -ge 1 ] || { sed -n 2,12p "$0"; exit 2; }
base=$1
new=${2:-.}
root=$(git rev-parse --show-toplevel)
# DMPC_BENCH_WORK=DIR keeps the two builds there (reused by a later call with the same DIR).
if [ -n "${DMPC_BENCH_WORK:-}" ]; then
  work=$DMPC_BENCH_WORK
  mkdir -p "$work"
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi

build() {  # build REV DIR: the library of REV, the harness of this tree
  local rev=$1 dir=$2
  mkdir -p "$dir/src"
  if [ "$rev" = "." ]; then
    (cd "$root" && git ls-files -co --exclude-standard -z | xargs -0 cp --parents -t "$dir/src")
  else
    git -C "$root" archive "$rev" | tar -x -C "$dir/src"
  fi
  mv "$dir/src/tests/benchmarks" "$dir/own_harness"
  cp -r "$root/tests/benchmarks" "$dir/src/tests/benchmarks"
  local harness="this tree's harness"
  configure_and_build "$dir" || {
    # An older library may lack an API the current harness uses: fall back to its own harness
    # (the same P1–P3 sequences; the counters it lacks, e.g. mean_us, are then not compared).
    rm -rf "$dir/src/tests/benchmarks" "$dir/build"
    mv "$dir/own_harness" "$dir/src/tests/benchmarks"
    harness="its own harness"
    configure_and_build "$dir" || { tail -40 "$dir/build.log"; exit 1; }
  }
  echo "built $rev ($(git -C "$root" rev-parse --short "${rev/#./HEAD}")$([ "$rev" = . ] && echo +worktree)) with $harness" >&2
}
configure_and_build() {
  cmake -S "$1/src" -B "$1/build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O3 -DNDEBUG" \
    -DDMPC_BENCHMARK_NATIVE=ON -DDMPC_BUILD_TESTS=ON -DDMPC_BUILD_EXAMPLES=OFF \
    -DDMPC_BUILD_BENCHMARKS=ON -DDMPC_WERROR=OFF >"$1/configure.log" 2>&1 &&
    cmake --build "$1/build" --target dmpc_benchmarks -j2 >"$1/build.log" 2>&1
}
bin=build/tests/benchmarks/dmpc_benchmarks
[ -x "$work/base/$bin" ] || build "$base" "$work/base"
[ -x "$work/new/$bin" ] || build "$new" "$work/new"
rm -f "$work"/base.*.json "$work"/new.*.json
pin=()
command -v taskset >/dev/null && pin=(taskset -c "$cpu")
mapfile -t names < <("$work/new/$bin" --benchmark_list_tests --benchmark_filter="$filter")
[ ${#names[@]} -gt 0 ] || { echo "no benchmark matches $filter" >&2; exit 1; }
for i in $(seq "$runs"); do
  order="base new"
  [ $((i % 2)) -eq 0 ] && order="new base"  # ABBA: a linear drift cancels in the pairs
  for j in "${!names[@]}"; do
    for side in $order; do
      "${pin[@]}" "$work/$side/$bin" --benchmark_filter="^${names[$j]}\$" \
        --benchmark_format=json --benchmark_out="$work/$side.$i.$j.json" $extra >/dev/null 2>&1
    done
  done
  echo "run $i of $runs done" >&2
done
python3 - "$work" "$runs" "$base" "$new" "${#names[@]}" <<'PY'
import json, statistics, sys
work, runs, base, new, count = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], int(sys.argv[5])
keys = ["med_us", "p99_us", "mean_us"]
def load(side):
    out = {}
    for i in range(1, runs + 1):
        for j in range(count):
            try:  # absent when that side's binary lacks the benchmark (an older harness)
                rows = json.load(open(f"{work}/{side}.{i}.{j}.json"))["benchmarks"]
            except (OSError, ValueError, KeyError):
                continue
            for b in rows:
                for k in keys:
                    if k in b:
                        out.setdefault(b["name"], {}).setdefault(k, []).append(b[k])
    return out
A, B = load("base"), load("new")
print(f"base = {base}, new = {new}; µs per QP (step), median over {runs} alternating runs;")
print("new/base = median over the runs of the ratio of the two adjacent runs of a benchmark")
print("(robust to drift of the machine's speed); spread = max/min - 1 of those ratios;")
print("min ratio = (smallest value of new) / (smallest of base) over the runs: on a machine whose")
print("runs fall into a fast and a slow state (a busy neighbour; the spread then exceeds 50 %),")
print("the ratio of the fast states — the figure to quote when the spread is large")
print(f"{'benchmark':22s} {'stat':8s} {'base':>10s} {'new':>10s} {'new/base':>9s} {'spread':>7s} {'min ratio':>9s}")
for name in A:
    for k in keys:
        if k not in A[name] or name not in B or k not in B[name]:
            continue
        a, b = statistics.median(A[name][k]), statistics.median(B[name][k])
        ratios = [y / x for x, y in zip(A[name][k], B[name][k]) if x > 0]
        r = statistics.median(ratios)
        sp = max(ratios) / min(ratios) - 1
        lo_a, lo_b = min(A[name][k]), min(B[name][k])
        mr = lo_b / lo_a if lo_a > 0 else float("nan")
        print(f"{name:22s} {k:8s} {a:10.3f} {b:10.3f} {r:9.3f} {100*sp:6.1f}% {mr:9.3f}")
PY
