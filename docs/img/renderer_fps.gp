# Renderer frame rates (comocap bench render, median of 7 runs, three invocations) against the
# issue's targets. Data: renderer_fps.dat, written from the bench's JSON files.
# gnuplot docs/img/renderer_fps.gp  (run from the repository root)
set terminal pngcairo size 720,420 font "sans,10"
set output "docs/img/renderer_fps.png"
set title "Two skinned avatars (18,664 triangles) + floor, llvmpipe, LP\\_NUM\\_THREADS=2"
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.85 border -1
set boxwidth 0.9
set ylabel "frames per second"
set yrange [0:*]
set grid ytics
set key top right
plot "docs/img/renderer_fps.dat" using 2:xtic(1) title "measured (median, busy machine)" lc rgb "#3b7dd8", \
     "" using 3 title "48.7k plain triangles, same run" lc rgb "#9a9a9a", \
     "" using 4 title "target" lc rgb "#e08a2a"
