/* Nanoseconds per action of an exported C controller, batch 1: tools/bench_export.sh. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "policy.h"

int main(int argc, char **argv)
{
    long calls = argc > 1 ? atol(argv[1]) : 200000, k;
    float obs[REGULUS_POLICY_OBS_DIM] = {0}, action[REGULUS_POLICY_ACT_DIM];
    double sink = 0.0, ns;
    struct timespec t0, t1;
    for (k = 0; k < calls / 10; ++k) regulus_policy_act(obs, action);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (k = 0; k < calls; ++k) {
        obs[0] = (float)(k % 1000) * 1e-3f;
        regulus_policy_act(obs, action);
        sink += action[0];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    ns = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / (double)calls;
    printf("%.1f ns per action (checksum %.3f)\n", ns, sink);
    return 0;
}
