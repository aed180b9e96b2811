# Example 4, the θ-r robot's time series as the seed's code plots them: r [m], θ [deg],
# torque u1 [N m] and force u2 [N] against t, one panel each, for the three controllers
# (unconstrained; constrained 1 ≤ r ≤ 2 with the seed's first-order Lagrangian iteration;
# the controller-observer compensator of Figure 4) and, dashed, the constrained and observer
# controllers with the exact QP solver. The targets θ = 45°, r = 2 m are dotted; the band
# 1 ≤ r ≤ 2 m is shaded. Inputs are drawn as staircases (held on [t_k, t_k + h)). The first 10 s
# are shown: all controllers have settled by then.
# Usage: gnuplot -e "csv='CSV_DIR'" -e "out='SVG_DIR'" fig_robot_timeseries.gp
# Reads CSV_DIR/example4_robot_<case>.csv, writes SVG_DIR/fig_robot_timeseries.svg.
if (!exists("csv")) csv = '.'
if (!exists("out")) out = '.'
F(c) = csv.'/example4_robot_'.c.'.csv'
set encoding utf8
set datafile separator comma
set terminal svg size 1100,820 enhanced font "Helvetica,12" background rgb "white"
set output out.'/fig_robot_timeseries.svg'

# Case name, legend title, colour, dash type.
cases = "unconstrained constrained constrained_exact observer observer_exact"
names = "'unconstrained' 'constrained (seed iteration)' 'constrained (exact QP)' 'observer (seed iteration)' 'observer (exact QP)'"
colours = "#0060b0 #c00000 #c00000 #008040 #008040"
dashes = "1 1 2 1 2"
rad2deg = 180/pi

set multiplot layout 2,2 title "Example 4: θ-r robot from θ = −45°, r = 0.2 m to θ = 45°, r = 2 m (h = 0.05 s, N_{p} = 25)"
set grid
set xrange [0:10]  # every controller has settled by 10 s (the runs last 20 s)
set xlabel "time t [s]"
set key bottom right box opaque font ",10" spacing 0.9

set ylabel "r [m]"
set yrange [0:2.5]
set object 1 rect from graph 0, first 1 to graph 1, first 2 fc rgb "#e8f0e0" fs solid border lc rgb "#a0c090" behind
plot for [i=1:5] F(word(cases,i)) using "t":"x3" with lines lw 1.5 lc rgb word(colours,i) dt int(word(dashes,i)) title word(names,i), \
     2 with lines dt 3 lw 2 lc rgb "black" title "target r = 2 m", \
     NaN with filledcurves fc rgb "#e8f0e0" title "band 1 ≤ r ≤ 2 m"
unset object 1

set ylabel "θ [deg]"
set yrange [*:*]
plot for [i=1:5] F(word(cases,i)) using "t":(column("x1")*rad2deg) with lines lw 1.5 lc rgb word(colours,i) dt int(word(dashes,i)) title word(names,i), \
     45 with lines dt 3 lw 2 lc rgb "black" title "target θ = 45°"

set ylabel "torque u_{1} [N m]"
set key top right
plot for [i=1:5] F(word(cases,i)) using "t":"u1" with steps lw 1.2 lc rgb word(colours,i) dt int(word(dashes,i)) title word(names,i)

set ylabel "force u_{2} [N]"
set key bottom right
plot for [i=1:5] F(word(cases,i)) using "t":"u2" with steps lw 1.2 lc rgb word(colours,i) dt int(word(dashes,i)) title word(names,i)
unset multiplot
