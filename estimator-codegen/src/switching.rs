//! The gain switch of the adaptive loop, simulated exactly.
//!
//! Between switches the observer-structure loop is linear, and
//! [`simulator::ClosedLoop`] verifies it from its poles and its step. The
//! switch itself is not: at the sample the estimator converges, the runtime
//! (`runtime::adaptive::AdaptiveController::update`) keeps the observer's
//! state, changes the row (gains, Φ, Γ, observer gains) and adds a bumpless
//! offset that then decays. An observer whose poles are slow carries the
//! nominal observer's model error over the switch and lets it decay at its
//! own rate: the tip creeps in long after t_s (measured before this check
//! existed: the Table 1 arm at 199.92 g, switched at 0.084 s to a row with
//! ω_d = 1.41 rad/s, settled at 2.33 s on its own single-mass plant).
//!
//! [`switched_step`] runs that sequence sample for sample, as the runtime
//! does: the nominal row from rest, the switch at a given sample, then the
//! identified row.
//!
//! # Exact handover
//!
//! A modal row's state (two modes, each the share of the tip angle of a
//! mode shape that depends on the payload) is not the nominal row's: on
//! the family of arms, the nominal observer's state handed to the
//! identified row made most rows overshoot right after an early switch
//! (0.5–8 % at 0.05 t_s) although each row's own loop overshoots by less
//! than 0.1 %. Mapping the state through what both rows estimate alike
//! (the tip deflection and Γc) did not help: the nominal observer's error
//! is in its dynamics, not in its coordinates. So the modal structure's
//! runtime runs every row's observer on the command it issues (each row's
//! own innovations), and a switch takes the identified row's own state
//! ([`SwitchFrom::exact`]); the bumpless offset then only carries the
//! difference of the two laws. [`crate::controller`] requires, of every row and for
//! every switch time t_sw of [`SWITCH_FACTORS`]: overshoot within the
//! specification, and 2 % settling by t_sw + 1.6 t_s.
//!
//! Why t_sw + 1.6 t_s and not 1.6 t_s: until the switch the arm moves with
//! the nominal gains, which are wrong for it (Fig. 11); from the switch on,
//! the row's closed loop has the poles of its design and needs about its
//! own settling time from wherever the arm is. Measured on the Table 1 arm
//! at 199.92 g with the observer's estimate handed over perfectly (every
//! row's observer run from the start): 2 % settling 1.57 s + 0.5·t_sw; the
//! paper's own loop on its own plant, switched at 0.084 s: 1.69 s. No
//! choice of observer makes a late switch settle by 1.6 t_s; a slow one
//! makes it settle much later, and that is what this check refuses.

use crate::controller::{ObserverDesign, Prefilter};
use model_derive::gains::Gains;
use simulator::{SampledPlant, Spec, StepMetrics, StepTracker};

/// Switch times verified, multiples of the settling time t_s. The paper's
/// runs converge in 0.1–0.4 s for t_s = 1 s; on the arm (distributed beam,
/// damping) flexid's converge later: the Table 1 arm 0.35–0.9 s, the
/// aluminium strip at 0.5 kg 1.49 s = 0.75 t_s (measured), so
/// the grid runs to 0.75 t_s.
pub const SWITCH_FACTORS: [f64; 7] = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.75];

/// The switch a table row is verified with: from the nominal row, with the
/// shared Γc low-pass and the bumpless offset's decay.
#[derive(Clone, Copy, Debug)]
pub struct SwitchFrom<'a> {
    /// The nominal row (gains and observer).
    pub nominal: SwitchRow<'a>,
    /// The Γc low-pass.
    pub prefilter: &'a Prefilter,
    /// e^(−T/τ_b).
    pub offset_decay: f64,
    /// Every row's observer runs from the start and the switch takes the
    /// identified row's own state (the modal structure;
    /// `runtime::adaptive::LoopConfig::exact_handover`); otherwise the
    /// nominal observer's state is kept.
    pub exact: bool,
}

/// One row of the observer structure: its PD gains and its observer.
#[derive(Clone, Copy, Debug)]
pub struct SwitchRow<'a> {
    /// Kp, Kv.
    pub gains: Gains,
    /// The row's observer.
    pub observer: &'a ObserverDesign,
}

fn law(g: Gains, r: f64, theta_hat: f64, rate: f64) -> f64 {
    r + g.kp * (r - theta_hat) - g.kv * rate
}

/// A step of θt_ref = `angle` from rest on `plant`, `duration` s, with
/// `from`'s nominal row until sample `switch_sample` and the `second` row
/// from it on (switched inside that sample's update, bumplessly, the offset
/// decaying by `from.offset_decay` per sample), exactly as the runtime
/// updates: overshoot and 2 % settling of the true tip angle. With a
/// `spec`, the step ends as soon as it is sure to fail it
/// (`simulator::ClosedLoop::step_until`).
pub fn switched_step(
    plant: &SampledPlant,
    from: SwitchFrom<'_>,
    second: SwitchRow<'_>,
    switch_sample: usize,
    angle: f64,
    duration: f64,
    spec: Option<Spec>,
) -> StepMetrics {
    let (prefilter, first, offset_decay) = (from.prefilter, from.nominal, from.offset_decay);
    const N: usize = crate::controller::OBSERVER_STATES;
    let steps = (duration / plant.period).round().max(0.0) as usize;
    let mut x = nalgebra::DVector::<f64>::zeros(plant.order());
    let mut next = x.clone();
    // From rest: the runtime's first-sample initialisation gives zeros.
    let mut xhat = [0.0; N];
    let mut xhat2 = [0.0; N];

    let mut xf = [0.0; 2];
    let mut offset = 0.0;
    let mut u_prev = 0.0;
    let mut row = first;
    let mut track = StepTracker::new(angle);
    for k in 0..=steps {
        if !track.push(k, plant.theta_t.dot(&x))
            || spec.is_some_and(|s| track.fails(k, plant.period, s))
        {
            break;
        }
        let theta_m = plant.theta_m.dot(&x);
        let gamma_c = plant.gamma_c.dot(&x);
        let o = row.observer;
        let e1 = theta_m - xhat[0];
        let e2 = xf[1] - xhat[5];
        let mut xc: [f64; N] =
            std::array::from_fn(|i| xhat[i] + o.gain[i][0] * e1 + o.gain[i][1] * e2);
        // The identified row's own observer (exact handover), run on the
        // same command and measurements before its switch.
        let o2 = second.observer;
        let xc2: [f64; N] = std::array::from_fn(|i| {
            xhat2[i] + o2.gain[i][0] * (theta_m - xhat2[0]) + o2.gain[i][1] * (xf[1] - xhat2[5])
        });
        let command = |r: SwitchRow<'_>, xc: &[f64; N]| {
            let (theta_hat, rate) = (xc[0] + xc[2] + xc[6], xc[1] + xc[3] + xc[7]);
            law(r.gains, angle, theta_hat, rate) - r.observer.correction(xc)
        };
        if k == switch_sample {
            let before = command(row, &xc);
            if from.exact {
                xc = xc2;
            }
            row = second;
            offset += before - command(row, &xc);
        }
        let u = command(row, &xc) + offset;
        offset *= offset_decay;
        let o = row.observer;
        xhat = std::array::from_fn(|i| {
            o.gamma[i] * u + (0..N).map(|j| o.phi[i][j] * xc[j]).sum::<f64>()
        });
        if from.exact {
            xhat2 = std::array::from_fn(|i| {
                o2.gamma[i] * u + (0..N).map(|j| o2.phi[i][j] * xc2[j]).sum::<f64>()
            });
        }
        let p = &prefilter.phi;
        let g = &prefilter.gamma;
        xf = [
            p[0][0] * xf[0] + p[0][1] * xf[1] + g[0] * gamma_c,
            p[1][0] * xf[0] + p[1][1] * xf[1] + g[1] * gamma_c,
        ];
        // The plant holds the previous output for the computational delay.
        // x ← Φx + Γu + Γ_prev u_prev, in nalgebra's order of operations
        // (bit for bit `&Φ * &x + &Γ * u + &Γ_prev * u_prev`), without
        // allocating.
        simulator::mul_into(&plant.phi, x.as_slice(), next.as_mut_slice());
        for ((v, g), gp) in next.iter_mut().zip(&plant.gamma).zip(&plant.gamma_prev) {
            *v = (*v + g * u) + gp * u_prev;
        }
        std::mem::swap(&mut x, &mut next);
        u_prev = u;
    }
    track.finish(steps, plant.period)
}
