#!/usr/bin/env bash
# The caching of pipelines/experiments.mk: `make -j2` runs independent runs side by side, a
# second `make experiments` does no work (`make -q` and `make -n`), an interrupted make resumes
# with only the unfinished runs, touching one config reruns only its runs, the sweep's choice of
# alpha and beta reaches the ITRS runs (and only them) and reruns them only when it changes,
# and a relearn reruns the runs only when what they read changed.
# The onral binaries are stubs that write valid run files (the real loop is tested by
# plan_experiment_loop_test); aggregate.py, choose_alpha_beta.py, plot.sh, report.py and the real
# onral-curve-fit run, and the report's sections and figures are checked to be there.
# Usage: pipeline_cache_test.sh SOURCE_DIR CURVE_FIT_BINARY WORK_DIR
set -euo pipefail
src=$1 fit=$2 work=$3
rm -rf "$work" && mkdir -p "$work/bin" "$work/data/cy101" "$work/out"
cp -r "$src/pipelines" "$work/pipelines"
cp "$fit" "$work/bin/onral-curve-fit"
echo "stub" > "$work/data/cy101/labels.csv"
cat > "$work/bin/onral-import" <<'STUB'
#!/usr/bin/env bash
out=${@: -1}; mkdir -p "$out"; echo "x" > "$out/labels.csv"; echo "onral-import: stub" >&2
STUB
cat > "$work/bin/onral-learn" <<'STUB'
#!/usr/bin/env bash
dir=$3; echo "x" > "$dir/observation_model.csv"; echo "${STUB_ATTRIBUTES:-soft}" > "$dir/attributes.txt"; echo "x" > "$dir/learn_complete"; echo "attribute,best_context"
STUB
cat > "$work/bin/onral-experiment" <<'STUB'
#!/usr/bin/env bash
# Writes every file the pipeline reads, curve.csv last, like the real tool; logs start and end
# for the concurrency check and its arguments (args.txt). Accuracy: 0.7 + batch + seed, + 0.05
# for a sweep cell whose alpha is STUB_BEST_ALPHA (default 1).
args="$*"; alpha=""
while [ $# -gt 0 ]; do case $1 in --out) out=$2; shift;; --seed) seed=$2; shift;; --set) case $2 in alpha=*) alpha=${2#alpha=};; esac; shift;; esac; shift; done
echo "start $(date +%s.%N)" >> "$STUB_LOG"
echo "$args" > "$out/args.txt"
sleep "${STUB_SLEEP:-0.3}"
bonus=0; [[ $out == */sweep/* && $alpha == "${STUB_BEST_ALPHA:-1}" ]] && bonus=5
acc() { echo "0.$((70 + $1 + seed + bonus))"; }
{ echo "batch,training_cost_hours,attribute,accuracy"; for b in 0 1 2 3; do echo "$b,$b,soft,$(acc $b)"; done; } > "$out/attribute_accuracy.csv"
batch() { echo "{\"batch\":$1,\"calibration_error\":0.1,\"mean_answer_belief\":0.9,\"mean_positive_reward_steps\":0.$1,\"delta\":6,\"reliability\":0.8}"; }
echo "{\"majority_rate\": 0.6, \"warnings\": [], \"batches\": [$(batch 0),$(batch 1),$(batch 2),$(batch 3)]}" > "$out/run.json"
{ echo "# stub"; echo "batch,bin,mean_belief,accuracy,count"; for b in 0 1 2 3; do echo "$b,7,0.75,0.7,50"; echo "$b,9,0.97,0.$((80 + seed)),150"; done; } > "$out/calibration.csv"
{ echo '{"provenance":{}}'; echo '{"phase":"train","batch":0,"query":["soft"],"object":"o","truth":0,"answer":0,"correct":true,"cost":1,"actions":["look","report_0"],"observations":["z_0"],"beliefs":[[0.5,0.5],[0.8,0.2]]}'; } > "$out/trials.jsonl"
{ echo "# stub"; echo "batch,training_cost_hours,test_accuracy,mean_test_cost_seconds"; for b in 0 1 2 3; do echo "$b,$(awk "BEGIN{print $b * 0.3}"),$(acc $b),20"; done; } > "$out/curve.csv.tmp"
mv "$out/curve.csv.tmp" "$out/curve.csv"
echo "end $(date +%s.%N)" >> "$STUB_LOG"
STUB
chmod +x "$work/bin/"*
export STUB_LOG="$work/stub.log"
# V=1: the recipe lines in the logs, where the runs are counted.
mk() { make --no-print-directory -f "$work/pipelines/experiments.mk" BIN="$work/bin" DATA_DIR="$work/data" OUT_DIR="$work/out" SYNTH=0 QUICK=1 V=1 "$@"; }
runs() { grep -c "/onral-experiment " || true; }
fail() { echo "FAIL: $*" >&2; exit 1; }

# 1. A fresh run with -j2: 6 panel runs + 2 sweep runs, at most and at least 2 at once.
mk -j2 experiments > "$work/first.log" 2>&1 || { cat "$work/first.log"; fail "first make"; }
q=$work/out/quick
[ -f "$q/report.md" ] && [ -f "$q/figures/fits.csv" ] || fail "no report or fits"
for f in figures/fig4_cy101_n1.svg figures/calib_cy101_n1.png figures/calib_cy101_n1.svg figures/fig5_cy101_n1.png; do
  [ -s "$q/$f" ] || fail "missing figure $f"
done
# The sweep's choice: alpha 1 is the stub's best cell; the ITRS runs take it, the others do not.
python3 -c "import json, sys; c = json.load(open(sys.argv[1])); sys.exit(not (c['alpha'] == 1 and c['beta'] == 40 and len(c['cells']) == 2))" \
  "$q/sweep/chosen.json" || fail "chosen.json: expected alpha 1, beta 40 and 2 cells"
[ "$(cat "$q/sweep/chosen_args.txt")" = "--set alpha=1 --set beta=40" ] || fail "chosen_args.txt: $(cat "$q/sweep/chosen_args.txt")"
grep -q -- "--set alpha=1 --set beta=40" "$q/runs/cy101_n1/itrs-calibrated/seed2/args.txt" || fail "itrs-calibrated run without the chosen args"
! grep -q -- "alpha=" "$q/runs/cy101_n1/random-legal/seed1/args.txt" || fail "random-legal run given alpha"
for section in "## Calibration" "## Positive-reward loop" "## Protocol variants against the paper's claims" "Chosen: \*\*alpha = 1, beta = 40\*\*" "ITRS (calibrated)"; do
  grep -q "$section" "$q/report.md" || fail "report.md lacks: $section"
done
[ "$(grep -c '^start' "$STUB_LOG")" = 8 ] || fail "expected 8 runs, got $(grep -c '^start' "$STUB_LOG")"
max=$(sort -k2 -n "$STUB_LOG" | awk '$1=="start"{n++} $1=="end"{n--} n>m{m=n} END{print m}')
[ "$max" = 2 ] || fail "expected 2 runs side by side with -j2, saw $max"

# 2. Nothing changed: make -q says up to date, make -n would run nothing.
mk -q "$work/out/quick/report.md" || fail "make -q: report not up to date"
[ "$(mk -n experiments | grep -cE 'onral-|python3|plot.sh')" = 0 ] || { mk -n experiments; fail "second make would do work"; }

# 3. An interrupted make (killed mid-run): only the unfinished runs are redone.
rm -f "$work/out/quick/runs/cy101_n1/itrs/seed"*/curve.csv
rm -f "$work/out/quick/runs/cy101_n1/itrs-calibrated/seed"*/curve.csv
STUB_SLEEP=3 setsid make --no-print-directory -f "$work/pipelines/experiments.mk" BIN="$work/bin" DATA_DIR="$work/data" \
  OUT_DIR="$work/out" SYNTH=0 QUICK=1 -j2 experiments > "$work/killed.log" 2>&1 &
pid=$!
sleep 1.5
kill -TERM -- -"$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
pending=$(mk -n experiments | runs)
[ "$pending" = 4 ] || { mk -n experiments; fail "after the interruption expected 4 runs pending, got $pending"; }
mk -j2 experiments > "$work/resume.log" 2>&1 || { cat "$work/resume.log"; fail "resume"; }
[ "$(runs < "$work/resume.log")" = 4 ] || fail "resume ran $(runs < "$work/resume.log") runs, expected 4"
# The progress lines count the 4 runs left done (said once) and end at 8 of 8.
grep -qx "progress: 4 of 8 runs already done (cached), 4 to run" "$work/resume.log" || fail "resume: no count of the runs done"
[ "$(grep -cE '^\[[5-8]/8\] cy101_n1 itrs(-calibrated)? seed [12]: 0\.7[0-9]{2} after 3 batches \([0-9]+ s\), ' "$work/resume.log")" = 4 ] ||
  fail "resume: expected 4 progress lines [5/8]..[8/8]"
grep -qE '^\[8/8\] .*, all runs done$' "$work/resume.log" || fail "resume: the last line is not [8/8] ... all runs done"
[ "$(mk -n experiments | runs)" = 0 ] || fail "work left after resuming"

# 4. Touching the sweep's config reruns the 2 sweep runs; the same choice reruns no panel run
# (counted in the make's log: `make -n` cannot know the choice before the sweep reruns).
sleep 1; touch "$work/pipelines/configs/cy101_n1_sweep.json"
mk -j2 experiments > "$work/sweep.log" 2>&1 || { cat "$work/sweep.log"; fail "sweep rerun"; }
[ "$(runs < "$work/sweep.log")" = 2 ] || fail "sweep config: expected 2 runs, got $(runs < "$work/sweep.log")"
# Another choice (alpha 4 now best) reruns the 4 ITRS and ITRS (calibrated) panel runs with it.
sleep 1; touch "$work/pipelines/configs/cy101_n1_sweep.json"
STUB_BEST_ALPHA=4 mk -j2 experiments > "$work/choice.log" 2>&1 || { cat "$work/choice.log"; fail "new choice"; }
[ "$(runs < "$work/choice.log")" = 6 ] || fail "new choice: expected 2 sweep + 4 panel runs, got $(runs < "$work/choice.log")"
[ "$(grep "/onral-experiment " "$work/choice.log" | grep -c "/runs/cy101_n1/itrs")" = 4 ] || fail "new choice: not the ITRS runs"
grep -q -- "--set alpha=4 --set beta=40" "$q/runs/cy101_n1/itrs/seed1/args.txt" || fail "itrs run without the new choice"
[ "$(mk -n experiments | runs)" = 0 ] || fail "work left after the new choice"
# Touching the panel's config reruns the 6 panel runs.
sleep 1; touch "$work/pipelines/configs/cy101_n1.json"
[ "$(mk -n experiments | runs)" = 6 ] || fail "panel config: expected 6 runs"
mk -j2 experiments > /dev/null 2>&1

# 5. A relearn (learn.mk touched) that selects the same attributes from the same data reruns
# no run; one that selects others reruns all 8.
sleep 1; touch "$work/pipelines/configs/learn.mk"
mk -j2 experiments > "$work/relearn.log" 2>&1 || { cat "$work/relearn.log"; fail "relearn"; }
grep -q "/onral-learn " "$work/relearn.log" || fail "learn.mk touched: learn did not rerun"
[ "$(runs < "$work/relearn.log")" = 0 ] || fail "same run inputs: $(runs < "$work/relearn.log") runs reran, expected 0"
sleep 1; touch "$work/pipelines/configs/learn.mk"
STUB_ATTRIBUTES=hard mk -j2 experiments > "$work/relearn2.log" 2>&1 || { cat "$work/relearn2.log"; fail "relearn 2"; }
[ "$(runs < "$work/relearn2.log")" = 8 ] || fail "new attributes: $(runs < "$work/relearn2.log") runs reran, expected 8"
# 6. Without V=1 the recipe lines are hidden: a line per step and a progress line per run.
sleep 1; touch "$work/pipelines/configs/cy101_n1_sweep.json"
make --no-print-directory -f "$work/pipelines/experiments.mk" BIN="$work/bin" DATA_DIR="$work/data" OUT_DIR="$work/out" \
  SYNTH=0 QUICK=1 -j2 experiments > "$work/quiet.log" 2>&1 || { cat "$work/quiet.log"; fail "make without V=1"; }
! grep -qE "/onral-experiment |python3 |plot.sh" "$work/quiet.log" || { cat "$work/quiet.log"; fail "recipe lines shown without V=1"; }
grep -qx "progress: 6 of 8 runs already done (cached), 2 to run" "$work/quiet.log" || fail "quiet: no count of the runs done"
[ "$(grep -cE '^\[[78]/8\] sweep a[14]_b40 seed 1: 0\.7[49]0 after 3 batches' "$work/quiet.log")" = 2 ] || { cat "$work/quiet.log"; fail "quiet: expected 2 progress lines"; }
for step in "aggregate: " "figures: " "fits: " "report: "; do
  grep -q "^$step" "$work/quiet.log" || fail "quiet: no line for the step $step"
done
echo "pipeline_cache_test: OK"
