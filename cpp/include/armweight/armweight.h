/* armweight: arm weight support for upper-limb exoskeletons, the C ABI of the native core.
 *
 * The weight-support laws of Verdel et al. (2021), section 2.2, and Just et al. (2020)'s arm
 * compensation, with their safety, built from the parameter files armweight's identification
 * commands write, for any host that can call C: a robot's real-time process, Simulink,
 * LabVIEW, Rust, Python's ctypes.
 *
 *   char err[256];
 *   aw_settings settings = aw_settings_default();  // then change what differs
 *   settings.period_s = 1e-3;                      // the loop's nominal period [s]
 *   aw_law *law = aw_law_create_with("ffcm", "params.json", "robot.json", "ff.json", 1.0,
 *                                    &settings, err, sizeof err);
 *   if (!law) { fprintf(stderr, "%s\n", err); return 1; }
 *   for (;;) {                       // at 1-2 kHz
 *       double tau = aw_law_step(law, q, dq, F, dt);
 *       ...
 *   }
 *   aw_law_destroy(law);
 *
 * Libraries: libarmweight provides aw_version, aw_settings_*, aw_law_* (C++ standard library
 * only); libarmweight_arm provides aw_arm_* and aw_arm_law_* (it carries Pinocchio). Link the
 * one whose functions you call (both for both).
 *
 * Units: SI and radians. q is the robot elbow angle from the horizontal, positive upward [rad];
 * dq its velocity [rad/s]; F the normal interaction force, positive when the robot carries
 * weight [N] (V(7)); dt the control period [s]; the torque is the motor torque [N m].
 *
 * Threads: a law is a small object with state; one law per control loop (never share one
 * between threads without a lock). The step functions allocate nothing, take bounded time and
 * never fail: on a non-finite or implausible input (or a NULL buffer) they hold the last safe
 * torque, then fall back (see the AW_MODE_* and AW_REASON_* codes), and they never output NaN
 * or a torque beyond the law's limit. The setters (aw_law_set_alpha, aw_*_set_settings) are
 * called between two steps, from the loop's thread; they allocate nothing when they succeed.
 *
 * ABI policy (docs/native.md): within one AW_VERSION_MAJOR, functions and enum values are only
 * added and struct fields only appended; every public struct starts with its struct_size,
 * which its *_default() fills with the caller's sizeof, so that a caller built against an
 * older header keeps working with a newer library. The library's SONAME carries the major
 * version (libarmweight.so.0).
 */
#ifndef ARMWEIGHT_H
#define ARMWEIGHT_H

#include <stddef.h>

/* The version of this header; aw_version() gives the library's ("0.1.0"). */
#define AW_VERSION_MAJOR 0
#define AW_VERSION_MINOR 1
#define AW_VERSION_PATCH 0

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32)
#if defined(ARMWEIGHT_BUILDING_LIBRARY)
#define AW_API __declspec(dllexport)
#else
#define AW_API __declspec(dllimport)
#endif
#else
#define AW_API __attribute__((visibility("default")))
#endif

/* A law's mode after a step (aw_law_mode, aw_arm_law_mode); -1 for a NULL law. */
enum {
    AW_MODE_NORMAL = 0,   /* the law's torque */
    AW_MODE_HOLDING = 1,  /* the last safe torque, held for hold_samples after a fault */
    AW_MODE_FALLBACK = 2  /* after a sustained fault, kept until reset: see AW_FALLBACK_* */
};

/* What a law does in its fallback (aw_settings.fallback): the torque ramps to it at the rate
 * limit on the nominal period (whatever dt says), so it is there within |tau| / rate_limit
 * seconds of the hold's end. */
enum {
    AW_FALLBACK_ZERO = 0,        /* no torque */
    AW_FALLBACK_TRANSPARENT = 1  /* the robot's own V(14) gravity compensation only */
};

/* Why a law left its normal mode (aw_law_reason_code); aw_law_reason gives the line. */
enum {
    AW_REASON_NONE = 0,
    AW_REASON_NON_FINITE_INPUT = 1,   /* a NaN or infinite q, dq, F or wrench */
    AW_REASON_FORCE_RANGE = 2,        /* |F| (a cuff force) at or beyond force_range */
    AW_REASON_ANGLE_JUMP = 3,         /* |q - q_prev| > max_speed dt */
    AW_REASON_FORCE_FROZEN = 4,       /* stuck_samples equal readings in a row */
    AW_REASON_NON_FINITE_OUTPUT = 5,  /* the law's own torque not finite */
    AW_REASON_INVALID_PERIOD = 6,     /* dt not finite or outside period_s / or * period_ratio */
    AW_REASON_SPEED_RANGE = 7,        /* |dq| > max_speed */
    AW_REASON_JOINT_RANGE = 8,        /* q outside [q_min_rad, q_max_rad] */
    AW_REASON_MISSING_INPUT = 9       /* a NULL input buffer */
};

/* Status of the functions that change a law: the law is unchanged unless AW_OK. */
enum {
    AW_OK = 0,
    AW_ERROR_NULL = -1,     /* a NULL law or argument */
    AW_ERROR_INVALID = -2,  /* a value out of its range (err, when given, names it) */
    AW_ERROR_VERSION = -3   /* a struct_size this library does not know */
};

/* An opaque law. */
typedef struct aw_law aw_law;

/* Gains, limits and safety settings of a law; start from aw_settings_default(). Every field
 * is checked at create and by aw_law_set_settings: finite and in its range, else NULL (or
 * AW_ERROR_INVALID) and one line naming the field. */
typedef struct aw_settings {
    size_t struct_size;   /* sizeof(aw_settings) of the caller's header: aw_settings_default() */
    double kp;            /* proportional gain on the force error [N m / N], >= 0 */
    double ki;            /* integral gain [N m / (N s)], >= 0 */
    double torque_limit;  /* |tau| limit [N m], > 0 */
    double rate_limit;    /* |d tau / dt| limit [N m / s], > 0 */
    double force_range;   /* largest plausible |F| [N]; at or beyond it the reading is a fault */
    double max_speed;     /* largest plausible |dq| [rad/s]; a larger jump of q is a fault */
    double lever_m;       /* lever of the feedforward torques, in [0, 2] m; < 0: the file's l_m */
    int stuck_samples;    /* equal F readings that mean a frozen sensor (0: no check) */
    int hold_samples;     /* periods the last safe torque is held after a fault */
    int fallback;         /* AW_FALLBACK_ZERO or AW_FALLBACK_TRANSPARENT */
    int partial;          /* 1: partial support, less of it while the elbow moves down */
    double partial_speed_rad_s;  /* downward speed that reduces the support [rad/s], > 0 */
    double partial_floor;        /* share of the support kept while moving down, [0, 1] */
    double partial_time_s;       /* time constant of the switch [s], >= 0 */
    double period_s;      /* nominal control period [s], in (0, 1] */
    double period_ratio;  /* dt outside [period_s / ratio, period_s * ratio] is a fault, >= 1 */
    double q_min_rad;     /* the joint's range [rad], within [-pi, pi]: outside it, a fault */
    double q_max_rad;
} aw_settings;

/* Fill *settings with armweight's defaults, up to struct_size bytes (the caller's sizeof):
 * kp 0.3, ki 0.005, 20 N m, 2000 N m/s, 130 N, 20 rad/s, lever from the file, 250 equal
 * readings, 50 periods held, AW_FALLBACK_ZERO; no partial support (0.3 rad/s, floor 0.25,
 * 0.08 s when it is switched on); a 1 ms period within a ratio of 4; q in [-pi/2, pi/2] (the
 * forearm from hanging down to pointing up). AW_OK, or AW_ERROR_VERSION for a struct_size
 * smaller than armweight 0.1's or larger than this library's. */
AW_API int aw_settings_init(aw_settings *settings, size_t struct_size);

/* The defaults, in the caller's own struct (inline: its sizeof is the caller's). */
static inline aw_settings aw_settings_default(void) {
    aw_settings settings;
    aw_settings_init(&settings, sizeof settings);
    return settings;
}

/* Build a law from parameter files.
 *
 * name:        "transparent", "bc" (V(13)), "fftf" (V(15)), "ffcm" (V(17)) or "ffdyn" (V(17)
 *              with the inertia, delay and residual terms learned from FFCM blocks).
 * params_json: path of the sagittal_weight file of `armweight identify` (NULL for transparent).
 * robot_json:  path of the robot_dynamics file of `armweight identify-robot`.
 * ff_json:     path of the feedforward file of `armweight learn-ff` (fftf, ffcm, ffdyn), or
 *              NULL.
 * alpha:       support level of V(12) in [0, 1].
 * err:         receives one line naming the problem when the result is NULL (may be NULL).
 * err_len:     size of err [bytes].
 *
 * The gains and limits are aw_settings_default()'s. Returns NULL on any error, among them: a
 * file the law does not take (bc given a feedforward file, transparent a weight file), a
 * schema_version this library does not read, an l_m that is not in metres. */
AW_API aw_law *aw_law_create(const char *name, const char *params_json, const char *robot_json,
                             const char *ff_json, double alpha, char *err, size_t err_len);

/* aw_law_create with the gains and limits of *settings (NULL: the defaults). */
AW_API aw_law *aw_law_create_with(const char *name, const char *params_json,
                                  const char *robot_json, const char *ff_json, double alpha,
                                  const aw_settings *settings, char *err, size_t err_len);

/* One control period: the motor torque [N m]. A NULL law returns 0. */
AW_API double aw_law_step(aw_law *law, double q, double dq, double F, double dt);

/* AW_MODE_NORMAL, AW_MODE_HOLDING or AW_MODE_FALLBACK; -1 for a NULL law. */
AW_API int aw_law_mode(const aw_law *law);

/* Why the law left its normal mode: an AW_REASON_* code (-1 for a NULL law) ... */
AW_API int aw_law_reason_code(const aw_law *law);
/* ... and its line ("" in normal mode or for a NULL law). */
AW_API const char *aw_law_reason(const aw_law *law);

/* The target force F^ = alpha V(7) of the last normal step [N] (NaN before the first). */
AW_API double aw_law_target(const aw_law *law);

/* 1 when the last torque was clipped (magnitude or rate), 0 if not, -1 for a NULL law. */
AW_API int aw_law_saturated(const aw_law *law);

/* The integral of the force error [N s] and the last torque [N m] (0 for a NULL law). */
AW_API double aw_law_integral(const aw_law *law);
AW_API double aw_law_torque(const aw_law *law);

/* The support level applied now, moving during an aw_law_set_alpha ramp (-1 for NULL). */
AW_API double aw_law_alpha(const aw_law *law);

/* Move the support level to alpha in [0, 1], linearly over ramp_s >= 0 seconds of normal
 * periods (0: at the next period; the torque stays rate-limited). AW_OK, AW_ERROR_NULL or
 * AW_ERROR_INVALID (the law unchanged). Allocates nothing. */
AW_API int aw_law_set_alpha(aw_law *law, double alpha, double ramp_s);

/* New gains, limits and safety for the next period, with the state kept (integral, torque,
 * mode, alpha): checked as at create. AW_OK, or an error code and one line in err with the law
 * unchanged. Allocates nothing when it succeeds. */
AW_API int aw_law_set_settings(aw_law *law, const aw_settings *settings, char *err,
                               size_t err_len);

/* The law's settings into *settings, up to settings->struct_size bytes (set it first, e.g.
 * from aw_settings_default()). AW_OK, AW_ERROR_NULL or AW_ERROR_VERSION. */
AW_API int aw_law_get_settings(const aw_law *law, aw_settings *settings);

/* A bumpless reset: clear the integral, the fault state (leaving fallback) and the input
 * history; the rate limiter starts from the torque commanded last, not from zero. */
AW_API void aw_law_reset(aw_law *law);

/* Free a law (NULL is allowed). */
AW_API void aw_law_destroy(aw_law *law);

/* An opaque arm model: J's compensation (Average, Full or Equilibrium) on a URDF robot. */
typedef struct aw_arm aw_arm;

/* Load an arm_weight file (`armweight identify-arm`) on a robot.
 *
 * arm_json:    path of the arm_weight file.
 * urdf:        path of the robot's URDF.
 * device_toml: path of its device file (its [cuffs] table names the cuff frames).
 * Returns NULL on any error, with one line in err. */
AW_API aw_arm *aw_arm_create(const char *arm_json, const char *urdf, const char *device_toml,
                             char *err, size_t err_len);

/* Number of joint angles aw_arm_torque reads and of torques it writes (-1 for NULL). */
AW_API int aw_arm_nq(const aw_arm *arm);

/* The joint torques [N m] that carry the arm at the joint angles q [rad], in the URDF's joint
 * order (J(2), J(4), J(5)). Allocates nothing. A non-finite or NULL q gives zero torques; a
 * NULL arm or tau writes nothing. One aw_arm per control loop: it holds its own scratch memory. */
AW_API void aw_arm_torque(aw_arm *arm, const double *q, double *tau);

/* Free an arm (NULL is allowed). */
AW_API void aw_arm_destroy(aw_arm *arm);

/* An opaque multi-DoF law: J's compensation with V's force feedback per joint (ArmLaw). */
typedef struct aw_arm_law aw_arm_law;

/* Gains, limits and safety of a multi-DoF law, per joint; start from
 * aw_arm_settings_default(). Checked as aw_settings are. */
typedef struct aw_arm_settings {
    size_t struct_size;   /* sizeof(aw_arm_settings): aw_arm_settings_default() sets it */
    double kp;            /* proportional gain on the torque error [N m / N m], >= 0 */
    double ki;            /* integral gain [1/s], >= 0 */
    double torque_limit;  /* cap of |tau_j| [N m]: joint j's limit is the lower of it and the
                             URDF's effort limit of that joint */
    double rate_limit;    /* |d tau_j / dt| limit [N m / s] */
    double force_range;   /* largest plausible |force| component at a cuff [N] */
    double max_speed;     /* largest plausible |dq_j| [rad/s] */
    int stuck_samples;    /* equal wrench readings meaning a frozen sensor (0: no check) */
    int hold_samples;     /* periods the last safe torques are held after a fault */
    double period_s;      /* nominal control period [s] */
    double period_ratio;  /* dt outside [period_s / ratio, period_s * ratio] is a fault */
    double range_margin_rad;  /* joint j's range: the URDF's [lower - margin, upper + margin] */
} aw_arm_settings;

/* Fill *settings with the defaults of armweight.control.make_arm_law, up to struct_size bytes:
 * kp 2 N m/N m, ki 0.033 /s, a 30 N m cap, 2000 N m/s, 150 N, 20 rad/s, 250 frozen readings,
 * 50 held periods, a 1 ms period within a ratio of 4, a 0.05 rad margin. AW_OK or
 * AW_ERROR_VERSION. */
AW_API int aw_arm_settings_init(aw_arm_settings *settings, size_t struct_size);

static inline aw_arm_settings aw_arm_settings_default(void) {
    aw_arm_settings settings;
    aw_arm_settings_init(&settings, sizeof settings);
    return settings;
}

/* Build a multi-DoF law.
 *
 * name:        "feedforward" (J's compensation alone) or "bc" (V(13) per joint toward it).
 * arm_json, urdf, device_toml: as aw_arm_create.
 * alpha:       support level in [0, 1].
 * The gains and limits are aw_arm_settings_default()'s. Returns NULL on any error, with one
 * line in err naming the file or the setting at fault. */
AW_API aw_arm_law *aw_arm_law_create(const char *name, const char *arm_json, const char *urdf,
                                     const char *device_toml, double alpha, char *err,
                                     size_t err_len);

/* aw_arm_law_create with the gains and limits of *settings (NULL: the defaults). */
AW_API aw_arm_law *aw_arm_law_create_with(const char *name, const char *arm_json,
                                          const char *urdf, const char *device_toml,
                                          double alpha, const aw_arm_settings *settings,
                                          char *err, size_t err_len);

/* One control period: q [rad] and dq [rad/s] (nq each), wrenches (12: the upper-arm cuff's
 * force [N] and moment [N m], then the forearm cuff's, by the user on the robot, in the cuff
 * frame; read by "bc" only, may be NULL for "feedforward"), dt [s]; writes nq torques [N m] to
 * add to the robot's gravity compensation. Allocates nothing; never NaN, never beyond the
 * limits. A NULL q, dq or (for bc) wrenches is a fault (AW_REASON_MISSING_INPUT): the held or
 * fallback torques are written. A NULL law or tau writes nothing. */
AW_API void aw_arm_law_step(aw_arm_law *law, const double *q, const double *dq,
                            const double *wrenches, double dt, double *tau);

/* AW_MODE_* (the fallback: zero added torque, kept until reset); -1 for NULL. */
AW_API int aw_arm_law_mode(const aw_arm_law *law);

/* Why the law left its normal mode: an AW_REASON_* code (-1 for NULL) and its line. */
AW_API int aw_arm_law_reason_code(const aw_arm_law *law);
AW_API const char *aw_arm_law_reason(const aw_arm_law *law);

/* 1 when a torque was clipped in the last step, 0 if not, -1 for NULL. */
AW_API int aw_arm_law_saturated(const aw_arm_law *law);

/* The support level applied now (-1 for NULL); a ramp to a new one, as aw_law_set_alpha. */
AW_API double aw_arm_law_alpha(const aw_arm_law *law);
AW_API int aw_arm_law_set_alpha(aw_arm_law *law, double alpha, double ramp_s);

/* New settings for the next period, the state kept (as aw_law_set_settings); the joints'
 * limits are recomputed from them and the URDF. */
AW_API int aw_arm_law_set_settings(aw_arm_law *law, const aw_arm_settings *settings, char *err,
                                   size_t err_len);
AW_API int aw_arm_law_get_settings(const aw_arm_law *law, aw_arm_settings *settings);

/* Each joint's torque limit [N m] and range [rad] (nq values each; a NULL array is skipped):
 * read them, or set them for the next period (a NULL array keeps that kind). AW_OK or an
 * error code (the law unchanged; err names the value). */
AW_API int aw_arm_law_joint_limits(const aw_arm_law *law, double *torque_limit, double *q_min,
                                   double *q_max);
AW_API int aw_arm_law_set_joint_limits(aw_arm_law *law, const double *torque_limit,
                                       const double *q_min, const double *q_max, char *err,
                                       size_t err_len);

/* A bumpless reset: clear the integrals and the fault state; the rate limiter starts from the
 * torques commanded last. */
AW_API void aw_arm_law_reset(aw_arm_law *law);

/* Number of joints (-1 for NULL). */
AW_API int aw_arm_law_nq(const aw_arm_law *law);

/* Free a law (NULL is allowed). */
AW_API void aw_arm_law_destroy(aw_arm_law *law);

/* The core's version, e.g. "0.1.0". */
AW_API const char *aw_version(void);

#ifdef __cplusplus
}
#endif

#endif /* ARMWEIGHT_H */
