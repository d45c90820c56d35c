# Fig. 6: ITRS accuracy over alpha x beta at one learning phase.
eval("set term ".term_spec)
set output out
set title title noenhanced
set xlabel "alpha"
set ylabel "beta"
set view map
set palette defined (0 "#440154", 0.5 "#21918c", 1 "#fde725")
stats data u 4 nooutput
plot data u 1:2:3 w image notitle, '' u 1:2:(sprintf("%.3f",$3)) w labels tc rgb "white" notitle, \
     '' u 1:(-0.5):xtic(4) w p ps 0 notitle, '' u (-0.5):2:ytic(5) w p ps 0 notitle
