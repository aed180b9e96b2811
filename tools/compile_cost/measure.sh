#!/usr/bin/env bash
# Compile cost of a user's translation unit (issue 11, docs/performance.md "Compile cost").
#   tools/compile_cost/measure.sh [CXX] [REPEATS]
# Compiles each probe (and, for scale, a plain Eigen TU: Eigen/Dense, one LLT solve, iostream)
# with `CXX -std=c++17 -O2 -c`, REPEATS times (default 3), and prints for each the smallest CPU
# time (user + sys, /usr/bin/time) and the largest peak memory (max RSS). Probes:
#   controller_probe     <dmpc/controller.hpp>, one Controller<double, 2, 1, 1>, input limits, one step
#   unconstrained_probe  the README's original 15-line UnconstrainedMpc snippet (<dmpc/dmpc.hpp>)
# and both probes again with -DDMPC_SEPARATE_COMPILATION (rows "... separate"): the user's TU of a
# program that compiles dmpc's cores once in another TU (include/dmpc/instantiate.hpp; that TU's
# own cost is the last row, paid once per program).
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
printf '%-30s %8s %8s\n' "translation unit" "CPU s" "peak MB"
for row in "plain_eigen:$work/plain_eigen.cpp:" "controller_probe:$here/controller_probe.cpp:" \
  "unconstrained_probe:$here/unconstrained_probe.cpp:" \
  "controller_probe separate:$here/controller_probe.cpp:-DDMPC_SEPARATE_COMPILATION" \
  "unconstrained_probe separate:$here/unconstrained_probe.cpp:-DDMPC_SEPARATE_COMPILATION" \
  "instantiate.hpp (once):$root/tests/separate/instances.cpp:-DDMPC_SEPARATE_COMPILATION"; do
  IFS=: read -r name src def <<<"$row"
  best=""
  peak=0
  for _ in $(seq "$repeats"); do
    # shellcheck disable=SC2086  # $def is empty or one flag
    read -r u s m < <({ /usr/bin/time -f "%U %S %M" "$cxx" -std=c++17 -O2 $def -I"$root/include" \
      -isystem "$eigen" -c "$src" -o "$work/out.o"; } 2>&1 | tail -n 1)
    t=$(awk -v u="$u" -v s="$s" 'BEGIN { printf "%.2f", u + s }')
    if [ -z "$best" ] || awk -v a="$t" -v b="$best" 'BEGIN { exit !(a < b) }'; then best=$t; fi
    [ "$m" -gt "$peak" ] && peak=$m
  done
  printf '%-30s %8s %8d\n' "$name" "$best" $((peak / 1024))
done
