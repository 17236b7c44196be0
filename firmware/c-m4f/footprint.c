/* The C export's footprint image, built like benches/footprint-m4f (the
 * Rust one): a loop reading (theta_m, gamma_c, theta_t_ref) from volatile
 * statics, one controller update, its outputs written back; the controller
 * a static (its RAM is its symbol). No semihosting, no stdio. */
#include <stdint.h>

#include "flexid_lab_arm.h"

volatile float fx_input[3];
volatile float fx_output[2];
static flexid_lab_arm_controller ctl;

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
void Reset_Handler(void);
__attribute__((section(".isr_vector"), used)) const void *const vectors[2] = {&_estack,
                                                                              Reset_Handler};

__attribute__((noinline)) static void sample(float theta_t_ref, float theta_m, float gamma_c) {
    flexid_lab_arm_control c = flexid_lab_arm_controller_update(&ctl, theta_t_ref, theta_m, gamma_c);
    fx_output[0] = c.theta_m_ref;
    fx_output[1] = c.step.estimate;
}

void Reset_Handler(void) {
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm volatile("dsb\n\tisb");
    flexid_lab_arm_controller_init(&ctl, true);
    for (;;) sample(fx_input[2], fx_input[0], fx_input[1]);
}
