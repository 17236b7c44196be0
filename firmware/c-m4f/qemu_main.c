/* The export's example (replay.c or control.c, compiled with
 * -Dmain=flexid_example_main) on the Cortex-M4F, its stdin the host file
 * INPUT_FILE read through semihosting. */
#include <stdio.h>

#ifndef INPUT_FILE
#error "define INPUT_FILE"
#endif

extern int flexid_example_main(int argc, char **argv);

int main(void) {
    static char name[] = "example";
    char *argv[2] = {name, 0};
    if (freopen(INPUT_FILE, "r", stdin) == NULL) {
        printf("cannot open %s through semihosting\n", INPUT_FILE);
        return 1;
    }
    return flexid_example_main(1, argv);
}
