#!/usr/bin/env bash
# `make experiments-quick EXECUTOR=slurm` against a real Slurm on this machine (make test-slurm):
# installs slurm-wlm and munge (scripts/install-deps.sh slurm), starts munged, slurmctld and
# slurmd (scripts/slurm_local.sh), checks `srun -n1 -c1 hostname`, runs the quick experiments
# locally and then under Slurm in the same output folder (moved aside in between, so that every
# recorded path is the same), and checks:
#   - the results are byte-identical: every file of both runs but the logs (*.log, log.txt: the
#     tools' wall times), timing.csv and figures/done.txt (wall clock), the lines of the JSON
#     fields named *seconds (run.json's learn, solve and trial times) and slurm/ (srun's logs,
#     only under Slurm);
#   - each run was a Slurm job (its srun log names the job and "exit 0");
#   - a second make has nothing to do; a make killed (SIGTERM) while jobs run leaves no job
#     behind, and the resumed make ends with the same results;
#   - a failed job prints its progress line, log path, the error and srun's exit line.
# Skips (exit 77) only when the daemons cannot start (not root) or CY101 is not in DATA_DIR.
# Usage: experiments_slurm_test.sh SOURCE_DIR BUILD_DIR WORK_DIR  (DATA_DIR from the environment)
set -euo pipefail
src=$(cd "$1" && pwd) build=$(cd "$2" && pwd) work=$3
fail() { echo "FAIL: $*" >&2; exit 1; }
data=${DATA_DIR:-$src/data/datasets}
[ -d "$data/cy101" ] || { echo "experiments_slurm_test: no CY101 in DATA_DIR=$data: skipped" >&2; exit 77; }
[ "$(id -u)" = 0 ] || { echo "experiments_slurm_test: not root, slurmd cannot start: skipped" >&2; exit 77; }
bash "$src/scripts/install-deps.sh" slurm
export PATH=$PATH:/usr/sbin

rm -rf "$work" && mkdir -p "$work"
work=$(cd "$work" && pwd)
trap 'bash "$src/scripts/slurm_local.sh" stop "$work/slurm"' EXIT
status=0
bash "$src/scripts/slurm_local.sh" start "$work/slurm" > "$work/slurm_conf.txt" || status=$?
[ "$status" = 0 ] || exit "$status"
export SLURM_CONF=$work/slurm/slurm.conf
[ "$(srun -n1 -c1 hostname)" = "$(hostname)" ] || fail "srun -n1 -c1 hostname"
echo "experiments_slurm_test: srun -n1 -c1 hostname: $(hostname)"

quick() { make --no-print-directory -C "$src" experiments-quick BUILD_DIR="$build" DATA_DIR="$data" OUT_DIR="$work/out" SYNTH=0 "$@"; }
timed() {  # $1 log, then the make's arguments: runs it, prints its wall time
  local log=$1 start
  shift
  start=$(date +%s.%N)
  quick "$@" > "$log" 2>&1 || { tail -n 40 "$log"; fail "make experiments-quick $*"; }
  echo "experiments_slurm_test: make experiments-quick $*: $(awk "BEGIN{printf \"%.0f\", $(date +%s.%N) - $start}") s"
}
timed "$work/local.log"
mv "$work/out" "$work/local"
timed "$work/slurm.log" EXECUTOR=slurm

# Results: the same files, byte for byte but for what measures time.
skip_file() { case $1 in *.log | */log.txt | */timing.csv | */figures/done.txt | quick/slurm/*) return 0 ;; esac; return 1; }
strip_seconds() { grep -v -E '"[a-z_]*seconds": ' "$1" || true; }
compare() {  # the local run's files against $work/out's; prints how many were compared
  local compared=0 rel
  while IFS= read -r rel; do
    skip_file "$rel" && continue
    [ -e "$work/out/$rel" ] || fail "$rel: in the local run, missing under Slurm"
    if [[ $rel == *.json ]]; then
      cmp -s <(strip_seconds "$work/local/$rel") <(strip_seconds "$work/out/$rel") || fail "$rel differs (Slurm against local)"
    else
      cmp -s "$work/local/$rel" "$work/out/$rel" || fail "$rel differs (Slurm against local)"
    fi
    compared=$((compared + 1))
  done < <(cd "$work/local" && find . -type f | sed 's|^\./||' | sort)
  while IFS= read -r rel; do
    skip_file "$rel" || [ -e "$work/local/$rel" ] || fail "$rel: written under Slurm only"
  done < <(cd "$work/out" && find . -type f | sed 's|^\./||' | sort)
  echo "$compared"
}
compared=$(compare)
curves=$(find "$work/out/quick" -name curve.csv | wc -l)
[ "$curves" = 8 ] || fail "expected 8 runs, got $curves"
echo "experiments_slurm_test: $compared files identical to the local run's ($curves runs)"

# Every run was a Slurm job that exited 0, and its progress line was printed.
jobs=$(grep -l '^srun: jobid [0-9]*:' "$work/out/quick/slurm/"*.log | wc -l)
[ "$jobs" = 8 ] || fail "expected 8 srun logs with a job id, got $jobs"
[ "$(grep -lx 'exit 0 (.*)' "$work/out/quick/slurm/"*.log | wc -l)" = 8 ] || fail "not every job exited 0"
[ "$(grep -cE '^\[[1-8]/8\] (cy101_n1|sweep) .*: 0\.[0-9]{3} after 3 batches \(' "$work/slurm.log")" = 8 ] ||
  fail "expected 8 progress lines under Slurm"
grep -q '/onral-experiment ' "$work/slurm.log" && fail "recipe lines shown without V=1"
[ "$(quick -n EXECUTOR=slurm | grep -cE '/onral-(experiment|learn|import) |python3|plot.sh')" = 0 ] ||
  fail "a second make would do work"

# Killed while jobs run: SIGTERM to the make's process group cancels them (srun forwards it).
rm -f "$work/out/quick/runs/cy101_n1/itrs"*/seed*/curve.csv
setsid make --no-print-directory -C "$src" experiments-quick BUILD_DIR="$build" DATA_DIR="$data" OUT_DIR="$work/out" \
  SYNTH=0 EXECUTOR=slurm > "$work/killed.log" 2>&1 &
pid=$!
for _ in $(seq 300); do [ -n "$(squeue -h -t R -o %i)" ] && break; sleep 0.2; done
[ -n "$(squeue -h -t R -o %i)" ] || fail "no job running after 60 s"
kill -TERM -- -"$pid"
wait "$pid" 2>/dev/null || true
for _ in $(seq 200); do [ -z "$(squeue -h -o %i)" ] && break; sleep 0.2; done
[ -z "$(squeue -h -o %i)" ] || { squeue; fail "jobs left after the make was killed"; }
timed "$work/resume.log" EXECUTOR=slurm
grep -qE '^progress: [4-7] of 8 runs already done \(cached\), [1-4] to run$' "$work/resume.log" ||
  fail "resume: no count of the runs already done"
compared=$(compare)
echo "experiments_slurm_test: killed with jobs running, no job left, resumed: $compared files identical"

# A failed job: its progress line with the log's path, the tool's error and srun's account.
rm -f "$work/out/quick/runs/cy101_n1/random-legal/seed1/curve.csv"
if quick EXECUTOR=slurm RUN_ARGS='--set num_batches=-1' > "$work/failed.log" 2>&1; then fail "a failing run did not fail"; fi
log=$work/out/quick/runs/cy101_n1/random-legal/seed1/log.txt
for expected in "cy101_n1 random-legal seed 1: failed \\(exit 2\\) after [0-9]+ s, log: $log" \
                "usage error: --set num_batches=-1" "srun: error: .*: task 0: Exited with exit code 2" "^exit 2 "; do
  grep -qE -- "$expected" "$work/failed.log" || { cat "$work/failed.log"; fail "failed job: no line matching '$expected'"; }
done
echo "experiments_slurm_test: OK"
