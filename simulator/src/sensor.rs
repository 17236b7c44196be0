//! Measurement model: strain-gauge noise on Γc, encoder quantisation of θm.

use chacha20::ChaCha12Rng;
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{SimError, non_negative, positive};
use crate::sim::Sample;

/// What the sensors add to the true signals (§4.4, §5.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Variance σ² \[(N m)²\] of the white Gaussian noise added to every
    /// Γc sample (the paper's §4.4 uses 1e−5). 0 = noise-free.
    pub noise_variance: f64,
    /// Seed of the noise generator: the same seed gives the same noise
    /// sequence.
    pub seed: u64,
    /// Encoder resolution \[rad\] (§5.1: 7e−5 rad); `None` = exact θm.
    pub encoder_step: Option<f64>,
}

/// Turns true [`Sample`]s into measured (θm, Γc).
///
/// The noise is σ·z with z ~ N(0, 1) (rand_distr's `StandardNormal`)
/// drawn from a named generator, ChaCha12 (`chacha20::ChaCha12Rng`) seeded
/// by `seed_from_u64(seed)`: one draw per [`measure`](Self::measure) call,
/// also when σ = 0, so that runs with the same seed and different
/// variances see the same standardised noise (common random numbers).
/// The generator is named rather than rand's `StdRng`, whose algorithm
/// rand may change in any release; the stream is pinned by a test
/// (`tests/sensor.rs`), so an upgrade that changed it would be seen.
/// The encoder reports step·round(θm/step) (nearest count).
#[derive(Debug)]
pub struct Sensor {
    cfg: Measurement,
    std_dev: f64,
    rng: ChaCha12Rng,
}

impl Sensor {
    /// A sensor with its generator freshly seeded.
    ///
    /// # Panics
    /// If `noise_variance` is negative or not finite, or `encoder_step` is
    /// `Some` of a non-positive or non-finite value; use
    /// [`try_new`](Self::try_new) to get an error instead.
    pub fn new(cfg: &Measurement) -> Sensor {
        match Sensor::try_new(cfg) {
            Ok(s) => s,
            Err(e) => panic!("invalid Measurement: {e}"),
        }
    }

    /// Non-panicking [`new`](Self::new).
    pub fn try_new(cfg: &Measurement) -> Result<Sensor, SimError> {
        non_negative("noise_variance", cfg.noise_variance)?;
        if let Some(step) = cfg.encoder_step {
            positive("encoder_step", step)?;
        }
        Ok(Sensor {
            cfg: *cfg,
            std_dev: cfg.noise_variance.sqrt(),
            rng: ChaCha12Rng::seed_from_u64(cfg.seed),
        })
    }

    /// Restarts the noise sequence from the seed.
    pub fn reset(&mut self) {
        self.rng = ChaCha12Rng::seed_from_u64(self.cfg.seed);
    }

    /// The measurement model.
    pub fn config(&self) -> &Measurement {
        &self.cfg
    }

    /// Next standardised noise value z ~ N(0, 1) times σ.
    fn noise(&mut self) -> f64 {
        let z: f64 = StandardNormal.sample(&mut self.rng);
        self.std_dev * z
    }

    /// The encoder reading of an angle.
    pub fn quantise(&self, theta: f64) -> f64 {
        match self.cfg.encoder_step {
            Some(step) => step * (theta / step).round(),
            None => theta,
        }
    }

    /// Measured (θm, Γc) of a true sample: the encoder reading of θm and
    /// Γc plus one fresh noise draw.
    pub fn measure(&mut self, s: &Sample) -> (f64, f64) {
        let gc = s.gamma_c + self.noise();
        (self.quantise(s.theta_m), gc)
    }
}
