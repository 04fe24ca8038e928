# Position error against the slot budget for round-robin and information-gain scheduling
# (comocap bench schedule, medians over 5 seeds). Data: schedule_rms.dat, written from the bench's
# JSON file. gnuplot docs/img/schedule_rms.gp  (run from the repository root)
set terminal pngcairo size 720,420 font "sans,10"
set output "docs/img/schedule_rms.png"
set title "8 users x 13 transceivers + 8 anchors, ms-comocap, one firing per slot heard by all"
set logscale xy
set xlabel "slot budget (firings per second)"
set ylabel "position error (mm)"
set xtics (500, 1000, 2000)
set xrange [400:2500]
set yrange [2:40]
set grid
set key top right
plot "docs/img/schedule_rms.dat" using 1:2 with linespoints lw 2 lc rgb "#9a9a9a" title "round-robin, RMS", \
     "" using 1:3 with linespoints lw 2 lc rgb "#3b7dd8" title "info-gain (chain), RMS", \
     "" using 1:4 with linespoints lw 2 lc rgb "#2aa876" title "info-gain (sum), RMS", \
     "" using 1:5 with linespoints lw 1 dt 2 lc rgb "#9a9a9a" title "round-robin, worst transceiver", \
     "" using 1:6 with linespoints lw 1 dt 2 lc rgb "#3b7dd8" title "info-gain (chain), worst transceiver", \
     "" using 1:7 with linespoints lw 1 dt 2 lc rgb "#2aa876" title "info-gain (sum), worst transceiver"
