# docs/figures/compaction-50k.png: the paper's volume element (100 samples of 500, 50000
# particles) against 10 samples of 500, 100 nm agglomerates, default numerics, seed 1.
set terminal pngcairo size 1000,420 font ",10"
set output 'compaction-50k.png'
set datafile separator ','
set multiplot layout 1,2
set key top left
set xlabel 'relative density'
set ylabel 'stress (MPa)'
set logscale y
set grid
set title 'Axial and lateral stress, 100 nm agglomerates'
plot 'c50k.csv' every ::1 u 1:($3*1e-6) w l lw 2 lc rgb '#1f4e9c' t 'axial, 100 x 500', \
     'c5k.csv'  every ::1 u 1:($3*1e-6) w l lw 1.5 dt 2 lc rgb '#1f4e9c' t 'axial, 10 x 500', \
     'c50k.csv' every ::1 u 1:($4*1e-6) w l lw 2 lc rgb '#c0392b' t 'lateral, 100 x 500', \
     'c5k.csv'  every ::1 u 1:($4*1e-6) w l lw 1.5 dt 2 lc rgb '#c0392b' t 'lateral, 10 x 500'
unset logscale y
set key top right
set ylabel 'CV of the local density (4 x 4 x 4 sub-cells)'
set y2label 'coordination between samples'
set y2tics
set ytics nomirror
set title 'Heterogeneity and contacts between samples'
plot 'c50k.csv' every ::1 u 1:13 w l lw 2 lc rgb '#1f4e9c' t 'CV, 100 x 500', \
     'c5k.csv'  every ::1 u 1:13 w l lw 1.5 dt 2 lc rgb '#1f4e9c' t 'CV, 10 x 500', \
     'c50k.csv' every ::1 u 1:6 axes x1y2 w l lw 2 lc rgb '#27ae60' t 'Z between, 100 x 500', \
     'c5k.csv'  every ::1 u 1:6 axes x1y2 w l lw 1.5 dt 2 lc rgb '#27ae60' t 'Z between, 10 x 500'
unset multiplot
