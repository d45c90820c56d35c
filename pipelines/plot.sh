#!/usr/bin/env bash
# Draws every figure of a figures folder (written by aggregate.py) as PNG and SVG with gnuplot:
# the Fig. 4 panels and a reliability diagram per panel (every strategy present), Fig. 5 and
# the Fig. 6 sweep. Each strategy keeps its name and colour in every figure.
set -euo pipefail
dir="$1"
here="$(cd "$(dirname "$0")" && pwd)"
order=(random-legal random-legal-offline repeated-assembly itrs itrs-calibrated)
declare -A name=([random-legal]="Random Legal" [random-legal-offline]="Random Legal (frozen)"
                 [repeated-assembly]="Repeated Assembly" [itrs]="ITRS" [itrs-calibrated]="ITRS (calibrated)")
declare -A colour=([random-legal]="#1f77b4" [random-legal-offline]="#17becf" [repeated-assembly]="#2ca02c"
                   [itrs]="#d62728" [itrs-calibrated]="#ff7f0e")
declare -A point=([random-legal]=4 [random-legal-offline]=12 [repeated-assembly]=8 [itrs]=5 [itrs-calibrated]=7)
# gnuplot arrays S (strategy), T (title), C (colour), P (point type) of the strategies given,
# in that order.
arrays() {
  local s="" t="" c="" p="" st
  for st in "$@"; do
    s+="${s:+,}'$st'"; t+="${t:+,}'${name[$st]:-$st}'"; c+="${c:+,}'${colour[$st]:-#7f7f7f}'"; p+="${p:+,}${point[$st]:-1}"
  done
  echo "array S = [$s]; array T = [$t]; array C = [$c]; array P = [$p]"
}
# Panels: fig4_<panel>_<strategy>.dat (strategy names have no underscore).
panels=()
for f in "$dir"/fig4_*.dat; do
  [ -e "$f" ] || continue
  base="$(basename "$f" .dat)"; base="${base#fig4_}"; panel="${base%_*}"
  [[ " ${panels[*]:-} " == *" $panel "* ]] || panels+=("$panel")
done
for term in png svg; do
  if [ "$term" = png ]; then t="pngcairo size 900,600 font ',11'"; else t="svg size 900,600"; fi
  for panel in ${panels[@]+"${panels[@]}"}; do
    present=(); calibrated=()
    for st in "${order[@]}"; do
      [ -e "$dir/fig4_${panel}_$st.dat" ] && present+=("$st")
      [ -e "$dir/calib_${panel}_$st.dat" ] && calibrated+=("$st")
    done
    [ ${#present[@]} -gt 0 ] && gnuplot -e "term_spec=\"$t\"; out='$dir/fig4_$panel.$term'; prefix='$dir/fig4_${panel}_'; title='$panel'; $(arrays "${present[@]}")" "$here/curves.gp"
    [ ${#calibrated[@]} -gt 0 ] && gnuplot -e "term_spec=\"$t\"; out='$dir/calib_$panel.$term'; prefix='$dir/calib_${panel}_'; title='$panel: reliability at the last batch'; $(arrays "${calibrated[@]}")" "$here/calibration.gp"
  done
  for f in "$dir"/fig5_*.dat; do
    [ -e "$f" ] || continue
    file="$(basename "$f" .dat)"
    read -r -a columns < <(head -n 1 "$f" | sed 's/^# attribute //')
    gnuplot -e "term_spec=\"$t\"; out='$dir/$file.$term'; data='$f'; $(arrays "${columns[@]}")" "$here/attributes.gp"
  done
  for f in "$dir"/fig6_*.dat; do
    [ -e "$f" ] || continue
    file="$(basename "$f" .dat)"
    gnuplot -e "term_spec=\"$t\"; out='$dir/$file.$term'; data='$f'; title='$file'" "$here/sweep.gp"
  done
done
