# Example 2, case `first` (−0.3 ≤ u[k] ≤ 0.5 on the first component of U): the seed's first-order
# Lagrangian iteration (α = β = 0.005, example2_wang's default budget of 200 iterations per step,
# cold start) against the exact QP solution.
# Top: control effort (staircases); middle: output y[k] (circles joined by lines); bottom:
# uerr = |U − U_exact|∞ of the iteration's predicted sequence at each step, on a log axis.
# Usage: gnuplot -e "csv='CSV_DIR'" -e "out='SVG_DIR'" fig_example2_lagrangian_vs_exact.gp
# Reads CSV_DIR/example2_wang_{lagrangian_first,first}.csv,
# writes SVG_DIR/fig_example2_lagrangian_vs_exact.svg.
if (!exists("csv")) csv = '.'
if (!exists("out")) out = '.'
lag = csv.'/example2_wang_lagrangian_first.csv'
exact = csv.'/example2_wang_first.csv'
set encoding utf8
set datafile separator comma
set terminal svg size 800,900 enhanced font "Helvetica,13" background rgb "white"
set output out.'/fig_example2_lagrangian_vs_exact.svg'

set multiplot layout 3,1 title "Example 2, limits on the first component of U: seed's Lagrangian iteration vs exact QP"
set grid
set xrange [0:10]
set key top right box opaque

set ylabel "control effort u"
set yrange [-0.4:0.6]
plot 0.5 with lines dt 2 lc rgb "#808080" title "limits −0.3, 0.5", \
     -0.3 with lines dt 2 lc rgb "#808080" notitle, \
     exact using "t":"u1" with steps lw 2 lc rgb "#0060b0" title "exact QP", \
     lag using "t":"u1" with steps lw 2 lc rgb "#c05000" title "Lagrangian, 200 iterations"

set ylabel "plant output y"
set yrange [*:*]
set key bottom right
plot 1 with lines dt 2 lc rgb "#505050" title "reference (unit step)", \
     exact using "t":"y1" with linespoints pt 6 ps 0.6 lw 1.5 lc rgb "#0060b0" title "exact QP", \
     lag using "t":"y1" with linespoints pt 6 ps 0.6 lw 1.5 lc rgb "#c05000" title "Lagrangian, 200 iterations"

set xlabel "time t [s]"
set ylabel "|U − U_{exact}|_∞"
set logscale y
set format y "10^{%L}"
set key top right
plot lag using "t":"uerr" with linespoints pt 6 ps 0.6 lw 1.5 lc rgb "#c05000" title "uerr of the Lagrangian iteration"
unset multiplot
