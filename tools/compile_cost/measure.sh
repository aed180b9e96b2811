#!/usr/bin/env bash
# Compile cost of a user's translation unit (issue 11, docs/performance.md "Compile cost").
#   tools/compile_cost/measure.sh [CXX] [REPEATS]
# Compiles each probe (and, for scale, a plain Eigen TU: Eigen/Dense, one LLT solve, iostream)
# with `CXX -std=c++17 -O2 -c`, REPEATS times (default 3), and prints for each the smallest CPU
# time (user + sys, /usr/bin/time) and the largest peak memory (max RSS). Probes:
#   controller_probe     <dmpc/controller.hpp>, one Controller<double, 2, 1, 1>, input limits, one step
#   unconstrained_probe  the README's original 15-line UnconstrainedMpc snippet (<dmpc/dmpc.hpp>)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cxx=${1:-g++}
repeats=${2:-3}
eigen=${EIGEN_INCLUDE:-/usr/include/eigen3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat >"$work/plain_eigen.cpp" <<'CPP'
#include <Eigen/Dense>
#include <iostream>
int main() {
  const Eigen::Matrix2d A = Eigen::Matrix2d::Random();
  std::cout << (A * A.transpose() + Eigen::Matrix2d::Identity()).llt().solve(Eigen::Vector2d(1, 2))
            << "\n";
}
CPP
printf '%-22s %8s %8s\n' "translation unit" "CPU s" "peak MB"
for src in "$work/plain_eigen.cpp" "$here/controller_probe.cpp" "$here/unconstrained_probe.cpp"; do
  best=""
  peak=0
  for _ in $(seq "$repeats"); do
    read -r u s m < <({ /usr/bin/time -f "%U %S %M" "$cxx" -std=c++17 -O2 -I"$root/include" \
      -isystem "$eigen" -c "$src" -o "$work/out.o"; } 2>&1 | tail -n 1)
    t=$(awk -v u="$u" -v s="$s" 'BEGIN { printf "%.2f", u + s }')
    if [ -z "$best" ] || awk -v a="$t" -v b="$best" 'BEGIN { exit !(a < b) }'; then best=$t; fi
    [ "$m" -gt "$peak" ] && peak=$m
  done
  printf '%-22s %8s %8d\n' "$(basename "$src" .cpp)" "$best" $((peak / 1024))
done
