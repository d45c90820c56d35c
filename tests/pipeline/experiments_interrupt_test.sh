#!/usr/bin/env bash
# `make experiments-quick` killed with SIGKILL at several moments, then rerun to the end, gives
# the same results as an uninterrupted run: every file of the quick experiments byte for byte,
# but for the fields that measure time (log files, timing.csv, *_seconds) and the learn cache's
# account of what it reused (learn_changes.txt, and its section in report.md). Real binaries
# through pipelines/experiments.mk; the uninterrupted run is experiments_quick_test's output.
# The kill moments are drawn from KILL_SEED (printed, so that a failure can be replayed).
# Usage: experiments_interrupt_test.sh SOURCE_DIR BIN_DIR REFERENCE_OUT WORK_DIR
set -euo pipefail
src=$1 bin=$2 reference=$3 work=$4
fail() { echo "FAIL: $*" >&2; exit 1; }
data=${DATA_DIR:-$src/data/datasets}
if [ ! -d "$data/cy101" ]; then
  echo "experiments_interrupt_test: no CY101 in DATA_DIR=$data: skipped" >&2
  exit 77
fi
[ -s "$reference/quick/report.md" ] || fail "no uninterrupted run in $reference (experiments_quick_test runs first)"
rm -rf "$work" && mkdir -p "$work"
out=$work/out
mk_cmd=(make --no-print-directory -f "$src/pipelines/experiments.mk" BIN="$bin" DATA_DIR="$data" OUT_DIR="$out"
        SYNTH=0 QUICK=1 -j2 experiments)

seed=${KILL_SEED:-$(date +%s)}
RANDOM=$seed
echo "experiments_interrupt_test: KILL_SEED=$seed"
kills=0
# Four kills: the first within the import and learn, the later ones among the runs and the
# figures (each make resumes, so later moments reach later stages).
for delay_ms in $((300 + RANDOM % 3000)) $((2000 + RANDOM % 15000)) $((2000 + RANDOM % 15000)) $((1000 + RANDOM % 8000)); do
  setsid "${mk_cmd[@]}" >> "$work/make.log" 2>&1 &
  pid=$!
  sleep "$(awk "BEGIN{print $delay_ms / 1000}")"
  if kill -0 "$pid" 2>/dev/null; then
    kill -KILL -- "-$pid" 2>/dev/null || true
    kills=$((kills + 1))
    echo "killed after ${delay_ms} ms" >> "$work/make.log"
  fi
  wait "$pid" 2>/dev/null || true
done
"${mk_cmd[@]}" >> "$work/make.log" 2>&1 || { tail -n 40 "$work/make.log"; fail "make after the kills"; }
[ "$kills" -ge 2 ] || fail "only $kills of 4 kills hit a running make (raise the delays' range)"

# Files that measure time are left out; in JSON, the lines of the *_seconds fields. The runs
# record their dataset folder, which here is the other run's: compared as the reference's.
strip_timing() { grep -v -E '"[a-z_]*seconds": ' "$1" || true; }
# report.md quotes learn_changes.txt in a section of its own: left out like the file.
strip_learn_changes() { awk '/^## /{skip = ($0 == "## What the last learn step changed")} !skip' "$1"; }
same() { cmp -s "$1" "$2" || cmp -s "$1" <(sed "s|$out/|$reference/|g" "$2"); }
compared=0
while IFS= read -r -d '' file; do
  rel=${file#"$reference/"}
  case $rel in
    # learn_changes.txt says what the learn cache held, which a killed run has filled.
    *.log | */log.txt | */timing.csv | */make.log | */done.txt | */learn_changes.txt) continue ;;
  esac
  [ -e "$out/$rel" ] || fail "$rel: in the uninterrupted run, missing after the kills"
  if [[ $rel == */report.md ]]; then
    same <(strip_learn_changes "$file") <(strip_learn_changes "$out/$rel" | sed "s|$out/|$reference/|g") ||
      fail "$rel differs from the uninterrupted run"
  elif [[ $rel == *.json ]]; then
    same <(strip_timing "$file") <(strip_timing "$out/$rel" | sed "s|$out/|$reference/|g") ||
      fail "$rel differs from the uninterrupted run"
  else
    same "$file" "$out/$rel" || fail "$rel differs from the uninterrupted run"
  fi
  compared=$((compared + 1))
done < <(find "$reference" -type f ! -path '*/learn_cache/*' -print0)
# A process killed while writing leaves its hidden temporary file (`.<name>.tmp.<pid>.<n>`),
# never a half-written result; those are counted, not compared.
stale=$(cd "$out" && find . -type f -name '.*.tmp.*' | wc -l)
echo "experiments_interrupt_test: OK ($kills kills, $compared files identical, $stale stale temporary files)"
