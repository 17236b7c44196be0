//! Rust source for one model: `const` coefficients and specialised
//! difference equations (syn, quote, proc-macro2; formatted by prettyplease).
//!
//! The code is generated twice, once for f64 and once for f32, rather than
//! made generic: each type gets its own rounded literals, zero and unit
//! coefficients are elided *after* rounding for that type, and the f32 pole
//! check applies to exactly the literals that are emitted. The arithmetic of
//! every section is Direct Form II transposed, in the same operation order as
//! the runtime's interpreter (`runtime::sos::df2t`), so the generated filters
//! and the interpreter give bit-identical results on finite inputs.

use crate::Discretized;
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

/// Which float type to generate for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FloatType {
    /// f32
    F32,
    /// f64
    F64,
}

impl FloatType {
    fn ident(self) -> Ident {
        match self {
            FloatType::F32 => format_ident!("f32"),
            FloatType::F64 => format_ident!("f64"),
        }
    }
    fn round(self, v: f64) -> f64 {
        match self {
            FloatType::F32 => v as f32 as f64,
            FloatType::F64 => v,
        }
    }
    fn lit(self, v: f64) -> TokenStream {
        let mag = v.abs();
        let l = match self {
            FloatType::F32 => Literal::f32_suffixed(mag as f32),
            FloatType::F64 => Literal::f64_suffixed(mag),
        };
        if v.is_sign_negative() {
            quote!(-#l)
        } else {
            quote!(#l)
        }
    }
    fn lit_abs(self, v: f64) -> TokenStream {
        match self {
            FloatType::F32 => {
                let l = Literal::f32_suffixed(v.abs() as f32);
                quote!(#l)
            }
            FloatType::F64 => {
                let l = Literal::f64_suffixed(v.abs());
                quote!(#l)
            }
        }
    }
}

fn f64_lit(v: f64) -> TokenStream {
    FloatType::F64.lit(v)
}

/// A signed product term `coef · var` (coef = None: the bare variable).
struct Term {
    negative: bool,
    coef: Option<f64>,
    var: TokenStream,
}

fn term(ft: FloatType, c: f64, var: TokenStream) -> Option<Term> {
    let c = ft.round(c);
    if c == 0.0 {
        return None;
    }
    Some(Term {
        negative: c < 0.0,
        coef: if c.abs() == 1.0 { None } else { Some(c.abs()) },
        var,
    })
}

fn product(ft: FloatType, t: &Term) -> TokenStream {
    let v = &t.var;
    match t.coef {
        None => quote!(#v),
        Some(c) => {
            let l = ft.lit_abs(c);
            quote!(#l * #v)
        }
    }
}

/// `t0 ± t1 ± … (+ tail)`, left to right, as the interpreter evaluates it.
fn sum(ft: FloatType, terms: &[Term], tail: Option<TokenStream>) -> TokenStream {
    let mut out: Option<TokenStream> = None;
    for t in terms {
        let p = product(ft, t);
        out = Some(match (out, t.negative) {
            (None, false) => p,
            (None, true) => quote!(-(#p)),
            (Some(acc), false) => quote!(#acc + #p),
            (Some(acc), true) => quote!(#acc - #p),
        });
    }
    match (out, tail) {
        (None, None) => {
            let z = ft.lit(0.0);
            quote!(#z)
        }
        (None, Some(t)) => t,
        (Some(acc), None) => acc,
        (Some(acc), Some(t)) => quote!(#acc + #t),
    }
}

/// The statements of one path: returns (statements, output expression).
fn path_code(
    ft: FloatType,
    secs: &[[f64; 6]],
    base: usize,
    input: &Ident,
    out: &Ident,
) -> TokenStream {
    if secs.is_empty() {
        let z = ft.lit(0.0);
        return quote!(let #out = #z;);
    }
    let mut stmts = TokenStream::new();
    let mut x: TokenStream = quote!(#input);
    for (k, s) in secs.iter().enumerate() {
        let i = Literal::usize_unsuffixed(base + k);
        let y = format_ident!("{}_{}", out, k);
        let s0 = quote!(self.state[#i][0]);
        let s1 = quote!(self.state[#i][1]);
        // y = b0 x + s0
        let y_expr = sum(
            ft,
            &term(ft, s[0], x.clone()).into_iter().collect::<Vec<_>>(),
            Some(s0.clone()),
        );
        // s0 = b1 x − a1 y + s1
        let t1: Vec<Term> = [term(ft, s[1], x.clone()), term(ft, -s[4], quote!(#y))]
            .into_iter()
            .flatten()
            .collect();
        let s0_expr = sum(ft, &t1, Some(s1.clone()));
        // s1 = b2 x − a2 y
        let t2: Vec<Term> = [term(ft, s[2], x.clone()), term(ft, -s[5], quote!(#y))]
            .into_iter()
            .flatten()
            .collect();
        let s1_expr = sum(ft, &t2, None);
        stmts.extend(quote! {
            let #y = #y_expr;
            #s0 = #s0_expr;
            #s1 = #s1_expr;
        });
        x = quote!(#y);
    }
    stmts.extend(quote!(let #out = #x;));
    stmts
}

fn coef_array(ft: FloatType, name: &Ident, secs: &[[f64; 6]], doc: &str) -> TokenStream {
    let t = ft.ident();
    let n = Literal::usize_unsuffixed(secs.len());
    let rows = secs.iter().map(|s| {
        let c = [s[0], s[1], s[2], s[4], s[5]].map(|v| ft.lit(ft.round(v)));
        quote!([#(#c),*])
    });
    quote! {
        #[doc = #doc]
        pub const #name: [[#t; 5]; #n] = [#(#rows),*];
    }
}

/// The pieces of the output-error bank in a float module.
struct BankCode {
    consts: TokenStream,
    fields: TokenStream,
    new: TokenStream,
    finite: TokenStream,
    trait_impl: TokenStream,
}

/// The bank, generated only for models whose `method` is `oe` (others keep
/// their filters lean; the host runs a bank for them through the
/// interpreter). Coefficients are `const`, the state lives in `Filters`, the
/// kernel is `crate::bank` (one loop over hypotheses and modes: the same
/// code the interpreter runs, so both stay bit-identical).
fn bank_code(ft: FloatType, d: &Discretized) -> Option<BankCode> {
    let b = d.bank.as_ref()?;
    if d.model.estimator.method != model_derive::Method::Oe {
        return None;
    }
    let t = ft.ident();
    let k = Literal::usize_unsuffixed(b.hypotheses.len());
    let rows_total = Literal::usize_unsuffixed(b.hypotheses.len() * b.damping_rows());
    let z = Literal::usize_unsuffixed(b.dampings.len());
    let n = Literal::usize_unsuffixed(b.modes_per_hypothesis);
    let total = Literal::usize_unsuffixed(b.sections.len());
    let hyps = b.hypotheses.iter().map(|&h| ft.lit(ft.round(h)));
    let dampings = b.dampings.iter().map(|&h| ft.lit(ft.round(h)));
    let coords = b.hypotheses.iter().zip(&b.coordinates).map(|(&h, c)| {
        let (u, d, m) = (
            ft.lit(ft.round(c.0)),
            ft.lit(ft.round(c.1)),
            ft.lit(ft.round(h)),
        );
        quote!(crate::bank::Coordinate { u: #u, dm_du: #d, m: #m })
    });
    let rows = b.sections.iter().map(|m| {
        let [g, c1, c0, ratio, dc1, dc0] = [m.gain, m.c1, m.c0, m.gain_ratio, m.d_c1, m.d_c0]
            .map(|v| ft.lit(ft.round(v)));
        quote!(crate::bank::BankMode { gain: #g, c1: #c1, c0: #c0, gain_ratio: #ratio, d_c1: #dc1, d_c0: #dc0 })
    });
    let zero = ft.lit(0.0);
    let doc_h = format!(
        " The output-error bank's payload hypotheses, kg: {} log-spaced over [{}, {}] (`estimator.payload_range`).",
        b.hypotheses.len(),
        b.hypotheses[0],
        b.hypotheses[b.hypotheses.len() - 1]
    );
    Some(BankCode {
        consts: quote! {
            #[doc = #doc_h]
            pub const HYPOTHESES: [#t; #k] = [#(#hyps),*];
            /// The hypotheses' interpolation coordinates: u = ω₁ of the loaded first mode, dm/du, m.
            pub const BANK_COORDINATES: [crate::bank::Coordinate<#t>; #k] = [#(#coords),*];
            /// The bank's damping hypotheses ζ (`beam.damping = "estimate"`;
            /// empty: the file gives the damping).
            pub const BANK_DAMPINGS: [#t; #z] = [#(#dampings),*];
            /// Loaded modes per hypothesis.
            pub const BANK_MODES_PER_HYPOTHESIS: usize = #n;
            /// Per (damping, payload) hypothesis and loaded mode: the
            /// predictor of s²a/(s² + 2ζωs + ω²), Tustin with the pole
            /// pre-warped, in delta form, and its derivative in the payload.
            pub const BANK: [crate::bank::BankMode<#t>; #total] = [#(#rows),*];
        },
        fields: quote! {
            bank_state: [crate::bank::ModeState<#t>; #total],
            bank_sums: [crate::bank::BankSums<#t>; #rows_total],
            bank_shadow: [crate::bank::BankSums<#t>; #rows_total],
            bank_finite: bool,
            bank_observer: [crate::bank::ObserverState<#t>; #n],
            bank_observer_row: u32,
        },
        new: quote! {
            bank_state: [[[#zero; 2]; 2]; #total],
            bank_sums: [[#zero; crate::bank::SUMS]; #rows_total],
            bank_shadow: [[#zero; crate::bank::SUMS]; #rows_total],
            bank_finite: true,
            bank_observer: [[#zero; 2]; #n],
            bank_observer_row: crate::bank::NO_ROW,
        },
        finite: quote! {
            && self.bank_finite
        },
        trait_impl: quote! {
            fn has_bank(&self) -> bool {
                true
            }
            #[inline]
            fn bank_update(&mut self, theta_dd: #t, gamma_c: #t, lambda: #t, energy: #t, inv_weight: #t, shadow: bool) -> Option<crate::bank::BankEstimate<#t>> {
                let sh: &mut [crate::bank::BankSums<#t>] = if shadow { &mut self.bank_shadow } else { &mut [] };
                self.bank_finite = crate::bank::update(&BANK, BANK_MODES_PER_HYPOTHESIS, &mut self.bank_state, &mut self.bank_sums, sh, theta_dd, gamma_c, lambda);
                crate::bank::estimate_grid(&BANK_COORDINATES, &BANK_DAMPINGS, &self.bank_sums, energy, inv_weight)
            }
            fn bank_restart(&mut self) {
                self.bank_sums = [[#zero; crate::bank::SUMS]; #rows_total];
            }
            fn bank_is_finite(&self) -> bool {
                self.bank_finite
            }
            fn bank_shadow_restart(&mut self) {
                self.bank_shadow = [[#zero; crate::bank::SUMS]; #rows_total];
            }
            fn bank_shadow_estimate(&self, energy: #t, inv_weight: #t) -> Option<crate::bank::BankEstimate<#t>> {
                crate::bank::estimate_grid(&BANK_COORDINATES, &BANK_DAMPINGS, &self.bank_shadow, energy, inv_weight)
            }
            fn bank_adopt_shadow(&mut self) {
                self.bank_sums = self.bank_shadow;
            }
            fn bank_rest(&mut self) {
                crate::bank::rest(&BANK, BANK_MODES_PER_HYPOTHESIS, &mut self.bank_state, self.bank_observer_row, &self.bank_observer);
            }
            fn bank_observe(&mut self, theta_dd: #t, gamma_c: #t, decay: #t) {
                crate::bank::observe(&BANK, BANK_MODES_PER_HYPOTHESIS, &mut self.bank_observer_row, &mut self.bank_observer, theta_dd, gamma_c, decay);
            }
            fn bank_observer_select(&mut self, payload: #t, damping: #t) {
                let row = crate::bank::nearest_row(&BANK_COORDINATES, &BANK_DAMPINGS, payload, damping);
                crate::bank::observer_select(&BANK, BANK_MODES_PER_HYPOTHESIS, &self.bank_state, &mut self.bank_observer_row, &mut self.bank_observer, row);
            }
        },
    })
}

/// The `f32` or `f64` submodule of a model.
fn float_module(ft: FloatType, d: &Discretized) -> TokenStream {
    let t = ft.ident();
    let names = ["n_theta", "n_gamma", "d_theta", "d_gamma"];
    let mut consts = TokenStream::new();
    let mut body = TokenStream::new();
    let mut base = 0usize;
    let theta = format_ident!("theta_m");
    let gamma = format_ident!("gamma_c");
    for (p, name) in names.iter().enumerate() {
        let secs = &d.sections[p];
        let cname = format_ident!("{}", name.to_uppercase());
        let doc = format!(
            " `{name}`: {} second-order section(s) `[b0, b1, b2, a1, a2]` (a0 = 1), Direct Form II transposed.",
            secs.len()
        );
        consts.extend(coef_array(ft, &cname, secs, &doc));
        let input = if p % 2 == 0 { &theta } else { &gamma };
        let out = format_ident!("{}", name);
        body.extend(path_code(ft, secs, base, input, &out));
        base += secs.len();
    }
    let total = Literal::usize_unsuffixed(base);
    let zero = ft.lit(0.0);
    let n_sum = {
        let (a, b) = (d.sections[0].is_empty(), d.sections[1].is_empty());
        match (a, b) {
            (true, true) => quote!(#zero),
            (true, false) => quote!(n_gamma),
            (false, true) => quote!(n_theta),
            (false, false) => quote!(n_theta + n_gamma),
        }
    };
    let d_sum = {
        let (a, b) = (d.sections[2].is_empty(), d.sections[3].is_empty());
        match (a, b) {
            (true, true) => quote!(#zero),
            (true, false) => quote!(d_gamma),
            (false, true) => quote!(d_theta),
            (false, false) => quote!(d_theta + d_gamma),
        }
    };
    // Silence unused bindings of empty paths.
    let unused: Vec<TokenStream> = names
        .iter()
        .enumerate()
        .filter(|(p, _)| d.sections[*p].is_empty())
        .map(|(_, n)| {
            let i = format_ident!("{}", n);
            quote!(let _ = #i;)
        })
        .collect();
    let mod_doc = format!(" The `{}` estimator filters in `{t}`.", d.model.name);
    // One source of truth: the values come from `constants`, which the host
    // library uses too.
    let cv = crate::constants::config_values(d);
    let sigma = ft.lit(ft.round(cv.sigma_limit));
    let rel = ft.lit(ft.round(cv.relative_limit));
    let gsl = ft.lit(ft.round(cv.gamma_step_limit));
    let blank = Literal::u32_unsuffixed(cv.fault_blanking);
    let initial = ft.lit(ft.round(cv.initial));
    let corr = ft.lit(ft.round(cv.correction));
    let forgetting = ft.lit(ft.round(cv.forgetting));
    let bank_forgetting = ft.lit(ft.round(cv.bank_forgetting));
    let gamma_c_scale = ft.lit(ft.round(cv.gamma_c_scale));
    let change_threshold = ft.lit(ft.round(cv.change_threshold));
    let change_forgetting = ft.lit(ft.round(cv.change_forgetting));
    let change_min = ft.lit(ft.round(cv.change_min));
    let change_samples = ft.lit(ft.round(cv.change_samples));
    let bank_observer = ft.lit(ft.round(cv.bank_observer));
    let gauge_offset = cv.gauge_offset;
    let bank = bank_code(ft, d);
    let (bank_hyps, bank_coords, bank_rows, bank_zetas) = if bank.is_some() {
        (
            quote!(&HYPOTHESES),
            quote!(&BANK_COORDINATES),
            quote!(&BANK),
            quote!(&BANK_DAMPINGS),
        )
    } else {
        (quote!(&[]), quote!(&[]), quote!(&[]), quote!(&[]))
    };
    let (bank_consts, bank_fields, bank_new, bank_finite, bank_impl) = match &bank {
        Some(b) => (
            b.consts.clone(),
            b.fields.clone(),
            b.new.clone(),
            b.finite.clone(),
            b.trait_impl.clone(),
        ),
        None => (
            TokenStream::new(),
            TokenStream::new(),
            TokenStream::new(),
            TokenStream::new(),
            TokenStream::new(),
        ),
    };
    let min_exc = ft.lit(ft.round(cv.min_excitation));
    let min_corr = ft.lit(ft.round(cv.min_correlation));
    let period = f64_lit(cv.period);
    let method = match cv.method {
        model_derive::Method::Ratio => quote!(crate::estimator::Method::Ratio),
        model_derive::Method::Lsq => quote!(crate::estimator::Method::Lsq),
        model_derive::Method::Iv => quote!(crate::estimator::Method::Iv),
        model_derive::Method::Oe => quote!(crate::estimator::Method::Oe),
    };
    let controller = match (d.controller(), &d.model.controller) {
        (Ok(Some(cd)), Some(c)) => {
            let n = Literal::usize_unsuffixed(cd.rows.len());
            let lit = |v: f64| ft.lit(ft.round(v));
            let row_tokens = |r: &crate::controller::RowDesign| {
                let (p, kp, kv) = (lit(r.payload), lit(r.gains.kp), lit(r.gains.kv));
                let observer = match &r.observer {
                    Some(o) => {
                        let phi = o.phi.iter().map(|row| {
                            let v = row.iter().map(|x| lit(*x));
                            quote!([#(#v),*])
                        });
                        let gam = o.gamma.iter().map(|x| lit(*x));
                        let gain = o.gain.iter().map(|g| {
                            let (a, b) = (lit(g[0]), lit(g[1]));
                            quote!([#a, #b])
                        });
                        let fb = o.feedback.iter().map(|x| lit(*x));
                        quote!(crate::gains::Observer { phi: [#(#phi),*], gamma: [#(#gam),*], gain: [#(#gain),*], feedback: [#(#fb),*] })
                    }
                    None => quote!(crate::gains::Observer::ZERO),
                };
                quote!(crate::gains::GainRow { payload: #p, kp: #kp, kv: #kv, observer: #observer })
            };
            let rows = cd.rows.iter().map(row_tokens);
            let nominal = row_tokens(&cd.nominal);
            let docs = cd.rows.iter().map(|r| {
                let worst = r
                    .checks
                    .iter()
                    .map(|c| {
                        format!(
                            "{} ζ={}: ρ {:.6}, ζmin {:.1e}",
                            c.plant, c.damping, c.spectral_radius, c.min_damping
                        )
                    })
                    .collect::<Vec<_>>()
                    .join("; ");
                let s = format!(
                    " - {:.2} g: Kp = {:.6}, Kv = {:.6} s; verified on {worst}",
                    r.payload * 1e3,
                    r.gains.kp,
                    r.gains.kv,
                );
                quote!(#[doc = #s])
            });
            let lv = crate::constants::loop_values(d, cd);
            let stiff = lit(lv.stiffness);
            let inv = lit(lv.inv_period);
            let dg = lit(lv.derivative_gain);
            let decay = lit(lv.offset_decay);
            let structure = match lv.structure {
                model_derive::Structure::Observer | model_derive::Structure::Modal => {
                    quote!(crate::adaptive::Structure::Observer)
                }
                model_derive::Structure::Paper => quote!(crate::adaptive::Structure::Paper),
            };
            let (pphi, pgam) = (lv.prefilter_phi, lv.prefilter_gamma);
            let (p00, p01, p10, p11) = (
                lit(pphi[0][0]),
                lit(pphi[0][1]),
                lit(pphi[1][0]),
                lit(pphi[1][1]),
            );
            let (g0, g1) = (lit(pgam[0]), lit(pgam[1]));
            let fault = Literal::u32_unsuffixed(lv.fault_samples);
            let exact = lv.exact_handover;
            let handover = Literal::usize_unsuffixed(crate::controller::handover_rows(cd));
            let nom_doc = format!(
                " The nominal row, designed at {} kg (§4.4), verified on the arm at every payload of the table.",
                c.nominal_payload
            );
            quote! {
                /// The PD gain table (§4.4, Table 7), each row designed for no
                /// overshoot and verified at build time on the model's own
                /// n-mass plant and on the distributed beam (5 modes, damping 0 and 0.01):
                #(#docs)*
                pub const GAINS: [crate::gains::GainRow<#t>; #n] = [#(#rows),*];
                #[doc = #nom_doc]
                pub const NOMINAL: crate::gains::GainRow<#t> = #nominal;
                /// The outer loop's constants.
                pub const LOOP: crate::adaptive::LoopConfig<#t> = crate::adaptive::LoopConfig {
                    stiffness: #stiff,
                    inv_period: #inv,
                    derivative_gain: #dg,
                    offset_decay: #decay,
                    structure: #structure,
                    prefilter_phi: [[#p00, #p01], [#p10, #p11]],
                    prefilter_gamma: [#g0, #g1],
                    fault_samples: #fault,
                    exact_handover: #exact,
                };
                /// The adaptive controller of Fig. 10 for this model.
                /// (The gain table, the nominal row and the loop's constants
                /// stay in flash: the controller holds `&'static`s to `GAINS`,
                /// `NOMINAL` and `LOOP`, not copies in RAM; its room for the
                /// exact handover's observers is sized to this loop.)
                pub type Adaptive = crate::adaptive::AdaptiveController<'static, #t, Filters, [#t; super::WINDOW], &'static [crate::gains::GainRow<#t>; #n], Settings, #handover>;
                /// Starts on the nominal gains, switches once the payload is identified
                /// (and again after every `rearm` or detected change).
                pub const fn adaptive() -> Adaptive {
                    crate::adaptive::AdaptiveController::new(estimator(), &GAINS, &NOMINAL, &LOOP, true)
                }
                /// The fixed nominal PD loop (Fig. 11), estimator running.
                pub const fn nominal_pd() -> Adaptive {
                    crate::adaptive::AdaptiveController::new(estimator(), &GAINS, &NOMINAL, &LOOP, false)
                }
            }
        }
        (Err(e), Some(_)) => {
            let text = e.to_string();
            let doc = format!(
                " This model's `[controller]` cannot be met, so this module has no gain table and no `adaptive()`; the estimator is unaffected: {text}"
            );
            quote! {
                #[doc = #doc]
                pub const CONTROLLER_ERROR: &str = #text;
            }
        }
        _ => TokenStream::new(),
    };
    quote! {
        #[doc = #mod_doc]
        pub mod #t {
            #controller

            #consts

            /// Estimator settings from the model file, in this type.
            pub const CONFIG: crate::estimator::Config<#t> = crate::estimator::Config {
                method: #method,
                sigma_limit: #sigma,
                relative_limit: #rel,
                initial: #initial,
                correction: #corr,
                forgetting: #forgetting,
                bank_forgetting: #bank_forgetting,
                min_excitation: #min_exc,
                min_correlation: #min_corr,
                gamma_step_limit: #gsl,
                fault_blanking: #blank,
                period: #period,
                gamma_c_scale: #gamma_c_scale,
                change_threshold: #change_threshold,
                change_forgetting: #change_forgetting,
                change_min: #change_min,
                change_samples: #change_samples,
                bank_observer: #bank_observer,
                gauge_offset: #gauge_offset,
            };

            /// Every section of the four paths, in order (n_θ, n_Γ, d_θ, d_Γ).
            pub const SECTIONS: [&[[#t; 5]]; 4] = [&N_THETA, &N_GAMMA, &D_THETA, &D_GAMMA];

            /// Number of second-order sections, all paths together.
            pub const TOTAL_SECTIONS: usize = #total;

            #bank_consts
            /// The output-error bank's hypotheses, kg (empty: no bank generated).
            pub const BANK_HYPOTHESES: &[#t] = #bank_hyps;
            /// The output-error bank's interpolation coordinates (empty: no bank generated).
            pub const BANK_INTERPOLATION: &[crate::bank::Coordinate<#t>] = #bank_coords;
            /// The output-error bank's sections (empty: no bank generated).
            pub const BANK_SECTIONS: &[crate::bank::BankMode<#t>] = #bank_rows;
            /// The output-error bank's damping hypotheses (empty: given, or no bank).
            pub const BANK_DAMPING_HYPOTHESES: &[#t] = #bank_zetas;

            /// The four filtered estimator paths of Eqs. 34–35 as difference
            /// equations: one update per sample (θm, Γc) → (Ñ, D̃).
            /// State only; the coefficients are compile-time literals.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Filters {
                state: [[#t; 2]; #total],
                #bank_fields
            }

            impl Filters {
                /// All states zero.
                pub const fn new() -> Self {
                    Self { state: [[#zero; 2]; #total], #bank_new }
                }

                /// One sample: motor angle θm (rad) and coupling torque Γc
                /// (N·m) in; (Ñ, D̃) out, with m = Ñ/D̃ (Eq. 5 filtered).
                /// No division, no branch, no allocation.
                #[inline]
                #[allow(clippy::neg_multiply, unused_variables)]
                pub fn update(&mut self, theta_m: #t, gamma_c: #t) -> (#t, #t) {
                    #body
                    #(#unused)*
                    (#n_sum, #d_sum)
                }

                /// One sample, the four paths separately: [n_θ·θm, n_Γ·Γc, d_θ·θm, d_Γ·Γc].
                #[inline]
                #[allow(clippy::neg_multiply, unused_variables)]
                pub fn update_paths(&mut self, theta_m: #t, gamma_c: #t) -> [#t; 4] {
                    #body
                    [n_theta, n_gamma, d_theta, d_gamma]
                }

                /// Back to all states zero.
                pub fn reset(&mut self) {
                    *self = Self::new();
                }

                /// True when every state is finite.
                pub fn is_finite(&self) -> bool {
                    self.state.iter().all(|s| s[0].is_finite() && s[1].is_finite()) #bank_finite
                }
            }

            impl Default for Filters {
                fn default() -> Self {
                    Self::new()
                }
            }

            impl crate::filters::EstimatorFilters<#t> for Filters {
                #[inline]
                fn update(&mut self, theta_m: #t, gamma_c: #t) -> (#t, #t) {
                    Filters::update(self, theta_m, gamma_c)
                }
                #[inline]
                fn update_paths(&mut self, theta_m: #t, gamma_c: #t) -> [#t; 4] {
                    Filters::update_paths(self, theta_m, gamma_c)
                }
                fn reset(&mut self) {
                    Filters::reset(self)
                }
                fn is_finite(&self) -> bool {
                    Filters::is_finite(self)
                }
                #bank_impl
            }

            /// The model's settings as compile-time constants: a zero-sized
            /// stand-in for `CONFIG`, so that the estimator's branches on the
            /// settings fold away and no `Config` is kept in RAM.
            #[derive(Clone, Copy, Debug, Default)]
            pub struct Settings;

            impl crate::estimator::Settings<#t> for Settings {
                #[inline(always)]
                fn config(&self) -> &crate::estimator::Config<#t> {
                    &CONFIG
                }
            }

            /// The model's estimator: these filters, the on-line estimate and
            /// the stopping rule, configured from the model file (at compile
            /// time).
            pub type Estimator = crate::estimator::Estimator<#t, Filters, [#t; super::WINDOW], Settings>;

            /// The same estimator with its settings in RAM (`estimator_with`).
            pub type EstimatorWith = crate::estimator::Estimator<#t, Filters, [#t; super::WINDOW]>;

            /// A fresh estimator with the model's settings.
            pub const fn estimator() -> Estimator {
                crate::estimator::Estimator::new(Filters::new(), [CONFIG.initial; super::WINDOW], Settings)
            }

            /// A fresh estimator with the model's settings but another method
            /// (`Oe` needs the model's bank: generated only when the file's
            /// method is `oe`; without it, `Oe` never converges).
            pub const fn estimator_with(method: crate::estimator::Method) -> EstimatorWith {
                crate::estimator::Estimator::new(
                    Filters::new(),
                    [CONFIG.initial; super::WINDOW],
                    crate::estimator::Config { method, ..CONFIG },
                )
            }
        }
    }
}

/// The whole module of one model.
pub fn model_module(d: &Discretized) -> TokenStream {
    let m = &d.model;
    let name = format_ident!("{}", m.name);
    let b = &m.beam;
    let mut doc = vec![
        format!(" Model `{}` (from `{}`).", m.name, d.source_label),
        String::new(),
    ];
    if let Some(desc) = &m.description {
        doc.push(format!(" {}", desc.replace('\n', " ")));
        doc.push(String::new());
    }
    doc.extend([
        format!(" - n = {} lumped mass(es); l = {} m; EI = {} N·m²; c = 3EI/l = {} N·m/rad; m_b = {} kg", b.masses, b.length, b.ei, b.stiffness, b.mass),
        format!(
            " - ω² = (n−1)EI/(m_b l³) = {}",
            d.omega2.map_or("— (massless beam)".to_string(), |w| format!("{w} rad²/s²"))
        ),
        format!(" - T = {} s; ω_f = {} rad/s; filter order {} (extra poles: {})", m.period, d.filter.cutoff, d.filter.order, d.filter.extra_poles_text()),
        format!(" - form `{}`; discretization `{}`", d.form.as_str(), d.method.as_str()),
        format!(
            " - estimator `{}`; window {}; σ_m = {} kg; initial {} kg; beam-mass correction {}·m_b",
            m.estimator.method.as_str(),
            m.estimator.window,
            m.estimator.sigma_limit,
            m.estimator.initial,
            m.estimator.beam_mass_correction
        ),
    ]);
    let doc = doc.iter().map(|l| quote!(#[doc = #l]));
    let name_s = m.name.as_str();
    let period = f64_lit(m.period);
    let masses = Literal::usize_unsuffixed(b.masses);
    let length = f64_lit(b.length);
    let ei = f64_lit(b.ei);
    let stiffness = f64_lit(b.stiffness);
    let beam_mass = f64_lit(b.mass);
    let window = Literal::usize_unsuffixed(m.estimator.window);
    let disc = d.method.as_str();
    let form = d.form.as_str();
    let f64m = float_module(FloatType::F64, d);
    let f32m = float_module(FloatType::F32, d);
    quote! {
        #(#doc)*
        pub mod #name {
            /// The model's name (its module name).
            pub const NAME: &str = #name_s;
            /// Sampling period T, s.
            pub const PERIOD: f64 = #period;
            /// Number of lumped masses n.
            pub const MASSES: usize = #masses;
            /// Beam length l, m.
            pub const LENGTH: f64 = #length;
            /// Bending stiffness EI used by the derivation, N·m².
            pub const EI: f64 = #ei;
            /// c = 3EI/l, N·m/rad (Eq. 30; θ̂t = θm − Γc/c, Eq. 41).
            pub const STIFFNESS: f64 = #stiffness;
            /// Beam mass m_b, kg.
            pub const BEAM_MASS: f64 = #beam_mass;
            /// Stopping-rule window, samples.
            pub const WINDOW: usize = #window;
            /// Discretization method of the filters.
            pub const DISCRETIZATION: &str = #disc;
            /// Algebraic form of the estimator.
            pub const FORM: &str = #form;
            #f64m
            #f32m
        }
    }
}

/// The registry over all models: names and owned, by-name filter sets.
pub fn registry(ds: &[Discretized]) -> TokenStream {
    let names: Vec<&str> = ds.iter().map(|d| d.model.name.as_str()).collect();
    let idents: Vec<Ident> = ds
        .iter()
        .map(|d| Ident::new(&d.model.name, Span::call_site()))
        .collect();
    let n = Literal::usize_unsuffixed(names.len());
    let has_controller: Vec<bool> = ds
        .iter()
        .map(|d| matches!(d.controller(), Ok(Some(_))))
        .collect();
    let mut out = quote! {
        /// The names of every model built into this runtime.
        pub const NAMES: [&str; #n] = [#(#names),*];
    };
    for ft in [FloatType::F64, FloatType::F32] {
        let t = ft.ident();
        let any = format_ident!("Any{}", t.to_string().to_uppercase());
        let doc = format!(
            " The generated `{t}` filters of any built-in model, by value (no allocation)."
        );
        let controllers: Vec<TokenStream> = idents
            .iter()
            .zip(&has_controller)
            .map(|(i, &c)| {
                if c {
                    quote!(Some((&#i::#t::GAINS, #i::#t::NOMINAL, #i::#t::LOOP)))
                } else {
                    quote!(None)
                }
            })
            .collect();
        out.extend(quote! {
            #[doc = #doc]
            #[derive(Clone, Copy, Debug, PartialEq)]
            #[allow(non_camel_case_types, clippy::large_enum_variant)]
            pub enum #any {
                #(
                    #[doc = concat!(" `", #names, "`")]
                    #idents(#idents::#t::Filters),
                )*
            }

            impl #any {
                /// Fresh filters of the model `name`; `None` for an unknown name.
                pub fn by_name(name: &str) -> Option<Self> {
                    match name {
                        #(#names => Some(Self::#idents(#idents::#t::Filters::new())),)*
                        _ => None,
                    }
                }
                /// The model's name.
                pub fn name(&self) -> &'static str {
                    match self { #(Self::#idents(_) => #names,)* }
                }
                /// The model's coefficients (n_θ, n_Γ, d_θ, d_Γ).
                pub fn sections(&self) -> &'static [&'static [[#t; 5]]; 4] {
                    match self { #(Self::#idents(_) => &#idents::#t::SECTIONS,)* }
                }
                /// The model's estimator settings.
                pub fn config(&self) -> crate::estimator::Config<#t> {
                    match self { #(Self::#idents(_) => #idents::#t::CONFIG,)* }
                }
                /// The output-error bank's hypotheses (empty without a bank).
                pub fn bank_hypotheses(&self) -> &'static [#t] {
                    match self { #(Self::#idents(_) => #idents::#t::BANK_HYPOTHESES,)* }
                }
                /// The output-error bank's sections (empty without a bank).
                pub fn bank_sections(&self) -> &'static [crate::bank::BankMode<#t>] {
                    match self { #(Self::#idents(_) => #idents::#t::BANK_SECTIONS,)* }
                }
                /// The output-error bank's damping hypotheses (empty: given, or no bank).
                pub fn bank_damping_hypotheses(&self) -> &'static [#t] {
                    match self { #(Self::#idents(_) => #idents::#t::BANK_DAMPING_HYPOTHESES,)* }
                }
                /// The output-error bank's interpolation coordinates (empty without a bank).
                pub fn bank_coordinates(&self) -> &'static [crate::bank::Coordinate<#t>] {
                    match self { #(Self::#idents(_) => #idents::#t::BANK_INTERPOLATION,)* }
                }
                /// The outer loop's gain table, nominal row and constants
                /// (`None`: the model has no `[controller]` section).
                pub fn controller(&self) -> Option<crate::adaptive::ControllerTables<#t>> {
                    match self { #(Self::#idents(_) => #controllers,)* }
                }
            }

            impl crate::filters::EstimatorFilters<#t> for #any {
                #[inline]
                fn update(&mut self, theta_m: #t, gamma_c: #t) -> (#t, #t) {
                    match self { #(Self::#idents(f) => f.update(theta_m, gamma_c),)* }
                }
                #[inline]
                fn update_paths(&mut self, theta_m: #t, gamma_c: #t) -> [#t; 4] {
                    match self { #(Self::#idents(f) => f.update_paths(theta_m, gamma_c),)* }
                }
                fn reset(&mut self) {
                    match self { #(Self::#idents(f) => f.reset(),)* }
                }
                fn is_finite(&self) -> bool {
                    match self { #(Self::#idents(f) => f.is_finite(),)* }
                }
                fn has_bank(&self) -> bool {
                    match self { #(Self::#idents(f) => f.has_bank(),)* }
                }
                fn bank_update(&mut self, theta_dd: #t, gamma_c: #t, lambda: #t, energy: #t, inv_weight: #t, shadow: bool) -> Option<crate::bank::BankEstimate<#t>> {
                    match self { #(Self::#idents(f) => f.bank_update(theta_dd, gamma_c, lambda, energy, inv_weight, shadow),)* }
                }
                fn bank_restart(&mut self) {
                    match self { #(Self::#idents(f) => f.bank_restart(),)* }
                }
                fn bank_is_finite(&self) -> bool {
                    match self { #(Self::#idents(f) => f.bank_is_finite(),)* }
                }
                fn bank_shadow_restart(&mut self) {
                    match self { #(Self::#idents(f) => f.bank_shadow_restart(),)* }
                }
                fn bank_shadow_estimate(&self, energy: #t, inv_weight: #t) -> Option<crate::bank::BankEstimate<#t>> {
                    match self { #(Self::#idents(f) => f.bank_shadow_estimate(energy, inv_weight),)* }
                }
                fn bank_adopt_shadow(&mut self) {
                    match self { #(Self::#idents(f) => f.bank_adopt_shadow(),)* }
                }
                fn bank_rest(&mut self) {
                    match self { #(Self::#idents(f) => f.bank_rest(),)* }
                }
                fn bank_observe(&mut self, theta_dd: #t, gamma_c: #t, decay: #t) {
                    match self { #(Self::#idents(f) => f.bank_observe(theta_dd, gamma_c, decay),)* }
                }
                fn bank_observer_select(&mut self, payload: #t, damping: #t) {
                    match self { #(Self::#idents(f) => f.bank_observer_select(payload, damping),)* }
                }
            }
        });
    }
    out
}
