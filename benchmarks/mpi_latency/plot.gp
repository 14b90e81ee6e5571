# mpi-latency.png from measured.csv and model.csv (run.sh calls model.py, then this).
set datafile separator ","
set terminal pngcairo size 1300,560 font "sans,11"
set output "mpi-latency.png"
if (!exists("cond")) cond = ""
set multiplot layout 1,2 title "One PSO batch (30 astsmc gain vectors, hardware-robust) across test hosts over TCP, emulated one-way link latency L\n".cond font "sans,12"
set logscale y
set yrange [*:5e5]  # room above the points for the key
set xrange [0.7:4.3]
set xtics 1
set grid ytics mytics xtics lc rgb "#dddddd"
set xlabel "ranks N (one per host)"
set ylabel "time per batch (µs, log scale)"
set key top left box opaque font "sans,10" title "lines: model (W, L0, o from the L = 0 points; model.py)" left
lat(i) = real(word("0 30 100 300 1000", i))
lab(i) = word("0 30 100 300 1000", i)
col(i) = word("#1b9e77 #d95f02 #7570b3 #e7298a #66a61e", i)
set title "full batch (240 rollouts × 1000 steps)"
plot for [i=1:5] "model.csv" using (strcol(1) eq "full" && $2 == lat(i) ? $3 : 1/0):4 \
        with lines lw 2 lc rgb col(i) title sprintf("model, L = %s µs", lab(i)), \
     for [i=1:5] "measured.csv" using (strcol(1) eq "full" && $3 == lat(i) && $2 <= 2 ? $2 : 1/0):4 \
        with points pt 7 ps 1.4 lc rgb col(i) notitle, \
     for [i=1:5] "measured.csv" using (strcol(1) eq "full" && $3 == lat(i) && $2 > 2 ? $2 : 1/0):4 \
        with points pt 6 ps 1.4 lc rgb col(i) notitle, \
     1/0 with points pt 7 lc rgb "black" title "measured", \
     1/0 with points pt 6 lc rgb "black" title "measured, N > 2 cores"
set title "one-step batch (the same messages, almost no work)"
plot for [i=1:5] "model.csv" using (strcol(1) eq "one_step" && $2 == lat(i) ? $3 : 1/0):4 \
        with lines lw 2 lc rgb col(i) title sprintf("model, L = %s µs", lab(i)), \
     for [i=1:5] "measured.csv" using (strcol(1) eq "one_step" && $3 == lat(i) && $2 <= 2 ? $2 : 1/0):4 \
        with points pt 7 ps 1.4 lc rgb col(i) notitle, \
     for [i=1:5] "measured.csv" using (strcol(1) eq "one_step" && $3 == lat(i) && $2 > 2 ? $2 : 1/0):4 \
        with points pt 6 ps 1.4 lc rgb col(i) notitle, \
     1/0 with points pt 7 lc rgb "black" title "measured", \
     1/0 with points pt 6 lc rgb "black" title "measured, N > 2 cores"
unset multiplot
