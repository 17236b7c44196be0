//! The sampled-data closed loop of a plant and a linear discrete outer-loop
//! controller: its poles and its step response, computed exactly.
//!
//! This is how a gain table is verified on the arm rather than on the
//! design model (the paper's §5.2 met the second bending mode on the rig:
//! spillover). The plant is any [`PlantConfig`] — the single-mass,
//! n-lumped-mass or distributed Euler–Bernoulli beam with modal damping —
//! sampled at T with a zero-order hold on θm_ref, exactly as
//! [`Simulation`](crate::Simulation) advances it. The controller is given as
//! a discrete state-space system with inputs `w = [θt_ref, θm, Γc]` and
//! output `θm_ref`:
//!
//! ```text
//! xc[k+1] = A xc[k] + B w[k],     θm_ref[k] = C xc[k] + D w[k],
//! ```
//!
//! the output applied over [kT + τ, (k+1)T + τ), τ the computational delay
//! in [0, T] ([`SampledPlant::with_delay`]; τ = 0 is the output applied at
//! once, τ = T the output written at the next interrupt): over
//! [kT, kT + τ) the plant still holds the previous output. Every outer-loop
//! structure of the runtime is linear between gain switches, so the
//! closed loop is one LTI system whose eigenvalues decide stability.
//!
//! The damping of a closed-loop pole z is that of its continuous
//! equivalent s = ln(z)/T: ζ = −Re s/|s|.

use nalgebra::{DMatrix, DVector};

use crate::config::PlantConfig;
use crate::error::{SimError, positive};
use crate::modes::modes;

/// The plant sampled with a zero-order hold on θm_ref, state
/// `x = [θm, θ̇m, q_1, q̇_1, …, q_k, q̇_k]` (the modal coordinates of
/// [`modes`](crate::modes())).
#[derive(Clone, Debug)]
pub struct SampledPlant {
    /// Transition e^{A_c T}.
    pub phi: DMatrix<f64>,
    /// Input column of the output computed at kT: ∫₀^{T−τ} e^{A_c σ} dσ B_c
    /// (∫₀ᵀ without a computational delay).
    pub gamma: DVector<f64>,
    /// Input column of the previous output, held over [kT, kT + τ):
    /// e^{A_c (T−τ)} ∫₀^τ e^{A_c σ} dσ B_c (zero without a delay).
    pub gamma_prev: DVector<f64>,
    /// The computational delay τ, s.
    pub delay: f64,
    /// Output row of θm.
    pub theta_m: DVector<f64>,
    /// Output row of Γc (the elastic moment −Σκ_j q_j the gauges read).
    pub gamma_c: DVector<f64>,
    /// Output row of the true tip angle θt.
    pub theta_t: DVector<f64>,
    /// T, s.
    pub period: f64,
    /// The continuous system augmented with the held input, [[A, B], [0, 0]].
    held: DMatrix<f64>,
    /// Its balancing (θ̇m by α, q_j by ω_j).
    scale: Vec<f64>,
}

/// e^{M h} of the held system `m` in the balanced coordinates `scale`,
/// back in physical coordinates.
fn held_exp(m: &DMatrix<f64>, scale: &[f64], h: f64) -> Result<DMatrix<f64>, SimError> {
    let k = m.nrows();
    let scaled = DMatrix::from_fn(k, k, |i, j| m[(i, j)] * scale[i] / scale[j] * h);
    let e = scaled.exp();
    if e.iter().any(|v| !v.is_finite()) {
        return Err(SimError::Numerical("non-finite matrix exponential"));
    }
    Ok(DMatrix::from_fn(k, k, |i, j| {
        e[(i, j)] * scale[j] / scale[i]
    }))
}

impl SampledPlant {
    /// Samples `cfg` at `period` (zero-order hold).
    pub fn new(cfg: &PlantConfig, period: f64) -> Result<SampledPlant, SimError> {
        positive("period", period)?;
        let md = modes(cfg)?;
        let alpha = cfg.motor_time_constant;
        let n = 2 + 2 * md.len();
        let ia2 = 1.0 / (alpha * alpha);
        // Continuous system augmented with the held input: [[A, B], [0, 0]].
        let mut m = DMatrix::<f64>::zeros(n + 1, n + 1);
        m[(0, 1)] = 1.0;
        m[(1, 0)] = -ia2;
        m[(1, 1)] = -2.0 * alpha * ia2;
        m[(1, n)] = ia2;
        let mut theta_m = DVector::zeros(n);
        let mut gamma_c = DVector::zeros(n);
        let mut theta_t = DVector::zeros(n);
        theta_m[0] = 1.0;
        theta_t[0] = 1.0;
        for (j, mode) in md.iter().enumerate() {
            let i = 2 + 2 * j;
            m[(i, i + 1)] = 1.0;
            // q̈ = −ω²q − 2ζωq̇ − γ θ̈m
            for col in 0..=n {
                m[(i + 1, col)] = -mode.gamma * m[(1, col)];
            }
            m[(i + 1, i)] += -mode.omega * mode.omega;
            m[(i + 1, i + 1)] += -2.0 * cfg.zeta(j) * mode.omega;
            gamma_c[i] = -mode.root_moment;
            theta_t[i] = mode.tip;
        }
        // Balance before the exponential: θ̇m by α, q_j by ω_j (as Simulation does).
        let mut scale = vec![1.0; n + 1];
        scale[1] = alpha;
        for (j, mode) in md.iter().enumerate() {
            scale[2 + 2 * j] = mode.omega;
        }
        let e = held_exp(&m, &scale, period)?;
        Ok(SampledPlant {
            phi: e.view((0, 0), (n, n)).into_owned(),
            gamma: e.view((0, n), (n, 1)).column(0).into_owned(),
            gamma_prev: DVector::zeros(n),
            delay: 0.0,
            theta_m,
            gamma_c,
            theta_t,
            period,
            held: m,
            scale,
        })
    }

    /// The same plant with the controller's output applied `delay` s after
    /// the sample it was computed from (τ ∈ [0, T]): the previous output is
    /// held over [kT, kT + τ), the new one over [kT + τ, (k+1)T), so
    /// `x[k+1] = Φ x[k] + Γ u[k] + Γ_prev u[k−1]` with Γ + Γ_prev the
    /// undelayed column. τ = 0 returns the plant unchanged.
    pub fn with_delay(&self, delay: f64) -> Result<SampledPlant, SimError> {
        if !(delay.is_finite() && (0.0..=self.period).contains(&delay)) {
            return Err(SimError::InvalidParameter {
                name: "computation delay",
                value: delay,
                requirement: "in [0, T]",
            });
        }
        if delay == 0.0 {
            return Ok(self.clone());
        }
        let n = self.order();
        let before = held_exp(&self.held, &self.scale, delay)?;
        let after = held_exp(&self.held, &self.scale, self.period - delay)?;
        let e1 = before.view((0, 0), (n, n));
        let g1 = before.view((0, n), (n, 1));
        let e2 = after.view((0, 0), (n, n));
        let g2 = after.view((0, n), (n, 1));
        Ok(SampledPlant {
            phi: e2 * e1,
            gamma: g2.column(0).into_owned(),
            gamma_prev: (e2 * g1).column(0).into_owned(),
            delay,
            ..self.clone()
        })
    }

    /// Number of plant states.
    pub fn order(&self) -> usize {
        self.phi.nrows()
    }
}

/// A linear discrete controller, inputs `[θt_ref, θm, Γc]`, output θm_ref.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearController {
    /// State transition (nc × nc).
    pub a: DMatrix<f64>,
    /// Input matrix (nc × 3).
    pub b: DMatrix<f64>,
    /// Output row (nc).
    pub c: DVector<f64>,
    /// Feedthrough of `[θt_ref, θm, Γc]`.
    pub d: [f64; 3],
}

/// The closed loop of a [`SampledPlant`] and a [`LinearController`].
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// Closed-loop transition, state `[x; xc]`.
    pub a: DMatrix<f64>,
    /// Input column of θt_ref.
    pub b: DVector<f64>,
    /// Output row of the true tip angle.
    pub theta_t: DVector<f64>,
    /// T, s.
    pub period: f64,
}

/// What the poles of a closed loop say about its stability.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoleSummary {
    /// max |z| over the closed-loop poles.
    pub spectral_radius: f64,
    /// |Im s| of the pole with the largest |z|, rad/s.
    pub radius_omega: f64,
    /// The smallest damping ratio ζ = −Re s/|s| over the poles.
    pub min_damping: f64,
    /// |Im s| of that pole, rad/s.
    pub min_damping_omega: f64,
}

/// Overshoot and settling of a step of θt_ref.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepMetrics {
    /// `100·max(0, max θt/angle − 1)`, %.
    pub overshoot_pct: f64,
    /// Time of the last sample outside ±2 % of the step, s; `None` if the
    /// last sample is outside.
    pub settling_s: Option<f64>,
    /// The largest |θt| over the run, rad (a diverging loop shows here).
    pub peak: f64,
}

impl ClosedLoop {
    /// Closes `controller` around `plant`.
    pub fn new(
        plant: &SampledPlant,
        controller: &LinearController,
    ) -> Result<ClosedLoop, SimError> {
        let n = plant.order();
        let nc = controller.a.nrows();
        if controller.a.ncols() != nc
            || controller.b.nrows() != nc
            || controller.b.ncols() != 3
            || controller.c.len() != nc
        {
            return Err(SimError::Numerical(
                "controller matrices of inconsistent size",
            ));
        }
        // With a computational delay the previous output is one more state.
        let nd = usize::from(plant.delay > 0.0);
        let mut a = DMatrix::<f64>::zeros(n + nc + nd, n + nc + nd);
        let d = controller.d;
        // u = C xc + d0 r + d1 θm + d2 Γc
        let ux: DVector<f64> = &plant.theta_m * d[1] + &plant.gamma_c * d[2];
        for i in 0..n {
            for j in 0..n {
                a[(i, j)] = plant.phi[(i, j)] + plant.gamma[i] * ux[j];
            }
            for j in 0..nc {
                a[(i, n + j)] = plant.gamma[i] * controller.c[j];
            }
        }
        for i in 0..nc {
            for j in 0..n {
                a[(n + i, j)] = controller.b[(i, 1)] * plant.theta_m[j]
                    + controller.b[(i, 2)] * plant.gamma_c[j];
            }
            for j in 0..nc {
                a[(n + i, n + j)] = controller.a[(i, j)];
            }
        }
        let mut b = DVector::zeros(n + nc + nd);
        for i in 0..n {
            b[i] = plant.gamma[i] * d[0];
        }
        for i in 0..nc {
            b[n + i] = controller.b[(i, 0)];
        }
        if nd == 1 {
            // x⁺ += Γ_prev u_prev; u_prev⁺ = u = C xc + d·w.
            let k = n + nc;
            for i in 0..n {
                a[(i, k)] = plant.gamma_prev[i];
            }
            for j in 0..n {
                a[(k, j)] = ux[j];
            }
            for j in 0..nc {
                a[(k, n + j)] = controller.c[j];
            }
            b[k] = d[0];
        }
        let mut theta_t = DVector::zeros(n + nc + nd);
        theta_t.rows_mut(0, n).copy_from(&plant.theta_t);
        if a.iter().chain(b.iter()).any(|v| !v.is_finite()) {
            return Err(SimError::Numerical("non-finite closed-loop matrix"));
        }
        Ok(ClosedLoop {
            a,
            b,
            theta_t,
            period: plant.period,
        })
    }

    /// The poles' spectral radius and smallest damping ratio.
    pub fn poles(&self) -> PoleSummary {
        let t = self.period;
        let mut out = PoleSummary {
            spectral_radius: 0.0,
            radius_omega: 0.0,
            min_damping: f64::INFINITY,
            min_damping_omega: 0.0,
        };
        for z in &eigenvalues(&self.a) {
            let r = z.norm();
            let s = z.ln() / t;
            let omega = s.im.abs();
            if r > out.spectral_radius {
                out.spectral_radius = r;
                out.radius_omega = omega;
            }
            let zeta = if r == 0.0 || s.norm() == 0.0 {
                1.0
            } else {
                -s.re / s.norm()
            };
            if zeta < out.min_damping {
                out.min_damping = zeta;
                out.min_damping_omega = omega;
            }
        }
        if !out.spectral_radius.is_finite() || !out.min_damping.is_finite() {
            out.spectral_radius = f64::INFINITY;
            out.min_damping = f64::NEG_INFINITY;
        }
        out
    }

    /// Step of θt_ref = `angle` from rest, `duration` s: overshoot and 2 %
    /// settling of the true tip angle, sampled every T.
    pub fn step(&self, angle: f64, duration: f64) -> StepMetrics {
        self.step_until(angle, duration, None)
    }

    /// [`step`](Self::step), ending as soon as the step is sure to fail
    /// `spec` (see [`Spec`]): then the metrics are those of the samples run
    /// and fail it too. A search that rejects most candidates pays only
    /// for the samples that reject them.
    pub fn step_until(&self, angle: f64, duration: f64, spec: Option<Spec>) -> StepMetrics {
        let steps = (duration / self.period).round().max(0.0) as usize;
        let n = self.a.nrows();
        let mut x = DVector::<f64>::zeros(n);
        let mut next = DVector::<f64>::zeros(n);
        let bu = &self.b * angle;
        let mut track = StepTracker::new(angle);
        for k in 0..=steps {
            if !track.push(k, self.theta_t.dot(&x))
                || spec.is_some_and(|s| track.fails(k, self.period, s))
            {
                break;
            }
            mul_into(&self.a, x.as_slice(), next.as_mut_slice());
            for (v, b) in next.iter_mut().zip(bu.iter()) {
                *v += b;
            }
            std::mem::swap(&mut x, &mut next);
        }
        track.finish(steps, self.period)
    }
}

/// QR sweeps per state the closed loop's Schur decomposition may take
/// before [`eigenvalues`] gives it up (converging takes a few per
/// eigenvalue; nalgebra's own `complex_eigenvalues` has no bound, and on
/// some closed loops of the design's search it never ends).
pub const SCHUR_SWEEPS_PER_STATE: usize = 100;

/// The eigenvalues of `a`: nalgebra's Schur decomposition (the values
/// `complex_eigenvalues` gives, bit for bit, where it converges) within
/// [`SCHUR_SWEEPS_PER_STATE`]·n sweeps, else faer's eigenvalue solver,
/// else NaN (which [`ClosedLoop::poles`] reports as unstable: never a
/// hang, never a pass).
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<nalgebra::Complex<f64>> {
    let n = a.nrows();
    let nan = || vec![nalgebra::Complex::new(f64::NAN, f64::NAN); n];
    if n == 0 || a.ncols() != n || a.iter().any(|v| !v.is_finite()) {
        return nan();
    }
    if let Some(s) = a
        .clone()
        .try_schur(f64::EPSILON, SCHUR_SWEEPS_PER_STATE * n)
    {
        return s.complex_eigenvalues().iter().copied().collect();
    }
    let f = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    match f.eigenvalues() {
        Ok(ev) if ev.len() == n => ev
            .into_iter()
            .map(|c| nalgebra::Complex::new(c.re, c.im))
            .collect(),
        _ => nan(),
    }
}

/// `y = a x` without allocating, bit for bit nalgebra's `&a * &x` (its
/// gemv: y = a₀x₀, then y += aⱼxⱼ column by column): the step simulations
/// of the design's verification run it thousands of times per candidate.
pub fn mul_into(a: &DMatrix<f64>, x: &[f64], y: &mut [f64]) {
    let n = a.nrows();
    assert!(
        a.ncols() == x.len() && y.len() == n,
        "mul_into: dimensions mismatch"
    );
    let cols = a.as_slice();
    let Some((&x0, rest)) = x.split_first() else {
        y.fill(0.0);
        return;
    };
    for (v, c) in y.iter_mut().zip(&cols[..n]) {
        *v = c * x0;
    }
    for (j, &xj) in rest.iter().enumerate() {
        let col = &cols[(j + 1) * n..(j + 2) * n];
        for (v, c) in y.iter_mut().zip(col) {
            *v += c * xj;
        }
    }
}

/// A step specification: overshoot at most `overshoot_pct` and 2 %
/// settling by `settle_by_s` (s from the step), as the verification
/// checks it on [`StepMetrics`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spec {
    /// Largest overshoot, %.
    pub overshoot_pct: f64,
    /// Latest 2 % settling, s.
    pub settle_by_s: f64,
}

/// Overshoot and 2 % settling of a step response fed sample by sample
/// (shared by [`ClosedLoop::step`] and any other exact step simulation, such
/// as a loop whose gains switch mid-step).
#[derive(Clone, Copy, Debug)]
pub struct StepTracker {
    angle: f64,
    peak: f64,
    max_ratio: f64,
    last_outside: Option<usize>,
    diverged: bool,
}

impl StepTracker {
    /// A tracker for a step of `angle`.
    pub fn new(angle: f64) -> StepTracker {
        StepTracker {
            angle,
            peak: 0.0,
            max_ratio: f64::NEG_INFINITY,
            last_outside: None,
            diverged: false,
        }
    }

    /// Sample `k` of θt; false once it is not finite (stop feeding).
    pub fn push(&mut self, k: usize, theta_t: f64) -> bool {
        if !theta_t.is_finite() {
            self.diverged = true;
            return false;
        }
        self.peak = self.peak.max(theta_t.abs());
        if self.angle != 0.0 {
            self.max_ratio = self.max_ratio.max(theta_t / self.angle);
            if (theta_t - self.angle).abs() > 0.02 * self.angle.abs() {
                self.last_outside = Some(k);
            }
        }
        true
    }

    /// Whether the samples so far (the last one `k`, T = `period`) already
    /// fail `spec`, whatever follows: the overshoot is over its limit, or
    /// sample `k` is outside the 2 % band after the settling allowed
    /// (the same arithmetic as [`finish`](Self::finish)'s metrics).
    pub fn fails(&self, k: usize, period: f64, spec: Spec) -> bool {
        self.angle != 0.0
            && ((100.0 * (self.max_ratio - 1.0)).max(0.0) > spec.overshoot_pct
                || (self.last_outside == Some(k) && k as f64 * period > spec.settle_by_s))
    }

    /// The metrics of samples 0..=`steps`, T = `period`.
    pub fn finish(&self, steps: usize, period: f64) -> StepMetrics {
        if self.diverged {
            return StepMetrics {
                overshoot_pct: f64::INFINITY,
                settling_s: None,
                peak: f64::INFINITY,
            };
        }
        let settling_s = match self.last_outside {
            None => Some(0.0),
            Some(k) if k == steps => None,
            Some(k) => Some(k as f64 * period),
        };
        StepMetrics {
            overshoot_pct: if self.angle == 0.0 {
                0.0
            } else {
                (100.0 * (self.max_ratio - 1.0)).max(0.0)
            },
            settling_s,
            peak: self.peak,
        }
    }
}
