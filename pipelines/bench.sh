#!/usr/bin/env bash
# make bench: runs every benchmark binary the build produced (BUILD_DIR/bench/*), in name order.
set -euo pipefail
build_dir="${1:-build}"
status=0
for b in "$build_dir"/bench/*; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  "$b" || status=1
done
exit $status
