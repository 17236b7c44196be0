/* No contraction of a*b + c into a fused multiply-add: the Rust runtime
 * rounds every product and sum, and so must this file (C99 mode of GCC
 * already does; this also covers GNU mode, and Clang). */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

#include "flexid_MODEL.h"

#include <math.h>

typedef flexid_MODEL_real fx_real;

#define FX_ZERO ((fx_real)0)
#define FX_ONE ((fx_real)1)
#define FX_NAN ((fx_real)NAN)
/* runtime::estimator::SPIKE_SPREADS, SPIKE_WARMUP and 1/SPIKE_RATE. */
#define FX_SPIKE_SPREADS ((fx_real)10)
#define FX_SPIKE_WARMUP 8u
#define FX_SPIKE_MEMORY 64u
/* 1 + runtime::estimator::SPIKE_GROWTH (1 + 1/1024, exact in f32). */
#define FX_SPIKE_GROWTH ((fx_real)1.0009765625)

/* isfinite is a classification macro (no libm call). */
static bool fx_finite(fx_real x) { return isfinite(x) != 0; }
static fx_real fx_abs(fx_real x) { return @FABS@(x); }
static fx_real fx_sqrt(fx_real x) { return @SQRT@(x); }
static uint32_t fx_sat_add(uint32_t a, uint32_t b) { return a > UINT32_MAX - b ? UINT32_MAX : a + b; }

/* ---- Settings (the Rust runtime's `Config`) ---- */
typedef struct {
    flexid_MODEL_method method;
    fx_real sigma_limit, relative_limit, initial, correction, forgetting, bank_forgetting;
    fx_real min_excitation, min_correlation, gamma_step_limit;
    uint32_t fault_blanking;
    fx_real gamma_c_scale, change_threshold, change_forgetting, change_min, change_samples;
    fx_real bank_observer;
    bool gauge_offset;
} fx_config;

/* ---- The output-error bank's types (runtime::bank) ---- */
typedef struct {
    fx_real gain, c1, c0, gain_ratio, d_c1, d_c0;
} fx_bank_mode;
typedef struct {
    fx_real u, dm_du, m;
} fx_coordinate;
typedef struct {
    fx_real estimate, cost, information, energy, damping, damping_information, offset;
} fx_bank_estimate;

/* ---- The PD gain table's types (runtime::gains) ---- */
/* Observer state [θm, θ̇m, δ1, δ̇1, g1, g2, δ2, δ̇2] (runtime::gains). */
#define FX_OBSERVER_STATES 8
typedef struct {
    fx_real phi[FX_OBSERVER_STATES][FX_OBSERVER_STATES];
    fx_real gamma[FX_OBSERVER_STATES];
    fx_real gain[FX_OBSERVER_STATES][2];
    fx_real feedback[FX_OBSERVER_STATES];
} fx_observer;
typedef struct {
    fx_real payload, kp, kv;
    fx_observer observer;
} fx_gain_row;
typedef struct {
    fx_real stiffness, inv_period, derivative_gain, offset_decay;
    bool observer_structure;
    fx_real prefilter_phi[2][2];
    fx_real prefilter_gamma[2];
    uint32_t fault_samples;
    bool exact_handover;
} fx_loop;
/* Rows whose observers run side by side with the exact handover
 * (runtime::gains::HANDOVER_ROWS; the header sizes the state to the table). */
#define FX_HANDOVER_ROWS FLEXID_MODEL_HANDOVER_ROWS

/* @CONSTANTS@ */

/* ======================================================================
 * The output-error bank's kernel (runtime::bank), operation for operation.
 * ====================================================================== */
#if FLEXID_MODEL_HAS_BANK
/* The sums per hypothesis: J, G, H, R, S (runtime::bank::BankSums). */
#define FX_SUMS 5

/* J, G, H with the gauge offset profiled out, inv_weight = 1/W or 0: as
 * they are (runtime::bank::profiled). */
static void fx_profiled(const fx_real s[FX_SUMS], fx_real inv_weight, fx_real out[3]) {
    fx_real r, sv;
    if (inv_weight == FX_ZERO) {
        out[0] = s[0];
        out[1] = s[1];
        out[2] = s[2];
        return;
    }
    r = s[3] * inv_weight;
    sv = s[4] * inv_weight;
    out[0] = s[0] - s[3] * r;
    out[1] = s[1] - s[3] * sv;
    out[2] = s[2] - s[4] * sv;
}

/* The profiled cost J alone (runtime::bank::estimate, cost_of). */
static fx_real fx_cost_of(const fx_real s[FX_SUMS], fx_real inv_weight) {
    return inv_weight == FX_ZERO ? s[0] : s[0] - s[3] * (s[3] * inv_weight);
}

/* The offset R/W, NaN when not estimated (runtime::bank::offset_of). */
static fx_real fx_offset_of(const fx_real s[FX_SUMS], fx_real inv_weight) {
    return inv_weight == FX_ZERO ? FX_NAN : s[3] * inv_weight;
}

/* 1/W, 0 unless W > 0 (runtime::bank::inverse_weight). */
static fx_real fx_inverse_weight(fx_real weight) {
    return weight > FX_ZERO ? FX_ONE / weight : FX_ZERO;
}

/* a1 = c1 - 2 and a2 = 1 - c1 + c0 of a delta-form section
 * (runtime::bank::BankMode). */
static fx_real fx_mode_a1(const fx_bank_mode *m) { return m->c1 - (FX_ONE + FX_ONE); }
static fx_real fx_mode_a2(const fx_bank_mode *m) { return (FX_ONE - m->c1) + m->c0; }

/* One sample of a mode's predictor on the second difference of θm, delta
 * form (runtime::bank::predict). */
static fx_real fx_predict(const fx_bank_mode *m, fx_real s[2], fx_real theta_dd) {
    fx_real gu = m->gain * theta_dd;
    fx_real y = gu + s[0];
    s[0] = s[0] + (gu + gu) - m->c1 * y + s[1];
    s[1] = s[1] + gu - m->c0 * y;
    return y;
}

/* The second difference of θm from its last two values (NaN: none yet;
 * runtime::bank::second_difference). */
static fx_real fx_second_difference(fx_real theta_m, const fx_real history[2]) {
    fx_real x1 = fx_finite(history[0]) ? history[0] : theta_m;
    fx_real x2 = fx_finite(history[1]) ? history[1] : x1;
    return (theta_m - x1) - (x1 - x2);
}

/* One sample through every hypothesis; `shadow` NULL: off. Returns whether
 * the bank is still finite (O(1), see runtime::bank::update). */
static bool fx_bank_update(fx_real (*state)[2][2], fx_real (*sums)[FX_SUMS], fx_real (*shadow)[FX_SUMS],
                           fx_real theta_dd, fx_real gamma_c, fx_real lambda) {
    const uint32_t n = FLEXID_MODEL_BANK_MODES_PER_HYPOTHESIS;
    fx_real total = FX_ZERO;
    uint32_t j, i;
    if (n == 0) return true;
    for (j = 0; j < FX_BANK_ROWS; j++) {
        fx_real pred = FX_ZERO, sens = FX_ZERO, r, rr, rs, ss;
        for (i = 0; i < n; i++) {
            const fx_bank_mode *m = &FX_BANK[j * n + i];
            fx_real (*s)[2] = state[j * n + i];
            fx_real y = fx_predict(m, s[0], theta_dd);
            fx_real w = s[1][0];
            s[1][0] = w + m->d_c1 * y - m->c1 * w + s[1][1];
            s[1][1] = s[1][1] + m->d_c0 * y - m->c0 * w;
            pred = pred + y;
            sens = sens + m->gain_ratio * y - w;
        }
        if (!fx_finite(gamma_c)) continue;
        r = gamma_c - pred;
        rr = r * r;
        rs = r * sens;
        ss = sens * sens;
        sums[j][0] = lambda * sums[j][0] + rr;
        sums[j][1] = lambda * sums[j][1] + rs;
        sums[j][2] = lambda * sums[j][2] + ss;
        sums[j][3] = lambda * sums[j][3] + r;
        sums[j][4] = lambda * sums[j][4] + sens;
        total = total + sums[j][0] + sums[j][2];
        if (shadow != 0) {
            shadow[j][0] = lambda * shadow[j][0] + rr;
            shadow[j][1] = lambda * shadow[j][1] + rs;
            shadow[j][2] = lambda * shadow[j][2] + ss;
            shadow[j][3] = lambda * shadow[j][3] + r;
            shadow[j][4] = lambda * shadow[j][4] + sens;
            total = total + shadow[j][0] + shadow[j][2];
        }
    }
    return fx_finite(total);
}

#define FX_NO_ROW UINT32_MAX

/* The outputs y-1, y-2 a mode's predictor state stands for
 * (runtime::bank::outputs). */
static void fx_mode_outputs(const fx_bank_mode *m, const fx_real s[2], fx_real y[2]) {
    fx_real a1 = fx_mode_a1(m), a2 = fx_mode_a2(m);
    fx_real y1 = (s[0] - s[1]) / a2;
    fx_real y2 = -(s[0] + a1 * y1) / a2;
    if (fx_finite(y1) && fx_finite(y2)) {
        y[0] = y1;
        y[1] = y2;
    } else {
        y[0] = FX_ZERO;
        y[1] = FX_ZERO;
    }
}

/* The predictor state that produced outputs y
 * (runtime::bank::predictor_state). */
static void fx_predictor_state(const fx_bank_mode *m, const fx_real y[2], fx_real s[2]) {
    const fx_real two = FX_ONE + FX_ONE;
    fx_real a2 = fx_mode_a2(m);
    s[0] = (two - m->c1) * y[0] - a2 * y[1];
    s[1] = (FX_ONE - m->c0) * y[0] - a2 * y[1];
}

/* One sample through the observer of row *row (runtime::bank::observe). */
static void fx_bank_observe(uint32_t *row, fx_real (*state)[2], fx_real theta_dd, fx_real gamma_c,
                            fx_real decay) {
    const uint32_t n = FLEXID_MODEL_BANK_MODES_PER_HYPOTHESIS;
    fx_real pred = FX_ZERO;
    uint32_t i;
    bool finite = true;
    if (*row >= FX_BANK_ROWS || n == 0) return;
    for (i = 0; i < n; i++) {
        pred = pred + fx_predict(&FX_BANK[*row * n + i], state[i], theta_dd);
    }
    if (fx_finite(gamma_c)) {
        fx_real r = gamma_c - pred;
        fx_real e = decay - FX_ONE;
        for (i = 0; i < n; i++) {
            const fx_bank_mode *m = &FX_BANK[*row * n + i];
            fx_real l0 = e * fx_mode_a1(m);
            fx_real l1 = e * ((m->c0 + m->c0) - m->c1 + e * fx_mode_a2(m));
            state[i][0] = state[i][0] + l0 * r;
            state[i][1] = state[i][1] + l1 * r;
        }
    }
    for (i = 0; i < n; i++) {
        if (!(fx_finite(state[i][0]) && fx_finite(state[i][1]))) finite = false;
    }
    if (!finite) *row = FX_NO_ROW;
}

/* The observer moves to row `to` (runtime::bank::observer_select). */
static void fx_observer_select(fx_real (*bank)[2][2], uint32_t *row, fx_real (*state)[2],
                               uint32_t to) {
    const uint32_t n = FLEXID_MODEL_BANK_MODES_PER_HYPOTHESIS;
    uint32_t i;
    if (to >= FX_BANK_ROWS) return;
    if (*row < FX_BANK_ROWS) {
        for (i = 0; i < n; i++) {
            fx_real y[2];
            fx_mode_outputs(&FX_BANK[*row * n + i], state[i], y);
            fx_predictor_state(&FX_BANK[to * n + i], y, state[i]);
        }
    } else {
        for (i = 0; i < n; i++) {
            state[i][0] = bank[to * n + i][0][0];
            state[i][1] = bank[to * n + i][0][1];
        }
    }
    *row = to;
}

/* The bank row nearest to payload and damping (runtime::bank::nearest_row). */
static uint32_t fx_nearest_row(fx_real payload, fx_real damping) {
    const uint32_t zs = FLEXID_MODEL_BANK_DAMPINGS;
    uint32_t i, j = 0, z = 0;
    fx_real dist = FX_NAN;
    for (i = 0; i < FX_BANK_K; i++) {
        fx_real d = fx_abs(FX_COORDINATES[i].m - payload);
        if (i == 0 || d < dist) {
            j = i;
            dist = d;
        }
    }
    if (fx_finite(damping)) {
        dist = FX_NAN;
        for (i = 0; i < zs; i++) {
            fx_real d = fx_abs(FX_DAMPINGS[i] - damping);
            if (i == 0 || d < dist) {
                z = i;
                dist = d;
            }
        }
    }
    return z * FX_BANK_K + j;
}

/* Every predictor from the observer's state (runtime::bank::rest). */
static void fx_bank_rest(fx_real (*state)[2][2], uint32_t row, fx_real (*observer)[2]) {
    const uint32_t n = FLEXID_MODEL_BANK_MODES_PER_HYPOTHESIS;
    uint32_t j, k;
    if (n == 0) return;
    for (j = 0; j < FX_BANK_ROWS; j++) {
        for (k = 0; k < n; k++) {
            const fx_bank_mode *m = &FX_BANK[j * n + k];
            fx_real (*s)[2] = state[j * n + k];
            const fx_real two = FX_ONE + FX_ONE;
            fx_real y[2], w1, w2, a2, d_a2;
            if (row < FX_BANK_ROWS) {
                fx_mode_outputs(&FX_BANK[row * n + k], observer[k], y);
            } else {
                y[0] = FX_ZERO;
                y[1] = FX_ZERO;
            }
            w1 = m->gain_ratio * y[0];
            w2 = m->gain_ratio * y[1];
            a2 = fx_mode_a2(m);
            d_a2 = m->d_c0 - m->d_c1;
            fx_predictor_state(m, y, s[0]);
            s[1][0] = m->d_c1 * y[0] + d_a2 * y[1] + (two - m->c1) * w1 - a2 * w2;
            s[1][1] = m->d_c0 * y[0] + d_a2 * y[1] + (FX_ONE - m->c0) * w1 - a2 * w2;
        }
    }
}

static fx_real fx_clamp01(fx_real t) {
    if (!fx_finite(t)) return FX_NAN;
    if (t < FX_ZERO) return FX_ZERO;
    if (t > FX_ONE) return FX_ONE;
    return t;
}

/* The rising root in [0, 1] of qa t² + qb t + qc; NaN if none. */
static fx_real fx_hermite_root(fx_real qa, fx_real qb, fx_real qc) {
    const fx_real two = FX_ONE + FX_ONE;
    const fx_real four = two + two;
    const fx_real eps = (fx_real)1e-12;
    fx_real scale = fx_abs(qa) + fx_abs(qb) + fx_abs(qc);
    fx_real disc, sq, t;
    if (!fx_finite(scale) || scale <= FX_ZERO) return FX_NAN;
    if (fx_abs(qa) <= eps * scale) {
        return qb > FX_ZERO ? fx_clamp01(-qc / qb) : FX_NAN;
    }
    disc = qb * qb - four * qa * qc;
    if (!fx_finite(disc) || disc < FX_ZERO) return FX_NAN;
    sq = fx_sqrt(disc);
    if (qb >= FX_ZERO) {
        fx_real den = sq + qb;
        t = den > FX_ZERO ? -two * qc / den : FX_ZERO;
    } else {
        t = (-qb + sq) / (two * qa);
    }
    return fx_clamp01(t);
}

/* The minimum of the cubic Hermite interpolant of J (runtime::bank::estimate). */
static bool fx_estimate_row(const fx_real (*sums)[FX_SUMS], uint32_t nsums, fx_real energy,
                            fx_real inv_weight, fx_bank_estimate *out) {
    const fx_real two = FX_ONE + FX_ONE;
    const fx_real three = two + FX_ONE;
    const fx_real six = three + three;
    const fx_real four = two + two;
    const fx_coordinate *coords = FX_COORDINATES;
    bool have = false;
    fx_bank_estimate best;
    uint32_t len = FX_BANK_K < nsums ? FX_BANK_K : nsums;
    uint32_t low = 0, j, first, last;
    fx_real low_cost;
    if (len < 2) return false;
    low_cost = fx_cost_of(sums[0], inv_weight);
    for (j = 1; j < len; j++) {
        fx_real c = fx_cost_of(sums[j], inv_weight);
        if (c < low_cost) {
            low = j;
            low_cost = c;
        }
    }
    first = low > 0 ? low - 1 : 0;
    last = low + 1 < len - 1 ? low + 1 : len - 1;
    for (j = first; j < last; j++) {
        fx_real pa[3], pb[3], ja, jb, ua, ub, da, db;
        fx_real tmp, h, qa, qb, qc, t, t2, t3, cost, m, mb, ma, sb, sa;
        const fx_real *near, *near_sums;
        fx_profiled(sums[j], inv_weight, pa);
        fx_profiled(sums[j + 1], inv_weight, pb);
        ja = pa[0];
        jb = pb[0];
        ua = coords[j].u;
        ub = coords[j + 1].u;
        da = -two * pa[1] * coords[j].dm_du;
        db = -two * pb[1] * coords[j + 1].dm_du;
        tmp = ja; ja = jb; jb = tmp;
        tmp = da; da = db; db = tmp;
        if (!(da <= FX_ZERO && db >= FX_ZERO) || (da == FX_ZERO && db == FX_ZERO)) continue;
        h = ua - ub;
        qa = six * ja + three * h * da - six * jb + three * h * db;
        qb = -six * ja - four * h * da + six * jb - two * h * db;
        qc = h * da;
        t = fx_hermite_root(qa, qb, qc);
        if (!fx_finite(t)) continue;
        t2 = t * t;
        t3 = t2 * t;
        cost = (two * t3 - three * t2 + FX_ONE) * ja + (t3 - two * t2 + t) * h * da +
               (three * t2 - two * t3) * jb + (t3 - t2) * h * db;
        near = t < FX_ONE / two ? pb : pa;
        near_sums = t < FX_ONE / two ? sums[j + 1] : sums[j];
        mb = coords[j + 1].m;
        ma = coords[j].m;
        sb = coords[j + 1].dm_du * h;
        sa = coords[j].dm_du * h;
        m = (two * t3 - three * t2 + FX_ONE) * mb + (t3 - two * t2 + t) * sb +
            (three * t2 - two * t3) * ma + (t3 - t2) * sa;
        if (fx_finite(m) && fx_finite(cost) && (!have || cost < best.cost)) {
            best.estimate = m;
            best.cost = cost;
            best.information = near[2];
            best.energy = energy;
            best.damping = FX_NAN;
            best.damping_information = FX_ZERO;
            best.offset = fx_offset_of(near_sums, inv_weight);
            have = true;
        }
    }
    if (!have && low > 0 && low + 1 < len) {
        fx_real p[3], jj, g, hh;
        fx_profiled(sums[low], inv_weight, p);
        jj = p[0];
        g = p[1];
        hh = p[2];
        if (hh > FX_ZERO && fx_finite(jj) && fx_finite(g)) {
            fx_real m = coords[low].m + g / hh;
            fx_real lo = coords[low - 1].m, hi = coords[low + 1].m;
            if (m < lo) {
                m = lo;
            } else if (m > hi) {
                m = hi;
            }
            if (fx_finite(m)) {
                best.estimate = m;
                best.cost = jj - g * g / hh;
                best.information = hh;
                best.energy = energy;
                best.damping = FX_NAN;
                best.damping_information = FX_ZERO;
                best.offset = fx_offset_of(sums[low], inv_weight);
                have = true;
            }
        }
    }
    if (have) *out = best;
    return have;
}

/* The three-point quadratic through (x_i, f_i): value, slope, curvature at x. */
static void fx_quad(const fx_real x3[3], fx_real f0, fx_real f1, fx_real f2, fx_real x,
                    fx_real *value, fx_real *slope, fx_real *curv) {
    const fx_real two = FX_ONE + FX_ONE;
    fx_real x0 = x3[0], x1 = x3[1], x2 = x3[2];
    fx_real d01 = x0 - x1, d02 = x0 - x2, d12 = x1 - x2;
    fx_real c0 = f0 / (d01 * d02), c1 = -f1 / (d01 * d12), c2 = f2 / (d02 * d12);
    *value = c0 * (x - x1) * (x - x2) + c1 * (x - x0) * (x - x2) + c2 * (x - x0) * (x - x1);
    *slope = c0 * (two * x - x1 - x2) + c1 * (two * x - x0 - x2) + c2 * (two * x - x0 - x1);
    *curv = two * (c0 + c1 + c2);
}

/* Payload and damping over the Z × K grid (runtime::bank::estimate_grid). */
static bool fx_estimate_grid(const fx_real (*sums)[FX_SUMS], fx_real energy, fx_real inv_weight,
                             fx_bank_estimate *out) {
    const uint32_t k = FX_BANK_K;
    const uint32_t nz = FLEXID_MODEL_BANK_DAMPINGS;
    fx_bank_estimate rows[16];
    bool have_row[16];
    uint32_t z, i, b = 0, first;
    bool have_best = false;
    fx_real best_cost = FX_ZERO;
    fx_bank_estimate fallback, e0, e1, e2, res;
    fx_real s1, curv, x, cost, m, dm, h, half, information, unused_v, unused_c;
    fx_real xs[3];
    const fx_real two = FX_ONE + FX_ONE;
    if (nz <= 1 || k == 0) return fx_estimate_row(sums, FX_BANK_ROWS, energy, inv_weight, out);
    z = nz < 16 ? nz : 16;
    if (FX_BANK_ROWS / k < z) z = FX_BANK_ROWS / k;
    for (i = 0; i < z; i++) {
        have_row[i] = fx_estimate_row(sums + i * k, k, energy, inv_weight, &rows[i]);
        if (have_row[i] && (!have_best || rows[i].cost < best_cost)) {
            b = i;
            best_cost = rows[i].cost;
            have_best = true;
        }
    }
    if (!have_best) return false;
    fallback = rows[b];
    fallback.damping = FX_DAMPINGS[b];
    if (z < 3) {
        *out = fallback;
        return true;
    }
    first = b > 0 ? b - 1 : 0;
    if (first > z - 3) first = z - 3;
    if (!(have_row[first] && have_row[first + 1] && have_row[first + 2])) {
        *out = fallback;
        return true;
    }
    e0 = rows[first];
    e1 = rows[first + 1];
    e2 = rows[first + 2];
    xs[0] = FX_DAMPINGS[first];
    xs[1] = FX_DAMPINGS[first + 1];
    xs[2] = FX_DAMPINGS[first + 2];
    fx_quad(xs, e0.cost, e1.cost, e2.cost, xs[1], &unused_v, &s1, &curv);
    if (!fx_finite(curv) || curv <= FX_ZERO || !fx_finite(s1)) {
        *out = fallback;
        return true;
    }
    x = xs[1] - s1 / curv;
    if (x < xs[0]) x = xs[0];
    if (x > xs[2]) x = xs[2];
    fx_quad(xs, e0.cost, e1.cost, e2.cost, x, &cost, &unused_v, &unused_c);
    fx_quad(xs, e0.estimate, e1.estimate, e2.estimate, x, &m, &dm, &unused_c);
    h = rows[b].information;
    half = curv / two;
    information = FX_ONE / (FX_ONE / h + dm * dm / half);
    res.estimate = m;
    res.cost = cost;
    res.information = information;
    res.energy = energy;
    res.damping = x;
    res.damping_information = half;
    res.offset = rows[b].offset;
    if (fx_finite(res.estimate) && fx_finite(res.cost) && fx_finite(res.information)) {
        *out = res;
    } else {
        *out = fallback;
    }
    return true;
}
#endif /* FLEXID_MODEL_HAS_BANK */

/* ======================================================================
 * The filters: the four paths (generated above) and the bank's storage.
 * ====================================================================== */
static void fx_filters_reset(flexid_MODEL_estimator *e) {
    uint32_t i;
    for (i = 0; i < FLEXID_MODEL_SECTION_STORAGE; i++) {
        e->sections[i][0] = FX_ZERO;
        e->sections[i][1] = FX_ZERO;
    }
#if FLEXID_MODEL_HAS_BANK
    uint32_t j;
    for (i = 0; i < FLEXID_MODEL_BANK_SECTION_STORAGE; i++) {
        e->bank_state[i][0][0] = FX_ZERO;
        e->bank_state[i][0][1] = FX_ZERO;
        e->bank_state[i][1][0] = FX_ZERO;
        e->bank_state[i][1][1] = FX_ZERO;
    }
    for (i = 0; i < FLEXID_MODEL_BANK_ROW_STORAGE; i++) {
        for (j = 0; j < FX_SUMS; j++) {
            e->bank_sums[i][j] = FX_ZERO;
            e->bank_shadow[i][j] = FX_ZERO;
        }
    }
    e->bank_finite = true;
    for (i = 0; i < FLEXID_MODEL_BANK_MODE_STORAGE; i++) {
        e->bank_observer[i][0] = FX_ZERO;
        e->bank_observer[i][1] = FX_ZERO;
    }
    e->bank_observer_row = FX_NO_ROW;
#endif
}

static void fx_bank_restart(flexid_MODEL_estimator *e) {
#if FLEXID_MODEL_HAS_BANK
    uint32_t i, j;
    for (i = 0; i < FLEXID_MODEL_BANK_ROW_STORAGE; i++) {
        for (j = 0; j < FX_SUMS; j++) e->bank_sums[i][j] = FX_ZERO;
    }
#else
    (void)e;
#endif
}

static void fx_bank_shadow_restart(flexid_MODEL_estimator *e) {
#if FLEXID_MODEL_HAS_BANK
    uint32_t i, j;
    for (i = 0; i < FLEXID_MODEL_BANK_ROW_STORAGE; i++) {
        for (j = 0; j < FX_SUMS; j++) e->bank_shadow[i][j] = FX_ZERO;
    }
#else
    (void)e;
#endif
}

static void fx_bank_adopt_shadow(flexid_MODEL_estimator *e) {
#if FLEXID_MODEL_HAS_BANK
    uint32_t i;
    for (i = 0; i < FLEXID_MODEL_BANK_ROW_STORAGE; i++) {
        e->bank_sums[i][0] = e->bank_shadow[i][0];
        e->bank_sums[i][1] = e->bank_shadow[i][1];
        e->bank_sums[i][2] = e->bank_shadow[i][2];
    }
#else
    (void)e;
#endif
}

/* The bank's predictors from the observer's state (runtime::estimator,
 * bank_rest). */
static void fx_bank_rest_at(flexid_MODEL_estimator *e) {
#if FLEXID_MODEL_HAS_BANK
    fx_bank_rest(e->bank_state, e->bank_observer_row, e->bank_observer);
#else
    (void)e;
#endif
}

/* ======================================================================
 * The estimator (runtime::estimator), operation for operation.
 * ====================================================================== */
static void fx_restart_window(flexid_MODEL_estimator *e) {
    uint32_t i;
    for (i = 0; i < FLEXID_MODEL_WINDOW; i++) e->window[i] = FX_CONFIG.initial;
    e->head = 0;
    e->filled = 0;
    e->s_nd = FX_ZERO;
    e->s_dd = FX_ZERO;
    e->excitation = FX_ZERO;
    e->c_nn = FX_ZERO;
    e->c_dd = FX_ZERO;
    e->c_nd = FX_ZERO;
    e->bank_level[0] = FX_ZERO;
    e->bank_level[1] = FX_ZERO;
    fx_bank_restart(e);
    e->detector_g = FX_ZERO;
    e->detector_h = FX_ZERO;
    e->detector_v = FX_ZERO;
}

static void fx_restart_shadow(flexid_MODEL_estimator *e) {
    fx_bank_shadow_restart(e);
    e->shadow_energy = FX_ZERO;
    e->shadow_weight = FX_ZERO;
    e->shadow_level = FX_ZERO;
}

static void fx_rearm_for(flexid_MODEL_estimator *e, flexid_MODEL_identification why) {
    fx_restart_window(e);
    fx_restart_shadow(e);
    e->status = FLEXID_MODEL_RUNNING;
    e->cause = (uint8_t)why;
    e->event = (uint8_t)why;
    e->watching = false;
}

static void fx_rearm_adopting_shadow(flexid_MODEL_estimator *e) {
    fx_restart_window(e);
    fx_bank_adopt_shadow(e);
    e->c_nn = e->shadow_energy;
    e->bank_level[0] = e->shadow_level;
    e->bank_level[1] = e->shadow_weight;
    e->status = FLEXID_MODEL_RUNNING;
    e->cause = FLEXID_MODEL_CHANGE_DETECTED;
    e->event = FLEXID_MODEL_CHANGE_DETECTED;
    e->watching = false;
}

static void fx_stats(const flexid_MODEL_estimator *e, fx_real *mean, fx_real *std) {
    const uint32_t len = FLEXID_MODEL_WINDOW;
    fx_real sum = FX_ZERO, n, ss = FX_ZERO, dof;
    uint32_t i;
    for (i = 0; i < len; i++) sum = sum + e->window[i];
    n = (fx_real)len;
    *mean = sum / n;
    for (i = 0; i < len; i++) {
        fx_real d = e->window[i] - *mean;
        ss = ss + d * d;
    }
    dof = len > 1 ? (fx_real)(len - 1) : FX_ONE;
    *std = fx_sqrt(ss / dof);
}

static void fx_set_status(flexid_MODEL_step *s, const flexid_MODEL_estimator *e) {
    s->status = (flexid_MODEL_status)e->status;
    s->converged_sample = e->status == FLEXID_MODEL_CONVERGED ? e->converged_sample : 0;
    s->converged_estimate = e->status == FLEXID_MODEL_CONVERGED ? e->converged_estimate : FX_NAN;
}

static flexid_MODEL_step fx_step(const flexid_MODEL_estimator *e, fx_real n, fx_real d,
                                 fx_real inst, bool accepted) {
    flexid_MODEL_step s;
    fx_real mean, std;
    fx_stats(e, &mean, &std);
    mean = mean - FX_CONFIG.correction;
    s.n = n;
    s.d = d;
    s.instantaneous = inst;
    s.mean = mean;
    s.estimate = e->status == FLEXID_MODEL_CONVERGED ? e->converged_estimate : mean;
    s.std = std;
    s.accepted = accepted;
    fx_set_status(&s, e);
    s.damping = FX_NAN;
    s.damping_information = FX_ZERO;
    s.gauge_offset = FX_NAN;
    s.change = FX_ZERO;
    s.change_delta = FX_ZERO;
    s.rearm = FLEXID_MODEL_NO_REARM;
    return s;
}

/* The window, the stopping rule and the step, common to every method. */
static flexid_MODEL_step fx_finish(flexid_MODEL_estimator *e, uint32_t k, fx_real n, fx_real d,
                                   fx_real inst, bool correlated, bool accepted) {
    const uint32_t len = FLEXID_MODEL_WINDOW;
    flexid_MODEL_step s;
    fx_real mean, std, est;
    if (fx_finite(inst) && len > 0) {
        uint32_t h = e->head % len;
        e->window[h] = inst;
        e->head = (h + 1) % len;
        e->filled = fx_sat_add(e->filled, 1);
        if (e->filled > len) e->filled = len;
    }
    fx_stats(e, &mean, &std);
    est = (e->method == FLEXID_MODEL_RATIO ? mean : inst) - FX_CONFIG.correction;
    if (e->status == FLEXID_MODEL_RUNNING && e->filled >= len && len > 0 &&
        std < FX_CONFIG.sigma_limit &&
        (FX_CONFIG.relative_limit <= FX_ZERO || std < FX_CONFIG.relative_limit * fx_abs(est)) &&
        e->excitation >= FX_CONFIG.min_excitation && correlated && fx_finite(est)) {
        e->status = FLEXID_MODEL_CONVERGED;
        e->converged_sample = k;
        e->converged_estimate = est;
    }
    s.n = n;
    s.d = d;
    s.instantaneous = inst;
    s.mean = mean - FX_CONFIG.correction;
    s.estimate = est;
    s.std = std;
    s.accepted = accepted;
    fx_set_status(&s, e);
    s.damping = FX_NAN;
    s.damping_information = FX_ZERO;
    s.gauge_offset = FX_NAN;
    s.change = FX_ZERO;
    s.change_delta = FX_ZERO;
    s.rearm = FLEXID_MODEL_NO_REARM;
    return s;
}

/* The equation-error methods' change detection (runtime::change). */
static void fx_watch(flexid_MODEL_estimator *e, flexid_MODEL_step *step, bool has_residual,
                     fx_real r, fx_real sens) {
    fx_real estimate, lambda, rs, g, h, v, statistic, delta;
    if (FX_CONFIG.change_threshold <= FX_ZERO) return;
    if (e->status != FLEXID_MODEL_CONVERGED) return;
    estimate = e->converged_estimate;
    if (!e->watching) {
        e->watching = true;
        e->detector_g = e->detector_h = e->detector_v = FX_ZERO;
        return;
    }
    if (!has_residual) return;
    lambda = FX_CONFIG.change_forgetting;
    rs = r * sens;
    g = lambda * e->detector_g + rs;
    h = lambda * e->detector_h + sens * sens;
    v = lambda * e->detector_v + rs * rs;
    if (!(fx_finite(g) && fx_finite(h) && fx_finite(v))) {
        e->detector_g = e->detector_h = e->detector_v = FX_ZERO;
        statistic = FX_ZERO;
        delta = FX_ZERO;
    } else {
        e->detector_g = g;
        e->detector_h = h;
        e->detector_v = v;
        statistic = v > FX_ZERO ? (g / v) * g : FX_ZERO;
        delta = h > FX_ZERO ? g / h : FX_ZERO;
        if (!fx_finite(statistic)) statistic = FX_ZERO;
        if (!fx_finite(delta)) delta = FX_ZERO;
    }
    step->change = statistic;
    step->change_delta = delta;
    if (statistic >= FX_CONFIG.change_threshold &&
        fx_abs(delta) >= FX_CONFIG.change_min * fx_abs(estimate)) {
        fx_rearm_for(e, FLEXID_MODEL_CHANGE_DETECTED);
        fx_set_status(step, e);
    }
}

#if FLEXID_MODEL_HAS_BANK
/* oe's change detection: the shadow's estimate against the payload in use. */
/* The energy about the mean and 1/W with the gauge offset estimated, else
 * as they are (runtime::estimator, centred). */
static void fx_centred(fx_real energy, fx_real level, fx_real weight, fx_real *out_energy,
                       fx_real *inv_weight) {
    fx_real inv;
    if (!FX_CONFIG.gauge_offset) {
        *out_energy = energy;
        *inv_weight = FX_ZERO;
        return;
    }
    inv = fx_inverse_weight(weight);
    *out_energy = energy - level * (level * inv);
    *inv_weight = inv;
}

static void fx_watch_bank(flexid_MODEL_estimator *e, flexid_MODEL_step *step) {
    fx_bank_estimate b;
    fx_real estimate, fit, var, delta, t, energy, inv_weight;
    bool enough;
    if (e->status != FLEXID_MODEL_CONVERGED) return;
    estimate = e->converged_estimate;
    if (!e->watching) {
        e->watching = true;
        return;
    }
    fx_centred(e->shadow_energy, e->shadow_level, e->shadow_weight, &energy, &inv_weight);
    if (!fx_estimate_grid((const fx_real(*)[FX_SUMS])e->bank_shadow, energy, inv_weight, &b)) return;
    fit = FX_ONE - b.cost / b.energy;
    enough = fit >= FX_CONFIG.min_correlation && e->shadow_weight >= FX_CONFIG.change_samples;
    if (!enough) return;
    var = (b.cost / e->shadow_weight) / b.information;
    delta = b.estimate - (estimate + FX_CONFIG.correction);
    t = (delta / var) * delta;
    if (!(fx_finite(t) && fx_finite(delta))) return;
    step->change = t;
    step->change_delta = delta;
    if (t >= FX_CONFIG.change_threshold && fx_abs(delta) >= FX_CONFIG.change_min * fx_abs(estimate)) {
        fx_rearm_adopting_shadow(e);
        fx_set_status(step, e);
    }
}

/* The output-error path (runtime::estimator, update_bank). */
static flexid_MODEL_step fx_update_bank(flexid_MODEL_estimator *e, uint32_t k, fx_real theta_dd,
                                        fx_real gamma_c, bool accepted) {
    const fx_real lam = FX_CONFIG.bank_forgetting;
    const bool detecting = FX_CONFIG.change_threshold > FX_ZERO;
    fx_bank_estimate b;
    bool have, correlated, running;
    fx_real n, d, inst, fit, energy, inv_weight;
    flexid_MODEL_step step;
    if (fx_finite(gamma_c)) {
        fx_real en = lam * e->c_nn + gamma_c * gamma_c;
        fx_real l0 = lam * e->bank_level[0] + gamma_c;
        fx_real l1 = lam * e->bank_level[1] + FX_ONE;
        if (fx_finite(en)) {
            e->c_nn = en;
            e->bank_level[0] = l0;
            e->bank_level[1] = l1;
        } else {
            e->c_nn = FX_ZERO;
            e->bank_level[0] = FX_ZERO;
            e->bank_level[1] = FX_ZERO;
        }
        if (detecting) {
            fx_real se = lam * e->shadow_energy + gamma_c * gamma_c;
            fx_real sw = lam * e->shadow_weight + FX_ONE;
            fx_real sl = lam * e->shadow_level + gamma_c;
            if (fx_finite(se) && fx_finite(sw)) {
                e->shadow_energy = se;
                e->shadow_weight = sw;
                e->shadow_level = sl;
            } else {
                e->shadow_energy = FX_ZERO;
                e->shadow_weight = FX_ZERO;
                e->shadow_level = FX_ZERO;
            }
        }
    }
    fx_centred(e->c_nn, e->bank_level[0], e->bank_level[1], &energy, &inv_weight);
    e->bank_finite = fx_bank_update(e->bank_state, e->bank_sums, detecting ? e->bank_shadow : 0,
                                    theta_dd, gamma_c, lam);
    have = fx_estimate_grid((const fx_real(*)[FX_SUMS])e->bank_sums, energy, inv_weight, &b);
    if (!e->bank_finite) {
        e->faults = fx_sat_add(e->faults, 1);
        fx_filters_reset(e);
        fx_restart_window(e);
        return fx_step(e, FX_NAN, FX_NAN, FX_NAN, false);
    }
    if (have) {
        n = b.cost;
        d = b.information;
        inst = b.estimate;
        fit = FX_ONE - b.cost / b.energy;
    } else {
        n = d = inst = fit = FX_NAN;
    }
    e->excitation = fx_finite(d) ? d : FX_ZERO;
    correlated = !e->bank_broken &&
                 (FX_CONFIG.min_correlation <= FX_ZERO || fit >= FX_CONFIG.min_correlation);
    running = e->status == FLEXID_MODEL_RUNNING;
    step = fx_finish(e, k, n, d, inst, correlated, accepted);
    if (have) {
        step.damping = b.damping;
        step.damping_information = b.damping_information;
        step.gauge_offset = b.offset;
        if (running && e->status == FLEXID_MODEL_CONVERGED && FX_CONFIG.bank_observer > FX_ZERO) {
            /* The observer follows the identified arm. */
            fx_observer_select(e->bank_state, &e->bank_observer_row, e->bank_observer,
                               fx_nearest_row(b.estimate, b.damping));
        }
    }
    if (detecting) fx_watch_bank(e, &step);
    return step;
}
#endif /* FLEXID_MODEL_HAS_BANK */

static flexid_MODEL_step fx_update_inner(flexid_MODEL_estimator *e, fx_real theta_m,
                                         fx_real gamma_c) {
    const fx_real floor_limit = FX_CONFIG.gamma_step_limit;
    const fx_real two = FX_ONE + FX_ONE;
    fx_real scaled, limit, innovation = FX_NAN;
    bool armed;
    uint32_t k;
    fx_real raw_theta, n, d, z, inst, lam;
    bool jump = false, level = false, slew = false, confirmed, prev_has, new_level, spike;
    bool accepted, missing, correlated;
    fx_real prev;
    flexid_MODEL_step step;
    gamma_c = gamma_c * FX_CONFIG.gamma_c_scale;
    k = e->samples;
    e->samples = fx_sat_add(e->samples, 1);
    if (!e->has_theta_zero && fx_finite(theta_m) && fx_finite(gamma_c)) {
        e->has_theta_zero = true;
        e->theta_zero = theta_m;
    }
    if (e->has_theta_zero) theta_m = theta_m - e->theta_zero;
    raw_theta = theta_m;
    /* Sensor faults: the spike test follows Γc's trend, its limit the larger
     * of the floor and FX_SPIKE_SPREADS innovation spreads (runtime::estimator). */
    scaled = FX_SPIKE_SPREADS * e->spread;
    limit = scaled > floor_limit ? scaled : floor_limit;
    if (e->innovations >= FX_SPIKE_MEMORY) {
        fx_real most = e->spike_limit * FX_SPIKE_GROWTH;
        if (limit > most) limit = most;
    }
    e->spike_limit = limit;
    if (e->has_last_good) {
        fx_real steps = e->has_candidate ? two : FX_ONE;
        innovation = fx_abs(gamma_c - (e->last_gamma + e->slope * steps));
    }
    armed = e->innovations >= FX_SPIKE_WARMUP;
    jump = floor_limit > FX_ZERO && armed && innovation > limit;
    if (floor_limit > FX_ZERO && fx_finite(innovation)) {
        /* A rejected reading counts as at most twice the spread. */
        fx_real clip = !armed ? FX_SPIKE_SPREADS * limit : (jump ? two * e->spread : limit);
        fx_real term = innovation > clip ? clip : innovation;
        fx_real weight;
        if (e->innovations < FX_SPIKE_MEMORY) e->innovations += 1;
        /* 1/k while learning, then 1/64 itself (exact: no division). */
        weight = e->innovations < FX_SPIKE_MEMORY ? FX_ONE / (fx_real)e->innovations
                                                  : (fx_real)0.015625;
        e->spread = e->spread + weight * (term - e->spread);
    }
    if (jump && e->has_candidate && e->has_last_good) {
        fx_real c = e->candidate, g = e->last_gamma;
        level = fx_abs(gamma_c - c) <= limit;
        slew = fx_abs(gamma_c - (c + (c - g))) <= limit;
    }
    confirmed = level || slew;
    prev_has = e->has_candidate;
    prev = e->candidate;
    if (jump && !confirmed) {
        e->has_candidate = true;
        e->candidate = gamma_c;
    } else {
        e->has_candidate = false;
    }
    new_level = level && !slew;
    if (new_level) {
        e->faults = fx_sat_add(e->faults, 1);
        e->blank = FX_CONFIG.fault_blanking;
    }
    spike = jump && !confirmed;
    accepted = !new_level;
    missing = !fx_finite(theta_m) || !fx_finite(gamma_c);
    if (missing) e->blank = FX_CONFIG.fault_blanking;
    if (e->blank > 0) {
        e->blank -= 1;
        fx_restart_window(e);
    }
    if (missing || spike) {
        e->faults = fx_sat_add(e->faults, 1);
        fx_restart_window(e);
        accepted = false;
        if (!e->has_last_good) return fx_step(e, FX_NAN, FX_NAN, FX_NAN, false);
        theta_m = e->last_theta;
        gamma_c = e->last_gamma;
    } else {
        bool has_from = false;
        fx_real from = FX_ZERO;
        if (confirmed && prev_has) {
            has_from = true;
            from = prev;
        } else if (e->has_last_good) {
            has_from = true;
            from = e->last_gamma;
        }
        if (has_from) {
            fx_real dd = gamma_c - from;
            fx_real s = (e->slope + dd) / two;
            e->slope = fx_finite(s) ? s : FX_ZERO;
        }
        e->has_last_good = true;
        e->last_theta = theta_m;
        e->last_gamma = gamma_c;
    }
    if (e->method == FLEXID_MODEL_OE) {
#if FLEXID_MODEL_HAS_BANK
        fx_real th = fx_finite(raw_theta) ? raw_theta : theta_m;
        fx_real g = (missing || spike) ? FX_NAN : gamma_c;
        if (!fx_finite(raw_theta)) e->bank_broken = true;
        fx_real dd = fx_second_difference(th, e->bank_theta);
        e->bank_theta[1] = e->bank_theta[0];
        e->bank_theta[0] = th;
        if (FX_CONFIG.bank_observer > FX_ZERO) {
            fx_bank_observe(&e->bank_observer_row, e->bank_observer, dd, g, FX_CONFIG.bank_observer);
        }
        return fx_update_bank(e, k, dd, g, accepted);
#else
        return fx_step(e, FX_NAN, FX_NAN, FX_NAN, false);
#endif
    }
    if (e->method == FLEXID_MODEL_IV) {
        fx_real p[4];
        fx_paths(e->sections, theta_m, gamma_c, p);
        n = p[0] + p[1];
        d = p[2] + p[3];
        z = p[2];
    } else {
        fx_filters(e->sections, theta_m, gamma_c, &n, &d);
        z = d;
    }
    if (!fx_finite(n) || !fx_finite(d)) {
        e->faults = fx_sat_add(e->faults, 1);
        fx_filters_reset(e);
        fx_restart_window(e);
        return fx_step(e, n, d, FX_NAN, false);
    }
    if (e->method == FLEXID_MODEL_RATIO) {
        inst = n / d;
    } else {
        lam = FX_CONFIG.forgetting;
        e->s_nd = lam * e->s_nd + n * z;
        e->s_dd = lam * e->s_dd + d * z;
        if (!fx_finite(e->s_nd) || !fx_finite(e->s_dd)) {
            e->s_nd = FX_ZERO;
            e->s_dd = FX_ZERO;
            inst = FX_NAN;
        } else {
            inst = e->s_nd / e->s_dd;
        }
    }
    if (FX_CONFIG.min_excitation > FX_ZERO) {
        const uint32_t len = FLEXID_MODEL_WINDOW;
        fx_real a = len > 0 ? FX_ONE / (fx_real)len : FX_ONE;
        fx_real ex = e->excitation + a * (d * d - e->excitation);
        e->excitation = fx_finite(ex) ? ex : FX_ZERO;
    }
    lam = FX_CONFIG.forgetting;
    e->c_nn = lam * e->c_nn + n * n;
    e->c_dd = lam * e->c_dd + d * d;
    e->c_nd = lam * e->c_nd + n * d;
    if (!(fx_finite(e->c_nn) && fx_finite(e->c_dd) && fx_finite(e->c_nd))) {
        e->c_nn = FX_ZERO;
        e->c_dd = FX_ZERO;
        e->c_nd = FX_ZERO;
    }
    correlated = FX_CONFIG.min_correlation <= FX_ZERO ||
                 (e->c_nd / e->c_nn) * (e->c_nd / e->c_dd) >= FX_CONFIG.min_correlation;
    step = fx_finish(e, k, n, d, inst, correlated, accepted);
    if (FX_CONFIG.change_threshold <= FX_ZERO) return step;
    if (e->status == FLEXID_MODEL_CONVERGED && accepted) {
        fx_real m = e->converged_estimate + FX_CONFIG.correction;
        fx_watch(e, &step, true, n - m * d, d);
    } else {
        fx_watch(e, &step, false, FX_ZERO, FX_ZERO);
    }
    return step;
}

/* ---- The public estimator API ---- */
bool flexid_MODEL_init_method(flexid_MODEL_estimator *e, flexid_MODEL_method method) {
    if (method != FLEXID_MODEL_RATIO && method != FLEXID_MODEL_LSQ && method != FLEXID_MODEL_IV &&
        method != FLEXID_MODEL_OE)
        return false;
    if (method == FLEXID_MODEL_OE && !FLEXID_MODEL_HAS_BANK) return false;
    e->method = (uint8_t)method;
    flexid_MODEL_reset(e);
    return true;
}

void flexid_MODEL_init(flexid_MODEL_estimator *e) { (void)flexid_MODEL_init_method(e, FX_CONFIG.method); }

void flexid_MODEL_reset(flexid_MODEL_estimator *e) {
    fx_filters_reset(e);
    fx_restart_window(e);
    e->samples = 0;
    e->faults = 0;
    e->status = FLEXID_MODEL_RUNNING;
    e->converged_sample = 0;
    e->converged_estimate = FX_NAN;
    e->has_last_good = false;
    e->last_theta = FX_ZERO;
    e->last_gamma = FX_ZERO;
    e->slope = FX_ZERO;
    e->spread = FX_ZERO;
    e->innovations = 0;
    e->spike_limit = FX_ZERO;
    e->has_candidate = false;
    e->candidate = FX_ZERO;
    e->blank = 0;
    e->has_theta_zero = false;
    e->theta_zero = FX_ZERO;
    e->bank_broken = false;
    e->cause = FLEXID_MODEL_INITIAL;
    e->event = FLEXID_MODEL_NO_REARM;
    e->watching = false;
    e->shadow_energy = FX_ZERO;
    e->shadow_weight = FX_ZERO;
    e->shadow_level = FX_ZERO;
#if FLEXID_MODEL_HAS_BANK
    e->bank_theta[0] = FX_NAN;
    e->bank_theta[1] = FX_NAN;
#endif
}

void flexid_MODEL_rearm(flexid_MODEL_estimator *e) {
    fx_bank_rest_at(e);
    fx_rearm_for(e, FLEXID_MODEL_REARMED);
}

void flexid_MODEL_move_started(flexid_MODEL_estimator *e) {
    if (FX_CONFIG.change_threshold <= FX_ZERO || e->method != FLEXID_MODEL_OE) return;
    fx_bank_rest_at(e);
    fx_restart_shadow(e);
}

flexid_MODEL_step flexid_MODEL_update(flexid_MODEL_estimator *e, fx_real theta_m, fx_real gamma_c) {
    flexid_MODEL_step s = fx_update_inner(e, theta_m, gamma_c);
    if (e->event != FLEXID_MODEL_NO_REARM) {
        s.rearm = (flexid_MODEL_identification)e->event;
        e->event = FLEXID_MODEL_NO_REARM;
    }
    return s;
}

bool flexid_MODEL_estimate(const flexid_MODEL_estimator *e, fx_real *payload_kg) {
    if (e->status != FLEXID_MODEL_CONVERGED) return false;
    if (payload_kg != 0) *payload_kg = e->converged_estimate;
    return true;
}

flexid_MODEL_method flexid_MODEL_method_in_use(const flexid_MODEL_estimator *e) {
    return (flexid_MODEL_method)e->method;
}

const char *flexid_MODEL_method_name(flexid_MODEL_method method) {
    switch (method) {
    case FLEXID_MODEL_RATIO:
        return "ratio";
    case FLEXID_MODEL_LSQ:
        return "lsq";
    case FLEXID_MODEL_IV:
        return "iv";
    case FLEXID_MODEL_OE:
        return "oe";
    }
    return "?";
}

#if FLEXID_MODEL_HAS_CONTROLLER
/* ======================================================================
 * The adaptive controller (runtime::adaptive, runtime::gains).
 * ====================================================================== */
static int32_t fx_nearest(fx_real payload) {
    int32_t best = -1;
    fx_real best_ratio = FX_ZERO;
    uint32_t i;
    if (!fx_finite(payload) || payload <= FX_ZERO) return -1;
    for (i = 0; i < FLEXID_MODEL_GAIN_ROWS; i++) {
        fx_real p = FX_GAINS[i].payload, ratio;
        if (!fx_finite(p) || p <= FX_ZERO) continue;
        ratio = p > payload ? p / payload : payload / p;
        if (best < 0 || ratio < best_ratio) {
            best = (int32_t)i;
            best_ratio = ratio;
        }
    }
    return best;
}

static bool fx_interpolate(fx_real payload, fx_real *kp, fx_real *kv) {
    const uint32_t nrows = FLEXID_MODEL_GAIN_ROWS;
    uint32_t i;
    if (!fx_finite(payload) || nrows == 0) return false;
    if (payload <= FX_GAINS[0].payload) {
        *kp = FX_GAINS[0].kp;
        *kv = FX_GAINS[0].kv;
        return true;
    }
    if (payload >= FX_GAINS[nrows - 1].payload) {
        *kp = FX_GAINS[nrows - 1].kp;
        *kv = FX_GAINS[nrows - 1].kv;
        return true;
    }
    for (i = 0; i + 1 < nrows; i++) {
        const fx_gain_row *a = &FX_GAINS[i], *b = &FX_GAINS[i + 1];
        if (payload >= a->payload && payload <= b->payload) {
            fx_real span = b->payload - a->payload;
            fx_real f = span > FX_ZERO ? (payload - a->payload) / span : FX_ZERO;
            *kp = a->kp + f * (b->kp - a->kp);
            *kv = a->kv + f * (b->kv - a->kv);
            return true;
        }
    }
    *kp = FX_GAINS[nrows - 1].kp;
    *kv = FX_GAINS[nrows - 1].kv;
    return true;
}

static const fx_gain_row *fx_row(const flexid_MODEL_controller *c) {
    if (c->row >= 0 && (uint32_t)c->row < FLEXID_MODEL_GAIN_ROWS) return &FX_GAINS[c->row];
    return &FX_NOMINAL;
}

static fx_real fx_law(fx_real kp, fx_real kv, fx_real theta_t_ref, fx_real theta_hat, fx_real rate) {
    return theta_t_ref + kp * (theta_t_ref - theta_hat) - kv * rate;
}

/* The row's state feedback beside the PD law (runtime::gains::Observer::correction). */
static fx_real fx_correction(const fx_gain_row *r, const fx_real *xc) {
    fx_real acc = FX_ZERO;
    uint32_t j;
    if (!FX_LOOP.observer_structure) return FX_ZERO;
    for (j = 0; j < FX_OBSERVER_STATES; j++) acc = acc + r->observer.feedback[j] * xc[j];
    return acc;
}

static void fx_controller_clear(flexid_MODEL_controller *c) {
    uint32_t i, j;
    c->kp = FX_NOMINAL.kp;
    c->kv = FX_NOMINAL.kv;
    c->source = FLEXID_MODEL_GAINS_NOMINAL;
    c->source_payload = FX_ZERO;
    c->source_sample = 0;
    c->source_reason = FLEXID_MODEL_INITIAL;
    c->fault_sample = 0;
    c->row = -1;
    c->prev_theta = FX_ZERO;
    c->dtheta = FX_ZERO;
    c->started = false;
    c->offset = FX_ZERO;
    for (i = 0; i < FX_OBSERVER_STATES; i++) c->xhat[i] = FX_ZERO;
    for (j = 0; j < FX_HANDOVER_ROWS; j++)
        for (i = 0; i < FX_OBSERVER_STATES; i++) c->xrows[j][i] = FX_ZERO;
    c->xf[0] = FX_ZERO;
    c->xf[1] = FX_ZERO;
    c->gamma_held = FX_ZERO;
    c->last_u = FX_ZERO;
    c->rejects = 0;
    c->k = 0;
    c->pending = true;
    c->last_ref = FX_ZERO;
}

bool flexid_MODEL_controller_init_method(flexid_MODEL_controller *c, bool adapt,
                                         flexid_MODEL_method method) {
    if (!flexid_MODEL_init_method(&c->estimator, method)) return false;
    c->adapt = adapt;
    fx_controller_clear(c);
    return true;
}

void flexid_MODEL_controller_init(flexid_MODEL_controller *c, bool adapt) {
    (void)flexid_MODEL_controller_init_method(c, adapt, FX_CONFIG.method);
}

void flexid_MODEL_controller_reset(flexid_MODEL_controller *c) {
    flexid_MODEL_reset(&c->estimator);
    fx_controller_clear(c);
}

void flexid_MODEL_controller_rearm(flexid_MODEL_controller *c) {
    if (c->source == FLEXID_MODEL_GAINS_FAULT) return;
    flexid_MODEL_rearm(&c->estimator);
    c->pending = true;
}

flexid_MODEL_control flexid_MODEL_controller_update(flexid_MODEL_controller *c, fx_real theta_t_ref,
                                                    fx_real theta_m, fx_real gamma_c) {
    const fx_real cs = FX_LOOP.stiffness;
    flexid_MODEL_control out;
    flexid_MODEL_step step;
    bool accepted, theta_ok;
    uint32_t k, i, j, r, rows;
    fx_real gamma_in, theta_hat, rate, u;
    fx_real xc[FX_OBSERVER_STATES];
    if (c->started && theta_t_ref != c->last_ref) flexid_MODEL_move_started(&c->estimator);
    c->last_ref = theta_t_ref;
    step = flexid_MODEL_update(&c->estimator, theta_m, gamma_c);
    if (step.rearm == FLEXID_MODEL_CHANGE_DETECTED) c->pending = true;
    gamma_c = gamma_c * FX_CONFIG.gamma_c_scale;
    accepted = step.accepted && fx_finite(gamma_c);
    theta_ok = fx_finite(theta_m);
    k = c->k;
    c->k = fx_sat_add(c->k, 1);
    if (accepted) {
        c->rejects = c->rejects > 0 ? c->rejects - 1 : 0;
    } else {
        c->rejects = fx_sat_add(c->rejects, 4);
    }
    if (c->source != FLEXID_MODEL_GAINS_FAULT &&
        c->rejects >= (FX_LOOP.fault_samples > UINT32_MAX / 4 ? UINT32_MAX : FX_LOOP.fault_samples * 4)) {
        c->source = FLEXID_MODEL_GAINS_FAULT;
        c->fault_sample = k;
    }
    gamma_in = accepted ? gamma_c : c->gamma_held;
    c->gamma_held = gamma_in;
    if (!c->started) {
        fx_real th = theta_ok ? theta_m : FX_ZERO;
        c->xhat[0] = th;
        c->xhat[1] = FX_ZERO;
        c->xhat[2] = FX_ZERO - gamma_in / cs;
        c->xhat[3] = FX_ZERO;
        c->xhat[4] = gamma_in;
        c->xhat[5] = gamma_in;
        c->xhat[6] = FX_ZERO;
        c->xhat[7] = FX_ZERO;
        c->xf[0] = gamma_in;
        c->xf[1] = gamma_in;
        for (r = 0; r < FX_HANDOVER_ROWS; r++)
            for (i = 0; i < FX_OBSERVER_STATES; i++) c->xrows[r][i] = c->xhat[i];
        c->last_u = th;
    }
    rows = 0;
    if (FX_LOOP.exact_handover && FX_LOOP.observer_structure)
        rows = FLEXID_MODEL_GAIN_ROWS < FX_HANDOVER_ROWS ? FLEXID_MODEL_GAIN_ROWS : FX_HANDOVER_ROWS;
    for (i = 0; i < FX_OBSERVER_STATES; i++) xc[i] = c->xhat[i];
    if (FX_LOOP.observer_structure) {
        const fx_observer *o = &fx_row(c)->observer;
        fx_real e1 = theta_ok ? theta_m - c->xhat[0] : FX_ZERO;
        fx_real e2 = c->xf[1] - c->xhat[5];
        for (i = 0; i < FX_OBSERVER_STATES; i++) xc[i] = xc[i] + o->gain[i][0] * e1 + o->gain[i][1] * e2;
        for (r = 0; r < rows; r++) {
            const fx_observer *orow = &FX_GAINS[r].observer;
            fx_real f1 = theta_ok ? theta_m - c->xrows[r][0] : FX_ZERO;
            fx_real f2 = c->xf[1] - c->xrows[r][5];
            for (i = 0; i < FX_OBSERVER_STATES; i++)
                c->xrows[r][i] = c->xrows[r][i] + orow->gain[i][0] * f1 + orow->gain[i][1] * f2;
        }
        theta_hat = xc[0] + xc[2] + xc[6];
        rate = xc[1] + xc[3] + xc[7];
    } else {
        theta_hat = theta_m - gamma_c / cs;
        if (!fx_finite(theta_hat) || !accepted) theta_hat = c->prev_theta;
        if (c->started) {
            fx_real raw = (theta_hat - c->prev_theta) * FX_LOOP.inv_period;
            fx_real dd = c->dtheta + FX_LOOP.derivative_gain * (raw - c->dtheta);
            c->dtheta = fx_finite(dd) ? dd : FX_ZERO;
        }
        c->prev_theta = theta_hat;
        rate = c->dtheta;
    }
    c->started = true;
    if (c->adapt && c->pending && c->source != FLEXID_MODEL_GAINS_FAULT &&
        step.status == FLEXID_MODEL_CONVERGED) {
        fx_real estimate = step.converged_estimate, kp = FX_ZERO, kv = FX_ZERO;
        int32_t row = -1;
        bool chosen;
        c->pending = false;
        if (FX_LOOP.observer_structure) {
            row = fx_nearest(estimate);
            chosen = row >= 0;
            if (chosen) {
                kp = FX_GAINS[row].kp;
                kv = FX_GAINS[row].kv;
            }
        } else {
            chosen = fx_interpolate(estimate, &kp, &kv);
        }
        if (chosen) {
            const fx_gain_row *next_row = row >= 0 ? &FX_GAINS[row] : &FX_NOMINAL;
            fx_real before = fx_law(c->kp, c->kv, theta_t_ref, theta_hat, rate) - fx_correction(fx_row(c), xc);
            fx_real after;
            if (row >= 0 && (uint32_t)row < rows) {
                for (i = 0; i < FX_OBSERVER_STATES; i++) xc[i] = c->xrows[row][i];
                theta_hat = xc[0] + xc[2] + xc[6];
                rate = xc[1] + xc[3] + xc[7];
            }
            after = fx_law(kp, kv, theta_t_ref, theta_hat, rate) - fx_correction(next_row, xc);
            fx_real jump = before - after;
            if (fx_finite(jump)) c->offset = c->offset + jump;
            c->kp = kp;
            c->kv = kv;
            c->row = row;
            c->source = FLEXID_MODEL_GAINS_IDENTIFIED;
            c->source_payload = estimate;
            c->source_sample = step.converged_sample;
            c->source_reason = c->estimator.cause;
        }
    }
    if (c->source == FLEXID_MODEL_GAINS_FAULT) {
        u = c->last_u;
    } else {
        u = fx_law(c->kp, c->kv, theta_t_ref, theta_hat, rate) - fx_correction(fx_row(c), xc) + c->offset;
    }
    c->offset = c->offset * FX_LOOP.offset_decay;
    if (!fx_finite(u)) u = fx_finite(c->last_u) ? c->last_u : theta_t_ref;
    c->last_u = u;
    if (FX_LOOP.observer_structure) {
        const fx_observer *o = &fx_row(c)->observer;
        fx_real next[FX_OBSERVER_STATES], f0, f1;
        bool finite = true;
        for (i = 0; i < FX_OBSERVER_STATES; i++) {
            fx_real acc = o->gamma[i] * u;
            for (j = 0; j < FX_OBSERVER_STATES; j++) acc = acc + o->phi[i][j] * xc[j];
            next[i] = acc;
            finite = finite && fx_finite(acc);
        }
        if (finite) {
            for (i = 0; i < FX_OBSERVER_STATES; i++) c->xhat[i] = next[i];
        }
        for (r = 0; r < rows; r++) {
            const fx_observer *orow = &FX_GAINS[r].observer;
            finite = true;
            for (i = 0; i < FX_OBSERVER_STATES; i++) {
                fx_real acc = orow->gamma[i] * u;
                for (j = 0; j < FX_OBSERVER_STATES; j++) acc = acc + orow->phi[i][j] * c->xrows[r][j];
                next[i] = acc;
                finite = finite && fx_finite(acc);
            }
            if (finite) {
                for (i = 0; i < FX_OBSERVER_STATES; i++) c->xrows[r][i] = next[i];
            }
        }
        f0 = FX_LOOP.prefilter_phi[0][0] * c->xf[0] + FX_LOOP.prefilter_phi[0][1] * c->xf[1] +
             FX_LOOP.prefilter_gamma[0] * gamma_in;
        f1 = FX_LOOP.prefilter_phi[1][0] * c->xf[0] + FX_LOOP.prefilter_phi[1][1] * c->xf[1] +
             FX_LOOP.prefilter_gamma[1] * gamma_in;
        if (fx_finite(f0) && fx_finite(f1)) {
            c->xf[0] = f0;
            c->xf[1] = f1;
        }
    }
    out.theta_m_ref = u;
    out.kp = c->kp;
    out.kv = c->kv;
    out.source = (flexid_MODEL_gain_source)c->source;
    out.payload = c->source == FLEXID_MODEL_GAINS_IDENTIFIED ? c->source_payload : FX_NAN;
    out.sample = c->source == FLEXID_MODEL_GAINS_IDENTIFIED ? c->source_sample : 0;
    out.reason = c->source == FLEXID_MODEL_GAINS_IDENTIFIED ? (flexid_MODEL_identification)c->source_reason
                                                             : FLEXID_MODEL_NO_REARM;
    out.fault_sample = c->source == FLEXID_MODEL_GAINS_FAULT ? c->fault_sample : 0;
    out.theta_t_hat = theta_hat;
    out.step = step;
    return out;
}
#endif /* FLEXID_MODEL_HAS_CONTROLLER */
