#!/bin/sh
# Builds the libFuzzer targets (tests/fuzz/CMakeLists.txt) with clang in a build directory of their
# own and runs each for SECONDS_PER_TARGET seconds (default 10) from its committed seed corpus.
# Exits non-zero when any target finds a crash, a leak, a timeout or a broken invariant; the
# input is saved under $BUILD/fuzz-findings/ and its path printed: add it to the target's corpus
# and turn it into a regression unit test.
#
#   tests/fuzz/run_fuzz.sh [SECONDS_PER_TARGET]
#   ECOMPASS_FUZZ_BUILD=DIR (default build-fuzz/ in the source tree), ECOMPASS_FUZZ_JOBS (default 2)
set -eu
seconds=${1:-10}
case $seconds in '' | *[!0-9]*) echo "run_fuzz.sh: SECONDS_PER_TARGET must be a whole number" >&2; exit 2 ;; esac
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${ECOMPASS_FUZZ_BUILD:-$root/build-fuzz}
jobs=${ECOMPASS_FUZZ_JOBS:-2}
launcher=""
if command -v ccache >/dev/null 2>&1; then
  launcher="-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache"
fi

mkdir -p "$build"
# shellcheck disable=SC2086  # $launcher is two words or none
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DECOMPASS_FUZZ=ON -DECOMPASS_BUILD_BENCH=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo $launcher >"$build/configure.log" 2>&1 ||
  { cat "$build/configure.log" >&2; echo "run_fuzz.sh: configuring $build failed" >&2; exit 1; }
targets=$(cat "$build/fuzz_targets.txt")
# shellcheck disable=SC2086  # one word per target
cmake --build "$build" -j"$jobs" --target $targets

findings="$build/fuzz-findings"
mkdir -p "$findings"
failed=""
for t in $targets; do
  seeds="$root/tests/fuzz/corpus/$t"
  work="$build/fuzz-corpus/$t"  # grows while fuzzing; the committed seeds stay small
  mkdir -p "$work"
  [ -d "$seeds" ] || { echo "run_fuzz.sh: no seed corpus $seeds for $t" >&2; exit 1; }
  echo "== $t: $seconds s"
  if ! "$build/bin/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
      -print_final_stats=1 -artifact_prefix="$findings/$t-" "$work" "$seeds" >"$build/$t.log" 2>&1; then
    tail -n 40 "$build/$t.log"
    failed="$failed $t"
  else
    grep -E '^stat::number_of_executed_units|^Done' "$build/$t.log" || true
  fi
done
if [ -n "$failed" ]; then
  echo "run_fuzz.sh: findings in:$failed (inputs in $findings; logs $build/<target>.log)" >&2
  exit 1
fi
echo "run_fuzz.sh: no findings ($seconds s per target)"
