//! The adaptive PD outer loop of the paper's Fig. 10 (§4.4).
//!
//! It starts on the nominal gains, runs the estimator on every sample and,
//! once the stopping rule has fired, switches to the gains of the
//! identified payload. The switch is bumpless: the jump the new gains would
//! cause in θm_ref is cancelled by an offset that then decays (time
//! constant from the model's `[controller].bumpless_time`), so θm_ref is
//! continuous.
//!
//! Pick and place: [`AdaptiveController::rearm`] (at a grasp or a release)
//! starts a new identification and keeps the gains until it converges;
//! with the model's `change_detection` the estimator finds the change by
//! itself (each change of the tip reference starts a move,
//! `Estimator::move_started`). Every convergence switches the gains again,
//! bumplessly; [`GainSource::Identified`] says why it ran.
//!
//! Two structures ([`Structure`]) apply the PD law
//! `θm_ref = θt_ref + Kp(θt_ref − θ̂t) − Kv·dθ̂t/dt`:
//!
//! - `Observer` (the default): θ̂t and its rate come from a discrete
//!   current-estimator observer of the design model (motor loop + massless
//!   beam at the row's payload, Γc low-passed inside the model), driven by
//!   the command this loop issued. The design model's step response is the
//!   paper's PD design exactly (separation), and the observer's bandwidths
//!   are chosen per row at build time so that no bending mode of the arm
//!   loses damping (`estimator_codegen::controller`; verified on the
//!   distributed beam). The gains switch to the verified row nearest to the
//!   identified payload. A row of the modal design
//!   (`estimator_codegen::modal`: the motor and the first two bending
//!   modes) runs through the same code: its observer fills all eight
//!   states, and its `feedback` row acts beside the PD law
//!   (`θm_ref = … − Σ fⱼ x̂ⱼ`); a one-mode row leaves both at zero.
//!   With [`LoopConfig::exact_handover`] (the modal structure) every
//!   row's observer runs on the issued command from the start, each on its
//!   own innovations, and a switch takes the identified row's own state
//!   instead of the nominal observer's: a modal row's mode coordinates
//!   depend on its payload, and the nominal observer's state, handed over,
//!   made the arm overshoot after an early switch
//!   (`estimator_codegen::switching`). The cost is one observer update
//!   per row and sample, the same on every sample.
//! - `Paper`: θ̂t = θm − Γc/c (Eq. 41) and a backward difference through a
//!   first-order low-pass; gains interpolated. Unstable in the second
//!   bending mode of a real arm (spillover, §5.2); kept to show that.
//!
//! # Faults
//!
//! A Γc sample the estimator rejects (a spike, a non-finite reading) is
//! replaced by the last accepted one. Rejections are counted by a leaky
//! counter (+4 per rejected sample, −1 per accepted one, floored at 0);
//! when it reaches 4·`fault_samples` (the model's `fault_time`), the
//! controller enters its fault state and stays there until [`reset`]:
//! the gains are frozen, the estimator's verdict is ignored, θm_ref is
//! held at its last value (the motor holds position; nothing is fed back
//! from a sensor that cannot be trusted) and the source says
//! [`GainSource::Fault`]. A loop that oscillates until the spike rejection
//! clips Γc ends here, instead of being hidden by the clipping.
//!
//! [`reset`]: AdaptiveController::reset

use crate::estimator::{Config, Estimator, Identification, Settings, Status, Step};
use crate::filters::EstimatorFilters;
use crate::gains::{
    GainRow, Gains, HANDOVER_ROWS, OBSERVER_STATES, Observer, interpolate, nearest, tip_estimate,
};
use crate::real::Real;

/// The observer's prediction x̂(k+1|k) = Φ x̂(k|k) + Γ u, `None` when a
/// state is not finite (the caller keeps its last prediction).
fn predict<T: Real>(
    o: &Observer<T>,
    x: &[T; OBSERVER_STATES],
    u: T,
) -> Option<[T; OBSERVER_STATES]> {
    let mut next = [T::ZERO; OBSERVER_STATES];
    for (i, n) in next.iter_mut().enumerate() {
        let mut acc = o.gamma[i] * u;
        for (j, v) in x.iter().enumerate() {
            acc = acc + o.phi[i][j] * *v;
        }
        *n = acc;
    }
    next.iter().all(|v| v.is_finite()).then_some(next)
}

/// Why the gains in use were chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GainSource<T> {
    /// The nominal gains (before identification, or a fixed PD loop).
    Nominal,
    /// The row for the payload identified at `sample`.
    Identified {
        /// kg.
        payload: T,
        /// The sample at which the estimator converged.
        sample: u32,
        /// Why that identification ran: the first one, the caller's
        /// [`AdaptiveController::rearm`], or a detected payload change.
        reason: Identification,
    },
    /// The fault state, entered at `sample` (persistent rejected Γc): the
    /// gains are frozen and θm_ref held.
    Fault {
        /// The sample (since start or reset) at which the fault was declared.
        sample: u32,
    },
}

/// One control step's output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Control<T> {
    /// The motor reference for the next period, rad.
    pub theta_m_ref: T,
    /// The gains in use.
    pub gains: Gains<T>,
    /// Why.
    pub source: GainSource<T>,
    /// The tip angle the law used, rad.
    pub theta_t_hat: T,
    /// The estimator's step.
    pub step: Step<T>,
}

/// The outer loop's structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Structure {
    /// PD law on an observer's tip state (spillover-safe; the default).
    Observer,
    /// Eq. 41 as in the paper.
    Paper,
}

/// A generated model's outer loop: its gain table (in flash), the nominal
/// row and the loop's constants (`runtime::models::AnyF64::controller`).
pub type ControllerTables<T> = (&'static [GainRow<T>], GainRow<T>, LoopConfig<T>);

/// Constants of the outer loop (generated from the model file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopConfig<T> {
    /// c = 3EI/l, N m/rad.
    pub stiffness: T,
    /// 1/T, 1/s.
    pub inv_period: T,
    /// Low-pass coefficient of the paper structure's derivative, T/(τ + T).
    pub derivative_gain: T,
    /// Per-sample decay of the bumpless offset, e^(−T/τ_b).
    pub offset_decay: T,
    /// Which structure.
    pub structure: Structure,
    /// The Γc low-pass (observer structure): transition over T.
    pub prefilter_phi: [[T; 2]; 2],
    /// Its input column.
    pub prefilter_gamma: [T; 2],
    /// Fault threshold: rejected samples (leaky count, see the module docs).
    pub fault_samples: u32,
    /// Run every table row's observer (up to [`HANDOVER_ROWS`]) and hand
    /// the identified row its own state at a switch (see the module docs);
    /// `false` keeps the observer's state across a switch (the one-mode
    /// rows, whose states mean the same in every row).
    pub exact_handover: bool,
}

/// The adaptive controller: estimator + gain table + PD law. `G` stores the
/// table: `&'static [GainRow<T>; N]` in firmware (generated), a `Vec` on a host.
/// The nominal row and the loop's constants are held by reference too (in
/// firmware `&'static` to the generated `const`s, in flash), so the state in
/// RAM is only what changes. `R` is the room for the exact handover's
/// observers ([`LoopConfig::exact_handover`]): one row of
/// [`OBSERVER_STATES`] per table row it runs, none where the model's loop
/// has no exact handover (the generated types size it to the model; at most
/// [`HANDOVER_ROWS`] rows are run).
#[derive(Clone, Copy, Debug)]
pub struct AdaptiveController<'a, T, F, B, G, C = Config<T>, const R: usize = HANDOVER_ROWS> {
    estimator: Estimator<T, F, B, C>,
    table: G,
    nominal: &'a GainRow<T>,
    config: &'a LoopConfig<T>,
    adapt: bool,
    gains: Gains<T>,
    source: GainSource<T>,
    /// The table row in use (`None`: the nominal row).
    row: Option<usize>,
    prev_theta: T,
    dtheta: T,
    started: bool,
    offset: T,
    /// Observer prediction x̂(k|k−1).
    xhat: [T; OBSERVER_STATES],
    /// Each table row's own prediction (exact handover).
    xrows: [[T; OBSERVER_STATES]; R],
    /// Γc low-pass state.
    xf: [T; 2],
    /// The last accepted Γc.
    gamma_held: T,
    /// The last θm_ref issued.
    last_u: T,
    /// Leaky count of rejected Γc samples (×4).
    rejects: u32,
    /// Samples since start or reset.
    k: u32,
    /// An identification is running whose convergence switches the gains
    /// (from start, [`AdaptiveController::rearm`] or a detected change).
    pending: bool,
    /// The last tip reference: a change starts a move
    /// ([`Estimator::move_started`]).
    last_ref: T,
}

impl<
    'a,
    T: Real,
    F: EstimatorFilters<T>,
    B: AsRef<[T]> + AsMut<[T]>,
    G: AsRef<[GainRow<T>]>,
    C: Settings<T>,
    const R: usize,
> AdaptiveController<'a, T, F, B, G, C, R>
{
    /// A controller on the nominal row. `adapt = false` gives the fixed
    /// nominal PD loop (the paper's Fig. 11) with the estimator still running.
    pub const fn new(
        estimator: Estimator<T, F, B, C>,
        table: G,
        nominal: &'a GainRow<T>,
        config: &'a LoopConfig<T>,
        adapt: bool,
    ) -> Self {
        Self {
            estimator,
            table,
            nominal,
            config,
            adapt,
            gains: Gains {
                kp: nominal.kp,
                kv: nominal.kv,
            },
            source: GainSource::Nominal,
            row: None,
            prev_theta: T::ZERO,
            dtheta: T::ZERO,
            started: false,
            offset: T::ZERO,
            xhat: [T::ZERO; OBSERVER_STATES],
            xrows: [[T::ZERO; OBSERVER_STATES]; R],
            xf: [T::ZERO; 2],
            gamma_held: T::ZERO,
            last_u: T::ZERO,
            rejects: 0,
            k: 0,
            pending: true,
            last_ref: T::ZERO,
        }
    }

    /// The estimator.
    pub fn estimator(&self) -> &Estimator<T, F, B, C> {
        &self.estimator
    }

    /// The gains in use and why.
    pub fn gains(&self) -> (Gains<T>, GainSource<T>) {
        (self.gains, self.source)
    }

    /// Whether the controller is in its fault state.
    pub fn is_fault(&self) -> bool {
        matches!(self.source, GainSource::Fault { .. })
    }

    /// Back to the nominal gains and a fresh estimator (clears a fault).
    pub fn reset(&mut self) {
        self.estimator.reset();
        self.gains = Gains {
            kp: self.nominal.kp,
            kv: self.nominal.kv,
        };
        self.source = GainSource::Nominal;
        self.row = None;
        self.prev_theta = T::ZERO;
        self.dtheta = T::ZERO;
        self.started = false;
        self.offset = T::ZERO;
        self.xhat = [T::ZERO; OBSERVER_STATES];
        self.xrows = [[T::ZERO; OBSERVER_STATES]; R];
        self.xf = [T::ZERO; 2];
        self.gamma_held = T::ZERO;
        self.last_u = T::ZERO;
        self.rejects = 0;
        self.k = 0;
        self.pending = true;
        self.last_ref = T::ZERO;
    }

    /// Starts a new identification now (a grasp or a release: the payload
    /// is about to change) and keeps everything else: the gains in use, the
    /// observer and the offset, so θm_ref goes on without a bump. When the
    /// estimator converges again the gains switch to the new payload's row
    /// with the bumpless offset, as after the first identification
    /// ([`GainSource::Identified`] with `reason` `Rearmed`). In the fault
    /// state this does nothing (only [`reset`](Self::reset) leaves it).
    pub fn rearm(&mut self) {
        if self.is_fault() {
            return;
        }
        self.estimator.rearm();
        self.pending = true;
    }

    fn law(g: Gains<T>, theta_t_ref: T, theta_hat: T, rate: T) -> T {
        theta_t_ref + g.kp * (theta_t_ref - theta_hat) - g.kv * rate
    }

    /// The state feedback of row `row` (`None`: the nominal row) beside
    /// the PD law; zero for the paper structure.
    fn correction(&self, row: Option<usize>, xc: &[T; OBSERVER_STATES]) -> T {
        if self.config.structure != Structure::Observer {
            return T::ZERO;
        }
        let r = match row {
            Some(i) => self.table.as_ref().get(i).unwrap_or(self.nominal),
            None => self.nominal,
        };
        r.observer.correction(xc)
    }

    fn row_ref(&self) -> &GainRow<T> {
        match self.row {
            Some(i) => self.table.as_ref().get(i).unwrap_or(self.nominal),
            None => self.nominal,
        }
    }

    /// One sample: the tip reference θt_ref and the measurements θm, Γc.
    pub fn update(&mut self, theta_t_ref: T, theta_m: T, gamma_c: T) -> Control<T> {
        if self.started && theta_t_ref != self.last_ref {
            self.estimator.move_started();
        }
        self.last_ref = theta_t_ref;
        let step = self.estimator.update(theta_m, gamma_c);
        if step.rearm == Some(Identification::ChangeDetected) {
            // The estimator found the payload changed and rearmed itself.
            self.pending = true;
        }
        // The estimator scales its own reading; the loop needs Γc too.
        let gamma_c = gamma_c * self.estimator.config().gamma_c_scale;
        let c = self.config.stiffness;
        let accepted = step.accepted && gamma_c.is_finite();
        let theta_ok = theta_m.is_finite();
        let k = self.k;
        self.k = self.k.saturating_add(1);

        // Fault counting (see the module docs).
        if accepted {
            self.rejects = self.rejects.saturating_sub(1);
        } else {
            self.rejects = self.rejects.saturating_add(4);
        }
        if !self.is_fault() && self.rejects >= self.config.fault_samples.saturating_mul(4) {
            self.source = GainSource::Fault { sample: k };
        }
        let gamma_in = if accepted { gamma_c } else { self.gamma_held };
        self.gamma_held = gamma_in;

        if !self.started {
            let th = if theta_ok { theta_m } else { T::ZERO };
            self.xhat = [
                th,
                T::ZERO,
                T::ZERO - gamma_in / c,
                T::ZERO,
                gamma_in,
                gamma_in,
                T::ZERO,
                T::ZERO,
            ];
            self.xf = [gamma_in, gamma_in];
            self.xrows = [self.xhat; R];
            self.last_u = th;
        }

        // The tip estimate and its rate for the law.
        let mut xc = self.xhat;
        // Every row's own observer (exact handover), corrected in place.
        let rows = if self.config.exact_handover && self.config.structure == Structure::Observer {
            self.table.as_ref().len().min(R).min(HANDOVER_ROWS)
        } else {
            0
        };
        let (mut theta_hat, mut rate) = match self.config.structure {
            Structure::Observer => {
                let g = self.xf[1];
                let correct = |o: &Observer<T>, x: &mut [T; OBSERVER_STATES]| {
                    let e1 = if theta_ok { theta_m - x[0] } else { T::ZERO };
                    let e2 = g - x[5];
                    for (i, x) in x.iter_mut().enumerate() {
                        *x = *x + o.gain[i][0] * e1 + o.gain[i][1] * e2;
                    }
                };
                correct(&self.row_ref().observer, &mut xc);
                for (r, x) in self
                    .table
                    .as_ref()
                    .iter()
                    .zip(self.xrows.iter_mut())
                    .take(rows)
                {
                    correct(&r.observer, x);
                }
                tip_estimate(&xc)
            }
            Structure::Paper => {
                let mut theta_hat = theta_m - gamma_c / c;
                if !theta_hat.is_finite() || !accepted {
                    theta_hat = self.prev_theta;
                }
                if self.started {
                    let raw = (theta_hat - self.prev_theta) * self.config.inv_period;
                    let d = self.dtheta + self.config.derivative_gain * (raw - self.dtheta);
                    self.dtheta = if d.is_finite() { d } else { T::ZERO };
                }
                self.prev_theta = theta_hat;
                (theta_hat, self.dtheta)
            }
        };
        self.started = true;

        // Switch on each convergence (the first, and after every rearm) to
        // the identified payload's gains, bumplessly.
        if self.adapt
            && self.pending
            && !self.is_fault()
            && let Status::Converged { sample, estimate } = step.status
        {
            self.pending = false;
            let table = self.table.as_ref();
            let chosen = match self.config.structure {
                Structure::Observer => nearest(table, estimate).and_then(|i| {
                    table
                        .get(i)
                        .map(|r| (Some(i), Gains { kp: r.kp, kv: r.kv }))
                }),
                Structure::Paper => interpolate(table, estimate).map(|g| (None, g)),
            };
            if let Some((row, g)) = chosen {
                let before = Self::law(self.gains, theta_t_ref, theta_hat, rate)
                    - self.correction(self.row, &xc);
                if let Some(&own) = row.filter(|&i| i < rows).and_then(|i| self.xrows.get(i)) {
                    xc = own;
                    (theta_hat, rate) = tip_estimate(&xc);
                }
                let after = Self::law(g, theta_t_ref, theta_hat, rate) - self.correction(row, &xc);
                let jump = before - after;
                if jump.is_finite() {
                    self.offset = self.offset + jump;
                }
                self.gains = g;
                self.row = row;
                self.source = GainSource::Identified {
                    payload: estimate,
                    sample,
                    reason: self.estimator.identification(),
                };
            }
        }

        let mut u = if self.is_fault() {
            self.last_u
        } else {
            Self::law(self.gains, theta_t_ref, theta_hat, rate) - self.correction(self.row, &xc)
                + self.offset
        };
        self.offset = self.offset * self.config.offset_decay;
        if !u.is_finite() {
            u = if self.last_u.is_finite() {
                self.last_u
            } else {
                theta_t_ref
            };
        }
        self.last_u = u;

        if self.config.structure == Structure::Observer {
            if let Some(next) = predict(&self.row_ref().observer, &xc, u) {
                self.xhat = next;
            }
            for (r, x) in self
                .table
                .as_ref()
                .iter()
                .zip(self.xrows.iter_mut())
                .take(rows)
            {
                if let Some(next) = predict(&r.observer, x, u) {
                    *x = next;
                }
            }
            let p = &self.config.prefilter_phi;
            let g = &self.config.prefilter_gamma;
            let f0 = p[0][0] * self.xf[0] + p[0][1] * self.xf[1] + g[0] * gamma_in;
            let f1 = p[1][0] * self.xf[0] + p[1][1] * self.xf[1] + g[1] * gamma_in;
            if f0.is_finite() && f1.is_finite() {
                self.xf = [f0, f1];
            }
        }

        Control {
            theta_m_ref: u,
            gains: self.gains,
            source: self.source,
            theta_t_hat: theta_hat,
            step,
        }
    }
}
