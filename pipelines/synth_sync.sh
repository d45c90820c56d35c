#!/usr/bin/env bash
# synth_sync.sh DEST STAGING...: brings DEST/features/*.csv and DEST/labels.csv in line with
# what onral-extract wrote to the STAGING folders (features of all, labels.csv of the first),
# touching only files whose content changed, and keeps
# DEST/extract.sha256 (one hash of every feature file and the labels) changed only when one
# of them changed. So make sees new timestamps only when the recordings brought new content,
# and a rerun with nothing new starts no learn/run/figure work.
set -euo pipefail
dest=$1
shift
stagings=("$@")
staging=${stagings[0]}
mkdir -p "$dest/features"
changed=()
for s in "${stagings[@]}"; do
  for file in "$s"/features/*.csv; do
    [ -e "$file" ] || continue
    name=$(basename "$file")
    if ! cmp -s "$file" "$dest/features/$name"; then
      cp "$file" "$dest/features/$name.tmp" && mv "$dest/features/$name.tmp" "$dest/features/$name"
      changed+=("features/$name")
    fi
  done
done
for file in "$dest"/features/*.csv; do
  [ -e "$file" ] || continue
  name=$(basename "$file")
  found=0
  for s in "${stagings[@]}"; do [ -e "$s/features/$name" ] && found=1; done
  if [ $found -eq 0 ]; then
    rm -f "$file"
    changed+=("removed features/$name")
  fi
done
if ! cmp -s "$staging/labels.csv" "$dest/labels.csv"; then
  cp "$staging/labels.csv" "$dest/labels.csv.tmp" && mv "$dest/labels.csv.tmp" "$dest/labels.csv"
  changed+=("labels.csv")
fi
hash=$(cd "$dest" && sha256sum features/*.csv labels.csv)
if [ "$hash" != "$(cat "$dest/extract.sha256" 2>/dev/null)" ]; then
  printf '%s\n' "$hash" > "$dest/extract.sha256.tmp" && mv "$dest/extract.sha256.tmp" "$dest/extract.sha256"
fi
if [ ${#changed[@]} -eq 0 ]; then
  echo "synth: features and labels unchanged"
else
  shown=("${changed[@]:0:4}")
  more=$(( ${#changed[@]} - ${#shown[@]} ))
  echo "synth: ${#changed[@]} changed: ${shown[*]}$([ $more -gt 0 ] && echo " and $more more")"
fi
