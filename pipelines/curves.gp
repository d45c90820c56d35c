# Fig. 4 panel: mean test accuracy against cumulative training cost, 95% bands, per strategy.
eval("set term ".term_spec)
set output out
set title title noenhanced
set xlabel "cumulative training cost (hours)"
set ylabel "test accuracy"
set key bottom right
set grid
plot prefix."random-legal.dat" u 2:4:5 w filledcurves fs transparent solid 0.2 lc rgb "#1f77b4" notitle, \
     prefix."random-legal.dat" u 2:3 w linespoints lc rgb "#1f77b4" title "Random Legal", \
     prefix."repeated-assembly.dat" u 2:4:5 w filledcurves fs transparent solid 0.2 lc rgb "#2ca02c" notitle, \
     prefix."repeated-assembly.dat" u 2:3 w linespoints lc rgb "#2ca02c" title "Repeated Assembly", \
     prefix."itrs.dat" u 2:4:5 w filledcurves fs transparent solid 0.2 lc rgb "#d62728" notitle, \
     prefix."itrs.dat" u 2:3 w linespoints lc rgb "#d62728" title "ITRS"
