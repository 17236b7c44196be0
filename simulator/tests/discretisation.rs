//! Exact discretisation: closed-form ramp response, semigroup property,
//! zero-order hold, allocation-free state handling.

mod common;
use common::*;
use flexid_simulator::{PlantConfig, PlantKind, Reference, Simulation, simulate};

/// Closed-form response of the single plant (ζ = 0) to θref = r·t from rest
/// (partial fractions of r/(s²(1 + αs)²) and ω²/(s² + ω²) times it).
fn single_ramp_exact(cfg: &PlantConfig, r: f64, t: f64) -> (f64, f64, f64) {
    let a = cfg.motor_time_constant;
    let l = cfg.beam.length;
    let w2 = cfg.beam.stiffness() / (cfg.payload * l * l);
    let w = w2.sqrt();
    let e = (-t / a).exp();
    let theta_m = r * (t - 2.0 * a + 2.0 * a * e + t * e);
    let theta_m_dot = r * (1.0 - e * (1.0 + t / a));
    let d = 1.0 + a * a * w2;
    let theta_t = r
        * (t - 2.0 * a
            + 2.0 * a.powi(3) * w2 * (a * a * w2 + 2.0) / (d * d) * e
            + a * a * w2 / d * t * e
            + ((a * a * w2 - 1.0) * (w * t).sin() / w + 2.0 * a * (w * t).cos()) / (d * d));
    (theta_m, theta_m_dot, theta_t)
}

#[test]
fn ramp_matches_closed_form() {
    for &m in &flexid_simulator::TABLE1_PAYLOADS {
        let cfg = table1(m, PlantKind::Single);
        let c = cfg.beam.stiffness();
        let w2 = c / (m * cfg.beam.length.powi(2));
        let samples = simulate(&cfg, T, &Reference::Ramp { rate: 1.0 }, 1000).unwrap();
        let (mut e_th, mut e_thd, mut e_tt, mut e_gc, mut e_acc) = (0f64, 0f64, 0f64, 0f64, 0f64);
        for s in &samples {
            let (th, thd, tt) = single_ramp_exact(&cfg, 1.0, s.t);
            e_th = e_th.max((s.theta_m - th).abs());
            e_thd = e_thd.max((s.theta_m_dot - thd).abs());
            e_tt = e_tt.max((s.theta_t - tt).abs());
            e_gc = e_gc.max((s.gamma_c - c * (th - tt)).abs());
            e_acc = e_acc.max((s.tip_accel - w2 * (th - tt)).abs());
            assert_eq!(s.theta_m_ref, s.t);
        }
        println!(
            "m = {m}: max |err| over 2 s: θm {e_th:.1e} rad, θ̇m {e_thd:.1e} rad/s, θt {e_tt:.1e} rad, Γc {e_gc:.1e} N m, θ̈t {e_acc:.1e} rad/s²"
        );
        assert!(e_th < 1e-12 && e_thd < 1e-12 && e_tt < 1e-12, "m = {m}");
        assert!(e_gc < 1e-11 && e_acc < 1e-9, "m = {m}");
    }
}

#[test]
fn two_steps_equal_one_double_step() {
    // A first-order hold is exact for a piecewise-linear reference whose
    // kinks fall on the coarse grid, so period T twice and 2T once must
    // agree to rounding: checks e^{A·2T} = (e^{AT})² and the hold terms.
    for kind in [
        PlantKind::Single,
        PlantKind::Lumped(16),
        PlantKind::Distributed(8),
        PlantKind::Lumped(64),
        PlantKind::Distributed(32),
    ] {
        let mut cfg = table1(0.02134, kind);
        cfg.modal_damping = 0.01;
        let mut fine = Simulation::new(&cfg, T).unwrap();
        let mut coarse = Simulation::new(&cfg, 2.0 * T).unwrap();
        // ramp up 0.5 rad/s for 0.4 s, then hold, then ramp down
        let r = |t: f64| {
            if t < 0.4 {
                0.5 * t
            } else if t < 0.8 {
                0.2
            } else {
                0.2 - 0.3 * (t - 0.8)
            }
        };
        let mut worst = 0f64;
        let mut scale = 0f64;
        for k in 0..500 {
            let t0 = 2.0 * T * k as f64;
            fine.advance(r(t0), r(t0 + T));
            fine.advance(r(t0 + T), r(t0 + 2.0 * T));
            coarse.advance(r(t0), r(t0 + 2.0 * T));
            let (a, b) = (fine.sample(), coarse.sample());
            assert_eq!(a.t, b.t);
            worst = worst
                .max((a.theta_m - b.theta_m).abs())
                .max((a.theta_t - b.theta_t).abs())
                .max((a.gamma_c - b.gamma_c).abs());
            scale = scale.max(a.gamma_c.abs()).max(a.theta_m.abs());
            for (qa, qb) in fine.modal_state().iter().zip(coarse.modal_state()) {
                worst = worst.max((qa[0] - qb[0]).abs() / scale.max(1e-3));
            }
        }
        println!("{kind:?}: max |fine − coarse| = {worst:.2e} (signals up to {scale:.2e})");
        assert!(worst < 1e-12 * scale.max(1.0), "{kind:?}: {worst}");
    }
}

#[test]
fn zero_order_hold_step_settles_statically() {
    // A held step: θm → θref, and after the vibration has decayed the beam
    // is undeflected (θt = θm, Γc = 0).
    for kind in [
        PlantKind::Single,
        PlantKind::Lumped(3),
        PlantKind::Distributed(3),
    ] {
        let mut cfg = table1(0.09982, kind);
        cfg.modal_damping = 0.3;
        let mut sim = Simulation::new(&cfg, T).unwrap();
        for _ in 0..20000 {
            sim.advance(0.5, 0.5);
        }
        let s = sim.sample();
        assert!((s.theta_m - 0.5).abs() < 1e-12, "{kind:?}: {s:?}");
        assert!(
            (s.theta_t - 0.5).abs() < 1e-12 && s.gamma_c.abs() < 1e-12,
            "{kind:?}: {s:?}"
        );
        assert!((sim.time() - 40.0).abs() < 1e-12);
        sim.reset();
        let z = sim.sample();
        assert_eq!(
            (z.t, z.theta_m, z.theta_t, z.gamma_c, z.theta_m_ref),
            (0.0, 0.0, 0.0, 0.0, 0.0)
        );
    }
}

#[test]
fn massless_relations_hold_and_torque_is_positive_when_accelerating() {
    // Single: Γc = c(θm − θt) = m l² θ̈t at every sample; at the start of a
    // forward ramp the hub pushes the beam forward (Γc > 0, θt lags θm).
    let cfg = table1(0.06082, PlantKind::Single);
    let c = cfg.beam.stiffness();
    let ml2 = cfg.payload * cfg.beam.length.powi(2);
    let samples = simulate(&cfg, T, &Reference::Ramp { rate: 1.0 }, 500).unwrap();
    for s in &samples {
        assert!((s.gamma_c - c * (s.theta_m - s.theta_t)).abs() < 1e-14);
        assert!((s.gamma_c - ml2 * s.tip_accel).abs() < 1e-13);
    }
    for kind in [
        PlantKind::Single,
        PlantKind::Lumped(4),
        PlantKind::Distributed(3),
    ] {
        let s = simulate(
            &table1(0.06082, kind),
            T,
            &Reference::Ramp { rate: 1.0 },
            25,
        )
        .unwrap();
        let last = s.last().unwrap();
        assert!(
            last.gamma_c > 0.0 && last.theta_t < last.theta_m,
            "{kind:?}: {last:?}"
        );
    }
}

#[test]
fn lumped_torque_is_angular_momentum_rate() {
    // Eq. 10: the root moment Σ_i m_i x_i² θ̈_i (payload included) =
    // J θ̈m + Σ_j γ_j q̈_j is the elastic moment `sample` reports,
    // −Σ κ_j q_j, plus the damper's −Σ κ_j 2ζ q̇_j/ω_j: equal because the
    // lumped modes are complete (Σ γ_j² = J).
    for n in [2, 4, 9] {
        let mut cfg = table1(0.02134, PlantKind::Lumped(n));
        cfg.modal_damping = 0.05;
        let alpha = cfg.motor_time_constant;
        let j = flexid_simulator::rigid_inertia(&cfg).unwrap();
        let mut sim = Simulation::new(&cfg, T).unwrap();
        let modes = sim.modes().to_vec();
        let r = Reference::Ramp { rate: 1.0 };
        let (mut worst, mut scale) = (0f64, 0f64);
        for k in 0..400 {
            let t = k as f64 * T;
            sim.advance(r.at(t), r.at(t + T));
            let s = sim.sample();
            let thdd = (s.theta_m_ref - s.theta_m - 2.0 * alpha * s.theta_m_dot) / (alpha * alpha);
            let mut gc = j * thdd;
            for (md, q) in modes.iter().zip(sim.modal_state()) {
                let qdd = -md.omega.powi(2) * q[0]
                    - 2.0 * cfg.modal_damping * md.omega * q[1]
                    - md.gamma * thdd;
                gc += md.gamma * qdd;
                // The damper's moment, which strains nothing.
                gc += md.root_moment * 2.0 * cfg.modal_damping * q[1] / md.omega;
            }
            worst = worst.max((gc - s.gamma_c).abs());
            scale = scale.max(s.gamma_c.abs());
        }
        println!("Lumped({n}): max |J θ̈m + Σγq̈ − Γc| = {worst:.2e} (|Γc| up to {scale:.2e})");
        assert!(worst < 1e-11 * scale, "n = {n}: {worst}");
    }
}
