/* The memory's streaming bandwidth on this machine, for the engine's
 * figures on a million vehicles (README, "Speed", threads): the triad
 * a[i] = b[i] + s c[i] over three arrays of 64 Mi doubles (1.6 GB), five
 * times, on OMP_NUM_THREADS threads; "with the reads for ownership" counts
 * the line of `a` each plain store reads first.
 *   gcc -O3 -march=native -fopenmp benches/triad.c -o /tmp/triad
 *   OMP_NUM_THREADS=1 /tmp/triad; OMP_NUM_THREADS=2 /tmp/triad */
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#define N (64L * 1024 * 1024)
int main(void) {
    double *a = malloc(N * 8), *b = malloc(N * 8), *c = malloc(N * 8);
    if (!a || !b || !c)
        return 1;
#pragma omp parallel for
    for (long i = 0; i < N; i++) {
        a[i] = 1;
        b[i] = 2;
        c[i] = 3;
    }
    for (int r = 0; r < 5; r++) {
        double t0 = omp_get_wtime();
#pragma omp parallel for
        for (long i = 0; i < N; i++)
            a[i] = b[i] + 1.5 * c[i];
        double t = omp_get_wtime() - t0;
        printf("triad, %d threads: %.1f GB/s, %.1f GB/s with the reads for ownership\n",
               omp_get_max_threads(), 3.0 * N * 8 / t / 1e9, 4.0 * N * 8 / t / 1e9);
    }
    return a[N / 2] == 6.5 ? 0 : 1;
}
