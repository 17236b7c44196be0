//! The bank's section in f32, two realizations against the f64 reference:
//! Direct Form II transposed on θm (b = g[1, −2, 1], a = [1, a1, a2]) and
//! the delta form on Δ²θm that `runtime::bank` runs. One undamped mode
//! s²a/(s² + ω²), Tustin with the pole pre-warped, on a 1 rad move
//! (1 − cos over 1 s) and 9 s of free ringing; printed: the largest f32
//! error over the run as a share of the f64 run's peak output.
//!
//! ```sh
//! cargo run --release -p flexid-host --example bank_realizations
//! ```

/// The delta form on Δ²θm over `theta` (samples 0..n) in type `T`: the
/// outputs, as f64.
fn delta_form<T: runtime::real::Real>(
    g: f64,
    c: f64,
    n: usize,
    theta: impl Fn(usize) -> f64,
) -> Vec<f64> {
    let (g, c) = (T::from_f64(g), T::from_f64(c));
    let (mut s, mut x) = ([T::ZERO; 2], [T::ZERO; 2]);
    (0..n)
        .map(|i| {
            let th = T::from_f64(theta(i));
            let u = (th - x[0]) - (x[0] - x[1]);
            x = [th, x[0]];
            let gu = g * u;
            let y = gu + s[0];
            s[0] = s[0] + (gu + gu) - c * y + s[1];
            s[1] = s[1] + gu - c * y;
            y.to_f64()
        })
        .collect()
}

fn main() {
    println!("| ω (rad/s) | T (ms) | c0 = A(1) | DF2T on θm | delta form on Δ²θm |");
    println!("|---:|---:|---:|---:|---:|");
    for (w, t) in [
        (1.3f64, 1e-3f64),
        (1.3, 2e-3),
        (4.0, 1e-3),
        (7.0, 2e-3),
        (50.0, 1e-3),
    ] {
        let k = w / (w * t / 2.0).tan();
        let den = k * k + w * w;
        let g = k * k / den;
        let (a1, a2) = (2.0 * (w * w - k * k) / den, 1.0);
        let c = 4.0 * w * w / den;
        let n = (10.0 / t) as usize;
        let theta = |i: usize| 0.5 * (1.0 - (std::f64::consts::PI * (i as f64 * t).min(1.0)).cos());
        // f64 reference (the delta form; in f64 both agree to 1e-9).
        let r = delta_form::<f64>(g, c, n, theta);
        let peak = r.iter().fold(0.0f64, |m, y| m.max(y.abs()));
        // DF2T on θm, f32.
        let (g32, a132, a232) = (g as f32, a1 as f32, a2 as f32);
        let mut s = [0.0f32; 2];
        let mut e_df2t = 0.0f64;
        for (i, &yr) in r.iter().enumerate() {
            let gx = g32 * theta(i) as f32;
            let y = gx + s[0];
            s[0] = s[1] - (gx + gx) - a132 * y;
            s[1] = gx - a232 * y;
            e_df2t = e_df2t.max((y as f64 - yr).abs());
        }
        // Delta form on Δ²θm, f32.
        let e_delta = delta_form::<f32>(g, c, n, theta)
            .iter()
            .zip(&r)
            .fold(0.0f64, |m, (y, yr)| m.max((y - yr).abs()));
        println!(
            "| {w} | {} | {c:.2e} | {:.3e} | {:.3e} |",
            t * 1e3,
            e_df2t / peak,
            e_delta / peak
        );
    }
}
