#!/usr/bin/env bash
# make bench: runs every benchmark binary the build produced (BUILD_DIR/bench/*), in name order,
# then the pipeline's stages on the published datasets (pipelines/pipeline_bench.py; DATA_DIR,
# default data/datasets; skipped without them). BASELINE_BIN=<another build's bin/> times that
# build in the same run and checks its outputs are byte-identical; BENCH_DIR is the scratch
# folder (default out/bench), which keeps the last table to compare with.
set -euo pipefail
build_dir="${1:-build}"
here=$(dirname "$0")
status=0
for b in "$build_dir"/bench/*; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  "$b" || status=1
done
echo "== pipeline_bench"
python3 "$here/pipeline_bench.py" --bin "$build_dir/bin" ${BASELINE_BIN:+--baseline "$BASELINE_BIN"} \
  --data-dir "${DATA_DIR:-data/datasets}" --configs "$here/configs" --out "${BENCH_DIR:-out/bench}" || status=1
exit $status
