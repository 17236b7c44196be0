//! Wall time of one estimator update (filters + estimate + stopping rule),
//! f32 and f64, for every shipped model: the generated estimator, the
//! generic interpreter (reference a) and, for `lab_arm`, the hand-written
//! single-mass estimator (reference b) and its O(1)-window variant.
//!
//! `cargo bench -p benches --bench estimator` (timed; see BENCHMARKS.md);
//! `cargo bench -p benches --bench estimator -- --test` runs each once (CI).

use benches::hand::{Hand, HandFixed};
use benches::{discretized, inputs, interp, with_models};
use divan::Bencher;
use std::hint::black_box;

fn main() {
    divan::main();
}

const LEN: usize = 4096;

fn input<T: runtime::real::Real>(model: &str) -> Vec<(T, T)> {
    inputs::trajectory(&discretized(model), LEN)
        .into_iter()
        .map(|(a, b)| (T::from_f64(a), T::from_f64(b)))
        .collect()
}

/// Times `update` on successive samples of the §4.1 trajectory (cyclic).
macro_rules! run {
    ($b:expr, $t:ident, $model:expr, $est:expr) => {{
        let input = input::<$t>($model);
        let mut e = $est;
        let mut i = 0usize;
        $b.bench_local(|| {
            let (x, y) = input[i];
            i = (i + 1) % LEN;
            black_box(e.update(black_box(x), black_box(y)))
        });
    }};
}

macro_rules! model_benches {
    ($name:ident) => {
        #[divan::bench_group(sample_count = 200, sample_size = 400)]
        mod $name {
            use super::*;
            #[divan::bench]
            fn generated_f32(b: Bencher) {
                run!(
                    b,
                    f32,
                    stringify!($name),
                    runtime::models::$name::f32::estimator_with(runtime::Method::Iv)
                );
            }
            #[divan::bench]
            fn generated_f64(b: Bencher) {
                run!(
                    b,
                    f64,
                    stringify!($name),
                    runtime::models::$name::f64::estimator_with(runtime::Method::Iv)
                );
            }
            #[divan::bench]
            fn interpreted_f32(b: Bencher) {
                run!(
                    b,
                    f32,
                    stringify!($name),
                    interp::estimator::<f32>(&discretized(stringify!($name)))
                );
            }
            #[divan::bench]
            fn interpreted_f64(b: Bencher) {
                run!(
                    b,
                    f64,
                    stringify!($name),
                    interp::estimator::<f64>(&discretized(stringify!($name)))
                );
            }
        }
    };
}
with_models!(model_benches);

#[divan::bench_group(sample_count = 200, sample_size = 400)]
mod hand_written_lab_arm {
    use super::*;
    #[divan::bench]
    fn two_pass_f32(b: Bencher) {
        run!(b, f32, "lab_arm", Hand::<f32>::new());
    }
    #[divan::bench]
    fn two_pass_f64(b: Bencher) {
        run!(b, f64, "lab_arm", Hand::<f64>::new());
    }
    #[divan::bench]
    fn fixed_point_window_f32(b: Bencher) {
        run!(b, f32, "lab_arm", HandFixed::<f32>::new());
    }
    #[divan::bench]
    fn fixed_point_window_f64(b: Bencher) {
        run!(b, f64, "lab_arm", HandFixed::<f64>::new());
    }
}
