/* Native step time of vcu_step: reads vcu_inputs_t records from stdin into memory, then times
 * `repeat` passes over them with CLOCK_MONOTONIC. Prints "<steps> <ns per step>". */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "vcu.h"

int main(int argc, char **argv)
{
    const long repeat = (argc > 1) ? atol(argv[1]) : 10L;
    const int32_t strategy = (argc > 2) ? (int32_t)atol(argv[2]) : 2;
    size_t n = 0U;
    size_t cap = 1024U;
    vcu_inputs_t *in = malloc(cap * sizeof *in);
    vcu_state_t state;
    vcu_outputs_t out;
    struct timespec t0;
    struct timespec t1;
    long r;
    size_t k;
    int32_t checksum = 0;
    while (in != NULL && fread(&in[n], sizeof *in, 1U, stdin) == 1U) {
        n++;
        if (n == cap) {
            cap *= 2U;
            in = realloc(in, cap * sizeof *in);
        }
    }
    if (in == NULL || n == 0U) {
        return 2;
    }
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (r = 0; r < repeat; r++) {
        vcu_init(&state, strategy);
        for (k = 0U; k < n; k++) {
            vcu_step(&state, &in[k], &out);
            checksum ^= out.setpoint[0];
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    {
        const double ns = (double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec);
        printf("%zu %.1f %d\n", n, ns / ((double)n * (double)repeat), (int)checksum);
    }
    free(in);
    return 0;
}
