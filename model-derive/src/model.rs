//! The beam model file: TOML in, a validated [`Model`] out.
//!
//! The key names are a contract: model files written elsewhere are
//! fed to flexid unchanged, so keys are only ever added, never renamed.
//! Unknown keys are refused. Every refusal names the file, the key, the line
//! and column where they are known, and the reason.
//!
//! ```toml
//! name = "lab_arm"            # optional; default: the file stem in snake_case
//! [beam]
//! length = 0.7                # l, m
//! youngs_modulus = 123.0e9    # E, Pa
//! second_moment = 3.02e-12    # I, m^4 -- or radius = 1.4e-3 (I = pi r^4 / 4)
//! masses = 2                  # n >= 1 lumped masses
//! mass = 0.0069               # m_b, kg -- or lambda with [controller].nominal_payload
//! [sampling]
//! period = 0.002              # T, s
//! [filter]                    # optional
//! cutoff = 10.0               # omega_f, rad/s (default: `default_cutoff`)
//! ```

use crate::error::{Location, ModelError};
use serde::Deserialize;
use std::path::Path;

/// Largest number of lumped masses accepted. The exact derivation handles
/// more, but beyond this the generated filters become larger than any
/// microcontroller use justifies, and the numerics of the highest beam modes
/// (far above the Nyquist frequency of any sensible period) mean nothing.
pub const MAX_MASSES: usize = 64;

/// Largest stopping-rule window accepted (samples).
pub const MAX_WINDOW: usize = 4096;

/// The largest output-error bank accepted.
pub const MAX_HYPOTHESES: usize = 256;

/// How the continuous estimator paths are turned into difference equations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Discretization {
    /// The paper's Eqs. 36–37: impulse-invariant low-pass filter and backward
    /// differences for every `s`. Kept for comparison: it delays the
    /// differentiated paths by T/2 per `s` and so biases the ratio.
    Paper,
    /// Bilinear (Tustin) transform of every pole and zero; all paths see the
    /// same frequency warping, so the ratio N/D is preserved.
    Tustin,
    /// Step-invariant (zero-order hold) discretisation of each path.
    Zoh,
}

impl Discretization {
    /// The method's name as used in model files, JSON and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Discretization::Paper => "paper",
            Discretization::Tustin => "tustin",
            Discretization::Zoh => "zoh",
        }
    }

    /// Parses a method name (`paper`, `tustin`, `zoh`).
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "paper" => Some(Self::Paper),
            "tustin" => Some(Self::Tustin),
            "zoh" => Some(Self::Zoh),
            _ => None,
        }
    }

    /// flexid's default, chosen by measurement (see `estimator-codegen`'s
    /// crate documentation and the `discretization_accuracy` test).
    pub const DEFAULT: Discretization = Discretization::Tustin;
}

/// Which algebraic form of the estimator is built: the paper's Eq. 5 as
/// written, or the stable form whose paths share no marginally stable poles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// N and D multiplied by the common denominator d(s) of the g_ij: every
    /// path has only the filter's poles and is BIBO-stable. The default.
    Stable,
    /// Eq. 5 as printed: the g_ij keep their undamped poles (the modes of the
    /// unloaded beam), so for n >= 2 the paths are marginally stable.
    Paper,
}

impl Form {
    /// The form's name as used in files and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Form::Stable => "stable",
            Form::Paper => "paper",
        }
    }
    /// Parses `stable` or `paper`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "stable" => Some(Self::Stable),
            "paper" => Some(Self::Paper),
            _ => None,
        }
    }
}

/// Which beam the output-error bank's predictors are built on
/// (`[estimator] beam_model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BeamModel {
    /// The paper's lumped beam of `beam.masses` masses (n = 1: the massless
    /// beam of §3.1). The default where the file gives no beam mass.
    Lumped,
    /// The Euler–Bernoulli beam of uniform mass `beam.mass` clamped at the
    /// hub with the payload at its tip (§4.3): its modes from the
    /// clamped–mass frequency equation (`crate::output_error`). The default
    /// where the file gives the beam's mass.
    Distributed,
}

impl BeamModel {
    /// The name as used in files and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            BeamModel::Lumped => "lumped",
            BeamModel::Distributed => "distributed",
        }
    }
}

/// The beam's modal damping (`[beam] damping`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Damping {
    /// Known ratios ζ_1, ζ_2, …: mode j takes entry j, modes past the end
    /// the last entry (one entry: every mode). `[0.0]` without the key.
    Known(Vec<f64>),
    /// Unknown, in [lo, hi] (`damping = "estimate"`, `damping_range`): the
    /// bank carries a grid of damping hypotheses and identifies ζ with the
    /// payload.
    Estimate {
        /// [lo, hi], 0 ≤ lo < hi < 1.
        range: [f64; 2],
    },
}

impl Damping {
    /// ζ of mode `j` (0-based) when known; the range's middle when estimated.
    pub fn zeta(&self, j: usize) -> f64 {
        match self {
            Damping::Known(v) if v.is_empty() => 0.0,
            Damping::Known(v) => v[j.min(v.len() - 1)],
            Damping::Estimate { range } => 0.5 * (range[0] + range[1]),
        }
    }

    /// Whether every known ratio is zero (the paper's undamped model).
    pub fn is_zero(&self) -> bool {
        matches!(self, Damping::Known(v) if v.iter().all(|&z| z == 0.0))
    }
}

/// The default `beam_mass_correction` of a single-mass estimator whose
/// file gives the beam's mass: the paper's m_b/4 (§4.2.1), which the
/// measurement on the uniform distributed beam confirms (see `validate`).
pub const DEFAULT_BEAM_MASS_CORRECTION: f64 = 0.25;

/// The default `[estimator] change_threshold`: the GLR level of a payload
/// change (see `Estimator::change_threshold`).
pub const DEFAULT_CHANGE_THRESHOLD: f64 = 20.0;

/// The default `[estimator] change_window`, s.
pub const DEFAULT_CHANGE_WINDOW: f64 = 0.1;

/// The default `[estimator] change_min`: 5 % of the payload.
pub const DEFAULT_CHANGE_MIN: f64 = 0.05;

/// The default `[estimator] observer_time`, s.
pub const DEFAULT_OBSERVER_TIME: f64 = 0.1;

/// The damping range the output-error bank identifies ζ over when the file
/// gives no `beam.damping` (`damping = "estimate"` with this
/// `damping_range`): lightly damped metal and composite beams.
pub const DEFAULT_DAMPING_RANGE: [f64; 2] = [0.0, 0.05];

/// The largest number of per-mode damping ratios a file may list.
pub const MAX_DAMPING_ENTRIES: usize = 16;

/// The largest number of damping hypotheses of an estimating bank.
pub const MAX_DAMPING_HYPOTHESES: usize = 16;

/// The largest number of beam modes the bank keeps as they are.
pub const MAX_BANK_MODES: usize = 16;

/// The outer loop's structure (`[controller] structure`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Structure {
    /// The PD law of Eq. 41 on the tip state estimated
    /// by an observer of the design model (motor loop + massless beam at
    /// the row's payload) whose Γc channel is low-passed. Separation keeps
    /// the design model's step response exactly that of the paper's PD
    /// design; the observer's bandwidths are chosen per gain row so that no
    /// bending mode of the arm loses damping (`estimator_codegen::controller`).
    /// The default for a massless beam ([`default_structure`]).
    Observer,
    /// Eq. 41 as in the paper: θ̂t = θm − Γc/c and a backward-difference
    /// derivative through a first-order low-pass. Unstable in the second
    /// bending mode of a real arm (spillover, §5.2); kept so that this stays
    /// reproducible. Verified on the design model only (the arm's checks are
    /// reported, not enforced).
    Paper,
    /// Full-state feedback on the arm's own modal model (the motor loop and the first two bending modes of
    /// the beam the file describes, at the row's payload) with a Kalman
    /// observer, the Γc channel low-passed. It places the step's poles and
    /// damps the second mode, where the one-mode model of `observer` cannot
    /// see it; verified on the arm as `observer` is
    /// (`estimator_codegen::modal`). Its gains are not the paper's Table 7.
    /// The default where the file gives the beam's mass
    /// ([`default_structure`]).
    Modal,
}

impl Structure {
    /// The structure's name as used in files and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Structure::Observer => "observer",
            Structure::Paper => "paper",
            Structure::Modal => "modal",
        }
    }
    /// Parses `observer`, `paper` or `modal`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "observer" => Some(Self::Observer),
            "paper" => Some(Self::Paper),
            "modal" => Some(Self::Modal),
            _ => None,
        }
    }
    /// Whether the runtime runs the structure's observer (`observer` and
    /// `modal`: the same runtime law, different designs).
    pub fn uses_observer(self) -> bool {
        matches!(self, Structure::Observer | Structure::Modal)
    }
}

/// The on-line estimate formed from the filtered N and D.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's pointwise ratio m = Ñ/D̃ (Eq. 5 after filtering).
    Ratio,
    /// Least squares over an exponentially forgetting window:
    /// m = ΣÑD̃ / ΣD̃², which does not blow up where D̃ crosses zero.
    Lsq,
    /// Instrumental variables: m = ΣÑz / ΣD̃z with the noise-free
    /// instrument z = d_θ·θm; unbiased where noise on Γc enters both Ñ and D̃.
    Iv,
    /// Output error (maximum likelihood): a bank of predictors Γ̂c(m_j)
    /// driven by θm over payload hypotheses, the cost Σ(Γc − Γ̂c)² and its
    /// derivative at each, and the minimum of their cubic Hermite
    /// interpolant (`crate::output_error`).
    Oe,
}

impl Method {
    /// The method's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Ratio => "ratio",
            Method::Lsq => "lsq",
            Method::Iv => "iv",
            Method::Oe => "oe",
        }
    }
    /// Parses `ratio` or `lsq`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "ratio" => Some(Self::Ratio),
            "lsq" => Some(Self::Lsq),
            "iv" => Some(Self::Iv),
            "oe" => Some(Self::Oe),
            _ => None,
        }
    }
}

// ---------------------------------------------------------------- raw file

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawFile {
    name: Option<String>,
    description: Option<String>,
    beam: RawBeam,
    sampling: RawSampling,
    filter: Option<RawFilter>,
    estimator: Option<RawEstimator>,
    controller: Option<RawController>,
    sensors: Option<RawSensors>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSensors {
    gauge_gain: Option<f64>,
    gauge_offset: Option<String>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawBeam {
    length: f64,
    youngs_modulus: f64,
    second_moment: Option<f64>,
    radius: Option<f64>,
    masses: i64,
    mass: Option<f64>,
    lambda: Option<f64>,
    stiffness: Option<f64>,
    damping: Option<toml::Value>,
    damping_range: Option<Vec<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSampling {
    period: f64,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawFilter {
    cutoff: Option<f64>,
    order: Option<i64>,
    discretization: Option<Discretization>,
    extra_cutoff: Option<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawEstimator {
    window: Option<i64>,
    window_time: Option<f64>,
    sigma_limit: Option<f64>,
    initial: Option<f64>,
    beam_mass_correction: Option<f64>,
    form: Option<Form>,
    method: Option<Method>,
    forgetting: Option<f64>,
    min_excitation: Option<f64>,
    relative_limit: Option<f64>,
    gamma_step_limit: Option<f64>,
    min_correlation: Option<f64>,
    hypotheses: Option<i64>,
    payload_range: Option<Vec<f64>>,
    beam_model: Option<BeamModel>,
    modes: Option<i64>,
    damping_hypotheses: Option<i64>,
    bank_forgetting: Option<f64>,
    change_detection: Option<bool>,
    change_threshold: Option<f64>,
    change_window: Option<f64>,
    change_min: Option<f64>,
    observer_time: Option<f64>,
}

/// `controller.settling_time`: seconds, or `"fastest"`.
#[derive(Deserialize, Debug)]
#[serde(untagged)]
enum RawSettlingTime {
    Seconds(f64),
    Word(String),
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawController {
    motor_time_constant: Option<f64>,
    settling_time: Option<RawSettlingTime>,
    nominal_payload: Option<f64>,
    payloads: Option<Vec<f64>>,
    derivative_filter: Option<f64>,
    bumpless_time: Option<f64>,
    structure: Option<Structure>,
    fault_time: Option<f64>,
    computation_delay: Option<f64>,
}

// ---------------------------------------------------------------- validated

/// The beam of a model (paper Table 1 and Eqs. 9–20), in SI units.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Beam {
    /// l, m.
    pub length: f64,
    /// E, Pa (as given; when `stiffness` overrides c, `ei` is c·l/3 instead of E·I).
    pub youngs_modulus: f64,
    /// I, m⁴ (given, or π r⁴/4 from `radius`).
    pub second_moment: f64,
    /// EI used everywhere, N m². Equals E·I, or c·l/3 when `stiffness` is given.
    pub ei: f64,
    /// c = 3EI/l, N m/rad (the static stiffness of the massless beam, Eq. 30).
    pub stiffness: f64,
    /// n, the number of lumped masses (n = 1: the massless beam of §3.1).
    pub masses: usize,
    /// m_b, kg (0 for a massless beam whose file gives no mass).
    pub mass: f64,
    /// The modal damping ζ (`damping`, `damping_range`; default none).
    pub damping: Damping,
}

/// The filter of Eqs. 34–35: F(s) = (ω_f/(s+ω_f))² · (ω_h/(s+ω_h))^(order−2).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Filter {
    /// ω_f, rad/s.
    pub cutoff: f64,
    /// The order the file asked for, if any (the default depends on the form).
    pub order: Option<usize>,
    /// How the paths are discretised.
    pub discretization: Discretization,
    /// ω_h, rad/s, where the poles beyond the first two are placed. `None`:
    /// the default of [`Filter::extra_cutoff_or_default`].
    pub extra_cutoff: Option<f64>,
}

impl Filter {
    /// ω_h: the file's value, or 0.6/T capped at half the Nyquist frequency and
    /// kept at least 10·ω_f (300 rad/s at T = 2 ms). The extra poles only
    /// make the stable form proper; they sit well above the payload's modes so
    /// that the estimate is as fast as the paper's second-order filter (see
    /// `shared/notes/derivation.md`: a 2n-th order filter all at ω_f lags by
    /// ≈ 2n/ω_f). Without
    /// a file value, ω_h is only the upper limit: the derivation puts pole
    /// pair k at min(ω_uk, ω_h) (`estimator::default_extra_poles`).
    pub fn extra_cutoff_or_default(&self, period: f64) -> f64 {
        self.extra_cutoff.unwrap_or_else(|| {
            let nyq = std::f64::consts::PI / period;
            (0.6 / period).min(0.5 * nyq).max(10.0 * self.cutoff)
        })
    }
}

/// The stopping rule and on-line estimate (paper §4.1).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Estimator {
    /// Samples in the moving mean/std (40 in the paper): the file's
    /// `window`, or `window_time`/T, or a tenth of the loaded first mode's
    /// period at the middle of the payload range (40 without a range).
    pub window: usize,
    /// σ_m, kg: converged when the window std falls below it (10⁻³ in the paper).
    pub sigma_limit: f64,
    /// Initial mean and std, kg (−2 in the paper).
    pub initial: f64,
    /// Fraction of m_b subtracted from the estimate (0.25 in §4.2.1): the
    /// file's, or [`DEFAULT_BEAM_MASS_CORRECTION`] for a single-mass lumped
    /// estimator whose file gives the beam mass, else 0.
    pub beam_mass_correction: f64,
    /// Algebraic form of the estimator paths.
    pub form: Form,
    /// How the estimate is formed: ratio, lsq, iv or oe (the default where a payload range is known).
    pub method: Method,
    /// When positive, the window std must also be below this fraction of
    /// the estimate (default 10⁻³; 0 gives the paper's absolute rule alone).
    pub relative_limit: f64,
    /// Largest plausible |ΔΓc| between samples, N m; larger jumps are
    /// rejected as sensor spikes. Default 0.02·c (0 disables).
    pub gamma_step_limit: f64,
    /// Forgetting factor per sample of the least-squares sums (0 < λ ≤ 1).
    pub forgetting: f64,
    /// The rule is armed only once the window energy of D̃ (mean of D̃² over
    /// the window, in (m² rad/s²)²) exceeds this. 0 disables the guard.
    pub min_excitation: f64,
    /// The rule is armed only while the squared correlation of Ñ and D̃
    /// over the forgetting window, ρ² = (ΣÑD̃)²/(ΣÑ²·ΣD̃²), is at least this
    /// (default 0.9; 0 disables): m·D̃ = Ñ holds on consistent data (ρ² → 1
    /// noise-free), so a low ρ² says the data do not carry the payload (no
    /// motion, a strain-gauge offset, a sensor that is not the model's).
    pub min_correlation: f64,
    /// Forgetting factor of the output-error bank's sums: the file's
    /// `bank_forgetting`, or 0.999 (the bank is a maximum-likelihood fit: it
    /// keeps ≈ 2 s of data at T = 2 ms, where lsq/iv's 0.99 keeps 0.2 s).
    /// `forgetting` is lsq/iv's alone.
    pub bank_forgetting: f64,
    /// After convergence, watch the identified model against the data and
    /// rearm when the payload has changed (pick and place;
    /// `runtime::change`). Default false: one identification per run, as
    /// the paper.
    pub change_detection: bool,
    /// The level T = Δ̂²/σ̂² a change must reach (default
    /// [`DEFAULT_CHANGE_THRESHOLD`]; χ²₁ without a change on white noise).
    /// Higher: fewer false alarms, later detection (BENCHMARKS §17).
    pub change_threshold: f64,
    /// s (default [`DEFAULT_CHANGE_WINDOW`]). oe: no decision before this
    /// much of a move has been seen (the first samples of a step are the
    /// model's error at its largest); ratio/lsq/iv: the GLR's forgetting
    /// time constant. Shorter: a faster reaction, more false alarms.
    pub change_window: f64,
    /// The smallest relative change |Δ̂|/m̂ declared (default
    /// [`DEFAULT_CHANGE_MIN`]): below it the model's own error on the arm
    /// would rearm it; a smaller change stays undetected (its error stays).
    pub change_min: f64,
    /// oe: the time constant τ_o, s, of the observer that tracks the arm's
    /// bending state on the identified payload's model, from which every
    /// new identification (a rearm, a move's start) starts its predictors
    /// (`runtime::bank::observe`; default [`DEFAULT_OBSERVER_TIME`]; 0:
    /// off, the predictors start at rest). Shorter: it follows the arm
    /// closer and averages less of the gauge's noise. Longer than a few
    /// tenths of a second it follows the nearest hypothesis's model (up to
    /// half a grid step off the payload) for too long (BENCHMARKS §17).
    pub observer_time: f64,
    /// Number K of payload hypotheses of the output-error bank (default 20;
    /// 40 with `beam_model = "distributed"`).
    pub hypotheses: usize,
    /// The bank's payload range [lo, hi], kg (log-spaced hypotheses):
    /// the file's, or [min/2, 2·max] of `[controller].payloads`, or
    /// [m_b/2, 50·m_b]; `None` when none of these exists (then `oe` is
    /// refused with this key named).
    pub payload_range: Option<[f64; 2]>,
    /// The beam the bank's predictors are built on: the file's, or
    /// distributed where the file gives the beam's mass (else lumped).
    pub beam_model: BeamModel,
    /// Loaded modes the bank keeps as they are (the rest merged into one
    /// residual mode): the file's `modes`, or `None` for those below half
    /// the Nyquist frequency at the lightest hypothesis.
    pub modes: Option<usize>,
    /// Damping hypotheses Z of the bank when `damping = "estimate"`
    /// (`damping_hypotheses`, default 6, evenly spaced over `damping_range`).
    pub damping_hypotheses: usize,
}

/// The PD gain table's design inputs (§4.4).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Controller {
    /// α of Eq. 39, s.
    pub motor_time_constant: f64,
    /// Settling time of the outer loop, s, with no overshoot. For
    /// `settling_time = "fastest"` ([`Controller::settling_time_fastest`])
    /// the first rung of the design's ladder, 17 α, until the design
    /// resolves it (`estimator_codegen::resolve_fastest`).
    pub settling_time: f64,
    /// The file asks for the fastest settling time the design verifies
    /// (`settling_time = "fastest"`), not yet resolved.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub settling_time_fastest: bool,
    /// The payload the nominal gains are designed for, kg.
    pub nominal_payload: f64,
    /// The gain table's grid, kg, strictly increasing.
    pub payloads: Vec<f64>,
    /// τ, s, of the first-order low-pass on dθ̂t/dt (default 0.01).
    pub derivative_filter: f64,
    /// τ_b, s, of the decaying offset that makes a gain switch bumpless (default 0.05).
    pub bumpless_time: f64,
    /// The outer loop's structure (default [`default_structure`]).
    pub structure: Structure,
    /// s: Γc samples rejected (spikes, non-finite) for this long — counted by a
    /// leaky counter, +1 per rejected sample, −1/4 per accepted one — put the
    /// controller into its fault state (default 0.05 s).
    pub fault_time: f64,
    /// τ_c, s, in [0, T]: how long after a sample the controller's output
    /// reaches the motor loop (default T: computed during the period and
    /// written at the next interrupt). Every row is verified over [0, τ_c].
    pub computation_delay: f64,
}

/// A validated beam model.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Model {
    /// A valid Rust module name.
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// The file it came from (for messages).
    pub file: String,
    /// The beam.
    pub beam: Beam,
    /// T, s.
    pub period: f64,
    /// The filter.
    pub filter: Filter,
    /// The estimator.
    pub estimator: Estimator,
    /// The optional controller section.
    pub controller: Option<Controller>,
    /// The sensors' calibration (`[sensors]`).
    pub sensors: Sensors,
    /// Every identification setting with where its value came from (the
    /// file, or the rule that derived it from the arm): what `flexid
    /// derive` prints. Not part of the model's identity (not serialised).
    #[serde(skip)]
    pub settings: Vec<Setting>,
}

/// One setting of the model and where its value came from.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Setting {
    /// The key, `section.key`.
    pub key: &'static str,
    /// Its value as used, with its unit.
    pub value: String,
    /// `"file"`: the file gives it; else the rule it came from, `"from the
    /// arm: …"` (derived from the beam, the period or the payloads) or
    /// `"default: …"` (a constant).
    pub source: String,
}

impl Setting {
    fn new(key: &'static str, value: String, given: bool, rule: impl Into<String>) -> Self {
        Self {
            key,
            value,
            source: if given { "file".into() } else { rule.into() },
        }
    }
}

/// The sensors' calibration (`[sensors]`, optional).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sensors {
    /// k: the strain gauges read k·Γc (default 1); the estimator and the
    /// controller divide every Γc reading by it. `flexid calibrate
    /// --fit gauge_gain` measures it.
    pub gauge_gain: f64,
    /// Whether the strain gauges' offset is estimated with the payload
    /// (`gauge_offset`, the `oe` method only).
    pub gauge_offset: GaugeOffset,
}

/// `[sensors] gauge_offset`: what the estimator assumes of the gauges'
/// zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GaugeOffset {
    /// The gauges read 0 at zero moment (tared by the rig).
    None,
    /// An unknown constant offset, estimated as a nuisance of the output
    /// error bank's fit (`runtime::bank::profiled`).
    Estimate,
}

impl GaugeOffset {
    /// The key's value.
    pub fn as_str(self) -> &'static str {
        match self {
            GaugeOffset::None => "none",
            GaugeOffset::Estimate => "estimate",
        }
    }
}

impl Model {
    /// The beam a simulated plant of this arm is built on: l, EI and m_b as
    /// the file gives them.
    pub fn plant_beam(&self) -> simulator::Beam {
        simulator::Beam {
            length: self.beam.length,
            ei: self.beam.ei,
            beam_mass: self.beam.mass,
        }
    }

    /// Reads and validates a model file.
    pub fn from_path(path: &Path) -> Result<Model, ModelError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ModelError::new(&file, None, format!("cannot read the file: {e}")))?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        Model::from_str_named(&text, &file, stem)
    }

    /// Validates model text. `file` labels messages; `stem` gives the default name.
    pub fn from_str_named(text: &str, file: &str, stem: &str) -> Result<Model, ModelError> {
        let raw: RawFile = toml::from_str(text).map_err(|e| toml_error(text, file, &e))?;
        validate(raw, text, file, stem)
    }

    /// The smallest filter order that keeps every path of `form` proper:
    /// 2 for the paper's form (Eq. 35 has s²·F), 2n for the stable form
    /// (s²·F times a polynomial of degree 2(n−1) in s).
    pub fn min_filter_order(&self, form: Form) -> usize {
        match form {
            Form::Paper => 2,
            Form::Stable => 2 * self.beam.masses,
        }
    }

    /// The filter order used for `form`: the file's, or the minimum.
    pub fn filter_order(&self, form: Form) -> usize {
        self.filter
            .order
            .unwrap_or_else(|| self.min_filter_order(form))
    }

    /// Checks that the filter order suits `form` (it can be overridden on the
    /// command line, so this is checked where the form is known).
    pub fn check_order(&self, form: Form) -> Result<(), ModelError> {
        let min = self.min_filter_order(form);
        if let Some(order) = self.filter.order
            && order < min
        {
            return Err(ModelError::new(
                &self.file,
                Some("filter.order"),
                format!(
                    "order {order} is too small: the {} form of an n = {} model needs at least {min} to keep every estimator path proper",
                    form.as_str(),
                    self.beam.masses
                ),
            ));
        }
        Ok(())
    }
}

// ---------------------------------------------------------------- helpers

fn line_col(text: &str, offset: usize) -> Location {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map_or(offset, |p| offset - p - 1) + 1;
    Location { line, column }
}

/// The table name of a `[table]` header line, if the (trimmed) line is one.
fn table_header(t: &str) -> Option<String> {
    t.starts_with('[').then(|| {
        t.trim_start_matches('[')
            .split(']')
            .next()
            .unwrap_or("")
            .trim()
            .to_string()
    })
}

/// Finds `key` in `[section]` (or at the top level for `section = ""`).
fn find_key(text: &str, section: &str, key: &str) -> Option<Location> {
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(name) = table_header(t) {
            current = name;
            continue;
        }
        if current == section
            && let Some(rest) = t.strip_prefix(key)
            && rest.trim_start().starts_with('=')
        {
            let column = line.find(key).unwrap_or(0) + 1;
            return Some(Location {
                line: i + 1,
                column,
            });
        }
    }
    None
}

/// The dotted key the line at `loc` belongs to: `section.key`.
fn key_at(text: &str, line_no: usize) -> Option<String> {
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(name) = table_header(t) {
            current = name;
        }
        if i + 1 == line_no {
            let (k, _) = t.split_once('=')?;
            let k = k.trim();
            if k.is_empty() || k.starts_with('[') {
                return None;
            }
            return Some(if current.is_empty() {
                k.to_string()
            } else {
                format!("{current}.{k}")
            });
        }
    }
    None
}

fn toml_error(text: &str, file: &str, e: &toml::de::Error) -> ModelError {
    let location = e.span().map(|s| line_col(text, s.start));
    let message = e.message().trim().to_string();
    let key = location.as_ref().and_then(|l| key_at(text, l.line));
    let reason = if message.starts_with("missing field") {
        // serde names the field but not its table; say which table is incomplete.
        let field = message
            .trim_start_matches("missing field")
            .trim()
            .trim_matches('`');
        let table = location
            .as_ref()
            .and_then(|l| text.lines().nth(l.line - 1))
            .map(|l| l.trim().to_string())
            .filter(|l| l.starts_with('['));
        match table {
            Some(t) => format!("missing key `{field}` in {t}"),
            None => format!("missing key `{field}`"),
        }
    } else {
        message
    };
    ModelError {
        file: file.to_string(),
        key: if reason.starts_with("missing key") || reason.starts_with("unknown field") {
            None
        } else {
            key
        },
        source_line: location
            .as_ref()
            .filter(|_| !reason.starts_with("missing key") && !reason.starts_with("unknown field"))
            .and_then(|l| text.lines().nth(l.line - 1))
            .map(|l| l.trim_end().to_string()),
        location,
        reason,
    }
}

struct Checker<'a> {
    text: &'a str,
    file: &'a str,
}

impl Checker<'_> {
    fn err(&self, dotted: &str, reason: impl Into<String>) -> ModelError {
        let (section, key) = dotted.rsplit_once('.').unwrap_or(("", dotted));
        ModelError {
            file: self.file.to_string(),
            key: Some(dotted.to_string()),
            location: find_key(self.text, section, key),
            reason: reason.into(),
            source_line: None,
        }
    }

    fn positive(&self, dotted: &str, v: f64) -> Result<f64, ModelError> {
        if !v.is_finite() {
            return Err(self.err(dotted, format!("must be a finite number, got {v}")));
        }
        if v <= 0.0 {
            return Err(self.err(dotted, format!("must be positive, got {v}")));
        }
        Ok(v)
    }

    fn finite(&self, dotted: &str, v: f64) -> Result<f64, ModelError> {
        if !v.is_finite() {
            return Err(self.err(dotted, format!("must be a finite number, got {v}")));
        }
        Ok(v)
    }
}

/// `lab-arm` → `lab_arm`, `TwoMass` → `two_mass`.
pub fn snake_case(stem: &str) -> String {
    let mut out = String::new();
    let mut prev_lower = false;
    for c in stem.chars() {
        if c.is_ascii_uppercase() {
            if prev_lower {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
            prev_lower = false;
        } else if c.is_ascii_alphanumeric() {
            out.push(c);
            prev_lower = c.is_ascii_lowercase() || c.is_ascii_digit();
        } else {
            if !out.ends_with('_') {
                out.push('_');
            }
            prev_lower = false;
        }
    }
    out.trim_matches('_').to_string()
}

const KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where",
    "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen", "union", "core",
    "std", "alloc",
];

/// Why `name` is not a valid module name, if it is not.
pub fn module_name_problem(name: &str) -> Option<String> {
    let mut chars = name.chars();
    match chars.next() {
        None => return Some("must not be empty".into()),
        Some(c) if !(c.is_ascii_lowercase() || c == '_') => {
            return Some(format!(
                "`{name}` is not a valid Rust module name: it must start with a lowercase letter or `_`"
            ));
        }
        _ => {}
    }
    if name == "_" {
        return Some("`_` is not a valid Rust module name".into());
    }
    if !name
        .chars()
        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
    {
        return Some(format!(
            "`{name}` is not a valid Rust module name: use lowercase letters, digits and `_` only"
        ));
    }
    if KEYWORDS.contains(&name) {
        return Some(format!(
            "`{name}` is a Rust keyword or a reserved crate name and cannot name a module"
        ));
    }
    None
}

/// `[beam] damping` (a ratio, a list of ratios, or "estimate") and
/// `damping_range`.
fn beam_damping(ck: &Checker, b: &RawBeam) -> Result<Damping, ModelError> {
    let ratio = |key: &str, what: &str, v: f64| -> Result<f64, ModelError> {
        if !v.is_finite() || !(0.0..1.0).contains(&v) {
            return Err(ck.err(
                key,
                format!("{what} is a damping ratio ζ and must lie in [0, 1), got {v}"),
            ));
        }
        Ok(v)
    };
    let number = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let damping = match &b.damping {
        None => Damping::Known(vec![0.0]),
        Some(toml::Value::String(w)) if w == "estimate" => {
            let Some(r) = &b.damping_range else {
                return Err(ck.err(
                    "beam.damping",
                    "\"estimate\" needs `damping_range = [lo, hi]` in [beam] (for example [0.0, 0.05])",
                ));
            };
            if r.len() != 2 {
                return Err(ck.err(
                    "beam.damping_range",
                    format!("must be [lo, hi], got {} values", r.len()),
                ));
            }
            let lo = ratio("beam.damping_range", "lo", r[0])?;
            let hi = ratio("beam.damping_range", "hi", r[1])?;
            if lo >= hi {
                return Err(ck.err(
                    "beam.damping_range",
                    format!("must have lo < hi, got [{lo}, {hi}]"),
                ));
            }
            return Ok(Damping::Estimate { range: [lo, hi] });
        }
        Some(toml::Value::String(w)) => {
            return Err(ck.err(
                "beam.damping",
                format!(
                    "must be a ratio ζ, a list of ratios (one per mode) or \"estimate\", got \"{w}\""
                ),
            ));
        }
        Some(toml::Value::Array(a)) => {
            if a.is_empty() || a.len() > MAX_DAMPING_ENTRIES {
                return Err(ck.err(
                    "beam.damping",
                    format!(
                        "a per-mode list must have 1..={MAX_DAMPING_ENTRIES} ratios, got {}",
                        a.len()
                    ),
                ));
            }
            let mut out = Vec::with_capacity(a.len());
            for (i, v) in a.iter().enumerate() {
                let Some(z) = number(v) else {
                    return Err(ck.err(
                        "beam.damping",
                        format!("entry {i} must be a number, got {v}"),
                    ));
                };
                out.push(ratio("beam.damping", &format!("entry {i}"), z)?);
            }
            Damping::Known(out)
        }
        Some(v) => match number(v) {
            Some(z) => Damping::Known(vec![ratio("beam.damping", "the value", z)?]),
            None => {
                return Err(ck.err(
                    "beam.damping",
                    format!(
                        "must be a ratio ζ, a list of ratios (one per mode) or \"estimate\", got {v}"
                    ),
                ));
            }
        },
    };
    if b.damping_range.is_some() {
        return Err(ck.err(
            "beam.damping_range",
            "is only used with damping = \"estimate\"",
        ));
    }
    Ok(damping)
}

/// Validates a parsed file, section by section; every error names the file,
/// the key and what is wrong (with the line where the key is).
fn validate(raw: RawFile, text: &str, file: &str, stem: &str) -> Result<Model, ModelError> {
    let ck = Checker { text, file };
    let name = model_name(&ck, &raw.name, stem)?;
    let b = &raw.beam;
    let g = beam_geometry(&ck, b)?;
    // The controller first: `beam.lambda` is relative to its nominal payload.
    let period = ck.positive("sampling.period", raw.sampling.period)?;
    let controller = match &raw.controller {
        None => None,
        Some(c) => Some(controller_section(&ck, c, period)?),
    };
    let mass = beam_mass(&ck, b, g.masses, controller.as_ref())?;
    let controller = controller.map(|mut c| {
        if raw
            .controller
            .as_ref()
            .is_some_and(|r| r.structure.is_none())
        {
            c.structure = default_structure(mass, c.payloads.len());
        }
        c
    });
    let (stiffness, ei) = stiffness(&ck, b, &g)?;
    let mut damping = beam_damping(&ck, b)?;
    let estimator = estimator_section(
        &ck,
        raw.estimator.as_ref(),
        &Arm {
            length: g.length,
            masses: g.masses,
            mass,
            stiffness,
            controller: controller.as_ref(),
            damping: &damping,
            period,
        },
    )?;
    // No damping in the file: where the output-error bank runs, it
    // identifies ζ over DEFAULT_DAMPING_RANGE with the payload (an arm's
    // damping is rarely known; measured on the family of arms with ζ ∈
    // {0, 0.01, 0.03} unknown to the file: 216 of 300 cases within 1 %,
    // against 170 with ζ taken as 0).
    if b.damping.is_none()
        && estimator.method == Method::Oe
        && estimator.hypotheses * estimator.damping_hypotheses <= MAX_HYPOTHESES * 4
    {
        damping = Damping::Estimate {
            range: DEFAULT_DAMPING_RANGE,
        };
    }
    let default_cutoff = estimator
        .payload_range
        .map(|[lo, _]| default_cutoff(ei, g.length, mass, lo, period));
    let filter = filter_section(&ck, raw.filter.as_ref(), period, default_cutoff)?;
    let sensors = sensors_section(&ck, raw.sensors.as_ref(), estimator.method)?;
    let mut settings = settings(
        &raw,
        &estimator,
        &filter,
        &damping,
        controller.is_some(),
        mass,
        stiffness,
        period,
    );
    if estimator.method == Method::Oe {
        settings.push(Setting::new(
            "sensors.gauge_offset",
            sensors.gauge_offset.as_str().into(),
            raw.sensors
                .as_ref()
                .is_some_and(|s| s.gauge_offset.is_some()),
            "default: estimated with the payload (method oe)",
        ));
    }
    if let (Some(c), Some(rc)) = (&controller, &raw.controller) {
        settings.push(Setting::new(
            "controller.structure",
            c.structure.as_str().into(),
            rc.structure.is_some(),
            "from the arm: modal where beam.mass is given and the table has at most 8 rows, else observer",
        ));
    }
    let model = Model {
        settings,
        sensors,
        name,
        description: raw.description,
        file: file.to_string(),
        beam: Beam {
            length: g.length,
            youngs_modulus: g.youngs,
            second_moment: g.second_moment,
            ei,
            stiffness,
            masses: g.masses,
            mass,
            damping,
        },
        period,
        filter,
        estimator,
        controller,
    };
    model.check_order(model.estimator.form)?;
    Ok(model)
}

/// Every identification setting and where it came from ([`Model::settings`]).
#[allow(clippy::too_many_arguments)]
fn settings(
    raw: &RawFile,
    e: &Estimator,
    f: &Filter,
    damping: &Damping,
    has_controller: bool,
    beam_mass: f64,
    stiffness: f64,
    period: f64,
) -> Vec<Setting> {
    let re = raw.estimator.as_ref();
    let given = |k: fn(&RawEstimator) -> bool| re.is_some_and(k);
    let oe = e.method == Method::Oe;
    let mut v = vec![
        Setting::new(
            "estimator.method",
            e.method.as_str().to_string(),
            given(|r| r.method.is_some()),
            "from the arm: output error where a payload range is known, else iv",
        ),
        Setting::new(
            "estimator.payload_range",
            e.payload_range
                .map_or("none".into(), |[lo, hi]| format!("[{lo:e}, {hi:e}] kg")),
            given(|r| r.payload_range.is_some()),
            if has_controller {
                "from the arm: [lightest/2, 2·heaviest] of [controller].payloads"
            } else if beam_mass > 0.0 {
                "from the arm: [m_b/2, 50 m_b]"
            } else {
                "none: no controller payloads, no beam mass"
            },
        ),
    ];
    if oe {
        v.push(Setting::new(
            "estimator.beam_model",
            e.beam_model.as_str().to_string(),
            given(|r| r.beam_model.is_some()),
            "from the arm: distributed where beam.mass is given, else lumped",
        ));
        v.push(Setting::new(
            "estimator.hypotheses",
            format!("{}", e.hypotheses),
            given(|r| r.hypotheses.is_some()),
            "default: 40 for the distributed bank, 20 for the lumped one",
        ));
    }
    let damping_given = raw.beam.damping.is_some();
    match damping {
        Damping::Estimate { range } => {
            v.push(Setting::new(
                "beam.damping",
                format!("estimated over [{}, {}]", range[0], range[1]),
                damping_given,
                "default: no damping in the file and method oe, so estimated with the payload",
            ));
            v.push(Setting::new(
                "estimator.damping_hypotheses",
                format!("{}", e.damping_hypotheses),
                given(|r| r.damping_hypotheses.is_some()),
                "default: 6, evenly spaced over the range",
            ));
        }
        Damping::Known(z) => v.push(Setting::new(
            "beam.damping",
            format!("{z:?}"),
            damping_given,
            "default: 0",
        )),
    }
    let window_given = given(|r| r.window.is_some() || r.window_time.is_some());
    v.push(Setting::new(
        "estimator.window",
        format!(
            "{} samples = {:.4} s",
            e.window,
            e.window as f64 * period
        ),
        window_given,
        if e.payload_range.is_some() {
            "from the arm: a tenth of the loaded first-mode period at the payload range's geometric middle"
        } else {
            "default: 40 samples (no payload range)"
        },
    ));
    let cutoff_given = raw.filter.as_ref().is_some_and(|f| f.cutoff.is_some());
    v.push(Setting::new(
        "filter.cutoff",
        format!("{} rad/s", f.cutoff),
        cutoff_given,
        "from the arm: √10 times the loaded first mode at the payload range's lightest end, at most 0.2π/T",
    ));
    if oe {
        v.push(Setting::new(
            "estimator.bank_forgetting",
            format!(
                "{} (memory T/(1 − λ) = {:.4} s)",
                e.bank_forgetting,
                period / (1.0 - e.bank_forgetting)
            ),
            given(|r| r.bank_forgetting.is_some()),
            if e.payload_range.is_some() {
                "from the arm: a memory of 4 loaded first-mode periods at the payload range's middle"
            } else {
                "default: 0.999"
            },
        ));
        v.push(Setting::new(
            "estimator.observer_time",
            format!("{} s", e.observer_time),
            given(|r| r.observer_time.is_some()),
            format!("default: {DEFAULT_OBSERVER_TIME} s"),
        ));
    } else {
        v.push(Setting::new(
            "estimator.forgetting",
            format!("{}", e.forgetting),
            given(|r| r.forgetting.is_some()),
            "default: 0.99",
        ));
    }
    v.push(Setting::new(
        "estimator.gamma_step_limit",
        format!(
            "{:e} N m (the spike test's floor; its limit follows the innovation's measured spread)",
            e.gamma_step_limit
        ),
        given(|r| r.gamma_step_limit.is_some()),
        format!("from the arm: 0.02 c, c = 3EI/l = {stiffness:e} N m/rad"),
    ));
    v.push(Setting::new(
        "estimator.sigma_limit",
        format!("{:e} kg", e.sigma_limit),
        given(|r| r.sigma_limit.is_some()),
        "default: 1e-3 kg (§4.1)",
    ));
    v.push(Setting::new(
        "estimator.relative_limit",
        format!("{:e}", e.relative_limit),
        given(|r| r.relative_limit.is_some()),
        "default: 1e-3 of the estimate",
    ));
    v.push(Setting::new(
        "estimator.beam_mass_correction",
        format!("{}", e.beam_mass_correction),
        given(|r| r.beam_mass_correction.is_some()),
        "from the arm: m_b/4 for one lumped mass with the beam's mass given, else 0",
    ));
    v
}

/// The model's name: `name`, or the file stem in snake case; a Rust
/// module name either way (the generated code's `runtime::models::<name>`).
fn model_name(ck: &Checker, name: &Option<String>, stem: &str) -> Result<String, ModelError> {
    match name {
        Some(n) => {
            if let Some(p) = module_name_problem(n) {
                return Err(ck.err("name", p));
            }
            Ok(n.clone())
        }
        None => {
            let n = snake_case(stem);
            if let Some(p) = module_name_problem(&n) {
                return Err(ModelError::new(
                    ck.file,
                    Some("name"),
                    format!(
                        "no `name` given and the file stem `{stem}` does not make one ({p}); add name = \"...\""
                    ),
                ));
            }
            Ok(n)
        }
    }
}

/// `[beam]`'s geometry: l, E, I (given, or πr⁴/4 from `radius`) and n.
struct Geometry {
    length: f64,
    youngs: f64,
    second_moment: f64,
    masses: usize,
}

fn beam_geometry(ck: &Checker, b: &RawBeam) -> Result<Geometry, ModelError> {
    let length = ck.positive("beam.length", b.length)?;
    let youngs = ck.positive("beam.youngs_modulus", b.youngs_modulus)?;
    let second_moment = match (b.second_moment, b.radius) {
        (Some(_), Some(_)) => {
            return Err(ck.err(
                "beam.radius",
                "give exactly one of `second_moment` and `radius`, not both",
            ));
        }
        (None, None) => {
            return Err(ModelError::new(
                ck.file,
                Some("beam.second_moment"),
                "missing: give exactly one of `second_moment` (I, m^4) and `radius` (m) in [beam]",
            ));
        }
        (Some(i), None) => ck.positive("beam.second_moment", i)?,
        (None, Some(r)) => {
            let r = ck.positive("beam.radius", r)?;
            std::f64::consts::PI * r.powi(4) / 4.0
        }
    };
    if b.masses < 1 {
        return Err(ck.err(
            "beam.masses",
            format!(
                "must be at least 1 (n = 1 is the massless beam), got {}",
                b.masses
            ),
        ));
    }
    if b.masses as usize > MAX_MASSES {
        return Err(ck.err(
            "beam.masses",
            format!(
                "{} masses is unreasonably large (at most {MAX_MASSES})",
                b.masses
            ),
        ));
    }
    let masses = b.masses as usize;
    Ok(Geometry {
        length,
        youngs,
        second_moment,
        masses,
    })
}

/// `[controller]`: the PD gain table's design inputs (§4.4).
fn controller_section(
    ck: &Checker,
    c: &RawController,
    period: f64,
) -> Result<Controller, ModelError> {
    let alpha = ck.positive(
        "controller.motor_time_constant",
        c.motor_time_constant.unwrap_or(0.02),
    )?;
    let (ts, fastest) = match &c.settling_time {
        None => (1.0, false),
        Some(RawSettlingTime::Seconds(v)) => (ck.positive("controller.settling_time", *v)?, false),
        Some(RawSettlingTime::Word(w)) if w == "fastest" => (17.0 * alpha, true),
        Some(RawSettlingTime::Word(w)) => {
            return Err(ck.err(
                "controller.settling_time",
                format!("must be a time in s or \"fastest\", got \"{w}\""),
            ));
        }
    };
    let nominal = match c.nominal_payload {
        Some(v) => ck.positive("controller.nominal_payload", v)?,
        None => {
            return Err(ModelError::new(
                ck.file,
                Some("controller.nominal_payload"),
                "missing: the [controller] section needs `nominal_payload` (kg)",
            ));
        }
    };
    let payloads = c.payloads.clone().unwrap_or_else(|| vec![nominal]);
    if payloads.is_empty() {
        return Err(ck.err("controller.payloads", "must list at least one payload"));
    }
    for (i, p) in payloads.iter().enumerate() {
        if !p.is_finite() || *p <= 0.0 {
            return Err(ck.err(
                "controller.payloads",
                format!("entry {i} must be a positive payload in kg, got {p}"),
            ));
        }
        if i > 0 && *p <= payloads[i - 1] {
            return Err(ck.err(
                "controller.payloads",
                format!(
                    "must be strictly increasing (entry {i}: {p} after {})",
                    payloads[i - 1]
                ),
            ));
        }
    }
    let tau = c.derivative_filter.unwrap_or(0.01);
    if !tau.is_finite() || tau < 0.0 {
        return Err(ck.err(
            "controller.derivative_filter",
            format!("must be a non-negative time in s, got {tau}"),
        ));
    }
    let tb = ck.positive("controller.bumpless_time", c.bumpless_time.unwrap_or(0.05))?;
    let fault_time = ck.positive("controller.fault_time", c.fault_time.unwrap_or(0.05))?;
    let computation_delay = c.computation_delay.unwrap_or(period);
    if !computation_delay.is_finite() || !(0.0..=period).contains(&computation_delay) {
        return Err(ck.err(
            "controller.computation_delay",
            format!(
                "must be a time in s within [0, sampling.period = {period}], got {computation_delay}"
            ),
        ));
    }
    Ok(Controller {
        computation_delay,
        structure: c.structure.unwrap_or(Structure::Observer),
        fault_time,
        derivative_filter: tau,
        bumpless_time: tb,
        motor_time_constant: alpha,
        settling_time: ts,
        settling_time_fastest: fastest,
        nominal_payload: nominal,
        payloads,
    })
}

/// The most rows a `structure = "modal"` table has: its runtime runs every
/// row's observer on the issued command (exact handover), and keeps room
/// for this many.
pub const MODAL_MAX_ROWS: usize = 8;

/// `[controller] structure` where the file gives none: `modal` (the design
/// on the beam's own two modes) where the file gives the beam's mass and
/// the table fits [`MODAL_MAX_ROWS`], else `observer` (the one-mode design
/// model, all a massless beam has). Measured on the family of arms
/// (`host/src/family.rs`, files as a new user writes them): the modal
/// design verifies most arms' requested specification where the one-mode
/// design verifies almost none (BENCHMARKS §15).
pub fn default_structure(beam_mass: f64, rows: usize) -> Structure {
    if beam_mass > 0.0 && rows <= MODAL_MAX_ROWS {
        Structure::Modal
    } else {
        Structure::Observer
    }
}

/// m_b: `beam.mass`, or `lambda` × the nominal payload; required for n ≥ 2
/// (the lumped masses are the beam's), 0 allowed for the massless beam.
fn beam_mass(
    ck: &Checker,
    b: &RawBeam,
    masses: usize,
    controller: Option<&Controller>,
) -> Result<f64, ModelError> {
    match (b.mass, b.lambda) {
        (Some(_), Some(_)) => {
            Err(ck.err("beam.lambda", "give one of `mass` and `lambda`, not both"))
        }
        (Some(m), None) => {
            let m = ck.finite("beam.mass", m)?;
            if m < 0.0 || (masses >= 2 && m == 0.0) {
                return Err(ck.err(
                    "beam.mass",
                    format!(
                        "must be positive{}, got {m}",
                        if masses >= 2 { " for n >= 2" } else { "" }
                    ),
                ));
            }
            Ok(m)
        }
        (None, Some(l)) => {
            let l = ck.positive("beam.lambda", l)?;
            match controller {
                Some(c) => Ok(l * c.nominal_payload),
                None => Err(ck.err(
                    "beam.lambda",
                    "`lambda` = m_b / nominal payload needs [controller].nominal_payload",
                )),
            }
        }
        (None, None) => {
            if masses >= 2 {
                return Err(ModelError::new(
                    ck.file,
                    Some("beam.mass"),
                    format!(
                        "missing: an n = {masses} beam has mass; give `mass` (m_b, kg) or `lambda` in [beam]"
                    ),
                ));
            }
            Ok(0.0)
        }
    }
}

/// (c, EI): `beam.stiffness` c = 3EI/l if given (then EI = c·l/3), else E·I.
fn stiffness(ck: &Checker, b: &RawBeam, g: &Geometry) -> Result<(f64, f64), ModelError> {
    match b.stiffness {
        Some(c) => {
            let c = ck.positive("beam.stiffness", c)?;
            Ok((c, c * g.length / 3.0))
        }
        None => {
            let ei = g.youngs * g.second_moment;
            if !ei.is_finite() || ei <= 0.0 {
                return Err(ck.err(
                    "beam.youngs_modulus",
                    format!("E·I = {ei} is not a usable bending stiffness"),
                ));
            }
            Ok((3.0 * ei / g.length, ei))
        }
    }
}

/// `[filter]`: the low-pass F of Eq. 34, below the Nyquist frequency.
/// The default `[filter] cutoff` ω_f, rad/s: the paper's rule (§3.3), half
/// a decade above the highest loaded first-mode frequency of the payload
/// range, ω₁ at its lightest payload `lo` (Rayleigh: the tip mass plus
/// 33/140 of the beam's), and at most a fifth of the Nyquist frequency
/// (the filter's poles stay well resolved at T).
pub fn default_cutoff(ei: f64, length: f64, beam_mass: f64, lo: f64, period: f64) -> f64 {
    let w1 = (3.0 * ei / (length.powi(3) * (lo + 33.0 / 140.0 * beam_mass))).sqrt();
    (10f64.sqrt() * w1).min(0.2 * std::f64::consts::PI / period)
}

fn filter_section(
    ck: &Checker,
    f: Option<&RawFilter>,
    period: f64,
    default_cutoff: Option<f64>,
) -> Result<Filter, ModelError> {
    let cutoff = match (f.and_then(|f| f.cutoff), default_cutoff) {
        (Some(w), _) => w,
        (None, Some(w)) => w,
        (None, None) => {
            return Err(ck.err(
                "filter.cutoff",
                "missing: give ω_f (rad/s), or the beam's mass (`beam.mass`) or `[controller].payloads` so that it can be derived from the payload range",
            ));
        }
    };
    let cutoff = ck.positive("filter.cutoff", cutoff)?;
    let nyquist = std::f64::consts::PI / period;
    if cutoff >= nyquist {
        return Err(ck.err(
            "filter.cutoff",
            format!(
                "{cutoff} rad/s is at or above the Nyquist frequency pi/T = {nyquist:.6} rad/s of period {period} s"
            ),
        ));
    }
    let order = match f.and_then(|f| f.order) {
        None => None,
        Some(o) => {
            if o < 1 {
                return Err(ck.err("filter.order", format!("must be at least 1, got {o}")));
            }
            let max = 2 * MAX_MASSES + 8;
            if o as usize > max {
                return Err(ck.err(
                    "filter.order",
                    format!("{o} is unreasonably large (at most {max})"),
                ));
            }
            Some(o as usize)
        }
    };
    let extra_cutoff = match f.and_then(|f| f.extra_cutoff) {
        None => None,
        Some(w) => {
            let w = ck.positive("filter.extra_cutoff", w)?;
            if w >= nyquist {
                return Err(ck.err(
                    "filter.extra_cutoff",
                    format!(
                        "{w} rad/s is at or above the Nyquist frequency pi/T = {nyquist:.6} rad/s"
                    ),
                ));
            }
            Some(w)
        }
    };
    Ok(Filter {
        cutoff,
        order,
        discretization: f
            .and_then(|f| f.discretization)
            .unwrap_or(Discretization::DEFAULT),
        extra_cutoff,
    })
}

/// What `[estimator]`'s defaults and checks depend on in the rest of the file.
struct Arm<'a> {
    /// l, m.
    length: f64,
    masses: usize,
    mass: f64,
    stiffness: f64,
    controller: Option<&'a Controller>,
    damping: &'a Damping,
    /// T, s.
    period: f64,
}

/// `[estimator]`: the estimate of Eq. 5 and its stopping rule (§3.3), and
/// the output-error bank's hypotheses, with their defaults from the arm.
fn estimator_section(
    ck: &Checker,
    e: Option<&RawEstimator>,
    arm: &Arm,
) -> Result<Estimator, ModelError> {
    let window_time = match e.and_then(|e| e.window_time) {
        None => None,
        Some(w) => {
            if e.and_then(|e| e.window).is_some() {
                return Err(ck.err(
                    "estimator.window_time",
                    "give the stopping rule's window once: `window` (samples) or `window_time` (s), not both",
                ));
            }
            let w = ck.positive("estimator.window_time", w)?;
            Some((w / arm.period).round().max(1.0) as i64)
        }
    };
    let window = e.and_then(|e| e.window).or(window_time);
    if let Some(window) = window {
        let key = if window_time.is_some() {
            "estimator.window_time"
        } else {
            "estimator.window"
        };
        if window < 1 {
            return Err(ck.err(key, format!("must be at least 1 sample, got {window}")));
        }
        if window as usize > MAX_WINDOW {
            return Err(ck.err(
                key,
                format!("{window} samples is unreasonably large (at most {MAX_WINDOW})"),
            ));
        }
    }
    let sigma_limit = ck.positive(
        "estimator.sigma_limit",
        e.and_then(|e| e.sigma_limit).unwrap_or(1.0e-3),
    )?;
    let initial = ck.finite(
        "estimator.initial",
        e.and_then(|e| e.initial).unwrap_or(-2.0),
    )?;
    // The default correction: where the estimator's model has no beam mass
    // of its own (one lumped mass, the massless beam of §3.1) and the file
    // gives m_b, the part of the beam the estimate counts as payload.
    // Measured on the distributed beam (README, "Identification on a real
    // arm"): the
    // single-mass output-error fit reads m + 0.234…0.253 m_b over 1 s of
    // the §4.1 ramp (Rayleigh's static-shape value is 33/140 = 0.236), and
    // m + 0.25…0.34 m_b at the stopping rule; the paper's m_b/4 (§4.2.1)
    // lies in both ranges. Models that carry the beam's mass (n ≥ 2, or
    // `beam_model = "distributed"`) need none.
    // The bank's beam: the file's, or the distributed beam wherever the
    // file gives the beam's mass. Measured on the family of arms (files
    // with the beam and the period only, distributed:5 with ζ ∈ {0, 0.01,
    // 0.03}, noise at 1.5 % of the peak Γc, encoder steps): the lumped
    // n-mass bank reads +2 … +15 % (a coarser model of the same beam, the
    // more so the heavier the beam is against the payload); the distributed
    // bank puts 170 of 300 cases within 1 %, against 13.
    let beam_model = e.and_then(|e| e.beam_model).unwrap_or(if arm.mass > 0.0 {
        BeamModel::Distributed
    } else {
        BeamModel::Lumped
    });
    let default_correction = if arm.masses == 1 && arm.mass > 0.0 && beam_model == BeamModel::Lumped
    {
        DEFAULT_BEAM_MASS_CORRECTION
    } else {
        0.0
    };
    let correction = ck.finite(
        "estimator.beam_mass_correction",
        e.and_then(|e| e.beam_mass_correction)
            .unwrap_or(default_correction),
    )?;
    if !(0.0..=1.0).contains(&correction) {
        return Err(ck.err(
            "estimator.beam_mass_correction",
            format!("is a fraction of m_b and must lie in [0, 1], got {correction}"),
        ));
    }
    let forgetting = e.and_then(|e| e.forgetting).unwrap_or(0.99);
    if !forgetting.is_finite() || forgetting <= 0.0 || forgetting > 1.0 {
        return Err(ck.err(
            "estimator.forgetting",
            format!("must lie in (0, 1], got {forgetting}"),
        ));
    }
    let min_excitation = ck.finite(
        "estimator.min_excitation",
        e.and_then(|e| e.min_excitation).unwrap_or(0.0),
    )?;
    if min_excitation < 0.0 {
        return Err(ck.err(
            "estimator.min_excitation",
            format!("must not be negative, got {min_excitation}"),
        ));
    }
    let relative_limit = ck.finite(
        "estimator.relative_limit",
        e.and_then(|e| e.relative_limit).unwrap_or(1.0e-3),
    )?;
    if !(0.0..1.0).contains(&relative_limit) {
        return Err(ck.err(
            "estimator.relative_limit",
            format!("must lie in [0, 1), got {relative_limit}"),
        ));
    }
    let min_correlation = ck.finite(
        "estimator.min_correlation",
        e.and_then(|e| e.min_correlation).unwrap_or(0.9),
    )?;
    if !(0.0..=1.0).contains(&min_correlation) {
        return Err(ck.err(
            "estimator.min_correlation",
            format!("is a squared correlation and must lie in [0, 1], got {min_correlation}"),
        ));
    }
    let gamma_step_limit = match e.and_then(|e| e.gamma_step_limit) {
        Some(v) => {
            let v = ck.finite("estimator.gamma_step_limit", v)?;
            if v < 0.0 {
                return Err(ck.err(
                    "estimator.gamma_step_limit",
                    format!("must not be negative, got {v}"),
                ));
            }
            v
        }
        None => 0.02 * arm.stiffness,
    };
    // The distributed bank's cost carries the higher modes' ringing, whose
    // phase moves faster with m than the first mode's: 20 hypotheses left
    // −0.06 % at 21 g between them (noise-free, 1 s of the §4.1 ramp), 40
    // leave 0.002 %.
    let default_hypotheses = match beam_model {
        BeamModel::Lumped => 20,
        BeamModel::Distributed => 40,
    };
    let hypotheses = e.and_then(|e| e.hypotheses).unwrap_or(default_hypotheses);
    if !(3..=MAX_HYPOTHESES as i64).contains(&hypotheses) {
        return Err(ck.err(
            "estimator.hypotheses",
            format!("must lie in 3..={MAX_HYPOTHESES}, got {hypotheses}"),
        ));
    }
    let payload_range = match e.and_then(|e| e.payload_range.clone()) {
        Some(v) => {
            if v.len() != 2 || !v.iter().all(|x| x.is_finite() && *x > 0.0) || v[0] >= v[1] {
                return Err(ck.err(
                    "estimator.payload_range",
                    format!("must be [lo, hi] in kg with 0 < lo < hi, got {v:?}"),
                ));
            }
            Some([v[0], v[1]])
        }
        None => match (arm.controller, arm.mass) {
            (Some(c), _) => Some([0.5 * c.payloads[0], 2.0 * c.payloads[c.payloads.len() - 1]]),
            (None, mb) if mb > 0.0 => Some([0.5 * mb, 50.0 * mb]),
            _ => None,
        },
    };
    // The default: output error where a payload range is known (at the
    // Cramér–Rao bound, BENCHMARKS.md and table 8+), else instrumental
    // variables.
    // Without `window` or `window_time`: a tenth of the loaded first
    // mode's period at the middle (geometric) of the payload range, so that
    // the window spans the same part of the arm's motion on a fast arm and
    // on a slow one (40 samples without a range). Measured on the family of
    // arms (distributed bank, ζ estimated, the spike test off): 40 samples
    // stopped the rule at 0.35–0.5 periods on the slow, finely sampled
    // arms, 1–5 % off; a tenth of a period put 300 of 300 cases within 1 %.
    let window = window.unwrap_or_else(|| {
        payload_range.map_or(40, |[lo, hi]| {
            let m = (lo * hi).sqrt();
            let w1 =
                (arm.stiffness / (arm.length * arm.length * (m + 33.0 / 140.0 * arm.mass))).sqrt();
            (0.1 * std::f64::consts::TAU / w1 / arm.period)
                .round()
                .clamp(1.0, MAX_WINDOW as f64) as i64
        })
    });
    let method = e
        .and_then(|e| e.method)
        .unwrap_or(if payload_range.is_some() {
            Method::Oe
        } else {
            Method::Iv
        });
    if method == Method::Oe && payload_range.is_none() {
        return Err(ck.err(
            "estimator.payload_range",
            "missing: method = \"oe\" needs the payload range [lo, hi] (kg) of its hypotheses (or [controller].payloads, or beam.mass)",
        ));
    }
    if beam_model == BeamModel::Distributed && arm.mass <= 0.0 {
        return Err(ck.err(
            "estimator.beam_model",
            "\"distributed\" builds the bank on the beam's own mass: give `beam.mass` (or `beam.lambda`)",
        ));
    }
    let modes = match e.and_then(|e| e.modes) {
        None => None,
        Some(k) => {
            let max = match beam_model {
                BeamModel::Lumped => arm.masses.min(MAX_BANK_MODES),
                BeamModel::Distributed => MAX_BANK_MODES,
            };
            if k < 1 || k as usize > max {
                return Err(ck.err(
                    "estimator.modes",
                    format!(
                        "must lie in 1..={max} (the {} beam{}), got {k}",
                        beam_model.as_str(),
                        if beam_model == BeamModel::Lumped {
                            format!(" of {} masses has {} modes", arm.masses, arm.masses)
                        } else {
                            String::new()
                        }
                    ),
                ));
            }
            Some(k as usize)
        }
    };
    let damping_hypotheses = e.and_then(|e| e.damping_hypotheses).unwrap_or(6);
    if !(2..=MAX_DAMPING_HYPOTHESES as i64).contains(&damping_hypotheses) {
        return Err(ck.err(
            "estimator.damping_hypotheses",
            format!("must lie in 2..={MAX_DAMPING_HYPOTHESES}, got {damping_hypotheses}"),
        ));
    }
    if matches!(arm.damping, Damping::Estimate { .. }) && payload_range.is_none() {
        return Err(ck.err(
            "beam.damping",
            "\"estimate\" identifies ζ with the output-error bank, which needs `estimator.payload_range` (or [controller].payloads, or beam.mass)",
        ));
    }
    if matches!(arm.damping, Damping::Estimate { .. })
        && (hypotheses as usize) * (damping_hypotheses as usize) > MAX_HYPOTHESES * 4
    {
        return Err(ck.err(
            "estimator.damping_hypotheses",
            format!(
                "{hypotheses} payload × {damping_hypotheses} damping hypotheses is unreasonably large (at most {} in all)",
                MAX_HYPOTHESES * 4
            ),
        ));
    }
    // Its own key: writing lsq/iv's documented default `forgetting = 0.99`
    // must not move the bank's. Without it, a memory T/(1 − λ) ≈ τ of
    // BANK_MEMORY_PERIODS loaded first-mode periods at the middle of the
    // payload range (the window's reference mode), λ = e^(−T/τ): the same
    // share of the arm's motion on a fast arm and a slow one (0.999 without
    // a range).
    let bank_forgetting = e.and_then(|e| e.bank_forgetting).unwrap_or_else(|| {
        payload_range.map_or(0.999, |[lo, hi]| {
            let m = (lo * hi).sqrt();
            let w1 =
                (arm.stiffness / (arm.length * arm.length * (m + 33.0 / 140.0 * arm.mass))).sqrt();
            let tau = BANK_MEMORY_PERIODS * std::f64::consts::TAU / w1;
            (-arm.period / tau).exp()
        })
    });
    if !bank_forgetting.is_finite() || bank_forgetting <= 0.0 || bank_forgetting > 1.0 {
        return Err(ck.err(
            "estimator.bank_forgetting",
            format!("must lie in (0, 1], got {bank_forgetting}"),
        ));
    }
    let period = arm.period;
    let change_detection = e.and_then(|e| e.change_detection).unwrap_or(false);
    let change_threshold = ck.positive(
        "estimator.change_threshold",
        e.and_then(|e| e.change_threshold)
            .unwrap_or(DEFAULT_CHANGE_THRESHOLD),
    )?;
    let change_window = ck.positive(
        "estimator.change_window",
        e.and_then(|e| e.change_window)
            .unwrap_or(DEFAULT_CHANGE_WINDOW),
    )?;
    if change_window < 2.0 * period || change_window > 1e4 * period {
        return Err(ck.err(
            "estimator.change_window",
            format!(
                "{change_window} s is outside 2 … 10000 sampling periods ({} … {} s)",
                2.0 * period,
                1e4 * period
            ),
        ));
    }
    let observer_time = e
        .and_then(|e| e.observer_time)
        .unwrap_or(DEFAULT_OBSERVER_TIME);
    if !observer_time.is_finite()
        || observer_time < 0.0
        || (observer_time > 0.0 && !(2.0 * period..=1e4 * period).contains(&observer_time))
    {
        return Err(ck.err(
            "estimator.observer_time",
            format!(
                "{observer_time} s: must be 0 (off) or within 2 … 10000 sampling periods ({} … {} s)",
                2.0 * period,
                1e4 * period
            ),
        ));
    }
    let change_min = e.and_then(|e| e.change_min).unwrap_or(DEFAULT_CHANGE_MIN);
    if !change_min.is_finite() || !(0.0..1.0).contains(&change_min) {
        return Err(ck.err(
            "estimator.change_min",
            format!("must lie in [0, 1) (a fraction of the payload), got {change_min}"),
        ));
    }
    Ok(Estimator {
        change_detection,
        change_threshold,
        change_window,
        change_min,
        observer_time,
        beam_model,
        modes,
        damping_hypotheses: damping_hypotheses as usize,
        bank_forgetting,
        hypotheses: hypotheses as usize,
        payload_range,
        gamma_step_limit,
        relative_limit,
        window: window as usize,
        sigma_limit,
        initial,
        beam_mass_correction: correction,
        form: e.and_then(|e| e.form).unwrap_or(Form::Stable),
        method,
        forgetting,
        min_excitation,
        min_correlation,
    })
}

/// `[sensors]`: the strain gauges' calibration k (they read k·Γc) and
/// their offset.
fn sensors_section(
    ck: &Checker,
    sensors: Option<&RawSensors>,
    method: Method,
) -> Result<Sensors, ModelError> {
    let gauge_gain = ck.positive(
        "sensors.gauge_gain",
        sensors.and_then(|s| s.gauge_gain).unwrap_or(1.0),
    )?;
    if !(0.1..=10.0).contains(&gauge_gain) {
        return Err(ck.err(
            "sensors.gauge_gain",
            format!("{gauge_gain} is not a plausible gauge calibration (expected 0.1 … 10; the gauges read k·Γc)"),
        ));
    }
    let gauge_offset = match sensors.and_then(|s| s.gauge_offset.as_deref()) {
        None if method == Method::Oe => GaugeOffset::Estimate,
        None => GaugeOffset::None,
        Some("none") => GaugeOffset::None,
        Some("estimate") if method == Method::Oe => GaugeOffset::Estimate,
        Some("estimate") => {
            return Err(ck.err(
                "sensors.gauge_offset",
                format!(
                    "\"estimate\" needs estimator.method = \"oe\" (the output-error bank estimates the offset with the payload), the method is \"{}\"",
                    method.as_str()
                ),
            ));
        }
        Some(other) => {
            return Err(ck.err(
                "sensors.gauge_offset",
                format!("\"{other}\" is not \"none\" or \"estimate\""),
            ));
        }
    };
    Ok(Sensors {
        gauge_gain,
        gauge_offset,
    })
}

/// The output-error bank's default memory, in loaded first-mode periods at
/// the middle of the payload range (`estimator.bank_forgetting`).
pub const BANK_MEMORY_PERIODS: f64 = 4.0;

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[beam]
length = 0.7
youngs_modulus = 123.0e9
radius = 1.4e-3
masses = 2
mass = 0.0069
[sampling]
period = 0.002
[filter]
cutoff = 10.0
"#;

    fn parse(text: &str) -> Result<Model, ModelError> {
        Model::from_str_named(text, "m.toml", "lab-arm")
    }

    /// Without `[controller] structure`, a beam with mass gets the modal
    /// design and a massless beam (or a table past the modal structure's
    /// rows) the one-mode observer; the file's own choice wins, and the
    /// setting's provenance says which it was.
    #[test]
    fn the_structure_defaults_to_modal_where_the_beam_has_mass() {
        let ctl = |extra: &str, payloads: &str| {
            format!(
                "{GOOD}[controller]\n{extra}motor_time_constant = 0.02\nsettling_time = 1.0\n\
                 nominal_payload = 0.06\npayloads = [{payloads}]\n"
            )
        };
        let structure = |text: &str| {
            let m = parse(text).unwrap();
            let s = m
                .settings
                .iter()
                .find(|s| s.key == "controller.structure")
                .expect("provenance")
                .clone();
            (m.controller.unwrap().structure, s.source)
        };
        let (st, source) = structure(&ctl("", "0.02, 0.06, 0.1"));
        assert_eq!(st, Structure::Modal);
        assert!(source.starts_with("from the arm"), "{source}");
        let (st, source) = structure(&ctl("structure = \"observer\"\n", "0.02, 0.06, 0.1"));
        assert_eq!((st, source.as_str()), (Structure::Observer, "file"));
        let nine = (1..=9)
            .map(|k| format!("{:.2}", 0.01 * k as f64))
            .collect::<Vec<_>>();
        let (st, _) = structure(&ctl("", &nine.join(", ")));
        assert_eq!(st, Structure::Observer, "nine rows");
        let massless = ctl("", "0.02, 0.06, 0.1")
            .replace("masses = 2", "masses = 1")
            .replace("mass = 0.0069", "mass = 0.0");
        let (st, _) = structure(&massless);
        assert_eq!(st, Structure::Observer, "massless beam");
    }

    /// A file with the beam and the sampling period only: the cut-off
    /// comes from the payload range (the beam's mass gives it), by the
    /// paper's rule; without a mass or payloads nothing gives it, and the
    /// error names the key.
    #[test]
    fn the_filter_section_is_optional_where_the_arm_gives_the_cutoff() {
        let short = "[beam]\nlength = 0.7\nyoungs_modulus = 123.0e9\nradius = 1.4e-3\nmasses = 2\nmass = 0.0069\n[sampling]\nperiod = 0.002\n";
        let m = parse(short).unwrap();
        let [lo, _] = m.estimator.payload_range.unwrap();
        assert_eq!(lo, 0.5 * 0.0069);
        let w1 = (3.0 * m.beam.ei / (0.7f64.powi(3) * (lo + 33.0 / 140.0 * 0.0069))).sqrt();
        assert!((m.filter.cutoff - 10f64.sqrt() * w1).abs() < 1e-9 * w1);
        // Capped at a fifth of the Nyquist frequency on a slow sampling.
        let slow = short.replace("period = 0.002", "period = 0.05");
        let m = parse(&slow).unwrap();
        assert_eq!(m.filter.cutoff, 0.2 * std::f64::consts::PI / 0.05);
        let massless = short
            .replace("masses = 2", "masses = 1")
            .replace("mass = 0.0069\n", "");
        let e = parse(&massless).unwrap_err().to_string();
        assert!(e.contains("filter.cutoff") && e.contains("missing"), "{e}");
    }

    /// The stopping rule's window on the arm's time scale: a tenth of the
    /// loaded first mode's period at the payload range's middle unless the
    /// file gives it, in samples or in seconds (not both).
    #[test]
    fn the_window_is_on_the_arms_time_scale() {
        let m = parse(GOOD).unwrap();
        let [lo, hi] = m.estimator.payload_range.unwrap();
        let mid = (lo * hi).sqrt();
        let w1 = (m.beam.stiffness / (0.49 * (mid + 33.0 / 140.0 * 0.0069))).sqrt();
        let want = (0.1 * std::f64::consts::TAU / w1 / 0.002).round() as usize;
        assert_eq!(m.estimator.window, want);
        let slow = GOOD.replace("length = 0.7", "length = 1.4");
        assert!(parse(&slow).unwrap().estimator.window > 2 * want);
        let timed = format!("{GOOD}[estimator]\nwindow_time = 0.1\n");
        assert_eq!(parse(&timed).unwrap().estimator.window, 50);
        let counted = format!("{GOOD}[estimator]\nwindow = 40\n");
        assert_eq!(parse(&counted).unwrap().estimator.window, 40);
        let both = format!("{GOOD}[estimator]\nwindow = 40\nwindow_time = 0.1\n");
        let e = parse(&both).unwrap_err().to_string();
        assert!(
            e.contains("estimator.window_time") && e.contains("not both"),
            "{e}"
        );
        let zero = format!("{GOOD}[estimator]\nwindow_time = 0.0\n");
        assert!(
            parse(&zero)
                .unwrap_err()
                .to_string()
                .contains("estimator.window_time")
        );
    }

    /// Defaults where the file gives the beam's mass and no damping: the
    /// distributed beam's bank, ζ identified over DEFAULT_DAMPING_RANGE;
    /// the file's own choices win.
    #[test]
    fn a_file_with_the_beams_mass_gets_the_distributed_bank_and_damping_estimated() {
        let m = parse(GOOD).unwrap();
        assert_eq!(m.estimator.beam_model, BeamModel::Distributed);
        assert_eq!(
            m.beam.damping,
            Damping::Estimate {
                range: DEFAULT_DAMPING_RANGE
            }
        );
        let own = GOOD.replace("mass = 0.0069", "mass = 0.0069\ndamping = 0.0");
        let own = format!("{own}[estimator]\nbeam_model = \"lumped\"\n");
        let m = parse(&own).unwrap();
        assert_eq!(m.estimator.beam_model, BeamModel::Lumped);
        assert_eq!(m.beam.damping, Damping::Known(vec![0.0]));
        // Without the bank (instrumental variables) there is nothing to
        // identify ζ with: it stays 0.
        let iv = format!("{GOOD}[estimator]\nmethod = \"iv\"\n");
        assert_eq!(parse(&iv).unwrap().beam.damping, Damping::Known(vec![0.0]));
    }

    #[test]
    fn good_file_and_default_name() {
        let m = parse(GOOD).unwrap();
        assert_eq!(m.name, "lab_arm");
        assert!((m.beam.second_moment - 3.0172e-12).abs() < 1e-15);
        assert_eq!(m.filter_order(Form::Stable), 4);
    }

    #[test]
    fn snake_case_stems() {
        assert_eq!(snake_case("TwoMass"), "two_mass");
        assert_eq!(snake_case("lab-arm v2"), "lab_arm_v2");
        assert!(module_name_problem("2arm").is_some());
        assert!(module_name_problem("fn").is_some());
        assert!(module_name_problem("arm_2").is_none());
    }

    fn expect_err(text: &str, key: Option<&str>, fragment: &str) -> ModelError {
        let e = parse(text).expect_err("must be refused");
        let msg = e.to_string();
        assert!(msg.starts_with("m.toml"), "{msg}");
        assert!(msg.contains(fragment), "`{msg}` lacks `{fragment}`");
        if let Some(k) = key {
            assert!(msg.contains(k), "`{msg}` lacks key `{k}`");
        }
        e
    }

    /// The bank's forgetting has its own key: lsq/iv's `forgetting` does not
    /// move it.
    #[test]
    fn bank_forgetting_is_its_own_key() {
        let est = |l: &str| GOOD.replace("[sampling]", &format!("[estimator]\n{l}\n[sampling]"));
        // Without the key, the bank's memory is the arm's: 4 loaded
        // first-mode periods at the payload range's middle.
        let plain = parse(GOOD).unwrap();
        let [lo, hi] = plain.estimator.payload_range.unwrap();
        let mid = (lo * hi).sqrt();
        let w1 = (3.0 * plain.beam.ei
            / (plain.beam.length.powi(3) * (mid + 33.0 / 140.0 * plain.beam.mass)))
            .sqrt();
        let memory = plain.period / (1.0 - plain.estimator.bank_forgetting);
        let periods = memory * w1 / std::f64::consts::TAU;
        assert!(
            (periods - BANK_MEMORY_PERIODS).abs() < 1e-3 * BANK_MEMORY_PERIODS,
            "{periods}"
        );
        let m = parse(&est("forgetting = 0.99")).unwrap();
        assert_eq!(
            (m.estimator.forgetting, m.estimator.bank_forgetting),
            (0.99, plain.estimator.bank_forgetting)
        );
        let m = parse(&est("bank_forgetting = 0.995")).unwrap();
        assert_eq!(
            (m.estimator.forgetting, m.estimator.bank_forgetting),
            (0.99, 0.995)
        );
        expect_err(
            &est("bank_forgetting = 1.5"),
            Some("estimator.bank_forgetting"),
            "(0, 1]",
        );
    }

    /// `[controller] computation_delay`: one period by default (the output
    /// written at the next interrupt), anything in [0, T].
    #[test]
    fn computation_delay_key() {
        let ctl = |l: &str| format!("{GOOD}[controller]\nnominal_payload = 0.06\n{l}\n");
        let delay = |text: &str| parse(text).unwrap().controller.unwrap().computation_delay;
        assert_eq!(delay(&ctl("")), 0.002);
        assert_eq!(delay(&ctl("computation_delay = 0.0")), 0.0);
        assert_eq!(delay(&ctl("computation_delay = 5e-4")), 5e-4);
        for bad in ["-1e-4", "0.0021", "nan"] {
            expect_err(
                &ctl(&format!("computation_delay = {bad}")),
                Some("controller.computation_delay"),
                "[0, sampling.period = 0.002]",
            );
        }
    }

    /// `[controller] settling_time`: seconds (an integer too), or
    /// `"fastest"` (flagged, 17 α until the design resolves it); any other
    /// word is refused naming the key.
    #[test]
    fn settling_time_key() {
        let ctl = |l: &str| format!("{GOOD}[controller]\nnominal_payload = 0.06\n{l}\n");
        let c = |text: &str| parse(text).unwrap().controller.unwrap();
        assert_eq!(c(&ctl("")).settling_time, 1.0);
        assert_eq!(c(&ctl("settling_time = 2")).settling_time, 2.0);
        assert!(!c(&ctl("settling_time = 1.5")).settling_time_fastest);
        let f = c(&ctl("settling_time = \"fastest\""));
        assert!(f.settling_time_fastest);
        assert_eq!(f.settling_time, 17.0 * f.motor_time_constant);
        expect_err(
            &ctl("settling_time = \"quick\""),
            Some("controller.settling_time"),
            "must be a time in s or \"fastest\", got \"quick\"",
        );
        expect_err(
            &ctl("settling_time = -1.0"),
            Some("controller.settling_time"),
            "must be positive, got -1",
        );
    }

    /// `[estimator] observer_time`: 0.1 s by default, 0 switches the
    /// observer off, anything else must span 2 … 10000 periods.
    #[test]
    fn observer_time_key() {
        let est = |l: &str| GOOD.replace("[sampling]", &format!("[estimator]\n{l}\n[sampling]"));
        assert_eq!(
            parse(GOOD).unwrap().estimator.observer_time,
            DEFAULT_OBSERVER_TIME
        );
        assert_eq!(
            parse(&est("observer_time = 0"))
                .unwrap()
                .estimator
                .observer_time,
            0.0
        );
        assert_eq!(
            parse(&est("observer_time = 0.25"))
                .unwrap()
                .estimator
                .observer_time,
            0.25
        );
        for bad in ["-0.1", "1e-9", "1e9", "nan"] {
            expect_err(
                &est(&format!("observer_time = {bad}")),
                Some("estimator.observer_time"),
                "sampling periods",
            );
        }
    }

    /// A TOML syntax error shows its line with a caret under the column,
    /// after the file:line:column message.
    #[test]
    fn syntax_errors_show_the_line() {
        let e = parse("[beam\nlength = 0.7\n").unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("m.toml:1:6: "), "{msg}");
        assert!(msg.ends_with("\n  |\n1 | [beam\n  |      ^"), "{msg}");
        // Content errors keep their one line.
        let e = parse(&GOOD.replace("length = 0.7", "length = -0.7")).unwrap_err();
        assert!(!e.to_string().contains('\n'), "{e}");
    }

    /// `[sensors] gauge_offset`: "estimate" by default with oe, "none"
    /// otherwise; "estimate" with oe only, anything else refused with the
    /// key.
    #[test]
    fn gauge_offset_key() {
        let with = |sensors: &str, est: &str| {
            format!(
                "{}\n[sensors]\n{sensors}\n",
                GOOD.replace("[sampling]", &format!("[estimator]\n{est}\n[sampling]"))
            )
        };
        let m = parse(&with("", "method = \"oe\"\npayload_range = [0.01, 0.4]")).unwrap();
        assert_eq!(m.sensors.gauge_offset, GaugeOffset::Estimate);
        assert!(m.settings.iter().any(|s| s.key == "sensors.gauge_offset"
            && s.value == "estimate"
            && s.source.starts_with("default")));
        let m = parse(&with("", "method = \"iv\"")).unwrap();
        assert_eq!(m.sensors.gauge_offset, GaugeOffset::None);
        let m = parse(&with(
            "gauge_offset = \"none\"",
            "method = \"oe\"\npayload_range = [0.01, 0.4]",
        ))
        .unwrap();
        assert_eq!(m.sensors.gauge_offset, GaugeOffset::None);
        let m = parse(&with(
            "gauge_offset = \"estimate\"",
            "method = \"oe\"\npayload_range = [0.01, 0.4]",
        ))
        .unwrap();
        assert_eq!(m.sensors.gauge_offset, GaugeOffset::Estimate);
        let e = parse(&with("gauge_offset = \"estimate\"", "method = \"iv\"")).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("m.toml") && msg.contains("sensors.gauge_offset") && msg.contains("oe"),
            "{msg}"
        );
        let e = parse(&with(
            "gauge_offset = \"tare\"",
            "method = \"oe\"\npayload_range = [0.01, 0.4]",
        ))
        .unwrap_err();
        assert!(
            e.to_string().contains("sensors.gauge_offset") && e.to_string().contains("tare"),
            "{e}"
        );
    }

    /// `[beam] damping`, `damping_range` and the bank's beam keys.
    #[test]
    fn damping_and_beam_model_keys() {
        let with = |beam: &str, est: &str| {
            GOOD.replace("mass = 0.0069", &format!("mass = 0.0069\n{beam}"))
                .replace("[sampling]", &format!("[estimator]\n{est}\n[sampling]"))
        };
        let m = parse(&with("damping = 0.01", "")).unwrap();
        assert_eq!(m.beam.damping, Damping::Known(vec![0.01]));
        // The beam's mass is given: the distributed bank by default.
        assert_eq!(
            (m.estimator.beam_model, m.estimator.hypotheses),
            (BeamModel::Distributed, 40)
        );
        let m = parse(&with("damping = 0.01", "beam_model = \"lumped\"")).unwrap();
        assert_eq!(
            (m.estimator.beam_model, m.estimator.hypotheses),
            (BeamModel::Lumped, 20)
        );
        let m = parse(&with(
            "damping = [0.01, 0.02]",
            "beam_model = \"distributed\"\nmodes = 3",
        ))
        .unwrap();
        assert_eq!(
            (m.beam.damping.zeta(0), m.beam.damping.zeta(5)),
            (0.01, 0.02)
        );
        assert_eq!((m.estimator.modes, m.estimator.hypotheses), (Some(3), 40));
        let m = parse(&with(
            "damping = \"estimate\"\ndamping_range = [0.0, 0.05]",
            "",
        ))
        .unwrap();
        assert_eq!(m.beam.damping, Damping::Estimate { range: [0.0, 0.05] });
        assert_eq!(m.estimator.damping_hypotheses, 6);
        // n = 2 models its beam: no default correction; n = 1 with m_b and
        // the lumped bank: m_b/4; the distributed bank (the default with
        // m_b) models the beam's mass.
        assert_eq!(m.estimator.beam_mass_correction, 0.0);
        let one = GOOD.replace("masses = 2", "masses = 1");
        assert_eq!(parse(&one).unwrap().estimator.beam_mass_correction, 0.0);
        let one_lumped = one.replace(
            "[sampling]",
            "[estimator]\nbeam_model = \"lumped\"\n[sampling]",
        );
        assert_eq!(
            parse(&one_lumped).unwrap().estimator.beam_mass_correction,
            0.25
        );

        expect_err(
            &with("damping = 1.5", ""),
            Some("beam.damping"),
            "must lie in [0, 1)",
        );
        expect_err(
            &with("damping = -0.1", ""),
            Some("beam.damping"),
            "must lie in [0, 1)",
        );
        expect_err(
            &with("damping = []", ""),
            Some("beam.damping"),
            "1..=16 ratios",
        );
        expect_err(
            &with("damping = [0.01, \"x\"]", ""),
            Some("beam.damping"),
            "entry 1 must be a number",
        );
        expect_err(
            &with("damping = \"guess\"", ""),
            Some("beam.damping"),
            "\"estimate\"",
        );
        expect_err(
            &with("damping = true", ""),
            Some("beam.damping"),
            "must be a ratio",
        );
        expect_err(
            &with("damping = \"estimate\"", ""),
            Some("beam.damping"),
            "needs `damping_range",
        );
        expect_err(
            &with("damping = \"estimate\"\ndamping_range = [0.05, 0.01]", ""),
            Some("beam.damping_range"),
            "lo < hi",
        );
        expect_err(
            &with("damping = \"estimate\"\ndamping_range = [0.0]", ""),
            Some("beam.damping_range"),
            "[lo, hi]",
        );
        expect_err(
            &with("damping_range = [0.0, 0.05]", ""),
            Some("beam.damping_range"),
            "only used with",
        );
        expect_err(
            &with("", "beam_model = \"lumped\"\nmodes = 3"),
            Some("estimator.modes"),
            "1..=2",
        );
        expect_err(
            &with("", "beam_model = \"beam\""),
            Some("beam_model"),
            "unknown variant",
        );
        expect_err(
            &with(
                "damping = \"estimate\"\ndamping_range = [0.0, 0.05]",
                "damping_hypotheses = 1",
            ),
            Some("estimator.damping_hypotheses"),
            "2..=16",
        );
        let massless = GOOD
            .replace("masses = 2", "masses = 1")
            .replace("mass = 0.0069\n", "");
        let massless = massless.replace(
            "[sampling]",
            "[estimator]\nbeam_model = \"distributed\"\n[sampling]",
        );
        expect_err(&massless, Some("estimator.beam_model"), "beam.mass");
    }

    #[test]
    fn refusals_name_key_and_reason() {
        expect_err(
            &GOOD.replace("masses = 2", "masses = 2\ncolour = 1"),
            Some("colour"),
            "unknown field",
        );
        expect_err(
            &GOOD.replace("length = 0.7\n", ""),
            Some("length"),
            "missing key",
        );
        expect_err(
            &GOOD.replace("length = 0.7", "length = \"long\""),
            Some("beam.length"),
            "invalid type",
        );
        expect_err(
            &GOOD.replace("radius", "second_moment = 3e-12\nradius"),
            Some("beam.radius"),
            "exactly one",
        );
        expect_err(
            &GOOD.replace("radius = 1.4e-3\n", ""),
            Some("beam.second_moment"),
            "exactly one",
        );
        expect_err(
            &GOOD.replace("length = 0.7", "length = -0.7"),
            Some("beam.length"),
            "positive",
        );
        expect_err(
            &GOOD.replace("length = 0.7", "length = nan"),
            Some("beam.length"),
            "finite",
        );
        expect_err(
            &GOOD.replace("masses = 2", "masses = 0"),
            Some("beam.masses"),
            "at least 1",
        );
        expect_err(
            &GOOD.replace("masses = 2", "masses = 1000"),
            Some("beam.masses"),
            "unreasonably large",
        );
        expect_err(
            &GOOD.replace("cutoff = 10.0", "cutoff = 1600.0"),
            Some("filter.cutoff"),
            "Nyquist",
        );
        expect_err(
            &format!("{GOOD}[estimator]\nwindow = 0\n"),
            Some("estimator.window"),
            "at least 1",
        );
        expect_err(
            &format!("{GOOD}[controller]\nnominal_payload = 0.06\npayloads = [0.02, -0.1]\n"),
            Some("controller.payloads"),
            "positive",
        );
        expect_err(
            &GOOD.replace("mass = 0.0069", "lambda = 0.1"),
            Some("beam.lambda"),
            "nominal_payload",
        );
        expect_err(
            &GOOD.replace("cutoff = 10.0", "cutoff = 10.0\ndiscretization = \"euler\""),
            Some("filter.discretization"),
            "unknown variant",
        );
        expect_err(
            &GOOD.replace("cutoff = 10.0", "cutoff = 10.0\norder = 2"),
            Some("filter.order"),
            "too small",
        );
        expect_err("this is not toml", None, "");
    }

    #[test]
    fn locations_point_at_the_key() {
        let e = expect_err(
            &GOOD.replace("length = 0.7", "length = -0.7"),
            Some("beam.length"),
            "positive",
        );
        assert_eq!(e.location, Some(Location { line: 3, column: 1 }));
    }

    #[test]
    fn lambda_with_nominal_payload() {
        let text = GOOD.replace("mass = 0.0069", "lambda = 0.1")
            + "[controller]\nnominal_payload = 0.06\n";
        let m = parse(&text).unwrap();
        assert!((m.beam.mass - 0.006).abs() < 1e-15);
    }

    #[test]
    fn stiffness_overrides_ei() {
        let m = parse(&GOOD.replace("masses = 2", "masses = 2\nstiffness = 1.5907")).unwrap();
        assert!((m.beam.ei - 1.5907 * 0.7 / 3.0).abs() < 1e-15);
        assert_eq!(m.beam.stiffness, 1.5907);
    }
}
