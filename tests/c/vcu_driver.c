/* Test driver: vcu_step over records read from stdin, outputs to stdout (binary, host byte order).
 * Each record is an int32 command (-1: vcu_init with the strategy that follows as the next int32;
 * 0: one step with a vcu_inputs_t following). Built with the sanitizers by tests/test_vcu_c.py. */
#include <stdio.h>

#include "vcu.h"

int main(void)
{
    vcu_state_t state;
    vcu_inputs_t in;
    vcu_outputs_t out;
    int32_t command;
    int32_t strategy = 0;
    vcu_init(&state, strategy);
    while (fread(&command, sizeof command, 1U, stdin) == 1U) {
        if (command < 0) {
            if (fread(&strategy, sizeof strategy, 1U, stdin) != 1U) {
                return 2;
            }
            vcu_init(&state, strategy);
        } else {
            if (fread(&in, sizeof in, 1U, stdin) != 1U) {
                return 2;
            }
            vcu_step(&state, &in, &out);
            if (fwrite(&out, sizeof out, 1U, stdout) != 1U) {
                return 3;
            }
        }
    }
    return 0;
}
