/* The flexid estimator and adaptive controller of model `@NAME@`, exported
 * for C firmware by `flexid export-c`. C99; no malloc, no recursion; the
 * only libm calls are @SQRT@ and @FABS@.
 *
 * Integration (README.md beside this file):
 *   flexid_MODEL_estimator est;            // static storage, no heap
 *   flexid_MODEL_init(&est);               // the model file's method
 *   // every T = FLEXID_MODEL_PERIOD_S s, in the sampling interrupt:
 *   flexid_MODEL_step s = flexid_MODEL_update(&est, theta_m, gamma_c);
 *   if (s.status == FLEXID_MODEL_CONVERGED) use(s.converged_estimate);
 *
 * The numbers equal the Rust runtime's (flexid_runtime) on the same inputs,
 * bit for bit, when compiled without floating-point contraction (C99
 * `-std=c99` with GCC, or `-ffp-contract=off`; the .c file also asks for
 * it) and with FLT_EVAL_METHOD 0 (any FPU or soft float; not the x87).
 */
#ifndef FLEXID_MODEL_H
#define FLEXID_MODEL_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** The sample type of this export (`--float @FLOAT@`). */
typedef @REAL@ flexid_MODEL_real;

/** Sampling period T, s: call the update functions every T. */
#define FLEXID_MODEL_PERIOD_S @PERIOD@
/** The stopping rule's window, samples (§4.1). */
#define FLEXID_MODEL_WINDOW @WINDOW@u
/** Second-order sections of the four estimator paths n_θ, n_Γ, d_θ, d_Γ. */
#define FLEXID_MODEL_SECTIONS @SECTIONS@u
/** 1 when the output-error bank (method oe) is in this export. */
#define FLEXID_MODEL_HAS_BANK @HAS_BANK@
/** The bank's payload hypotheses K, damping hypotheses Z (0: ζ given),
 *  and loaded modes per hypothesis n. */
#define FLEXID_MODEL_BANK_HYPOTHESES @BANK_K@u
#define FLEXID_MODEL_BANK_DAMPINGS @BANK_Z@u
#define FLEXID_MODEL_BANK_MODES_PER_HYPOTHESIS @BANK_N@u
/** 1 when the model has a [controller]: the adaptive controller is exported. */
#define FLEXID_MODEL_HAS_CONTROLLER @HAS_CONTROLLER@
/** Rows of the PD gain table (§4.4, Table 7). */
#define FLEXID_MODEL_GAIN_ROWS @GAIN_ROWS@u
/** Rows whose observers run side by side (the modal structure's exact
 *  handover: every row; 1 and unused otherwise). */
#define FLEXID_MODEL_HANDOVER_ROWS @HANDOVER_ROWS@u

/* Storage sizes (C99 has no zero-length arrays: at least 1). */
#define FLEXID_MODEL_SECTION_STORAGE @SECTION_STORAGE@
#define FLEXID_MODEL_BANK_SECTION_STORAGE @BANK_SECTION_STORAGE@
#define FLEXID_MODEL_BANK_MODE_STORAGE @BANK_MODE_STORAGE@
#define FLEXID_MODEL_BANK_ROW_STORAGE @BANK_ROW_STORAGE@

/** How the instantaneous estimate is formed (`[estimator] method`). */
typedef enum {
    /** m = Ñ/D̃ (Eq. 5, filtered). */
    FLEXID_MODEL_RATIO = 0,
    /** Least squares ΣλᵏÑD̃/ΣλᵏD̃². */
    FLEXID_MODEL_LSQ = 1,
    /** Instrumental variables, z = d_θ·θm. */
    FLEXID_MODEL_IV = 2,
    /** Output error: the bank of predictors (needs FLEXID_MODEL_HAS_BANK). */
    FLEXID_MODEL_OE = 3
} flexid_MODEL_method;

/** The stopping rule's verdict. */
typedef enum {
    /** Still identifying. */
    FLEXID_MODEL_RUNNING = 0,
    /** Fired: `converged_sample`, `converged_estimate` hold its result. */
    FLEXID_MODEL_CONVERGED = 1
} flexid_MODEL_status;

/** Why an identification started (`flexid_MODEL_step.rearm`, the controller's reason). */
typedef enum {
    /** None on this sample. */
    FLEXID_MODEL_NO_REARM = 0,
    /** The first identification since init or reset. */
    FLEXID_MODEL_INITIAL = 1,
    /** The application called rearm (a grasp or a release). */
    FLEXID_MODEL_REARMED = 2,
    /** The change detection found a new payload. */
    FLEXID_MODEL_CHANGE_DETECTED = 3
} flexid_MODEL_identification;

/** What one estimator update produced (the Rust runtime's `Step`). */
typedef struct {
    /** ratio/lsq/iv: Ñ; oe: the bank's cost J at the estimate. */
    flexid_MODEL_real n;
    /** ratio/lsq/iv: D̃; oe: the information Σŝ² at the estimate. */
    flexid_MODEL_real d;
    /** The instantaneous estimate (NaN when none could be formed). */
    flexid_MODEL_real instantaneous;
    /** Window mean minus the beam-mass correction, kg. */
    flexid_MODEL_real mean;
    /** What the estimator would report now, kg. */
    flexid_MODEL_real estimate;
    /** Window standard deviation, kg. */
    flexid_MODEL_real std;
    /** False when the sample was rejected (non-finite, a spike, a filter reset). */
    bool accepted;
    /** The status after this sample. */
    flexid_MODEL_status status;
    /** CONVERGED: the 0-based sample at which the rule fired. */
    uint32_t converged_sample;
    /** CONVERGED: the identified payload, kg. */
    flexid_MODEL_real converged_estimate;
    /** ζ identified with the payload (oe, `damping = "estimate"`); NaN otherwise. */
    flexid_MODEL_real damping;
    /** Half the profile cost's curvature in ζ (0 when ζ is not estimated). */
    flexid_MODEL_real damping_information;
    /** The gauges' offset identified with the payload, N m of Γc (oe,
     *  `gauge_offset = "estimate"`); NaN otherwise. */
    flexid_MODEL_real gauge_offset;
    /** The change detection's statistic (0 while identifying or off). */
    flexid_MODEL_real change;
    /** Its estimate of the payload's change, kg. */
    flexid_MODEL_real change_delta;
    /** Set on the sample at which a new identification started. */
    flexid_MODEL_identification rearm;
} flexid_MODEL_step;

/** The estimator's state. Every field is private: use the functions below.
 *  Its size is fixed at export time (sizeof; README.md gives it), nothing
 *  is allocated. */
typedef struct {
    flexid_MODEL_real sections[FLEXID_MODEL_SECTION_STORAGE][2];
#if FLEXID_MODEL_HAS_BANK
    flexid_MODEL_real bank_state[FLEXID_MODEL_BANK_SECTION_STORAGE][2][2];
    flexid_MODEL_real bank_sums[FLEXID_MODEL_BANK_ROW_STORAGE][5];
    flexid_MODEL_real bank_shadow[FLEXID_MODEL_BANK_ROW_STORAGE][5];
    flexid_MODEL_real bank_observer[FLEXID_MODEL_BANK_MODE_STORAGE][2];
    flexid_MODEL_real bank_theta[2];
    uint32_t bank_observer_row;
#endif
    flexid_MODEL_real window[FLEXID_MODEL_WINDOW];
    flexid_MODEL_real s_nd, s_dd, excitation, c_nn, c_dd, c_nd;
    flexid_MODEL_real theta_zero, converged_estimate;
    flexid_MODEL_real last_theta, last_gamma, slope, spread, spike_limit, candidate;
    flexid_MODEL_real detector_g, detector_h, detector_v;
    flexid_MODEL_real shadow_energy, shadow_weight, shadow_level, bank_level[2];
    uint32_t head, filled, samples, faults, converged_sample, blank, innovations;
    /* flexid_MODEL_method, _status, _identification ×2 as bytes: the
     * struct's size does not depend on the ABI's enum size. */
    uint8_t method, status, cause, event;
    bool has_theta_zero, bank_broken, has_last_good, has_candidate, watching, bank_finite;
} flexid_MODEL_estimator;

/** A fresh estimator with the model file's method. */
void flexid_MODEL_init(flexid_MODEL_estimator *e);
/** A fresh estimator with another method; false (and `e` untouched) when
 *  the method is not in this export (oe without the bank). */
bool flexid_MODEL_init_method(flexid_MODEL_estimator *e, flexid_MODEL_method method);
/** One sample: motor angle θm (rad) and the gauges' reading of Γc (N m,
 *  times `[sensors] gauge_gain`). Defined on every input (NaN, ±inf). */
flexid_MODEL_step flexid_MODEL_update(flexid_MODEL_estimator *e, flexid_MODEL_real theta_m,
                                      flexid_MODEL_real gamma_c);
/** Back to the initial state (filters, window, sums, status). */
void flexid_MODEL_reset(flexid_MODEL_estimator *e);
/** A new identification from now (a grasp or a release), keeping what
 *  tracks the arm; the bank's predictors start from the bending state its
 *  observer tracks (runtime::bank::rest): the arm need not be at rest. */
void flexid_MODEL_rearm(flexid_MODEL_estimator *e);
/** A new move starts (the controller calls it when θt_ref changes): with
 *  change detection (oe), the move is watched from here. */
void flexid_MODEL_move_started(flexid_MODEL_estimator *e);
/** The converged payload: true and `*payload_kg` once the rule has fired. */
bool flexid_MODEL_estimate(const flexid_MODEL_estimator *e, flexid_MODEL_real *payload_kg);
/** The method in use. */
flexid_MODEL_method flexid_MODEL_method_in_use(const flexid_MODEL_estimator *e);
/** `ratio`, `lsq`, `iv` or `oe`. */
const char *flexid_MODEL_method_name(flexid_MODEL_method method);

#if FLEXID_MODEL_HAS_CONTROLLER
/** Why the controller's gains were chosen. */
typedef enum {
    /** The nominal row (before identification, or the fixed PD loop). */
    FLEXID_MODEL_GAINS_NOMINAL = 0,
    /** The row of the identified payload (`payload`, `sample`, `reason`). */
    FLEXID_MODEL_GAINS_IDENTIFIED = 1,
    /** The fault state (persistent rejected Γc): gains frozen, θm_ref held. */
    FLEXID_MODEL_GAINS_FAULT = 2
} flexid_MODEL_gain_source;

/** One controller step's output (the Rust runtime's `Control`). */
typedef struct {
    /** The motor reference for the next period, rad. */
    flexid_MODEL_real theta_m_ref;
    /** The gains in use. */
    flexid_MODEL_real kp, kv;
    /** Why. */
    flexid_MODEL_gain_source source;
    /** IDENTIFIED: the payload, kg, and the sample of its convergence. */
    flexid_MODEL_real payload;
    uint32_t sample;
    /** IDENTIFIED: why that identification ran. */
    flexid_MODEL_identification reason;
    /** FAULT: the sample at which the fault was declared. */
    uint32_t fault_sample;
    /** The tip angle the law used, rad. */
    flexid_MODEL_real theta_t_hat;
    /** The estimator's step. */
    flexid_MODEL_step step;
} flexid_MODEL_control;

/** The adaptive controller's state (private fields; fixed size). */
typedef struct {
    flexid_MODEL_estimator estimator;
    flexid_MODEL_real kp, kv, source_payload, prev_theta, dtheta, offset;
    flexid_MODEL_real xhat[8];
    /* Each gain row's observer (the exact handover of the modal structure). */
    flexid_MODEL_real xrows[FLEXID_MODEL_HANDOVER_ROWS][8];
    flexid_MODEL_real xf[2];
    flexid_MODEL_real gamma_held, last_u, last_ref;
    uint32_t source_sample, fault_sample, rejects, k;
    int32_t row;
    /* flexid_MODEL_gain_source, flexid_MODEL_identification as bytes. */
    uint8_t source, source_reason;
    bool adapt, started, pending;
} flexid_MODEL_controller;

/** The adaptive loop of Fig. 10 (`adapt` true) or the fixed nominal PD loop
 *  (false), on the nominal gains, with the model file's method. */
void flexid_MODEL_controller_init(flexid_MODEL_controller *c, bool adapt);
/** The same with another method; false when it is not in this export. */
bool flexid_MODEL_controller_init_method(flexid_MODEL_controller *c, bool adapt,
                                         flexid_MODEL_method method);
/** One sample: tip reference θt_ref and the measurements θm, Γc. */
flexid_MODEL_control flexid_MODEL_controller_update(flexid_MODEL_controller *c,
                                                    flexid_MODEL_real theta_t_ref,
                                                    flexid_MODEL_real theta_m,
                                                    flexid_MODEL_real gamma_c);
/** A new identification (grasp or release); the gains stay until it converges. */
void flexid_MODEL_controller_rearm(flexid_MODEL_controller *c);
/** Back to the nominal gains and a fresh estimator (clears a fault). */
void flexid_MODEL_controller_reset(flexid_MODEL_controller *c);
#endif

#ifdef __cplusplus
}
#endif

#endif /* FLEXID_MODEL_H */
