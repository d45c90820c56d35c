#!/usr/bin/env bash
# README.md's own-robot section, as written: the sh block after its marker line is taken from
# README.md itself and run with the build's binaries on the PATH, from a folder that holds the
# repository's pipelines/ and examples/ and the binaries as build/bin (as the repository root
# does after `make`); then its outputs are checked.
# Usage: readme_own_robot_test.sh SOURCE_DIR BIN_DIR WORK_DIR
set -euo pipefail
src=$1 bin=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
cd "$work"
ln -s "$src/pipelines" pipelines
ln -s "$src/examples" examples
mkdir build && ln -s "$bin" build/bin
awk '/readme_own_robot_test.sh runs the block below as written/ {marker = 1; next}
     marker && !block && /^```sh$/ {block = 1; next}
     block && /^```$/ {exit}
     block {print}' "$src/README.md" > own_robot.sh
grep -q '^onral-experiment' own_robot.sh || { echo "README.md: no own-robot block after the marker" >&2; exit 1; }
if ! PATH="$bin:$PATH" bash -euo pipefail own_robot.sh > stdout.txt 2> stderr.txt; then
  echo "README.md's own-robot block failed:" >&2
  cat stderr.txt >&2
  exit 1
fi
fail() { echo "readme_own_robot_test: $*" >&2; exit 1; }
d=out/mylab
# extract: look's colour, no colour from the monochrome camera, labels.
[ -s $d/features/look_color.csv ] && [ -s $d/features/shake_audio.csv ] && [ -s $d/labels.csv ] || fail "features missing"
[ ! -e $d/features/shake_color.csv ] || fail "colour extracted for a monochrome behavior"
# learn: a finished run with selected attributes and Theta.
[ -s $d/learn_complete ] && [ -s $d/attributes.txt ] && [ -s $d/observation_model.csv ] || fail "learn outputs missing"
grep -q '^folds: first run' $d/learn_changes.txt || fail "learn_changes.txt: $(sed -n 2p $d/learn_changes.txt)"
attribute=$(head -n 1 $d/attributes.txt)
# plan: built from the folder's costs, solved within its bounds, simulated.
grep -qF "costs $d/costs.csv" stderr.txt || fail "build did not take $d/costs.csv"
[ -s "$d/pomdp/$attribute.pomdp" ] && [ -s "$d/pomdp/$attribute.alpha" ] || fail "no model or policy"
bounds=$(grep '^lower=' stdout.txt)
[[ $bounds =~ ^lower=([^ ]+)\ upper=([^ ]+)\ gap= ]] || fail "no bounds line: $bounds"
python3 -c "import sys; l, u = map(float, sys.argv[1:]); assert l <= u, (l, u)" "${BASH_REMATCH[1]}" "${BASH_REMATCH[2]}"
grep -q "$(printf '^step\taction\tobservation\treward\tbelief_before_action$')" stdout.txt || fail "no trace header"
grep -q '^trials=100 mean_discounted_return=' stdout.txt || fail "no simulation summary"
# experiment: batches 0..2 on the curve, and run.json with its warnings (possibly none).
run=$d/runs/first
[ "$(grep -cv '^#\|^batch' $run/curve.csv)" = 3 ] || fail "curve.csv: expected 3 batches"
python3 -c "import json, sys; r = json.load(open(sys.argv[1])); assert isinstance(r['warnings'], list)" $run/run.json
# No other library speaks on our stderr: every line is one of ours.
if grep -v '^onral-[a-z-]*: \|^  batch ' stderr.txt; then fail "lines above are not from an onral tool"; fi
# The live loop's transcript, replayed against onral-session, and the client block.
PATH="$bin:$PATH" python3 "$src/tests/pipeline/readme_live_loop_check.py" "$src/README.md" || fail "live loop"
echo "README own-robot section: $(wc -l < own_robot.sh) lines run; $attribute planned; $(grep -c . $run/curve.csv) curve lines"
