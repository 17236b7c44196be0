//! A seeded family of plausible single-link flexible arms, drawn from
//! physical ranges: the arms flexid was not written for.
//!
//! Every feature that claims to work on "any arm" is measured on this
//! family (`flexid reproduce --tables arms`, and reduced in CI), not on the
//! shipped files. Each arm is written out as the short model file a new
//! user writes: the beam, the sampling period and a `[controller]` with
//! the payloads the arm carries, nothing tuned.
//!
//! # The ranges
//!
//! | quantity | range |
//! |---|---|
//! | material | aluminium (E = 69 GPa, ρ = 2700 kg/m³), steel (200 GPa, 7850), carbon fibre (123 GPa, 1600) |
//! | section | a solid rod (r = 1–5 mm) or a strip bending about its thin axis (b = 10–40 mm, h = 0.5–3 mm) |
//! | length l | 0.4–1.5 m |
//! | masses n | 1–8 |
//! | payloads | 5, log-spaced over [k₀, k₁]·m_b with k₀ ∈ [0.5, 1], k₁ ∈ [2.5, 5]: heavy beams (payload < beam mass) included |
//! | sampling period T | 1 or 2 ms |
//! | motor time constant α | 10–30 ms |
//! | settling time t_s | 1–2.5 periods of the loaded first mode at the nominal payload |
//!
//! The draws are uniform, the dimensions log-uniform (so slow arms with
//! ω₁ ≈ 1 rad/s and stiff ones above 100 rad/s both occur). The generator
//! is SplitMix64, written out here so a seed names the same arm on every
//! platform and in every release.

use model_derive::Model;

/// Beam materials of the family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Material {
    /// 6061-T6: E = 69 GPa, ρ = 2700 kg/m³.
    Aluminium,
    /// E = 200 GPa, ρ = 7850 kg/m³.
    Steel,
    /// A pultruded carbon-fibre rod: E = 123 GPa, ρ = 1600 kg/m³.
    Carbon,
}

impl Material {
    /// Young's modulus, Pa, and density, kg/m³.
    pub fn properties(self) -> (f64, f64) {
        match self {
            Material::Aluminium => (69e9, 2700.0),
            Material::Steel => (200e9, 7850.0),
            Material::Carbon => (123e9, 1600.0),
        }
    }
    /// The name in tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Material::Aluminium => "aluminium",
            Material::Steel => "steel",
            Material::Carbon => "carbon",
        }
    }
}

/// The beam's cross-section.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Section {
    /// A solid round rod of radius `radius`, m.
    Rod {
        /// m.
        radius: f64,
    },
    /// A strip `width` × `thickness`, m, bending about its thin axis.
    Strip {
        /// m.
        width: f64,
        /// m.
        thickness: f64,
    },
}

impl Section {
    /// Area, m², and second moment of area, m⁴.
    pub fn area_and_inertia(self) -> (f64, f64) {
        match self {
            Section::Rod { radius } => (
                std::f64::consts::PI * radius * radius,
                std::f64::consts::PI * radius.powi(4) / 4.0,
            ),
            Section::Strip { width, thickness } => {
                (width * thickness, width * thickness.powi(3) / 12.0)
            }
        }
    }
    /// `rod` or `strip`.
    pub fn as_str(self) -> &'static str {
        match self {
            Section::Rod { .. } => "rod",
            Section::Strip { .. } => "strip",
        }
    }
}

/// One arm of the family.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Arm {
    /// The seed that drew it.
    pub seed: u64,
    /// The beam's material.
    pub material: Material,
    /// The beam's section.
    pub section: Section,
    /// l, m.
    pub length: f64,
    /// n, the lumped masses of the model file.
    pub masses: usize,
    /// E, Pa.
    pub youngs_modulus: f64,
    /// I, m⁴.
    pub second_moment: f64,
    /// m_b, kg.
    pub beam_mass: f64,
    /// The payloads of the gain table, kg, ascending.
    pub payloads: Vec<f64>,
    /// The nominal payload, kg (the table's geometric middle).
    pub nominal_payload: f64,
    /// T, s.
    pub period: f64,
    /// α, s.
    pub motor_time_constant: f64,
    /// The requested t_s, s.
    pub settling_time: f64,
    /// The loaded first mode at the nominal payload, rad/s (the clamped
    /// beam with a tip mass, Rayleigh's 33/140 of the beam at the tip).
    pub omega1: f64,
}

/// SplitMix64 (Steele, Lea, Flood 2014): a 64-bit counter through a fixed
/// mixing function; the same seed gives the same draws everywhere.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.unit()).exp()
    }
    fn pick(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n - 1)
    }
}

/// Rounds to 4 significant digits: the numbers a user writes in a file
/// (through their decimal text, so the value is the one the file holds).
fn sig4(v: f64) -> f64 {
    format!("{v:.3e}").parse().unwrap_or(v)
}

/// The arm drawn by `seed`.
pub fn arm(seed: u64) -> Arm {
    let mut r = SplitMix64(seed ^ 0x666C_6578_6964_0001);
    let material = [Material::Aluminium, Material::Steel, Material::Carbon][r.pick(3)];
    let section = if r.unit() < 0.5 {
        Section::Rod {
            radius: sig4(r.log_uniform(1e-3, 5e-3)),
        }
    } else {
        Section::Strip {
            width: sig4(r.log_uniform(10e-3, 40e-3)),
            thickness: sig4(r.log_uniform(0.5e-3, 3e-3)),
        }
    };
    let length = sig4(r.uniform(0.4, 1.5));
    let masses = 1 + r.pick(8);
    let (youngs_modulus, density) = material.properties();
    let (area, second_moment) = section.area_and_inertia();
    let second_moment = sig4(second_moment);
    let beam_mass = sig4(density * area * length);
    let k0 = r.uniform(0.5, 1.0);
    let k1 = r.uniform(2.5, 5.0);
    let payloads: Vec<f64> = (0..5)
        .map(|i| sig4(beam_mass * k0 * (k1 / k0).powf(i as f64 / 4.0)))
        .collect();
    let nominal_payload = payloads[2];
    let period = [1e-3, 2e-3][r.pick(2)];
    let motor_time_constant = sig4(r.uniform(10e-3, 30e-3));
    let ei = youngs_modulus * second_moment;
    let omega1 =
        (3.0 * ei / (length.powi(3) * (nominal_payload + 33.0 / 140.0 * beam_mass))).sqrt();
    let periods = r.uniform(1.0, 2.5);
    let settling_time = sig4(periods * 2.0 * std::f64::consts::PI / omega1);
    Arm {
        seed,
        material,
        section,
        length,
        masses,
        youngs_modulus,
        second_moment,
        beam_mass,
        payloads,
        nominal_payload,
        period,
        motor_time_constant,
        settling_time,
        omega1,
    }
}

/// The arms of seeds `0..count`.
pub fn family(count: u64) -> Vec<Arm> {
    (0..count).map(arm).collect()
}

impl Arm {
    /// The module name of its model file.
    pub fn name(&self) -> String {
        format!("arm{}", self.seed)
    }

    /// Whether the requested specification is physically reasonable: t_s at
    /// least 10 α (the motor loop must be faster than the outer loop) and
    /// at least one period of the loaded first mode.
    pub fn reasonable(&self) -> bool {
        self.settling_time >= 10.0 * self.motor_time_constant
            && self.settling_time >= 2.0 * std::f64::consts::PI / self.omega1
    }

    /// The model file a new user writes for this arm: the beam, the
    /// sampling period and the `[controller]`; no estimator keys.
    pub fn toml(&self) -> String {
        self.toml_with(self.settling_time)
    }

    /// [`Arm::toml`] with another settling time: [`Arm::estimator_toml`]
    /// with the filter's cut-off and the `[controller]`.
    pub fn toml_with(&self, settling_time: f64) -> String {
        let payloads = self
            .payloads
            .iter()
            .map(|p| format!("{p:e}"))
            .collect::<Vec<_>>()
            .join(", ");
        format!(
            "{head}\n\
             [filter]\n\
             cutoff = {wf:e}\n\
             \n\
             [controller]\n\
             motor_time_constant = {a:e}\n\
             settling_time = {ts:e}\n\
             nominal_payload = {nom:e}\n\
             payloads = [{payloads}]\n",
            head = self.estimator_toml(),
            a = self.motor_time_constant,
            ts = settling_time,
            nom = self.nominal_payload,
            wf = self.cutoff(),
        )
    }

    /// The estimator's cut-off ω_f, rad/s, by the paper's rule (§3.3): half
    /// a decade above the highest first-mode frequency of the payload range.
    pub fn cutoff(&self) -> f64 {
        sig4(10f64.sqrt() * self.omega1_at(self.payloads[0]))
    }

    /// The loaded first mode at `payload`, rad/s (as [`Arm::omega1`]).
    pub fn omega1_at(&self, payload: f64) -> f64 {
        let ei = self.youngs_modulus * self.second_moment;
        (3.0 * ei / (self.length.powi(3) * (payload + 33.0 / 140.0 * self.beam_mass))).sqrt()
    }

    /// The file a new user writes to identify payloads on this arm: the
    /// beam and the sampling period only, every estimator setting (window,
    /// cut-off, payload range, the distributed bank, the damping estimated)
    /// at its default.
    pub fn estimator_toml(&self) -> String {
        format!(
            "# A family arm (seed {seed}): {material} {section}, l = {l} m, n = {n}.\n\
             name = \"{name}\"\n\
             \n\
             [beam]\n\
             length = {l:e}\n\
             youngs_modulus = {e:e}\n\
             second_moment = {i:e}\n\
             masses = {n}\n\
             mass = {mb:e}\n\
             \n\
             [sampling]\n\
             period = {t:e}\n",
            seed = self.seed,
            material = self.material.as_str(),
            section = self.section.as_str(),
            name = self.name(),
            l = self.length,
            e = self.youngs_modulus,
            i = self.second_moment,
            n = self.masses,
            mb = self.beam_mass,
            t = self.period,
        )
    }

    /// The arm's model, parsed and validated as a user's file is.
    pub fn model(&self) -> Result<Model, String> {
        Model::from_str_named(&self.toml(), &format!("{}.toml", self.name()), &self.name())
            .map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seed_names_the_same_arm() {
        let a = arm(7);
        let b = arm(7);
        assert_eq!(a.toml(), b.toml());
        assert_ne!(arm(7).toml(), arm(8).toml());
    }

    #[test]
    fn the_family_spans_its_ranges_and_every_file_is_valid() {
        let f = family(200);
        let w: Vec<f64> = f.iter().map(|a| a.omega1).collect();
        let (lo, hi) = w
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(lo < 1.5 && hi > 100.0, "ω₁ spans {lo}..{hi} rad/s");
        assert!(
            f.iter().any(|a| a.payloads[0] < a.beam_mass),
            "no heavy beam"
        );
        assert!((1..=8).all(|n| f.iter().any(|a| a.masses == n)));
        for a in &f {
            a.model().unwrap_or_else(|e| panic!("seed {}: {e}", a.seed));
        }
    }
}
