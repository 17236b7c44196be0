//! flexid on an emulated Cortex-M4F (QEMU `mps2-an386`): the generated f32
//! adaptive controller of `models/lab_arm.toml` (estimator, gain table, PD
//! law) replayed over an embedded closed-loop simulator trace (Table 8
//! setup: 99.82 g, step of 1 rad, noise 1e-5 (N m)² on Γc, seed 1), and
//! checked against the host's f32 run of the same code on the same trace
//! (`expected.txt`, kept honest by `tests/tests/firmware_reference.rs`) and
//! against the simulator's own θm_ref column.
//!
//! Prints through semihosting and exits through it: success when the target
//! agrees with the host within the tolerances of `expected.txt`, failure
//! otherwise (and on any panic).

#![no_std]
#![no_main]

use core::panic::PanicInfo;

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};

mod check;

#[allow(clippy::unreadable_literal)]
mod trace {
    include!(concat!(env!("OUT_DIR"), "/trace.rs"));
}

#[allow(dead_code, clippy::unreadable_literal)]
mod expected {
    include!(concat!(env!("OUT_DIR"), "/expected.rs"));
}

/// Bytes of stack painted below the caller's frame to measure the run's use.
const PAINT: usize = 16 * 1024;
/// Left alone just below the current stack pointer (the painter's own frame).
const SLACK: usize = 64;
const PATTERN: u32 = 0xdead_beef;

/// Fills `[sp - PAINT, sp - SLACK)` with `PATTERN`; returns the lowest address.
#[inline(never)]
fn paint_stack() -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let low = sp - PAINT;
    let mut a = low;
    while a < sp - SLACK {
        // SAFETY: RAM below the live stack (4 MiB of it on mps2-an386; the
        // stack grows down from its top and nothing else lives there), word
        // aligned (the MSP is 8-byte aligned).
        unsafe { core::ptr::write_volatile(a as *mut u32, PATTERN) };
        a += 4;
    }
    low
}

/// The lowest address at or above `low` whose paint was overwritten.
#[inline(never)]
fn stack_low_water(low: usize) -> usize {
    let mut a = low;
    // SAFETY: the same words `paint_stack` wrote.
    while a < low + PAINT - SLACK && unsafe { core::ptr::read_volatile(a as *const u32) } == PATTERN
    {
        a += 4;
    }
    a
}

/// Equal bits, or within `tol`.
fn within(a: f32, b: f32, tol: f32) -> bool {
    a.to_bits() == b.to_bits() || (a - b).abs() <= tol
}

// The tolerances are data (expected.txt); a zero one is not absurd.
#[allow(clippy::absurd_extreme_comparisons)]
#[entry]
fn main() -> ! {
    // The top of the stack (cortex-m-rt's `_stack_start`, the end of RAM):
    // the measure is the whole stack in use, main's frame included.
    unsafe extern "C" {
        static _stack_start: u32;
    }
    let top = (&raw const _stack_start) as usize;
    let low = paint_stack();
    let out = check::run(&trace::TRACE);
    let stack = top - stack_low_water(low);

    let mut ok = true;
    let mut fail = |what: &str| {
        hprintln!("MISMATCH {}", what);
        ok = false;
    };

    hprintln!(
        "flexid qemu-m4f: {} f32 adaptive controller over {} ({} samples)",
        expected::MODEL,
        expected::TRACE,
        out.samples
    );
    hprintln!(
        "controller state {} bytes; peak stack of the run {} bytes (painted; overstates by at most {})",
        core::mem::size_of::<runtime::models::lab_arm::f32::Adaptive>(),
        stack,
        SLACK
    );
    if out.samples != expected::SAMPLES {
        fail("sample count");
    }

    match (out.converged, expected::CONVERGED_SAMPLE) {
        (Some((sample, estimate)), Some(host)) => {
            hprintln!(
                "estimate  {:?} kg at sample {} (t = {} ms)   host {:?} kg at sample {}",
                estimate,
                sample,
                sample * 2,
                expected::ESTIMATE,
                host
            );
            if sample.abs_diff(host) > expected::TOLERANCE_SAMPLE {
                fail("converged sample");
            }
            if !within(estimate, expected::ESTIMATE, expected::TOLERANCE_ESTIMATE) {
                fail("estimate");
            }
        }
        (None, None) => hprintln!("estimate  not converged (as on the host)"),
        (t, h) => {
            hprintln!("target {:?}, host sample {:?}", t, h);
            fail("convergence");
        }
    }
    hprintln!(
        "final     {:?} kg                      host {:?} kg",
        out.final_estimate,
        expected::FINAL_ESTIMATE
    );
    if !within(
        out.final_estimate,
        expected::FINAL_ESTIMATE,
        expected::TOLERANCE_ESTIMATE,
    ) {
        fail("final estimate");
    }

    hprintln!(
        "nominal   Kp {:?}, Kv {:?} s   host Kp {:?}, Kv {:?} s",
        out.nominal.0,
        out.nominal.1,
        expected::NOMINAL_KP,
        expected::NOMINAL_KV
    );
    match out.switched {
        Some((sample, payload)) => hprintln!(
            "switched  at sample {} to the gains of {:?} kg   host sample {:?}",
            sample,
            payload,
            expected::SWITCH_SAMPLE
        ),
        None => hprintln!("switched  never   host {:?}", expected::SWITCH_SAMPLE),
    }
    match (out.switched, expected::SWITCH_SAMPLE) {
        (Some((s, _)), Some(h)) if s.abs_diff(h) <= expected::TOLERANCE_SAMPLE => {}
        (None, None) => {}
        _ => fail("switch sample"),
    }
    hprintln!(
        "gains     Kp {:?}, Kv {:?} s   host Kp {:?}, Kv {:?} s",
        out.gains.0,
        out.gains.1,
        expected::KP,
        expected::KV
    );
    let tg = expected::TOLERANCE_GAIN;
    if !within(out.nominal.0, expected::NOMINAL_KP, tg)
        || !within(out.nominal.1, expected::NOMINAL_KV, tg)
        || !within(out.gains.0, expected::KP, tg)
        || !within(out.gains.1, expected::KV, tg)
    {
        fail("gains");
    }

    hprintln!(
        "theta_m_ref vs the simulator's trace: {} of {} outputs not bit-identical, max |diff| {:?} rad",
        out.ref_mismatches,
        out.samples.saturating_sub(1),
        out.ref_max_diff
    );
    if out.ref_max_diff > expected::TOLERANCE_THETA_M_REF {
        fail("theta_m_ref");
    }

    let exact = out.digest == expected::DIGEST;
    hprintln!(
        "digest    {:#010x}   host {:#010x}: {}",
        out.digest,
        expected::DIGEST,
        if exact {
            "bit-exact with the host"
        } else {
            "not bit-identical to the host"
        }
    );

    hprintln!(
        "peak stack including the printing so far {} bytes",
        top - stack_low_water(low)
    );

    if ok {
        hprintln!(
            "PASS (tolerances: sample {}, estimate {:?} kg, gains {:?}, theta_m_ref {:?} rad)",
            expected::TOLERANCE_SAMPLE,
            expected::TOLERANCE_ESTIMATE,
            expected::TOLERANCE_GAIN,
            expected::TOLERANCE_THETA_M_REF
        );
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        hprintln!("FAIL: the target differs from the host");
        debug::exit(debug::EXIT_FAILURE);
    }
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
