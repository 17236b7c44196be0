//! Natural frequencies: lumped → distributed, m_b → 0, Lumped(1) = Single.

mod common;
use common::*;
use flexid_simulator::{
    Beam, PlantConfig, PlantKind, Reference, TABLE1_PAYLOADS, gamma_c_response, modes,
    natural_frequencies, simulate,
};

#[test]
fn lumped_frequencies_converge_to_distributed() {
    for &m in &[TABLE1_PAYLOADS[0], TABLE1_PAYLOADS[4]] {
        let exact = natural_frequencies(&table1(m, PlantKind::Distributed(2))).unwrap();
        let mut last = [f64::INFINITY; 2];
        let mut prev_w = [0.0; 2];
        println!(
            "payload {m} kg: distributed ω1 = {:.6}, ω2 = {:.5} rad/s",
            exact[0], exact[1]
        );
        for n in [2, 4, 8, 16, 32] {
            let w = natural_frequencies(&table1(m, PlantKind::Lumped(n))).unwrap();
            assert_eq!(w.len(), n);
            assert!(w.windows(2).all(|p| p[0] < p[1]), "not ascending: {w:?}");
            let err = [rel(w[0], exact[0]), rel(w[1], exact[1])];
            println!(
                "  n = {n:2}: ω1 = {:.6} (rel err {:.3e}), ω2 = {:.5} (rel err {:.3e})",
                w[0], err[0], w[1], err[1]
            );
            for j in 0..2 {
                assert!(
                    err[j] < last[j],
                    "mode {} error did not decrease at n = {n}",
                    j + 1
                );
                if n >= 8 {
                    // first order in 1/n: the interior masses sit l/(2n) off
                    // the centroids of the segments they represent
                    let ratio = last[j] / err[j];
                    assert!(
                        (1.8..2.2).contains(&ratio),
                        "mode {} ratio {ratio} at n = {n}",
                        j + 1
                    );
                }
            }
            if n == 32 {
                // Richardson: 2ω(32) − ω(16) removes the O(1/n) term, so the
                // limit is the distributed beam, not merely something close
                let extrap = [
                    rel(2.0 * w[0] - prev_w[0], exact[0]),
                    rel(2.0 * w[1] - prev_w[1], exact[1]),
                ];
                println!(
                    "  Richardson 2ω(32) − ω(16): rel err {:.3e}, {:.3e}",
                    extrap[0], extrap[1]
                );
                assert!(extrap[0] < 1e-4 && extrap[1] < 1e-3, "{extrap:?}");
            }
            last = err;
            prev_w = [w[0], w[1]];
        }
        assert!(last[0] < 2e-3 && last[1] < 2e-2, "n = 32 errors {last:?}");
    }
}

#[test]
fn distributed_first_mode_tends_to_massless_beam() {
    let beam = Beam::TABLE1;
    let m = 0.06082;
    let single = 3.0 * beam.ei / (m * beam.length.powi(3));
    let mut last = f64::INFINITY;
    for e in 1..=9 {
        let mu = 10f64.powi(e);
        let cfg = PlantConfig::new(
            Beam {
                beam_mass: m / mu,
                ..beam
            },
            m,
            PlantKind::Distributed(3),
        );
        let w = natural_frequencies(&cfg).unwrap();
        let err = w[0] * w[0] / single - 1.0;
        println!(
            "m/m_b = 1e{e}: ω1²/(3EI/(m l³)) − 1 = {err:.4e}, ×μ = {:.6}",
            err * mu
        );
        assert!(err < 0.0 && err.abs() < last, "not converging at μ = {mu}");
        if e >= 4 {
            // Rayleigh: effective tip mass m + (33/140) m_b
            assert!(
                (err * mu + 33.0 / 140.0).abs() < 1e-3,
                "μ = {mu}: {}",
                err * mu
            );
        }
        last = err.abs();
    }
    assert!(last < 1e-9);
}

#[test]
fn lumped_one_is_single() {
    for &m in &TABLE1_PAYLOADS {
        let mut a = table1(m, PlantKind::Single);
        a.modal_damping = 0.03;
        let b = PlantConfig {
            kind: PlantKind::Lumped(1),
            ..a
        };
        let (ma, mb) = (modes(&a).unwrap(), modes(&b).unwrap());
        assert_eq!(ma.len(), 1);
        assert_eq!(mb.len(), 1);
        for (x, y) in [
            (ma[0].omega, mb[0].omega),
            (ma[0].gamma, mb[0].gamma),
            (ma[0].tip, mb[0].tip),
            (ma[0].root_moment, mb[0].root_moment),
        ] {
            assert!(rel(x, y) < 1e-14, "{ma:?} vs {mb:?}");
        }
        for w in [1.0, 7.0, 50.0] {
            let (ga, gb) = (gamma_c_response(&a, w), gamma_c_response(&b, w));
            assert!((ga - gb).norm() < 1e-13 * ga.norm());
        }
        let r = Reference::Ramp { rate: 1.0 };
        let sa = simulate(&a, T, &r, 1000).unwrap();
        let sb = simulate(&b, T, &r, 1000).unwrap();
        let mut worst = 0f64;
        for (x, y) in sa.iter().zip(&sb) {
            worst = worst
                .max((x.theta_t - y.theta_t).abs())
                .max((x.gamma_c - y.gamma_c).abs())
                .max((x.tip_accel - y.tip_accel).abs() * 1e-3);
        }
        assert!(worst < 1e-13, "max difference {worst}");
    }
}

#[test]
fn distributed_time_response_tends_to_single() {
    // m_b → 0: the distributed plant's Γc, θt, θ̈t under the §4.1 ramp
    // approach the massless beam's (Γc = c(θm − θt)), sign included.
    let m = 0.06082;
    let r = Reference::Ramp { rate: 1.0 };
    let single = simulate(&table1(m, PlantKind::Single), T, &r, 500).unwrap();
    let peak = single.iter().map(|s| s.gamma_c.abs()).fold(0.0, f64::max);
    let mut last = f64::INFINITY;
    for e in [2, 4, 6] {
        let mb = m * 10f64.powi(-e);
        let cfg = PlantConfig::new(
            Beam {
                beam_mass: mb,
                ..Beam::TABLE1
            },
            m,
            PlantKind::Distributed(2),
        );
        let c = cfg.beam.stiffness();
        let d = simulate(&cfg, T, &r, 500).unwrap();
        let mut worst = 0f64;
        for (a, b) in d.iter().zip(&single) {
            worst = worst
                .max((a.gamma_c - b.gamma_c).abs())
                .max(c * (a.theta_t - b.theta_t).abs());
        }
        println!(
            "m_b/m = 1e-{e}: max |ΔΓc|, c|Δθt| = {:.3e} of peak Γc {peak:.3e}",
            worst / peak
        );
        assert!(
            worst / peak < 3.0 * 10f64.powi(-e) && worst < last,
            "m_b/m = 1e-{e}: {worst}"
        );
        last = worst;
    }
}
