#!/usr/bin/env bash
# onral-plan end to end (issue 3): build an N=2 query from an observation_model.csv, solve it
# (the last stdout line: lower= upper= gap= vectors= seconds=, within the target gap, and the
# policy files written), simulate the written policy (a trace, then the mean return and the
# same value from the expected rewards, both within the bounds), and a missing file's error.
# Usage: onral_plan_cli_test.sh ONRAL_PLAN WORK_DIR
set -euo pipefail
plan=$1 work=$2
rm -rf "$work" && mkdir -p "$work"
cd "$work"
{
  echo "attribute,behavior,tp,fp,fn,tn,kappa,n_labeled"
  for a in red empty; do
    for b in look grasp lift hold shake drop push tap poke press; do echo "$a,$b,80,20,20,80,0.6,200"; done
  done
} > observation_model.csv
"$plan" build --observation-model observation_model.csv --attributes red,empty --output q.pomdp
grep -q '^discount: 0.99' q.pomdp
"$plan" solve q.pomdp --gap 1e-3 --time-limit 20 --policy q.alpha --sarsop-policy q.policy > solve.out
last=$(tail -n 1 solve.out)
echo "$last"
[[ $last =~ ^lower=([^ ]+)\ upper=([^ ]+)\ gap=([^ ]+)\ vectors=([0-9]+)\ seconds=([^ ]+)$ ]]
lower=${BASH_REMATCH[1]} upper=${BASH_REMATCH[2]} gap=${BASH_REMATCH[3]}
python3 -c "import sys; l, u, g = map(float, sys.argv[1:]); assert l <= u and g <= 1e-3 and abs((u - l) / max(abs(l), abs(u)) - g) < 1e-9, (l, u, g)" "$lower" "$upper" "$gap"
[ -s q.alpha ] && grep -q '<Policy' q.policy
"$plan" simulate q.pomdp --policy q.alpha --trials 4000 --seed 3 > sim.out
head -n 2 sim.out
last=$(tail -n 1 sim.out)
echo "$last"
[[ $last =~ ^trials=4000\ mean_discounted_return=([^ ]+)\ standard_error=([^ ]+)\ expected_return=([^ ]+)\ expected_standard_error=([^ ]+)\ at_step_limit=0$ ]]
python3 - "$lower" "$upper" "${BASH_REMATCH[@]:1}" <<'PY'
import sys
lower, upper, mean, se, expected, expected_se = map(float, sys.argv[1:])
assert lower - 4 * se <= mean <= upper + 4 * se, (lower, upper, mean, se)
assert lower - 4 * expected_se <= expected <= upper + 4 * expected_se, (lower, upper, expected, expected_se)
assert 0 < expected_se < se, (se, expected_se)
PY
[ "$(sed -n 1p sim.out)" = "$(printf 'step\taction\tobservation\treward\tbelief')" ]
# A missing model: an error naming the file, a non-zero exit.
if "$plan" solve missing.pomdp 2> err.txt; then echo "missing model accepted" >&2; exit 1; fi
grep -q 'missing.pomdp' err.txt
echo "onral-plan CLI: ok"
