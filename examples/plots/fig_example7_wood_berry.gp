# Example 7: the Wood-Berry column (model from its transfer functions with dead time) under
# TrackingMpc against the column with 10 % higher gains; r = (1, 0). Top: outputs y1, y2 of both
# cases; bottom: inputs u1, u2 with the limits |u| <= 0.15. The disturbance case adds +0.05 to
# both plant inputs from t = 60 min on (unmeasured).
# Usage: gnuplot -e "csv='CSV_DIR'" -e "out='SVG_DIR'" fig_example7_wood_berry.gp
# Reads CSV_DIR/example7_wood_berry_{setpoint,disturbance}.csv, writes
# SVG_DIR/fig_example7_wood_berry.svg.
if (!exists("csv")) csv = '.'
if (!exists("out")) out = '.'
a = csv.'/example7_wood_berry_setpoint.csv'
b = csv.'/example7_wood_berry_disturbance.csv'
set encoding utf8
set datafile separator comma
set terminal svg size 800,640 enhanced font "Helvetica,13" background rgb "white"
set output out.'/fig_example7_wood_berry.svg'

set multiplot layout 2,1 title "Example 7: Wood–Berry column, plant gains 1.1 × model, r = (1, 0), +0.05 on both inputs from t = 60 min"
set grid
set xrange [0:199]
set key right center box opaque

set ylabel "outputs y"
set yrange [-0.4:1.3]
plot 1 with lines dt 2 lc rgb "#505050" title "r", \
     0 with lines dt 2 lc rgb "#505050" notitle, \
     a using "t":"y1" with lines lw 1.5 lc rgb "#80a0d0" title "y1 setpoint", \
     a using "t":"y2" with lines lw 1.5 lc rgb "#80c0a0" title "y2 setpoint", \
     b using "t":"y1" with lines lw 2 lc rgb "#0060b0" title "y1 disturbance", \
     b using "t":"y2" with lines lw 2 lc rgb "#008040" title "y2 disturbance"

set xlabel "time t [min]"
set ylabel "inputs u"
set key right bottom
set yrange [-0.3:0.2]
plot 0.15 with lines dt 2 lc rgb "#c00000" title "limits", \
     -0.15 with lines dt 2 lc rgb "#c00000" notitle, \
     a using "t":"u1" with steps lw 1.5 lc rgb "#80a0d0" title "u1 setpoint", \
     a using "t":"u2" with steps lw 1.5 lc rgb "#80c0a0" title "u2 setpoint", \
     b using "t":"u1" with steps lw 2 lc rgb "#0060b0" title "u1 disturbance", \
     b using "t":"u2" with steps lw 2 lc rgb "#008040" title "u2 disturbance"
unset multiplot
