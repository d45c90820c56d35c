#!/usr/bin/env bash
# onral-plan end to end: build an N=2 query from an observation_model.csv, solve it
# (the last stdout line: lower= upper= gap= vectors= seconds=, within the target gap, and the
# policy files written), simulate the written policy (a trace, then the mean return and the
# same value from the expected rewards, both within the bounds); then bad input: each a one-line
# error naming the file and line or the flag, exit 1 (2 for bad usage), and nothing written.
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
"$plan" build --observation-model observation_model.csv --attributes red,empty --dataset cy101 --output q.pomdp
grep -q '^discount: 0.99' q.pomdp
"$plan" solve q.pomdp --gap 1e-3 --time-limit 3600 --policy q.alpha --sarsop-policy q.policy > solve.out 2> solve.err
# The relaxations are named by the attributes they keep (positions in x<k>_<bits>).
grep -qF "relaxations onto attribute subsets (positions in the state names x<k>_<bits>): 1 2 1+2; " solve.err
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
[ "$(sed -n 1p sim.out)" = "$(printf 'step\taction\tobservation\treward\tbelief_before_action')" ]

# A dataset folder holding observation_model.csv and costs.csv: build takes both from there,
# named by --dataset-dir or by --dataset under OUT_DIR, and writes into its pomdp/.
mkdir -p lab
cp observation_model.csv lab/
{ echo "behavior,cost"; for b in look grasp lift hold shake drop push tap poke press; do echo "$b,2.5"; done; } > lab/costs.csv
"$plan" build --dataset-dir lab --attributes red 2> lab.err
grep -qF "costs lab/costs.csv" lab.err
grep -q '^R: look .* -2.5$' lab/pomdp/red.pomdp
rm lab/pomdp/red.pomdp
OUT_DIR=. "$plan" build --dataset lab --attributes red 2> lab.err
grep -qF "costs ./lab/costs.csv" lab.err
[ -s lab/pomdp/red.pomdp ]

# expect STATUS TEXT COMMAND...: COMMAND exits with STATUS and its stderr holds TEXT, in terms
# of the files and flags the user gave (no internal struct such as SolverOptions::).
expect() {
  local status=$1 text=$2 rc=0
  shift 2
  "$@" > out.txt 2> err.txt || rc=$?
  if [ "$rc" != "$status" ] || ! grep -qF -- "$text" err.txt || grep -q 'Options::' err.txt; then
    echo "expected exit $status and '$text' from: $*; got exit $rc and:" >&2
    cat err.txt >&2
    exit 1
  fi
}
cat > tiger.pomdp <<'EOF'
discount: 0.95
values: reward
states: tiger-left tiger-right
actions: listen open-left open-right
observations: tiger-left tiger-right
T: listen identity
T: open-left uniform
T: open-right uniform
O: listen
0.85 0.15
0.15 0.85
O: open-left uniform
O: open-right uniform
R: listen : * : * : * -1
R: open-left : tiger-left : * : * -100
R: open-left : tiger-right : * : * 10
R: open-right : tiger-left : * : * 10
R: open-right : tiger-right : * : * -100
EOF
# Policies: an action index beyond the model's 3, values that are not finite, wrong lengths.
printf '0 1 1\n3 1 1\n' > bad_action.alpha
expect 1 "bad_action.alpha:2: action index 3 is out of range (the model has 3 actions, 0 to 2)" \
  "$plan" simulate tiger.pomdp --policy bad_action.alpha
printf '0 nan 1\n' > nan.alpha
expect 1 "nan.alpha:1: value nan is not finite" "$plan" simulate tiger.pomdp --policy nan.alpha
printf '0 1 1 1\n' > long.alpha
expect 1 "long.alpha:1: expected 2 values, got 3" "$plan" simulate tiger.pomdp --policy long.alpha
# Counts that do not fit, rewards that overflow the value function, rows off by 1e-6 and 1e-3.
for count in 999999999999 3000000000; do
  sed "s/^states: .*/states: $count/" tiger.pomdp > big.pomdp
  expect 1 "big.pomdp:3: the number of states $count is too large (at most 1000000)" "$plan" solve big.pomdp
done
sed "s/^states: .*/states: -3/" tiger.pomdp > negative.pomdp
expect 1 "negative.pomdp:3: the number of states must be positive, got -3" "$plan" solve negative.pomdp
sed "s/^observations: .*/observations: 99999999999/" tiger.pomdp > big_z.pomdp
expect 1 "big_z.pomdp:5: the number of observations 99999999999 is too large" "$plan" solve big_z.pomdp
sed "s/tiger-right : \* : \* -100/tiger-right : * : * 1e308/" tiger.pomdp > huge_reward.pomdp
expect 1 "huge_reward.pomdp:18: reward 1e+308 exceeds 1e+100 in magnitude" "$plan" solve huge_reward.pomdp
sed "s/^0.85 0.15/0.850002 0.15/" tiger.pomdp > near.pomdp
expect 0 "warning: near.pomdp: 1 row of T, O or start summed to 1 only within 1e-05" \
  "$plan" solve near.pomdp --time-limit 5 --gap 1e-2
grep -q '^lower=' out.txt
sed "s/^0.85 0.15/0.851 0.15/" tiger.pomdp > off.pomdp
expect 1 "off.pomdp:9: O(action listen, state tiger-left, .) sums to 1.001, not 1" "$plan" solve off.pomdp
# Folders and missing files as inputs; outputs in folders that do not exist (none created).
mkdir -p folder
expect 1 "folder: is a directory" "$plan" solve folder
expect 1 "folder: is a directory" "$plan" simulate tiger.pomdp --policy folder
expect 1 "missing.pomdp: cannot open" "$plan" solve missing.pomdp
expect 1 "missing.alpha: cannot open" "$plan" simulate tiger.pomdp --policy missing.alpha
expect 1 "folder: is a directory" \
  "$plan" build --observation-model folder --attributes red --dataset cy101 --output f.pomdp
expect 1 "folder: is a directory" \
  "$plan" build --observation-model observation_model.csv --attributes red --costs folder --output f.pomdp
expect 1 "no_dir/x.alpha: directory does not exist" "$plan" solve tiger.pomdp --policy no_dir/x.alpha
expect 1 "no_dir/x.policy: directory does not exist" "$plan" solve tiger.pomdp --sarsop-policy no_dir/x.policy
expect 1 "no_dir/q.pomdp: directory does not exist" \
  "$plan" build --observation-model observation_model.csv --attributes red --dataset cy101 --output no_dir/q.pomdp
[ ! -e no_dir ]
cp tiger.pomdp keep.pomdp
expect 2 "--policy: ./keep.pomdp is the model" "$plan" solve keep.pomdp --policy ./keep.pomdp
expect 2 "--policy and --sarsop-policy name the same file" "$plan" solve tiger.pomdp --policy t.out --sarsop-policy t.out
cmp keep.pomdp tiger.pomdp
# build: flags and costs files.
build=("$plan" build --observation-model observation_model.csv --output b.pomdp)
expect 2 "--attributes: 'red' given twice" "${build[@]}" --attributes red,red --dataset cy101
expect 2 "--behaviors: 'look' given twice" "${build[@]}" --attributes red --behaviors look,look --dataset cy101
expect 2 "--attributes: 'purple' is not in observation_model.csv (it has red, empty)" \
  "${build[@]}" --attributes red,purple --dataset cy101
expect 2 "--behaviors: 'fly' has no known role" "${build[@]}" --attributes red --behaviors look,fly --dataset cy101
expect 2 "--costs or --dataset-dir is required" "${build[@]}" --attributes red
mkdir -p nocosts && cp observation_model.csv nocosts/
expect 2 "nocosts/costs.csv: no such file; write the robot's behavior costs there (behavior,cost in seconds, as pipelines/synth_costs.csv) or give --costs" \
  "$plan" build --dataset-dir nocosts --attributes red
expect 2 "--dataset-dir nolab: no such folder" "$plan" build --dataset-dir nolab --attributes red
for flag in --alpha --beta --delta --discount; do
  expect 2 "$flag: nan is not in" "${build[@]}" --attributes red --dataset cy101 "$flag" nan
  expect 2 "$flag: inf is not in" "${build[@]}" --attributes red --dataset cy101 "$flag" inf
done
expect 2 "--discount: 1.5 is not in (0, 1]" "${build[@]}" --attributes red --dataset cy101 --discount 1.5
expect 2 "--alpha: -1 is not in [0, 1e+06]" "${build[@]}" --attributes red --dataset cy101 --alpha -1
expect 2 "--delta: 1e-300 is not in [1, 1e+15]" "${build[@]}" --attributes red --dataset cy101 --beta 1 --delta 1e-300
printf 'look 0.5\ngrasp 4.5\nlook 0.7\n' > twice_costs.txt
expect 1 "twice_costs.txt:3: behavior look given twice (first on line 1)" \
  "${build[@]}" --attributes red --costs twice_costs.txt
printf 'look 0.5\ngrasp nan\n' > nan_costs.txt
expect 1 "nan_costs.txt:2: cost of grasp: expected a finite number >= 0, got 'nan'" \
  "${build[@]}" --attributes red --costs nan_costs.txt
[ ! -e b.pomdp ]
# Usage errors exit 2 and name the flag as typed.
expect 2 "--time-limit: nan is not in (0, 1e+08]" "$plan" solve tiger.pomdp --time-limit nan
expect 2 "--time-limit: -1 is not in (0, 1e+08]" "$plan" simulate tiger.pomdp --time-limit -1
expect 2 "--gap: -1 is not in [0, 1e+300]" "$plan" solve tiger.pomdp --gap -1
expect 2 "--trials: Value 0 not in range" "$plan" simulate tiger.pomdp --trials 0
expect 2 "--seed" "$plan" simulate tiger.pomdp --seed -1
expect 2 "--bogus" "$plan" solve tiger.pomdp --bogus
expect 2 "A subcommand is required" "$plan"
echo "onral-plan CLI: ok"
