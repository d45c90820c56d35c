# Fig. 5: per-attribute test accuracy at a 2-hour training budget, attributes ranked by ITRS.
# Arrays S (strategy, column i + 1 of data), T (title), C (colour) come from
# plot.sh.
eval("set term ".term_spec)
set output out
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set yrange [0:1]
set ylabel "test accuracy"
set xtics rotate by -30 noenhanced
set key top right noenhanced
set grid ytics
plot for [i=1:|S|] data u i+1:xtic(1) lc rgb C[i] title T[i]
