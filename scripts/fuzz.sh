#!/usr/bin/env bash
# `make fuzz`: installs clang's libFuzzer if missing, configures build-fuzz/ with ONRAL_FUZZ=ON,
# builds every fuzz target and runs each in turn for SECONDS on a copy of its seed corpus.
# Prints one line per target; exits non-zero if any target crashed (docs/fuzzing.md).
#   scripts/fuzz.sh [SECONDS]   (default 60)
#   FUZZ_TARGETS="fuzz_csv fuzz_pcd"  only these;  FUZZ_BUILD_DIR  default build-fuzz
#   JOBS  build parallelism (default 2);  FUZZ_ARGS  extra libFuzzer flags
set -uo pipefail

seconds=${1:-60}
build=${FUZZ_BUILD_DIR:-build-fuzz}
jobs=${JOBS:-2}
source_dir=$(cd "$(dirname "$0")/.." && pwd)
cd "$source_dir" || exit 1

# clang, its sanitizer and libFuzzer runtimes (libclang-rt), and llvm-symbolizer for the
# stack traces; the same Debian packages as the rest of install-deps.sh uses.
packages=(clang-14 libclang-rt-14-dev llvm-14 ccache)
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then missing+=("$p"); fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "fuzz: installing ${missing[*]}" >&2
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2 || exit 1
fi

# A configuration of its own: clang, the fuzzers on, and nothing they do not need.
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(dirname "$source_dir")}
if ! grep -qs '^ONRAL_FUZZ:BOOL=ON' "$build/CMakeCache.txt"; then
  CC=clang-14 CXX=clang++-14 cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DONRAL_FUZZ=ON \
    -DONRAL_BUILD_TESTS=OFF -DONRAL_BUILD_BENCH=OFF -DONRAL_BUILD_SYNTH=OFF \
    -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >"$build.configure.log" 2>&1 ||
    { cat "$build.configure.log" >&2; exit 1; }
fi
nice -n 19 cmake --build "$build" --target fuzz_all -j"$jobs" || exit 1

targets=${FUZZ_TARGETS:-$(cat "$build/fuzz/targets.txt")}
mkdir -p "$build/tmp" "$build/logs"
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
status=0
for target in $targets; do
  corpus=$build/corpus/$target crashes=$build/crashes/$target log=$build/logs/$target.log
  mkdir -p "$corpus" "$crashes"
  # The seeds join what earlier runs found; the repo's corpus is never written.
  cp -n fuzz/corpus/"$target"/* "$corpus"/ 2>/dev/null
  dict=()
  if [ -f "fuzz/dict/$target.dict" ]; then dict=(-dict="fuzz/dict/$target.dict"); fi
  # Each run gets its own TMPDIR, so the scratch files of two targets never meet.
  TMPDIR=$build/tmp nice -n 10 "$build/fuzz/$target" -max_total_time="$seconds" -rss_limit_mb=2048 \
    -timeout=10 -print_final_stats=1 -artifact_prefix="$crashes/" "${dict[@]}" ${FUZZ_ARGS:-} "$corpus" \
    >"$log" 2>&1
  rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  if [ $rc -eq 0 ]; then
    result="clean"
  else
    status=1
    artifact=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -1)
    kind=$(grep -m1 '^SUMMARY: ' "$log" || grep -m1 -E 'ERROR: libFuzzer: |==ERROR: ' "$log")
    kind=$(echo "$kind" | sed 's/ (BuildId: [0-9a-f]*)//; s/ *$//' | cut -c1-140)
    result="CRASH ${artifact:-(no artifact, see $log)}: ${kind:-exit $rc}"
  fi
  printf '%-24s %5ss %10s runs %7s exec/s  %s\n' "$target" "$seconds" "${runs:-?}" "${speed:-?}" "$result"
done
echo "fuzz: logs in $build/logs/, crashes in $build/crashes/<target>/" >&2
exit $status
