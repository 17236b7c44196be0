//! Measurement noise and encoder quantisation.

mod common;
use common::*;
use flexid_simulator::{Measurement, PlantKind, Reference, Sensor, simulate};

fn zero_sample() -> flexid_simulator::Sample {
    flexid_simulator::Sample {
        t: 0.0,
        theta_m_ref: 0.0,
        theta_m: 0.0,
        theta_m_dot: 0.0,
        theta_t: 0.0,
        gamma_c: 0.0,
        tip_accel: 0.0,
    }
}

#[test]
fn noise_variance_and_mean() {
    let n = 200_000;
    for (var, seed) in [(1e-5, 1u64), (2.5e-3, 42)] {
        let mut s = Sensor::new(&Measurement {
            noise_variance: var,
            seed,
            encoder_step: None,
        });
        let zero = zero_sample();
        let x: Vec<f64> = (0..n).map(|_| s.measure(&zero).1).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let v = x.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // standard error of the variance estimate: σ²·√(2/n) = 0.32 %
        println!(
            "σ² = {var:e}: sample variance {v:.5e} (rel {:+.2e}), mean {mean:+.2e} (σ/√n = {:.1e})",
            v / var - 1.0,
            (var / n as f64).sqrt()
        );
        assert!((v / var - 1.0).abs() < 0.013, "variance {v} vs {var}");
        assert!(mean.abs() < 4.5 * (var / n as f64).sqrt(), "mean {mean}");
        // lag-1 autocorrelation of white noise ≈ 0 (± 1/√n)
        let r1 = x
            .windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / ((n - 1) as f64 * v);
        assert!(r1.abs() < 4.5 / (n as f64).sqrt(), "autocorrelation {r1}");
    }
}

#[test]
fn same_seed_same_sequence() {
    let m = Measurement {
        noise_variance: 1e-5,
        seed: 7,
        encoder_step: None,
    };
    let zero = zero_sample();
    let mut a = Sensor::new(&m);
    let mut b = Sensor::new(&m);
    let xa: Vec<f64> = (0..1000).map(|_| a.measure(&zero).1).collect();
    let xb: Vec<f64> = (0..1000).map(|_| b.measure(&zero).1).collect();
    assert_eq!(xa, xb);
    a.reset();
    let xr: Vec<f64> = (0..1000).map(|_| a.measure(&zero).1).collect();
    assert_eq!(xa, xr);
    let mut c = Sensor::new(&Measurement { seed: 8, ..m });
    let xc: Vec<f64> = (0..1000).map(|_| c.measure(&zero).1).collect();
    assert!(xa.iter().zip(&xc).filter(|(p, q)| p == q).count() == 0);
    // common random numbers: a different variance scales the same sequence
    let mut d = Sensor::new(&Measurement {
        noise_variance: 4e-5,
        ..m
    });
    for x in &xa {
        let y = d.measure(&zero).1;
        assert!((y - 2.0 * x).abs() <= 1e-15 * y.abs());
    }
    // no noise: exact values
    let mut e = Sensor::new(&Measurement {
        noise_variance: 0.0,
        ..m
    });
    let s = simulate(
        &table1(0.06082, PlantKind::Single),
        T,
        &Reference::Ramp { rate: 1.0 },
        100,
    )
    .unwrap();
    for smp in &s {
        assert_eq!(e.measure(smp), (smp.theta_m, smp.gamma_c));
    }
}

#[test]
fn encoder_quantisation() {
    let step = 7e-5;
    let mut s = Sensor::new(&Measurement {
        noise_variance: 0.0,
        seed: 0,
        encoder_step: Some(step),
    });
    let samples = simulate(
        &table1(0.06082, PlantKind::Single),
        T,
        &Reference::Ramp { rate: 1.0 },
        500,
    )
    .unwrap();
    let mut distinct = std::collections::BTreeSet::new();
    for smp in &samples {
        let (th, gc) = s.measure(smp);
        let counts = th / step;
        assert!(
            (counts - counts.round()).abs() < 1e-9,
            "not on the grid: {th}"
        );
        assert!((th - smp.theta_m).abs() <= 0.5 * step + 1e-15);
        assert_eq!(gc, smp.gamma_c);
        distinct.insert(counts.round() as i64);
    }
    assert!(distinct.len() > 100);
}

#[test]
fn invalid_measurement_is_an_error() {
    let ok = Measurement {
        noise_variance: 1e-5,
        seed: 0,
        encoder_step: Some(7e-5),
    };
    assert!(Sensor::try_new(&ok).is_ok());
    for bad in [
        Measurement {
            noise_variance: -1.0,
            ..ok
        },
        Measurement {
            noise_variance: f64::NAN,
            ..ok
        },
        Measurement {
            encoder_step: Some(0.0),
            ..ok
        },
        Measurement {
            encoder_step: Some(f64::INFINITY),
            ..ok
        },
    ] {
        assert!(Sensor::try_new(&bad).is_err(), "{bad:?}");
    }
}

/// The noise stream is pinned: ChaCha12 seeded by `seed_from_u64`, drawn
/// through rand_distr's `StandardNormal`. A dependency upgrade that changed
/// either would silently change every seeded table; this test makes it loud.
#[test]
fn noise_stream_is_pinned() {
    let mut s = Sensor::new(&Measurement {
        noise_variance: 1.0,
        seed: 42,
        encoder_step: None,
    });
    let zero = zero_sample();
    let z: Vec<u64> = (0..6).map(|_| s.measure(&zero).1.to_bits()).collect();
    assert_eq!(z, PINNED);
}

/// The first six N(0, 1) draws of seed 42, as bits (rand 0.10's `StdRng`
/// stream, which is ChaCha12; recorded before the generator was named).
const PINNED: [u64; 6] = [
    4589667229419389686,
    4593957620903944039,
    4598401775058808480,
    13820657376761054552,
    13827530061936442495,
    13820300307127400733,
];
