# Fig. 5: per-attribute test accuracy at a 2-hour training budget, attributes ranked by ITRS.
eval("set term ".term_spec)
set output out
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set yrange [0:1]
set ylabel "test accuracy"
set xtics rotate by -30 noenhanced
set key top right
set grid ytics
plot data u 2:xtic(1) title "Random Legal", '' u 3 title "Repeated Assembly", '' u 4 title "ITRS"
