# Seed Figure 3: Example 3, the discrete MPC of Example 2 (case `first`) driving the continuous
# plant through a zero-order hold.
# Top: the continuous output y(t) (RK4, 20 points per sample) as a line, its values at the
# sampling instants as circles; bottom: the control effort as a staircase with the samples marked.
# Usage: gnuplot -e "csv='CSV_DIR'" -e "out='SVG_DIR'" fig3_example3_continuous.gp
# Reads CSV_DIR/example3_wang_continuous_{fine,first}.csv, writes SVG_DIR/fig3_example3_continuous.svg.
if (!exists("csv")) csv = '.'
if (!exists("out")) out = '.'
fine = csv.'/example3_wang_continuous_fine.csv'
samples = csv.'/example3_wang_continuous_first.csv'
set encoding utf8
set datafile separator comma
set terminal svg size 800,640 enhanced font "Helvetica,13" background rgb "white"
set output out.'/fig3_example3_continuous.svg'

set multiplot layout 2,1 title "Example 3: continuous plant under zero-order hold, −0.3 ≤ u[k] ≤ 0.5 on the first component of U"
set grid
set xrange [0:10]
set key bottom right box opaque

set ylabel "plant output y"
plot 1 with lines dt 2 lc rgb "#505050" title "reference (unit step)", \
     fine using "t":"y1" with lines lw 1.5 lc rgb "#008040" title "y(t), continuous", \
     samples using "t":"y1" with points pt 6 ps 0.7 lc rgb "#008040" title "y(kh), samples"

set xlabel "time t [s]"
set ylabel "control effort u"
set yrange [-0.4:0.6]
set key top right
plot 0.5 with lines dt 2 lc rgb "#c00000" title "limits −0.3, 0.5", \
     -0.3 with lines dt 2 lc rgb "#c00000" notitle, \
     samples using "t":"u1" with steps lw 2 lc rgb "#0060b0" title "u (zero-order hold)", \
     samples using "t":"u1" with points pt 6 ps 0.7 lc rgb "#0060b0" title "u[k]"
unset multiplot
