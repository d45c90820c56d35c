#!/usr/bin/env bash
# content_stamp.sh STAMP DIR FILE_OR_FOLDER...: writes STAMP (one sha256 line per file: the
# named files of DIR and the *.csv of the named folders, those that exist) only when that
# content differs from what STAMP holds, atomically. Targets that depend on STAMP then rerun
# only when what they read changed, not whenever the rule that wrote those files ran again.
# QUIET=1: say nothing when the content is unchanged.
set -euo pipefail
stamp=$1 dir=$2
shift 2
files=()
for name in "$@"; do
  if [ -d "$dir/$name" ]; then
    for f in "$dir/$name"/*.csv; do [ -e "$f" ] && files+=("$name/$(basename "$f")"); done
  elif [ -e "$dir/$name" ]; then
    files+=("$name")
  fi
done
hash=$(cd "$dir" && { [ ${#files[@]} -eq 0 ] || sha256sum "${files[@]}"; })
if [ ! -e "$stamp" ] || [ "$hash" != "$(cat "$stamp")" ]; then
  printf '%s\n' "$hash" > "$stamp.tmp" && mv "$stamp.tmp" "$stamp"
  echo "$(basename "$(dirname "$stamp")"): run inputs changed"
elif [ -z "${QUIET:-}" ]; then
  echo "$(basename "$(dirname "$stamp")"): run inputs unchanged (no run reruns for this learn)"
fi
