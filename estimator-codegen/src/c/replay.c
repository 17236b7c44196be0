/* The smallest integration of the exported estimator: a recorded trace on
 * stdin, in `flexid estimate`'s CSV format (a header naming the columns t,
 * theta_m, gamma_c, in any order, among others), each sample fed to the
 * estimator; at the end of input one line:
 *   estimate_kg=<value> converged_sample=<k>    (0-based sample)
 * or `not converged` if the stopping rule never fired.
 *
 * An optional argument names another method of the export (ratio, lsq, iv, oe).
 * On a bad header or line it says which and exits with status 1.
 * Build (DIR: the export directory) and run: */
// cc -std=c99 DIR/*.c DIR/examples/replay.c -IDIR -lm -o replay
// ./replay < trace.csv
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flexid_MODEL.h"

#define LINE_MAX_CHARS 8192
#define FIELDS_MAX 256

/* Splits `line` at commas in place (trailing CR/LF removed); returns the count. */
static int split(char *line, char **fields) {
    int n = 0;
    char *p = line;
    size_t len = strlen(line);
    while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r')) line[--len] = '\0';
    for (;;) {
        char *comma = strchr(p, ',');
        if (n == FIELDS_MAX) return -1;
        while (*p == ' ' || *p == '\t') p++;
        fields[n++] = p;
        if (comma == NULL) break;
        *comma = '\0';
        p = comma + 1;
    }
    for (int i = 0; i < n; i++) {
        size_t l = strlen(fields[i]);
        while (l > 0 && (fields[i][l - 1] == ' ' || fields[i][l - 1] == '\t')) fields[i][--l] = '\0';
    }
    return n;
}

static int parse(const char *s, double *out) {
    char *end;
    if (*s == '\0') return 0;
    *out = strtod(s, &end);
    return *end == '\0';
}

int main(int argc, char **argv) {
    static char line[LINE_MAX_CHARS];
    char *fields[FIELDS_MAX];
    const char *names[3] = {"t", "theta_m", "gamma_c"};
    int col[3] = {-1, -1, -1};
    int ncols, lineno = 1;
    static flexid_MODEL_estimator est;
    flexid_MODEL_real payload;

    if (fgets(line, sizeof line, stdin) == NULL) {
        fprintf(stderr, "stdin: empty input: expected a header naming t, theta_m, gamma_c\n");
        return 1;
    }
    ncols = split(line, fields);
    for (int i = 0; i < ncols; i++) {
        for (int j = 0; j < 3; j++) {
            if (strcmp(fields[i], names[j]) == 0) col[j] = i;
        }
    }
    for (int j = 0; j < 3; j++) {
        if (col[j] < 0) {
            fprintf(stderr, "stdin:1: the header has no column `%s` (expected t, theta_m, gamma_c)\n",
                    names[j]);
            return 1;
        }
    }
    if (argc > 2) {
        fprintf(stderr, "usage: %s [ratio|lsq|iv|oe] < trace.csv\n", argv[0]);
        return 2;
    }
    if (argc == 2) {
        const flexid_MODEL_method methods[4] = {FLEXID_MODEL_RATIO, FLEXID_MODEL_LSQ, FLEXID_MODEL_IV,
                                                FLEXID_MODEL_OE};
        bool known = false;
        for (int i = 0; i < 4; i++) {
            if (strcmp(argv[1], flexid_MODEL_method_name(methods[i])) == 0) {
                known = true;
                if (!flexid_MODEL_init_method(&est, methods[i])) {
                    fprintf(stderr, "method `%s` is not in this export (the model has no payload_range)\n", argv[1]);
                    return 2;
                }
            }
        }
        if (!known) {
            fprintf(stderr, "unknown method `%s` (expected ratio, lsq, iv or oe)\n", argv[1]);
            return 2;
        }
    } else {
        flexid_MODEL_init(&est);
    }
    while (fgets(line, sizeof line, stdin) != NULL) {
        double v[3];
        int n;
        lineno++;
        if (strchr(line, '\n') == NULL && !feof(stdin)) {
            fprintf(stderr, "stdin:%d: line longer than %d characters\n", lineno, LINE_MAX_CHARS - 2);
            return 1;
        }
        n = split(line, fields);
        if (n == 1 && fields[0][0] == '\0') continue; /* blank line */
        if (n != ncols) {
            fprintf(stderr, "stdin:%d: %d fields, the header has %d\n", lineno, n, ncols);
            return 1;
        }
        for (int j = 0; j < 3; j++) {
            if (!parse(fields[col[j]], &v[j])) {
                fprintf(stderr, "stdin:%d: column `%s`: not a number: `%s`\n", lineno, names[j],
                        fields[col[j]]);
                return 1;
            }
        }
        (void)flexid_MODEL_update(&est, (flexid_MODEL_real)v[1], (flexid_MODEL_real)v[2]);
    }
    if (flexid_MODEL_estimate(&est, &payload)) {
        printf("estimate_kg=%.17g converged_sample=%lu\n", (double)payload,
               (unsigned long)est.converged_sample);
    } else {
        printf("not converged\n");
    }
    return 0;
}
