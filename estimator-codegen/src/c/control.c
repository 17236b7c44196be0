/* The exported adaptive controller behind `flexid control`'s line protocol,
 * for a rig's software or to compare with `flexid control` itself:
 *   stdin:  theta_t_ref,theta_m,gamma_c[,rearm]   one sample per line
 *           (rearm 1: a grasp or a release before this sample's update);
 *           blank lines and lines starting with # are skipped;
 *   stdout: the header theta_m_ref,theta_t_hat,estimate_kg,status, then one
 *           line per sample (status identifying | converged | fault).
 * An optional argument names another method of the export.
 * Build (DIR: the export directory): */
// cc -std=c99 DIR/*.c DIR/examples/control.c -IDIR -lm -o control
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flexid_MODEL.h"

static int field(char **p, double *out) {
    char *end;
    while (**p == ' ' || **p == '\t') (*p)++;
    *out = strtod(*p, &end);
    if (end == *p) return 0;
    while (*end == ' ' || *end == '\t' || *end == '\r' || *end == '\n') end++;
    *p = end;
    return 1;
}

int main(int argc, char **argv) {
    static char line[1024];
    static flexid_MODEL_controller ctl;
    const char *names[4] = {"theta_t_ref", "theta_m", "gamma_c", "rearm"};
    int lineno = 0;
    if (argc > 2) {
        fprintf(stderr, "usage: %s [ratio|lsq|iv|oe] < samples\n", argv[0]);
        return 2;
    }
    if (argc == 2) {
        const flexid_MODEL_method methods[4] = {FLEXID_MODEL_RATIO, FLEXID_MODEL_LSQ, FLEXID_MODEL_IV,
                                                FLEXID_MODEL_OE};
        bool known = false;
        for (int i = 0; i < 4; i++) {
            if (strcmp(argv[1], flexid_MODEL_method_name(methods[i])) == 0) {
                known = true;
                if (!flexid_MODEL_controller_init_method(&ctl, true, methods[i])) {
                    fprintf(stderr, "method `%s` is not in this export\n", argv[1]);
                    return 2;
                }
            }
        }
        if (!known) {
            fprintf(stderr, "unknown method `%s` (expected ratio, lsq, iv or oe)\n", argv[1]);
            return 2;
        }
    } else {
        flexid_MODEL_controller_init(&ctl, true);
    }
    printf("theta_m_ref,theta_t_hat,estimate_kg,status\n");
    while (fgets(line, sizeof line, stdin) != NULL) {
        double v[4] = {0, 0, 0, 0};
        int n = 0;
        char *p = line;
        flexid_MODEL_control out;
        const char *status;
        flexid_MODEL_real est;
        lineno++;
        while (*p == ' ' || *p == '\t') p++;
        if (*p == '\0' || *p == '\n' || *p == '\r' || *p == '#') continue;
        for (;;) {
            if (n == 4 || !field(&p, &v[n])) {
                fprintf(stderr, "line %d: field `%s`: not a number\n", lineno, names[n < 4 ? n : 3]);
                return 1;
            }
            n++;
            if (*p == ',') {
                p++;
                continue;
            }
            if (*p != '\0') {
                fprintf(stderr, "line %d: unexpected `%c`\n", lineno, *p);
                return 1;
            }
            break;
        }
        if (n < 3) {
            fprintf(stderr, "line %d: expected 3 fields theta_t_ref,theta_m,gamma_c (and an optional rearm)\n", lineno);
            return 1;
        }
        if (n == 4 && v[3] != 0.0 && v[3] != 1.0) {
            fprintf(stderr, "line %d: field `rearm`: expected 1 or 0\n", lineno);
            return 1;
        }
        if (n == 4 && v[3] == 1.0) flexid_MODEL_controller_rearm(&ctl);
        out = flexid_MODEL_controller_update(&ctl, (flexid_MODEL_real)v[0], (flexid_MODEL_real)v[1],
                                             (flexid_MODEL_real)v[2]);
        if (out.source == FLEXID_MODEL_GAINS_FAULT) {
            status = "fault";
            est = out.step.estimate;
        } else if (out.step.status == FLEXID_MODEL_CONVERGED) {
            status = "converged";
            est = out.step.converged_estimate;
        } else {
            status = "identifying";
            est = out.step.estimate;
        }
        printf("%.17e,%.17e,%.17e,%s\n", (double)out.theta_m_ref, (double)out.theta_t_hat,
               (double)est, status);
    }
    return 0;
}
