//! Γc/θm: simulated sinusoidal steady state and closed forms against
//! `gamma_c_response`.

mod common;
use common::*;
use flexid_simulator::{
    BeamResponse, PlantConfig, PlantKind, Simulation, gamma_c_response, natural_frequencies,
};
use nalgebra::Complex;

/// Complex amplitude of x at ω over a window holding an integer number of
/// periods with an integer number of samples per period (exact DFT bin).
fn bin(x: &[f64], t: &[f64], omega: f64) -> Complex<f64> {
    let mut acc = Complex::new(0.0, 0.0);
    for (xi, ti) in x.iter().zip(t) {
        acc += Complex::from_polar(*xi, -omega * ti);
    }
    acc * (2.0 / x.len() as f64)
}

/// Drives θref = sin(ωt) through the exact discretisation until all
/// transients have died out, then returns (θm/θref, Γc/θm) at ω from the
/// samples.
fn steady_state(
    cfg: &PlantConfig,
    period: f64,
    samples_per_cycle: usize,
    settle: f64,
) -> (Complex<f64>, Complex<f64>, f64) {
    let omega = 2.0 * std::f64::consts::PI / (samples_per_cycle as f64 * period);
    let mut sim = Simulation::new(cfg, period).unwrap();
    let cycles_settle = (settle / (samples_per_cycle as f64 * period)).ceil() as usize;
    let cycles_fit = 4;
    let total = (cycles_settle + cycles_fit) * samples_per_cycle;
    let (mut th, mut gc, mut rf, mut tt) = (vec![], vec![], vec![], vec![]);
    for k in 0..total {
        let t0 = k as f64 * period;
        let t1 = (k + 1) as f64 * period;
        sim.advance((omega * t0).sin(), (omega * t1).sin());
        if k + 1 >= total - cycles_fit * samples_per_cycle {
            let s = sim.sample();
            if th.len() < cycles_fit * samples_per_cycle {
                th.push(s.theta_m);
                gc.push(s.gamma_c);
                rf.push((omega * s.t).sin());
                tt.push(s.t);
            }
        }
    }
    let (bt, bg, br) = (
        bin(&th, &tt, omega),
        bin(&gc, &tt, omega),
        bin(&rf, &tt, omega),
    );
    (bt / br, bg / bt, omega)
}

/// Γc/θm at a signed frequency (real-signal symmetry for ω < 0).
fn g_signed(r: &BeamResponse, omega: f64) -> Complex<f64> {
    if omega >= 0.0 {
        r.at(omega)
    } else {
        r.at(-omega).conj()
    }
}

/// What the samples of the exact plant must show at ω: the linearly
/// interpolated sinusoid contains ω + nΩs (Ωs = 2π/T) with weight
/// sinc²((ω + nΩs)T/2), and every such component aliases onto ω when
/// sampled. Returns the predicted θm and Γc bins per unit θref bin.
fn alias_prediction(cfg: &PlantConfig, omega: f64, period: f64) -> (Complex<f64>, Complex<f64>) {
    let alpha = cfg.motor_time_constant;
    let ws = 2.0 * std::f64::consts::PI / period;
    let r = BeamResponse::new(cfg).unwrap();
    let (mut th, mut gc) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
    for n in -1000i32..=1000 {
        let w = omega + n as f64 * ws;
        let x = w * period / 2.0;
        let sinc2 = (x.sin() / x).powi(2);
        let m = Complex::new(1.0, alpha * w).powi(-2) * sinc2;
        th += m;
        gc += m * g_signed(&r, w);
    }
    (th, gc)
}

#[test]
fn simulated_sinusoid_matches_gamma_c_response() {
    let plants = [
        PlantKind::Single,
        PlantKind::Lumped(1),
        PlantKind::Lumped(2),
        PlantKind::Lumped(5),
        PlantKind::Distributed(1),
        PlantKind::Distributed(3),
    ];
    let alpha = 0.02;
    for (period, cycles) in [
        (2e-4, [15000usize, 3600, 300, 75]),
        (2e-3, [1500, 360, 30, 8]),
    ] {
        for kind in plants {
            let mut cfg = table1(0.06082, kind);
            cfg.modal_damping = 0.2;
            let w1 = natural_frequencies(&cfg).unwrap()[0];
            let settle = 30.0 / (0.2 * w1); // e^-30 of the slowest mode
            let (mut worst_plain, mut worst_alias) = (0f64, 0f64);
            // ≈ 2.1, 8.7, 105, 419 (T = 0.2 ms) / 393 (T = 2 ms) rad/s:
            // below, near, between and above the beam's modes
            for spc in cycles {
                let (motor, beam, omega) = steady_state(&cfg, period, spc, settle);
                let want = gamma_c_response(&cfg, omega);
                let err = (beam - want).norm() / want.norm();
                // the fundamental of a linearly interpolated sinusoid is scaled by sinc²(ωT/2)
                let x = omega * period / 2.0;
                let m = Complex::new(1.0, alpha * omega).powi(-2) * (x.sin() / x).powi(2);
                let err_m = (motor - m).norm() / m.norm();
                let (pt, pg) = alias_prediction(&cfg, omega, period);
                let err_alias = ((motor - pt).norm() / pt.norm())
                    .max((beam - pg / pt).norm() / (pg / pt).norm());
                println!(
                    "T = {period:e} {kind:?} ω = {omega:8.3}: |Γc/θm| = {:.6e}, rel err {err:.2e} (motor {err_m:.2e}); alias-exact rel err {err_alias:.2e}",
                    want.norm()
                );
                worst_plain = worst_plain.max(err).max(err_m);
                worst_alias = worst_alias.max(err_alias);
            }
            // plain comparison: the only difference is the aliasing of the
            // interpolated input's images, O((ωT)²/|M(jω)|·|M(jΩs)|)
            let tol_plain = if period < 1e-3 { 1e-6 } else { 5e-3 };
            assert!(
                worst_plain < tol_plain,
                "{kind:?} T = {period}: plain error {worst_plain}"
            );
            assert!(
                worst_alias < 1e-10,
                "{kind:?} T = {period}: alias-exact error {worst_alias}"
            );
        }
    }
}

/// Notes, "G(s) for n = 2" (Eq. 32 with its signs repaired), σ-free form:
/// ω² = EI/(m_b l³), c = 3EI/l.
fn g_two_mass(cfg: &PlantConfig, s: Complex<f64>) -> [Complex<f64>; 4] {
    let (l, ei, mb) = (cfg.beam.length, cfg.beam.ei, cfg.beam.beam_mass);
    let w2 = ei / (mb * l.powi(3));
    let c = 3.0 * ei / l;
    let s2 = s * s;
    let d = s2 + 24.0 * w2;
    let g11 = (-s2 / 4.0 + 24.0 * w2) / d;
    let g12 = (s2 * (7.0 / 96.0) + 8.0 * w2) * (l * l / ei) / d;
    let g21 = s2 * (2.0 * c) / d;
    let g22 = (-s2 / 4.0 + 24.0 * w2) * (-l) / d;
    [g11, g12, g21, g22]
}

#[test]
fn two_mass_response_matches_notes_closed_form() {
    for &m in &flexid_simulator::TABLE1_PAYLOADS {
        let cfg = table1(m, PlantKind::Lumped(2));
        let l = cfg.beam.length;
        let mut worst = 0f64;
        for i in 0..200 {
            let omega = 0.5 * 1.04f64.powi(i); // 0.5 … 1200 rad/s
            let s = Complex::new(0.0, omega);
            let [g11, g12, g21, g22] = g_two_mass(&cfg, s);
            // θt = g11 θm + g12 F, Γc = g21 θm + g22 F, F = −m l s² θt (Eq. 2)
            let mls2 = s * s * (m * l);
            let want = g21 - g22 * mls2 * g11 / (1.0 + mls2 * g12);
            let got = gamma_c_response(&cfg, omega);
            worst = worst.max((got - want).norm() / want.norm());
        }
        println!("m = {m}: worst relative difference over 0.5…1200 rad/s: {worst:.2e}");
        assert!(worst < 1e-10, "m = {m}: {worst}");
        // shared/notes/derivation.md's reciprocity g22 = −l g11 and
        // G(0) = [[1, l²/(3EI)], [0, −l]]
        let [g11, g12, g21, g22] = g_two_mass(&cfg, Complex::new(0.0, 0.0));
        assert!((g11.re - 1.0).abs() < 1e-15 && (g22.re + l).abs() < 1e-15 && g21.norm() == 0.0);
        assert!((g12.re - l * l / (3.0 * cfg.beam.ei)).abs() < 1e-14);
    }
}

#[test]
fn single_response_closed_form() {
    // c s²/(s² + ω²), ω² = c/(m l²); with ζ the hub–tip damper moves the
    // pole, the gauge reads the spring alone: c s²/(s² + 2ζωs + ω²)
    for zeta in [0.0, 0.05] {
        let mut cfg = table1(0.09982, PlantKind::Single);
        cfg.modal_damping = zeta;
        let c = cfg.beam.stiffness();
        let w2 = c / (cfg.payload * cfg.beam.length.powi(2));
        for omega in [0.3, 3.0, 9.0, 30.0, 300.0] {
            let s = Complex::new(0.0, omega);
            let d = 2.0 * zeta * w2.sqrt();
            let want = s * s * c / (s * s + s * d + w2);
            let got = gamma_c_response(&cfg, omega);
            assert!(
                (got - want).norm() < 1e-13 * want.norm(),
                "ω={omega}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn distributed_response_approaches_lumped_and_inertia() {
    // well below the first mode Γc/θm → −J ω² (J = ∫ρA x² + m l²); the
    // lumped model with many masses approaches the distributed one
    let m = 0.02134;
    let d = table1(m, PlantKind::Distributed(8));
    let jd = flexid_simulator::rigid_inertia(&d).unwrap();
    let omega = 0.01;
    let g = gamma_c_response(&d, omega);
    let rigid = -jd * omega * omega;
    // the truncated modal sum Σγ² falls short of J by the higher modes' share
    println!(
        "Distributed(8): Γc/θm at 0.01 rad/s = {:.9e}, −Jω² = {rigid:.9e}",
        g.re
    );
    assert!(rel(g.re, rigid) < 1e-4);
    let lumped = table1(m, PlantKind::Lumped(64));
    for omega in [2.0, 20.0, 100.0] {
        let a = gamma_c_response(&d, omega);
        let b = gamma_c_response(&lumped, omega);
        let e = (a - b).norm() / a.norm();
        println!(
            "ω = {omega}: |Γc/θm| distributed {:.6e}, lumped(64) {:.6e}, rel diff {e:.2e}",
            a.norm(),
            b.norm()
        );
        assert!(e < 2e-2);
    }
}

#[test]
fn distributed_truncation_inertia_shortfall() {
    // Γc = −EI w''(0) from k modes sees the inertia Σ_{j≤k} γ_j² at low
    // frequency; the shortfall J − Σγ² (the higher modes' quasi-static
    // share) must fall monotonically with k, towards 0.
    for &m in &[
        flexid_simulator::TABLE1_PAYLOADS[0],
        flexid_simulator::TABLE1_PAYLOADS[4],
    ] {
        let j = flexid_simulator::rigid_inertia(&table1(m, PlantKind::Distributed(1))).unwrap();
        let mut last = f64::INFINITY;
        for k in [1, 2, 3, 5, 10, 20, 40] {
            let md = flexid_simulator::modes(&table1(m, PlantKind::Distributed(k))).unwrap();
            let s: f64 = md.iter().map(|x| x.gamma * x.gamma).sum();
            let short = (j - s) / j;
            println!("m = {m}, k = {k:2}: (J − Σγ²)/J = {short:.3e}");
            assert!(short > 0.0 && short < last, "k = {k}: {short}");
            last = short;
        }
        assert!(last < 1e-6);
    }
}
