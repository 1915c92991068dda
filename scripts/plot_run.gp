# Learning curve of one run from its episodes.csv (bdrl-logger): training return per episode
# and its 20-episode moving average.  gnuplot -e "csv='runs/X/episodes.csv'; out='x.png'" plot_run.gp
set datafile separator ','
set terminal pngcairo size 900,500
set output out
set xlabel 'episode'
set ylabel 'return'
set yrange [-52:2]
set key bottom right
n = 20
array ring[n]
do for [i=1:n] { ring[i] = NaN }
k = 0
sum = 0.0
avg(x) = (k = k + 1, sum = sum + x - (k > n ? ring[(k-1)%n+1] : 0), ring[(k-1)%n+1] = x, sum / (k < n ? k : n))
plot csv every ::1 using ($9 == 0 ? $7 : NaN):10 with points pt 7 ps 0.4 lc rgb '#9ecae1' title 'training return', \
     csv every ::1 using ($9 == 0 ? $7 : NaN):($9 == 0 ? avg($10) : NaN) with lines lw 2 lc rgb '#08519c' title '20-episode mean'
