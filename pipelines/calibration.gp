# Reliability diagram of a panel: per belief bin of the reported answer (last batch, pooled over
# seeds), the fraction of right answers against the mean belief; the diagonal is a calibrated
# belief. Arrays S (strategy: file prefix.S[i].dat), T (title), C (colour), P (point type)
# come from plot.sh.
eval("set term ".term_spec)
set output out
set title title noenhanced
set xlabel "mean belief in the reported answer"
set ylabel "fraction of right answers"
set xrange [0:1]
set yrange [0:1]
set size ratio -1
set key top left noenhanced
set grid
plot x w l dt 2 lc rgb "#7f7f7f" title "calibrated", \
     for [i=1:|S|] prefix.S[i].".dat" u 2:3 w linespoints pt P[i] lc rgb C[i] title T[i]
