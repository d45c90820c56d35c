#!/usr/bin/env bash
# make data: downloads the published CY101 and ISPY32 files from their public sources into
# DATA_DIR (default data/datasets) and verifies each against data/datasets.sha256.
# Files already present with the right checksum are not downloaded again.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
data_dir="${1:-${DATA_DIR:-$here/datasets}}"
manifest="$here/datasets.sha256"

pp="https://raw.githubusercontent.com/shiqizhang6/perception_pomdp/1caf4093fef1b3834f5417bfca91af8585dc2d91"
pc="https://raw.githubusercontent.com/thomason-jesse/perception_classifiers/15321f73b571daf5fb1d6091870116f04d3ccb08"

# The public address of one manifest entry (see ../shared/datasets/README.md, Provenance).
source_url() {
  local rel="$1"
  case "$rel" in
    cy101/action_costs.txt) echo "$pp/models/action_costs.txt" ;;
    cy101/*) echo "$pp/data/$rel" ;;
    ispy32/images/*) local n; n="$(basename "$rel" .jpg)"; echo "$pc/www/images/$n.JPG" ;;
    ispy32/object_utterances.csv) echo "$pc/subjects_testing/object_utterances.csv" ;;
    ispy32/*) echo "$pp/data/ijcai2016/${rel#ispy32/}" ;;
    *) return 1 ;;
  esac
}

mkdir -p "$data_dir"
failed=0
while read -r sum rel; do
  rel="${rel#./}"
  target="$data_dir/$rel"
  if [ -f "$target" ] && [ "$(sha256sum "$target" | cut -d' ' -f1)" = "$sum" ]; then
    continue
  fi
  url="$(source_url "$rel")" || { echo "make data: no source known for $rel" >&2; failed=1; continue; }
  mkdir -p "$(dirname "$target")"
  tmp="$target.part"
  if ! curl -fsSL --retry 3 -o "$tmp" "$url"; then
    echo "make data: download failed: $url" >&2; rm -f "$tmp"; failed=1; continue
  fi
  got="$(sha256sum "$tmp" | cut -d' ' -f1)"
  if [ "$got" != "$sum" ]; then
    echo "make data: checksum mismatch for $rel (expected $sum, got $got)" >&2
    rm -f "$tmp"; failed=1; continue
  fi
  mv "$tmp" "$target"
  echo "make data: $rel" >&2
done < "$manifest"
if [ "$failed" -ne 0 ]; then
  echo "make data: some files could not be fetched or verified (see above)" >&2
  exit 1
fi
(cd "$data_dir" && sha256sum --quiet -c "$manifest")
echo "make data: all $(wc -l < "$manifest") files verified in $data_dir" >&2
