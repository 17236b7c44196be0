/* Instructions per sample of the exported f32 adaptive controller on the
 * Cortex-M4F, measured as firmware/qemu-m4f measures the Rust one: the
 * Table 8 trace (read through semihosting into RAM first) replayed through
 * the controller, each step's estimate, std, theta_m_ref, Kp and Kv folded
 * into the same FNV-1a digest as firmware/qemu-m4f/src/check.rs, so that
 * the digest printed here must equal the Rust firmware's. The replay runs
 * between bench_begin() and bench_end(); run.sh counts the instructions
 * QEMU executes between them (one instruction per translation block). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flexid_lab_arm.h"

#define MAX_SAMPLES 4096

static float theta_t_ref[MAX_SAMPLES], theta_m[MAX_SAMPLES], gamma_c[MAX_SAMPLES];
static flexid_lab_arm_controller ctl;

static uint32_t fnv(uint32_t h, float x) {
    uint32_t bits;
    int i;
    if (x != x) {
        bits = 0x7fc00000u;
    } else {
        memcpy(&bits, &x, sizeof bits);
    }
    for (i = 0; i < 4; i++) {
        h ^= (bits >> (8 * i)) & 0xffu;
        h *= 0x01000193u;
    }
    return h;
}

__attribute__((noinline)) void bench_begin(void);
__attribute__((noinline)) void bench_end(void);
void bench_begin(void) { __asm volatile(""); }
void bench_end(void) { __asm volatile(""); }

__attribute__((noinline)) static uint32_t replay(int n) {
    uint32_t digest = 0x811c9dc5u;
    int k;
    flexid_lab_arm_controller_init(&ctl, true);
    for (k = 0; k < n; k++) {
        flexid_lab_arm_control out =
            flexid_lab_arm_controller_update(&ctl, theta_t_ref[k], theta_m[k], gamma_c[k]);
        digest = fnv(digest, out.step.estimate);
        digest = fnv(digest, out.step.std);
        digest = fnv(digest, out.theta_m_ref);
        digest = fnv(digest, out.kp);
        digest = fnv(digest, out.kv);
    }
    return digest;
}

int main(void) {
    static char line[512];
    int n = 0;
    uint32_t digest;
    FILE *f = fopen("trace.csv", "r");
    if (f == NULL || fgets(line, sizeof line, f) == NULL) {
        printf("cannot read trace.csv through semihosting\n");
        return 1;
    }
    /* t,theta_t_ref,theta_m,gamma_c,theta_m_ref */
    while (n < MAX_SAMPLES && fgets(line, sizeof line, f) != NULL) {
        char *p = line;
        double v[4];
        int i;
        for (i = 0; i < 4; i++) {
            v[i] = strtod(p, &p);
            if (*p == ',') p++;
        }
        theta_t_ref[n] = (float)v[1];
        theta_m[n] = (float)v[2];
        gamma_c[n] = (float)v[3];
        n++;
    }
    bench_begin();
    digest = replay(n);
    bench_end();
    printf("samples=%d digest=0x%08lx state_bytes=%lu controller_bytes=%lu\n", n,
           (unsigned long)digest, (unsigned long)sizeof(flexid_lab_arm_estimator),
           (unsigned long)sizeof(flexid_lab_arm_controller));
    return 0;
}
