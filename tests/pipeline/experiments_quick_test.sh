#!/usr/bin/env bash
# End to end through pipelines/experiments.mk with the real binaries: what `make
# experiments-quick` runs after its build (CY101, N=1, 2 seeds, 3 batches, a 2-cell sweep on
# validation objects whose choice of alpha and beta the ITRS runs take;
# SYNTH=0: the synthetic chain has its own end-to-end test). Checks the runs, fits, figures
# and report, then that a second make has nothing to do.
# Usage: experiments_quick_test.sh SOURCE_DIR BIN_DIR WORK_DIR  (DATA_DIR from the environment)
set -euo pipefail
src=$1 bin=$2 work=$3
fail() { echo "FAIL: $*" >&2; exit 1; }
data=${DATA_DIR:-$src/data/datasets}
if [ ! -d "$data/cy101" ]; then
  echo "experiments_quick_test: no CY101 in DATA_DIR=$data (make data, or set DATA_DIR): skipped" >&2
  exit 77
fi
rm -rf "$work" && mkdir -p "$work"
mk() { make --no-print-directory -f "$src/pipelines/experiments.mk" BIN="$bin" DATA_DIR="$data" OUT_DIR="$work/out" SYNTH=0 QUICK=1 "$@"; }
mk -j2 experiments > "$work/make.log" 2>&1 || { tail -n 40 "$work/make.log"; fail "make experiments (quick)"; }
root=$work/out/quick
curves=$(find "$root/runs" "$root/sweep" -name curve.csv | wc -l)
[ "$curves" = 8 ] || fail "expected 8 runs (Random Legal, ITRS, ITRS (calibrated) x 2 seeds + 2 sweep cells), got $curves"
for f in $(find "$root/runs" -name curve.csv); do
  rows=$(grep -vc '^#' "$f")
  [ "$rows" = 5 ] || fail "$f: expected a header and 4 batches (0..3), got $rows lines"
done
for f in report.md figures/fits.csv figures/summary.json figures/fig4_cy101_n1.png figures/fig4_cy101_n1.svg \
         figures/calib_cy101_n1.png figures/calib_cy101_n1.svg sweep/chosen.json sweep/chosen_args.txt; do
  [ -s "$root/$f" ] || fail "missing or empty: $root/$f"
done
grep -q "ITRS above both baselines" "$root/report.md" || fail "report.md has no claims section"
grep -q "majority-class rate" "$root/report.md" || fail "report.md has no majority-class rate"
grep -q "^## Calibration" "$root/report.md" || fail "report.md has no calibration section"
# The ITRS panel runs take the sweep's choice (their provenance records the effective config).
args=$(cat "$root/sweep/chosen_args.txt")
alpha=${args#--set alpha=}; alpha=${alpha%% *}
grep -Eq "\"alpha\": ?$alpha[,}]" "$root/runs/cy101_n1/itrs-calibrated/seed1/run.json" ||
  fail "itrs-calibrated run.json does not record the chosen alpha $alpha"
[ "$(mk -n experiments | grep -cE '/onral-(experiment|learn|import) |python3|plot.sh')" = 0 ] || fail "a second make would do work"
echo "experiments_quick_test: OK ($(grep -c '' "$root/report.md") report lines)"
