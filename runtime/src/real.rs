//! The two sample types, f32 and f64, behind one small trait.
//!
//! `core` has no `sqrt` for floats, so [`libm`] provides it, except for f32
//! on a hard-float Arm target (the Cortex-M4F), where the FPU's `vsqrt.f32`
//! does; everything else is plain IEEE arithmetic. No operation here can
//! panic.

use core::ops::{Add, Div, Mul, Neg, Sub};

/// f32 or f64.
pub trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + core::fmt::Debug
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// Not a number.
    const NAN: Self;
    /// Square root (libm).
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Neither NaN nor infinite.
    fn is_finite(self) -> bool;
    /// From f64 (rounded for f32).
    fn from_f64(v: f64) -> Self;
    /// To f64 (exact).
    fn to_f64(self) -> f64;
    /// From a sample count.
    fn from_u32(v: u32) -> Self;
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const NAN: Self = f64::NAN;
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline]
    fn abs(self) -> Self {
        libm::fabs(self)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn from_u32(v: u32) -> Self {
        v as f64
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const NAN: Self = f32::NAN;
    #[inline]
    fn sqrt(self) -> Self {
        sqrtf(self)
    }
    #[inline]
    fn abs(self) -> Self {
        libm::fabsf(self)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline]
    fn from_u32(v: u32) -> Self {
        v as f32
    }
}

/// f32 square root on a hard-float Arm target: the FPU's `vsqrt.f32` (every
/// VFP has it, and an `eabihf` target has a VFP). It is IEEE 754's correctly
/// rounded square root, as libm's `sqrtf` is, so the two agree to the bit on
/// every input but NaN payloads (both return a quiet NaN for x < 0); the
/// firmware's digest on QEMU is the host's. libm's `sqrtf` is a software
/// routine there; this is five instructions.
#[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
#[inline]
#[allow(unsafe_code)]
fn sqrtf(x: f32) -> f32 {
    let r: u32;
    // The operands go through core registers: stable Rust does not count
    // thumbv7em-none-eabihf's FPU as the `vfp2` feature that the `sreg`
    // register class asks for. s0 is saved and restored around its use, so
    // the block clobbers nothing the compiler does not know of.
    // SAFETY: register moves and one FPU instruction: no memory, no stack,
    // no trap (the FPU's exception traps are not enabled on a Cortex-M). It
    // sets FPSCR's cumulative exception flags, so `preserves_flags` is not
    // claimed.
    unsafe {
        core::arch::asm!(
            "vmov {save}, s0",
            "vmov s0, {x}",
            "vsqrt.f32 s0, s0",
            "vmov {r}, s0",
            "vmov s0, {save}",
            x = in(reg) x.to_bits(),
            r = lateout(reg) r,
            save = out(reg) _,
            options(pure, nomem, nostack),
        );
    }
    f32::from_bits(r)
}

/// f32 square root elsewhere: libm's (correctly rounded).
#[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
#[inline]
fn sqrtf(x: f32) -> f32 {
    libm::sqrtf(x)
}
