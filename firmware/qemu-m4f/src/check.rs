//! The computation both sides run, word for word: the firmware (`main.rs`,
//! on the Cortex-M4F) and the host reference test
//! (`tests/tests/firmware_reference.rs`, which `#[path]`-includes this file).
//! `no_std`-clean: only `core` and `runtime`.
//!
//! It replays a closed-loop trace through the generated f32 adaptive
//! controller of `models/lab_arm.toml` (`runtime::models::lab_arm::f32::
//! adaptive()`: the generated estimator, the gain table, the PD law of
//! Fig. 10): each sample's measured (θm, Γc) and tip reference θt_ref go
//! in, and the controller's θm_ref comes out, which the trace also holds
//! (the simulator ran the same f32 controller to produce it).

use runtime::models::lab_arm;
use runtime::{GainSource, Status};

/// One sample of the trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Tip reference θt_ref, rad.
    pub theta_t_ref: f32,
    /// Measured motor angle θm, rad.
    pub theta_m: f32,
    /// Measured coupling torque Γc, N·m (with the sensor noise).
    pub gamma_c: f32,
    /// The motor reference the plant was driven with over the period
    /// ending at this sample: the controller's output at the previous
    /// sample (0 at sample 0), rad.
    pub theta_m_ref: f32,
}

/// What one replay gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// Samples fed.
    pub samples: u32,
    /// The sample (0-based) at which the stopping rule fired, and the
    /// payload it reported, kg.
    pub converged: Option<(u32, f32)>,
    /// The estimator's `Step::estimate` after the last sample, kg.
    pub final_estimate: f32,
    /// The nominal gains (Kp, Kv) the controller started on.
    pub nominal: (f32, f32),
    /// The gains (Kp, Kv) in use after the last sample.
    pub gains: (f32, f32),
    /// The first sample whose output used the identified gains, and the
    /// payload they were interpolated at, kg.
    pub switched: Option<(u32, f32)>,
    /// Samples whose θm_ref output is not bit-identical to the trace's
    /// `theta_m_ref` of the next sample (the simulator's f32 run).
    pub ref_mismatches: u32,
    /// The largest |θm_ref − trace|, rad.
    pub ref_max_diff: f32,
    /// FNV-1a (32-bit) over the bit patterns of every sample's estimate,
    /// window std, θm_ref, Kp and Kv (NaNs canonicalised): equal digests
    /// mean a bit-identical run.
    pub digest: u32,
}

const FNV_OFFSET: u32 = 0x811c_9dc5;
const FNV_PRIME: u32 = 0x0100_0193;

fn fnv(mut h: u32, x: f32) -> u32 {
    let bits = if x.is_nan() { 0x7fc0_0000 } else { x.to_bits() };
    for b in bits.to_le_bytes() {
        h ^= u32::from(b);
        h = h.wrapping_mul(FNV_PRIME);
    }
    h
}

/// Replays `trace` through `runtime::models::lab_arm::f32::adaptive()`.
pub fn run(trace: &[Sample]) -> Outcome {
    let mut ctl = lab_arm::f32::adaptive();
    let nominal = (lab_arm::f32::NOMINAL.kp, lab_arm::f32::NOMINAL.kv);
    let mut digest = FNV_OFFSET;
    let mut converged = None;
    let mut switched = None;
    let mut final_estimate = f32::NAN;
    let mut gains = nominal;
    let mut ref_mismatches = 0u32;
    let mut ref_max_diff = 0.0f32;
    let mut k = 0u32;
    for (i, s) in trace.iter().enumerate() {
        let out = ctl.update(s.theta_t_ref, s.theta_m, s.gamma_c);
        for x in [
            out.step.estimate,
            out.step.std,
            out.theta_m_ref,
            out.gains.kp,
            out.gains.kv,
        ] {
            digest = fnv(digest, x);
        }
        if let (None, Status::Converged { sample, estimate }) = (converged, out.step.status) {
            converged = Some((sample, estimate));
        }
        if let (None, GainSource::Identified { payload, .. }) = (switched, out.source) {
            switched = Some((k, payload));
        }
        if let Some(next) = trace.get(i + 1) {
            if out.theta_m_ref.to_bits() != next.theta_m_ref.to_bits() {
                ref_mismatches = ref_mismatches.saturating_add(1);
            }
            let d = (out.theta_m_ref - next.theta_m_ref).abs();
            // NaN counts as the largest difference.
            if d.is_nan() || d > ref_max_diff {
                ref_max_diff = if d.is_nan() { f32::INFINITY } else { d };
            }
        }
        final_estimate = out.step.estimate;
        gains = (out.gains.kp, out.gains.kv);
        k = k.wrapping_add(1);
    }
    Outcome {
        samples: k,
        converged,
        final_estimate,
        nominal,
        gains,
        switched,
        ref_mismatches,
        ref_max_diff,
        digest,
    }
}
