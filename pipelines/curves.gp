# Fig. 4 panel: mean test accuracy against cumulative training cost, 95% bands, per strategy.
# Arrays S (strategy: file prefix.S[i].dat), T (title), C (colour), P (point type)
# come from plot.sh.
eval("set term ".term_spec)
set output out
set title title noenhanced
set xlabel "cumulative training cost (hours)"
set ylabel "test accuracy"
set key bottom right noenhanced
set grid
plot for [i=1:|S|] prefix.S[i].".dat" u 2:4:5 w filledcurves fs transparent solid 0.2 lc rgb C[i] notitle, \
     for [i=1:|S|] prefix.S[i].".dat" u 2:3 w linespoints pt P[i] lc rgb C[i] title T[i]
