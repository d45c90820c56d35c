#!/usr/bin/env bash
# The golden learning curves: one full CY101 N = 1 panel run of each of ITRS (the config's
# alpha and beta) and ITRS (calibrated), seed 1, 10 batches, with the published features, as
# `make experiments` runs them. Their curve.csv (below the provenance line) must equal
# tests/pipeline/golden/: a change that alters them is meant to (its own commit, saying why).
# ONRAL_GOLDEN_UPDATE=1 rewrites them instead.
# Usage: experiment_golden_test.sh SOURCE_DIR BIN_DIR WORK_DIR  (DATA_DIR from the environment)
set -euo pipefail
src=$1 bin=$2 work=$3
fail() { echo "FAIL: $*" >&2; exit 1; }
data=${DATA_DIR:-$src/data/datasets}
if [ ! -d "$data/cy101" ]; then
  echo "experiment_golden_test: no CY101 in DATA_DIR=$data (make data, or set DATA_DIR): skipped" >&2
  exit 77
fi
rm -rf "$work" && mkdir -p "$work"
"$bin/onral-import" cy101 --source "$data/cy101" --out "$work/cy101" 2> "$work/import.log" ||
  { cat "$work/import.log"; fail "onral-import"; }
learn_args=$(sed -n 's/^LEARN_ARGS_cy101 := //p' "$src/pipelines/configs/learn.mk")
# shellcheck disable=SC2086
"$bin/onral-learn" run --dataset-dir "$work/cy101" $learn_args > "$work/learn.log" 2>&1 ||
  { cat "$work/learn.log"; fail "onral-learn run"; }
status=0
for strategy in itrs itrs-calibrated; do
  out=$work/runs/$strategy
  "$bin/onral-experiment" --config "$src/pipelines/configs/cy101_n1.json" --dataset-dir "$work/cy101" \
    --set strategy=$strategy --seed 1 --threads 2 --out "$out" 2> "$work/$strategy.log" ||
    { cat "$work/$strategy.log"; fail "onral-experiment $strategy"; }
  golden=$src/tests/pipeline/golden/cy101_n1_${strategy}_seed1_curve.csv
  grep -v '^#' "$out/curve.csv" > "$work/$strategy.curve.csv"
  if [ "${ONRAL_GOLDEN_UPDATE:-0}" = 1 ]; then
    cp "$work/$strategy.curve.csv" "$golden"
    echo "experiment_golden_test: rewrote $golden"
  elif ! diff -u "$golden" "$work/$strategy.curve.csv"; then
    echo "FAIL: $strategy's curve.csv differs from $golden" >&2
    status=1
  fi
done
[ $status = 0 ] && echo "experiment_golden_test: OK"
exit $status
