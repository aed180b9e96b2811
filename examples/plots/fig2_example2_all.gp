# Seed Figure 2: Example 2, case `all` (limits on every component of U), on the discretised plant.
# Top: control effort u[k] as a staircase (held on [kh, (k+1)h)) with the samples as circles;
# bottom: output y[k] at the samples (circles) joined by straight lines.
# Usage: gnuplot -e "csv='CSV_DIR'" -e "out='SVG_DIR'" fig2_example2_all.gp
# Reads CSV_DIR/example2_wang_all.csv, writes SVG_DIR/fig2_example2_all.svg.
if (!exists("csv")) csv = '.'
if (!exists("out")) out = '.'
f = csv.'/example2_wang_all.csv'
set encoding utf8
set datafile separator comma
set terminal svg size 800,640 enhanced font "Helvetica,13" background rgb "white"
set output out.'/fig2_example2_all.svg'

set multiplot layout 2,1 title "Example 2, limits on every component of U: −0.3 ≤ u ≤ 0.5, N_{p} = 3, h = 0.1 s"
set grid
set xrange [0:10]
set key top right box opaque

set ylabel "control effort u"
set yrange [-0.4:0.6]
plot 0.5 with lines dt 2 lc rgb "#c00000" title "limits −0.3, 0.5", \
     -0.3 with lines dt 2 lc rgb "#c00000" notitle, \
     f using "t":"u1" with steps lw 2 lc rgb "#0060b0" title "u (zero-order hold)", \
     f using "t":"u1" with points pt 6 ps 0.7 lc rgb "#0060b0" title "u[k]"

set xlabel "time t [s]"
set ylabel "plant output y"
set yrange [*:*]
set key bottom right
plot 1 with lines dt 2 lc rgb "#505050" title "reference (unit step)", \
     f using "t":"y1" with linespoints pt 6 ps 0.7 lw 1.5 lc rgb "#008040" title "y[k]"
unset multiplot
