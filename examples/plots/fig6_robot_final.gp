# Seed Figure 6: the final pose of Example 4's θ-r robot, drawn from the last row (t = t_f) of the
# simulated state in example4_robot_unconstrained.csv (x1 = θ [rad] from the horizontal, x3 = r [m]).
# The hinge is at the origin; link 1 (fixed length r1 = 1 m) carries m1; the telescoping link 2
# runs from m1 to m2, which sits at distance r from the hinge along the same angle θ.
# Usage: gnuplot -e "csv='CSV_DIR'" -e "out='SVG_DIR'" fig6_robot_final.gp
# Reads CSV_DIR/example4_robot_unconstrained.csv, writes SVG_DIR/fig6_robot_final.svg.
if (!exists("csv")) csv = '.'
if (!exists("out")) out = '.'
f = csv.'/example4_robot_unconstrained.csv'
set encoding utf8
set datafile separator comma

r1 = 1.0
stats f using "x1" nooutput
row = STATS_records - 1
stats f using "x1" every ::row::row nooutput
theta = STATS_min
stats f using "x3" every ::row::row nooutput
r = STATS_min
stats f using "t" every ::row::row nooutput
tk = STATS_min

# Link end points and masses as inline data blocks (comma separated, as the CSVs).
set print $link1
print sprintf("0,0\n%.17g,%.17g", r1*cos(theta), r1*sin(theta))
set print $link2
print sprintf("%.17g,%.17g\n%.17g,%.17g", r1*cos(theta), r1*sin(theta), r*cos(theta), r*sin(theta))
set print $m1
print sprintf("%.17g,%.17g", r1*cos(theta), r1*sin(theta))
set print $m2
print sprintf("%.17g,%.17g", r*cos(theta), r*sin(theta))
set print $target
print sprintf("0,0\n%.17g,%.17g", 2*cos(pi/4), 2*sin(pi/4))
unset print

set terminal svg size 640,640 enhanced font "Helvetica,13" background rgb "white"
set output out.'/fig6_robot_final.svg'
set title sprintf("Example 4: final pose of the θ-r robot (t = %g s): θ = %.1f°, r = %.2f m", tk, theta*180/pi, r)
set size ratio -1
set xrange [-3:3]
set yrange [-3:3]
set xtics 1
set ytics 1
set grid
set xlabel "horizontal position [m]"
set ylabel "vertical position [m]"
set key top left box opaque
set zeroaxis lt 1 lc rgb "#a0a0a0"

# Hinge (ground triangle) and gravity arrow; the angle θ is drawn as an arc from the horizontal.
set object 1 polygon from 0,0 to -0.18,-0.3 to 0.18,-0.3 to 0,0 fc rgb "#909090" fs solid border lc rgb "#404040"
set object 2 circle at 0,0 size 0.07 fc rgb "#404040" fs solid front
set label 1 "θ" at 0.7*cos(theta/2), 0.7*sin(theta/2) center
set arrow 1 from 2.4,-1.6 to 2.4,-2.5 lw 1.5 lc rgb "#404040"
set label 2 "g" at 2.55,-2.05

plot sample [s=0:theta] '+' using (0.55*cos(s)):(0.55*sin(s)) with lines lw 1.5 lc rgb "#404040" notitle, \
     $target with lines dt 2 lw 1.5 lc rgb "#808080" title "target θ = 45°, r = 2 m", \
     $link1 with lines lw 9 lc rgb "#606060" title "link 1 (r_{1} = 1 m)", \
     $link2 with lines lw 3 lc rgb "#d08000" title sprintf("link 2 (m_{1} to m_{2}, r = %.2f m)", r), \
     $m1 with points pt 7 ps 2.2 lc rgb "#0060b0" title "m_{1}", \
     $m2 with points pt 7 ps 1.8 lc rgb "#c00000" title "m_{2}"
