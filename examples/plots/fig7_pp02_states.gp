# Seed Figure 7: Practice Problem 2, the closed-loop states x1[k], x2[k] for k = 0..6 under the
# unconstrained MPC (Np = 3) from x[0] = [10; 10].
# Usage: gnuplot -e "csv='CSV_DIR'" -e "out='SVG_DIR'" fig7_pp02_states.gp
# Reads CSV_DIR/pp02.csv, writes SVG_DIR/fig7_pp02_states.svg.
if (!exists("csv")) csv = '.'
if (!exists("out")) out = '.'
f = csv.'/pp02.csv'
set encoding utf8
set datafile separator comma
set terminal svg size 700,480 enhanced font "Helvetica,13" background rgb "white"
set output out.'/fig7_pp02_states.svg'

set title "Practice Problem 2: state trajectories, x[0] = [10; 10]"
set grid
set key top right box opaque
set xlabel "sample k"
set ylabel "state x[k]"
set xtics 1
set offsets 0, 0, 1, 1
plot 0 with lines lc rgb "#808080" notitle, \
     f using "k":"x1" with linespoints pt 7 ps 0.8 lw 2 lc rgb "#0060b0" title "x_1[k]", \
     f using "k":"x2" with linespoints pt 5 ps 0.8 lw 2 lc rgb "#c05000" title "x_2[k]"
