/* Runs an exported controller on the float32 rows of stdin and writes its float32 actions to
 * stdout: `harness obs` applies regulus_policy_act, `harness state` regulus_policy_act_state.
 * Used by tools/cross_export.sh to run the export on other processors (under qemu). */
#include <stdio.h>
#include <string.h>
#include "policy.h"

int main(int argc, char **argv)
{
    int by_state = argc > 1 && strcmp(argv[1], "state") == 0;
    float in[REGULUS_POLICY_OBS_DIM > REGULUS_POLICY_STATE_DIM ? REGULUS_POLICY_OBS_DIM : REGULUS_POLICY_STATE_DIM];
    float out[REGULUS_POLICY_ACT_DIM];
    size_t width = by_state ? REGULUS_POLICY_STATE_DIM : REGULUS_POLICY_OBS_DIM;
    while (fread(in, sizeof(float), width, stdin) == width) {
#if REGULUS_POLICY_HAS_STATE
        if (by_state)
            regulus_policy_act_state(in, out);
        else
#endif
            regulus_policy_act(in, out);
        fwrite(out, sizeof(float), REGULUS_POLICY_ACT_DIM, stdout);
    }
    return 0;
}
