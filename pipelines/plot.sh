#!/usr/bin/env bash
# Draws every figure of a figures folder (written by aggregate.py) as PNG and SVG with gnuplot.
set -euo pipefail
dir="$1"
here="$(cd "$(dirname "$0")" && pwd)"
for term in png svg; do
  if [ "$term" = png ]; then t="pngcairo size 900,600 font ',11'"; else t="svg size 900,600"; fi
  for f in "$dir"/fig4_*_itrs.dat; do
    [ -e "$f" ] || continue
    panel="$(basename "$f" _itrs.dat)"; panel="${panel#fig4_}"
    gnuplot -e "term_spec=\"$t\"; out='$dir/fig4_$panel.$term'; prefix='$dir/fig4_${panel}_'; title='$panel'" "$here/curves.gp"
  done
  for f in "$dir"/fig5_*.dat; do
    [ -e "$f" ] || continue
    name="$(basename "$f" .dat)"
    gnuplot -e "term_spec=\"$t\"; out='$dir/$name.$term'; data='$f'" "$here/attributes.gp"
  done
  for f in "$dir"/fig6_*.dat; do
    [ -e "$f" ] || continue
    name="$(basename "$f" .dat)"
    gnuplot -e "term_spec=\"$t\"; out='$dir/$name.$term'; data='$f'; title='$name'" "$here/sweep.gp"
  done
done
