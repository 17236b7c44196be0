//! The runtime's constants of a discretised model, computed once.
//!
//! The generated code ([`crate::codegen`]) writes these values as literals
//! and the host library builds its `runtime::Config` and
//! `runtime::LoopConfig` from the same structs, so a mapping from the model
//! file to a runtime constant exists in exactly one place. (This crate is a
//! build dependency of the runtime and so cannot name the runtime's types;
//! the structs below mirror them field for field, in f64, rounded to the
//! target type by the consumer.)

use crate::Discretized;
use crate::controller::ControllerDesign;

/// `runtime::Config`'s values (see its field docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfigValues {
    /// The estimator (`[estimator] method`).
    pub method: model_derive::Method,
    /// σ_m threshold of the stopping rule, kg.
    pub sigma_limit: f64,
    /// Relative threshold of the stopping rule.
    pub relative_limit: f64,
    /// Window fill and the estimate before the first accepted sample, kg.
    pub initial: f64,
    /// Subtracted from the raw estimate: `beam_mass_correction · m_b`, kg.
    pub correction: f64,
    /// λ of lsq/iv.
    pub forgetting: f64,
    /// λ of the output-error bank.
    pub bank_forgetting: f64,
    /// Excitation threshold.
    pub min_excitation: f64,
    /// Correlation threshold.
    pub min_correlation: f64,
    /// Γc step limit, N m.
    pub gamma_step_limit: f64,
    /// Samples blanked after a fault: ⌈4/(ω_c T)⌉ (four time constants of
    /// the low-pass filter F of Eq. 34), at most 10⁶.
    pub fault_blanking: u32,
    /// The sampling period T, s (f64 in every runtime type).
    pub period: f64,
    /// Applied to every Γc reading: 1 / `[sensors] gauge_gain`.
    pub gamma_c_scale: f64,
    /// The change detection's level; 0 with `change_detection = false`.
    pub change_threshold: f64,
    /// e^(−T/`change_window`).
    pub change_forgetting: f64,
    /// `change_min`.
    pub change_min: f64,
    /// `change_window` / T.
    pub change_samples: f64,
    /// The bank observer's pole scaling ρ = e^(−T/`observer_time`), 0 off.
    pub bank_observer: f64,
    /// `[sensors] gauge_offset = "estimate"` (oe: the offset is a nuisance
    /// of the bank's fit).
    pub gauge_offset: bool,
}

/// The estimator's constants of `d`.
pub fn config_values(d: &Discretized) -> ConfigValues {
    let m = &d.model;
    let e = &m.estimator;
    ConfigValues {
        method: e.method,
        sigma_limit: e.sigma_limit,
        relative_limit: e.relative_limit,
        initial: e.initial,
        correction: e.beam_mass_correction * m.beam.mass,
        forgetting: e.forgetting,
        bank_forgetting: e.bank_forgetting,
        min_excitation: e.min_excitation,
        min_correlation: e.min_correlation,
        gamma_step_limit: e.gamma_step_limit,
        fault_blanking: (4.0 / (m.filter.cutoff * m.period)).ceil().min(1e6) as u32,
        period: m.period,
        gamma_c_scale: 1.0 / m.sensors.gauge_gain,
        change_threshold: if e.change_detection {
            e.change_threshold
        } else {
            0.0
        },
        change_forgetting: (-m.period / e.change_window).exp(),
        change_min: e.change_min,
        change_samples: e.change_window / m.period,
        bank_observer: if e.observer_time > 0.0 {
            (-m.period / e.observer_time).exp()
        } else {
            0.0
        },
        gauge_offset: m.sensors.gauge_offset == model_derive::model::GaugeOffset::Estimate,
    }
}

/// `runtime::LoopConfig`'s values (see its field docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopValues {
    /// The beam's stiffness c = 3EI/l, N m/rad (θt from Γc).
    pub stiffness: f64,
    /// 1/T, 1/s.
    pub inv_period: f64,
    /// The derivative's gain.
    pub derivative_gain: f64,
    /// The offset estimate's decay per sample.
    pub offset_decay: f64,
    /// The loop's structure.
    pub structure: model_derive::Structure,
    /// The reference prefilter's state matrix (zero: none).
    pub prefilter_phi: [[f64; 2]; 2],
    /// Its input vector.
    pub prefilter_gamma: [f64; 2],
    /// Samples of a bad Γc before the controller faults.
    pub fault_samples: u32,
    /// Every row's observer runs and a switch hands the identified row its
    /// own state (the modal structure, [`crate::switching`]).
    pub exact_handover: bool,
}

/// The outer loop's constants of `d` with the controller design `cd`.
pub fn loop_values(d: &Discretized, cd: &ControllerDesign) -> LoopValues {
    let (prefilter_phi, prefilter_gamma) = match &cd.prefilter {
        Some(pf) => (pf.phi, pf.gamma),
        None => ([[0.0; 2]; 2], [0.0; 2]),
    };
    LoopValues {
        stiffness: d.model.beam.stiffness,
        inv_period: 1.0 / d.model.period,
        derivative_gain: cd.derivative_gain,
        offset_decay: cd.offset_decay,
        structure: cd.structure,
        prefilter_phi,
        prefilter_gamma,
        fault_samples: cd.fault_samples,
        exact_handover: cd.structure == model_derive::Structure::Modal,
    }
}
