//! One sampling loop: read (θm, Γc, θt_ref) from volatile "registers", run
//! the estimator (or the adaptive controller), write two results. The baseline
//! (no feature) does the same reads and writes with no estimator, so the
//! difference is the estimator's own flash and RAM.
#![no_std]
#![no_main]

use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

/// The "ADC registers" and the output mailbox (in RAM, volatile).
static mut INPUT: [f32; 3] = [0.0; 3];
static mut OUTPUT: [f32; 2] = [0.0; 2];

#[cfg(feature = "estimator-f32")]
static mut EST: runtime::models::lab_arm::f32::Estimator =
    runtime::models::lab_arm::f32::estimator();
#[cfg(feature = "estimator-f64")]
static mut EST: runtime::models::lab_arm::f64::Estimator =
    runtime::models::lab_arm::f64::estimator();
#[cfg(feature = "adaptive-f32")]
static mut EST: runtime::models::lab_arm::f32::Adaptive = runtime::models::lab_arm::f32::adaptive();
#[cfg(feature = "eight-mass-f32")]
static mut EST: runtime::models::lab_arm_eight_mass::f32::Estimator =
    runtime::models::lab_arm_eight_mass::f32::estimator();

unsafe extern "C" {
    static mut __sdata: u32;
    static mut __edata: u32;
    static __sidata: u32;
    static mut __sbss: u32;
    static mut __ebss: u32;
}

#[unsafe(link_section = ".vector_table.reset")]
#[used]
static RESET_VECTOR: unsafe extern "C" fn() -> ! = Reset;

/// Reset handler: .data and .bss initialised as any Cortex-M runtime does, then the loop.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn Reset() -> ! {
    unsafe {
        let mut src = addr_of!(__sidata);
        let mut dst = addr_of_mut!(__sdata);
        while dst < addr_of_mut!(__edata) {
            write_volatile(dst, read_volatile(src));
            dst = dst.add(1);
            src = src.add(1);
        }
        let mut b = addr_of_mut!(__sbss);
        while b < addr_of_mut!(__ebss) {
            write_volatile(b, 0);
            b = b.add(1);
        }
        loop {
            let theta_m = read_volatile(addr_of!(INPUT[0]));
            let gamma_c = read_volatile(addr_of!(INPUT[1]));
            let theta_t_ref = read_volatile(addr_of!(INPUT[2]));
            let (estimate, converged) = sample(theta_t_ref, theta_m, gamma_c);
            write_volatile(addr_of_mut!(OUTPUT[0]), estimate);
            write_volatile(addr_of_mut!(OUTPUT[1]), converged);
        }
    }
}

#[cfg(any(feature = "estimator-f32", feature = "eight-mass-f32"))]
#[inline(never)]
fn sample(_: f32, theta_m: f32, gamma_c: f32) -> (f32, f32) {
    // SAFETY: single-threaded, no interrupts touch EST.
    let est = unsafe { &mut *addr_of_mut!(EST) };
    let s = est.update(theta_m, gamma_c);
    (
        s.estimate,
        matches!(s.status, runtime::Status::Converged { .. }) as u8 as f32,
    )
}

#[cfg(feature = "adaptive-f32")]
#[inline(never)]
fn sample(theta_t_ref: f32, theta_m: f32, gamma_c: f32) -> (f32, f32) {
    // SAFETY: single-threaded, no interrupts touch EST.
    let ctl = unsafe { &mut *addr_of_mut!(EST) };
    let c = ctl.update(theta_t_ref, theta_m, gamma_c);
    (c.theta_m_ref, c.step.estimate)
}

#[cfg(feature = "estimator-f64")]
#[inline(never)]
fn sample(_: f32, theta_m: f32, gamma_c: f32) -> (f32, f32) {
    // SAFETY: single-threaded, no interrupts touch EST.
    let est = unsafe { &mut *addr_of_mut!(EST) };
    let s = est.update(theta_m as f64, gamma_c as f64);
    (
        s.estimate as f32,
        matches!(s.status, runtime::Status::Converged { .. }) as u8 as f32,
    )
}

#[cfg(not(any(
    feature = "estimator-f32",
    feature = "estimator-f64",
    feature = "eight-mass-f32",
    feature = "adaptive-f32"
)))]
#[inline(never)]
fn sample(theta_t_ref: f32, theta_m: f32, gamma_c: f32) -> (f32, f32) {
    (theta_m + theta_t_ref, gamma_c)
}
