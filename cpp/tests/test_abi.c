/* The C ABI of armweight.h as a controller's C program meets it (issue 25): every check below
 * failed on the library before the supervisor. Built as C99 with the sanitizers and run by
 * tests/test_native.py:
 *   test_abi FOLDER URDF DEVICE_TOML
 * FOLDER is an empty folder for the parameter files it writes; URDF and DEVICE_TOML are the
 * shipped robot (armin5.urdf, armin5.toml). Prints "N checks; F failures".
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "armweight/armweight.h"

static int checks = 0, failures = 0;

static void expect(int ok, const char *what) {
    ++checks;
    if (!ok && ++failures <= 40) fprintf(stderr, "FAIL %s\n", what);
}

static char folder[512];

/* FOLDER/name with text in it; returns the path (a static buffer per call site is enough). */
static const char *write_file(char *path, size_t size, const char *name, const char *text) {
    snprintf(path, size, "%s/%s", folder, name);
    FILE *file = fopen(path, "w");
    if (file == NULL) {
        fprintf(stderr, "cannot write %s\n", path);
        exit(2);
    }
    fputs(text, file);
    fclose(file);
    return path;
}

static char params[600], robot[600], ff[600];

static void write_law_files(void) {
    write_file(params, sizeof params, "params.json",
               "{\"kind\": \"sagittal_weight\", \"schema_version\": 1, \"m_eq_kg\": 1.93, "
               "\"phi_rad\": 0.21, \"l_m\": 0.18}");
    write_file(robot, sizeof robot, "robot.json",
               "{\"kind\": \"robot_dynamics\", \"schema_version\": 1, \"inertia_kgm2\": 0.04, "
               "\"gravity_cos_Nm\": 2.0, \"gravity_sin_Nm\": -0.17, \"coulomb_Nm\": 0.05, "
               "\"viscous_Nms_rad\": 0.04}");
    write_file(ff, sizeof ff, "ff.json",
               "{\"kind\": \"feedforward\", \"schema_version\": 1, \"fftf\": {\"slope\": 0.2, "
               "\"intercept_N\": 0.4}, \"ffcm\": {\"slope_N_rad\": -1.7, \"intercept_N\": 0.8}}");
}

/* V(7) of the files' model, m g (cos q - tan phi sin q), carried at 80 %. */
static double force(double q) { return 0.8 * 1.93 * 9.80665 * (cos(q) - tan(0.21) * sin(q)); }

static aw_law *ffcm(const aw_settings *settings) {
    char err[256];
    aw_law *law = aw_law_create_with("ffcm", params, robot, ff, 1.0, settings, err, sizeof err);
    if (law == NULL) fprintf(stderr, "ffcm: %s\n", err);
    return law;
}

static double settle(aw_law *law, double q, int periods) {
    double tau = 0.0;
    for (int k = 0; k < periods; ++k) tau = aw_law_step(law, q, 0.0, force(q) + 1e-3 * (k % 7), 1e-3);
    return tau;
}

/* Row: aw_settings.torque_limit = NaN or inf, rate_limit, max_speed, kp = NaN accepted. */
static void settings_rows(void) {
    const char *fields[] = {"torque_limit", "torque_limit", "rate_limit", "max_speed", "kp",
                            "period_s",     "q_max_rad"};
    for (int k = 0; k < 7; ++k) {
        aw_settings s = aw_settings_default();
        switch (k) {
            case 0: s.torque_limit = NAN; break;
            case 1: s.torque_limit = INFINITY; break;
            case 2: s.rate_limit = NAN; break;
            case 3: s.max_speed = NAN; break;
            case 4: s.kp = NAN; break;
            case 5: s.period_s = -1e-3; break;
            default: s.q_max_rad = NAN; break;
        }
        char err[256] = "", needle[64];
        aw_law *law = aw_law_create_with("ffcm", params, robot, ff, 1.0, &s, err, sizeof err);
        snprintf(needle, sizeof needle, "settings.%s = ", fields[k]);
        expect(law == NULL && strstr(err, needle) != NULL && strchr(err, '\n') == NULL,
               "a non-finite or out-of-range setting gives NULL and one line naming it");
        aw_law_destroy(law);
    }
    /* struct_size: a size this library does not know is refused, a struct it knows is read. */
    aw_settings s = aw_settings_default();
    expect(s.struct_size == sizeof(aw_settings), "aw_settings_default fills struct_size");
    s.struct_size = 8;
    char err[300] = "";
    aw_law *law = aw_law_create_with("bc", params, robot, NULL, 1.0, &s, err, sizeof err);
    expect(law == NULL && strstr(err, "struct_size = 8") != NULL, "struct_size 8 refused");
    s.struct_size = sizeof(aw_settings) + 64; /* a caller built against a newer header */
    law = aw_law_create_with("bc", params, robot, NULL, 1.0, &s, err, sizeof err);
    expect(law == NULL && strstr(err, "newer header") != NULL, "a newer struct refused");
    expect(aw_settings_init(&s, 4) == AW_ERROR_VERSION, "init refuses a size it does not know");
    /* The version macros are the library's. */
    char version[32];
    snprintf(version, sizeof version, "%d.%d.%d", AW_VERSION_MAJOR, AW_VERSION_MINOR,
             AW_VERSION_PATCH);
    expect(strcmp(version, aw_version()) == 0, "AW_VERSION_* equals aw_version()");
}

/* Rows: dt = 0, NaN or -1e-3 for 10 000 periods; dt = 1e300 once. */
static void period_rows(void) {
    const double bad[] = {0.0, NAN, -1e-3, 1e300};
    for (int b = 0; b < 4; ++b) {
        aw_law *law = ffcm(NULL);
        const double held = settle(law, -0.3, 500);
        double tau = aw_law_step(law, -0.3, 0.0, 15.0, bad[b]);
        expect(tau == held && aw_law_mode(law) == AW_MODE_HOLDING &&
                   aw_law_reason_code(law) == AW_REASON_INVALID_PERIOD,
               "a bad period once holds the last torque");
        /* 50 held periods, then at 2000 N m/s on the 1-ms nominal period: zero within
         * ceil(|tau| / 2) more periods. */
        const int zero_at = 50 + (int)ceil(fabs(held) / 2.0) + 1;
        for (int k = 1; k < 10000; ++k) {
            tau = aw_law_step(law, -0.3, 0.0, 15.0, bad[b]);
            if (k == zero_at) expect(tau == 0.0, "the fallback reaches zero in time");
        }
        expect(tau == 0.0 && aw_law_mode(law) == AW_MODE_FALLBACK, "and stays at zero");
        aw_law_destroy(law);
    }
}

/* Row: q = 1e300, 3 rad or 10 rad held. */
static void joint_range_rows(void) {
    const double far[] = {1e300, 3.0, 10.0};
    for (int f = 0; f < 3; ++f) {
        aw_law *law = ffcm(NULL);
        settle(law, -0.3, 500);
        double tau = 0.0, worst = 0.0;
        int normal = 0;
        for (int k = 0; k < 1000; ++k) {
            tau = aw_law_step(law, far[f], 0.0, 15.0, 1e-3);
            worst = fabs(tau) > worst ? fabs(tau) : worst;
            normal += aw_law_mode(law) == AW_MODE_NORMAL;
        }
        expect(normal == 0 && tau == 0.0 && aw_law_reason_code(law) == AW_REASON_JOINT_RANGE,
               "an angle out of the joint's range is a fault until the fallback's zero");
        expect(strstr(aw_law_reason(law), "range") != NULL, "its reason says so");
        aw_law_destroy(law);
    }
}

/* Rows: alpha or gains changed during a session; aw_law_reset restarts from 0. */
static void run_time_rows(void) {
    aw_law *law = ffcm(NULL);
    const double held = settle(law, -0.3, 2000);
    aw_law_reset(law);
    const double after = aw_law_step(law, -0.3, 0.0, force(-0.3), 1e-3);
    expect(fabs(after - held) < 0.1, "aw_law_reset is bumpless");

    expect(aw_law_set_alpha(law, 0.5, 0.2) == AW_OK, "set_alpha with a ramp");
    for (int k = 1; k <= 100; ++k) aw_law_step(law, -0.3, 0.0, force(-0.3) + 1e-3 * (k % 7), 1e-3);
    expect(fabs(aw_law_alpha(law) - 0.75) < 1e-12, "alpha halfway through its ramp");
    for (int k = 1; k <= 150; ++k) aw_law_step(law, -0.3, 0.0, force(-0.3) + 1e-3 * (k % 7), 1e-3);
    expect(aw_law_alpha(law) == 0.5, "alpha at its target after the ramp");
    expect(aw_law_set_alpha(law, NAN, 0.0) == AW_ERROR_INVALID && aw_law_alpha(law) == 0.5,
           "set_alpha(NaN) refused, the law unchanged");
    expect(aw_law_set_alpha(NULL, 0.5, 0.0) == AW_ERROR_NULL, "set_alpha(NULL law)");

    aw_settings s = aw_settings_default();
    expect(aw_law_get_settings(law, &s) == AW_OK && s.torque_limit == 20.0, "get_settings");
    const double integral = aw_law_integral(law);
    s.torque_limit = 0.5;
    char err[256] = "";
    expect(aw_law_set_settings(law, &s, err, sizeof err) == AW_OK, "set_settings");
    expect(aw_law_integral(law) == integral, "set_settings keeps the integral");
    const double tau = aw_law_step(law, -0.3, 0.0, force(-0.3), 1e-3);
    expect(fabs(tau) <= 0.5 && aw_law_saturated(law) == 1 && aw_law_mode(law) == AW_MODE_NORMAL,
           "a lowered limit holds at once");
    s.kp = NAN;
    expect(aw_law_set_settings(law, &s, err, sizeof err) == AW_ERROR_INVALID &&
               strstr(err, "settings.kp = nan") != NULL,
           "set_settings refuses kp = NaN in one line");
    aw_settings now = aw_settings_default();
    aw_law_get_settings(law, &now);
    expect(now.kp == 0.3 && now.torque_limit == 0.5, "a refused change leaves the law as it was");
    aw_law_destroy(law);
}

/* Rows: schema_version 99, l_m 300 (mm), bc given a feedforward file. */
static void file_rows(void) {
    char path[600], err[512];
    write_file(path, sizeof path, "v99.json",
               "{\"kind\": \"sagittal_weight\", \"schema_version\": 99, \"m_eq_kg\": 1.9, "
               "\"phi_rad\": 0.2, \"l_m\": 0.18}");
    aw_law *law = aw_law_create("bc", path, robot, NULL, 1.0, err, sizeof err);
    expect(law == NULL && strstr(err, "v99.json: schema_version 99") != NULL,
           "schema_version 99 refused, the file named");
    write_file(path, sizeof path, "mm.json",
               "{\"kind\": \"sagittal_weight\", \"schema_version\": 1, \"m_eq_kg\": 1.9, "
               "\"phi_rad\": 0.2, \"l_m\": 300}");
    law = aw_law_create("bc", path, robot, NULL, 1.0, err, sizeof err);
    expect(law == NULL && strstr(err, "mm.json: l_m = 300 m") != NULL, "l_m = 300 refused");
    law = aw_law_create("bc", params, robot, ff, 1.0, err, sizeof err);
    expect(law == NULL && strstr(err, "ff.json: law 'bc' takes no feedforward") != NULL,
           "bc given a feedforward file refused, the file named");
}

/* Rows: NULL wrenches; the Equilibrium torque; the arm law's limits; a wrong cuff frame; a
 * negative mass. */
static void arm_rows(const char *urdf, const char *device) {
    char arm[600], err[512] = "";
    write_file(arm, sizeof arm, "arm.json",
               "{\"kind\": \"arm_weight\", \"method\": \"equilibrium\", \"support_N\": "
               "{\"upper_arm\": 11.0, \"forearm\": 7.5}}");
    aw_arm_law *law = aw_arm_law_create("bc", arm, urdf, device, 1.0, err, sizeof err);
    expect(law != NULL, err);
    if (law == NULL) return;
    const int nq = aw_arm_law_nq(law);
    double q[5] = {0.2, -0.3, 0.1, 1.2, 0.4}, dq[5] = {0}, w[12] = {0}, tau[5];
    double limits[5], low[5], high[5];
    aw_arm_law_joint_limits(law, limits, low, high);
    const double effort[5] = {30.0, 30.0, 30.0, 30.0, 10.0};
    int same = nq == 5;
    for (int j = 0; j < nq && j < 5; ++j) same = same && limits[j] == effort[j];
    expect(same, "the arm law's limits: min(30 N m, the URDF's effort), pronation 10 N m");
    expect(fabs(low[3] - (0.0 - 0.05)) < 1e-12 && fabs(high[3] - (2.4 + 0.05)) < 1e-12,
           "the elbow's range: the URDF's [0, 2.4] rad widened by 0.05 rad");
    for (int k = 0; k < 100; ++k) aw_arm_law_step(law, q, dq, w, 1e-3, tau);
    for (int j = 0; j < 5; ++j) tau[j] = 999.0;
    aw_arm_law_step(law, q, dq, NULL, 1e-3, tau);
    int written = 1;
    for (int j = 0; j < 5; ++j) written = written && isfinite(tau[j]) && tau[j] != 999.0;
    expect(written && aw_arm_law_mode(law) == AW_MODE_HOLDING &&
               aw_arm_law_reason_code(law) == AW_REASON_MISSING_INPUT,
           "NULL wrenches: the held torques are written");
    expect(aw_arm_law_set_alpha(law, 0.5, 0.0) == AW_OK && aw_arm_law_alpha(law) == 0.5,
           "the arm law's alpha at run time");
    aw_arm_settings s = aw_arm_settings_default();
    s.rate_limit = NAN;
    expect(aw_arm_law_set_settings(law, &s, err, sizeof err) == AW_ERROR_INVALID &&
               strstr(err, "arm settings.rate_limit = nan") != NULL,
           "the arm law's settings checked at run time");
    aw_arm_law_destroy(law);
    aw_arm_law *refused = aw_arm_law_create_with("bc", arm, urdf, device, 1.0, &s, err,
                                                 sizeof err);
    expect(refused == NULL && strstr(err, "arm settings.rate_limit") != NULL,
           "aw_arm_law_create_with checks its settings");

    aw_arm *model = aw_arm_create(arm, urdf, device, err, sizeof err);
    for (int j = 0; j < 5; ++j) tau[j] = 999.0;
    aw_arm_torque(model, NULL, tau);
    expect(tau[0] == 0.0 && tau[4] == 0.0, "aw_arm_torque with a NULL q writes zero torques");
    aw_arm_destroy(model);

    char wrong[600];
    write_file(wrong, sizeof wrong, "wrong.toml",
               "[cuffs]\nupper_arm = \"ua_cuff\"\nforearm = \"no_such_frame\"\n");
    model = aw_arm_create(arm, urdf, wrong, err, sizeof err);
    expect(model == NULL && strstr(err, "wrong.toml: [cuffs] forearm = 'no_such_frame'") != NULL,
           "a wrong cuff frame blames the device file");
    char negative[600];
    write_file(negative, sizeof negative, "negative.json",
               "{\"kind\": \"arm_weight\", \"method\": \"full\", \"segments\": {\"upper_arm\": "
               "{\"mass_kg\": -2.1, \"com_cuff_m\": [0.02, 0.01, -0.05]}, \"forearm\": "
               "{\"mass_kg\": 1.6, \"com_cuff_m\": [0.05, -0.006, -0.04]}}}");
    model = aw_arm_create(negative, urdf, device, err, sizeof err);
    expect(model == NULL && strstr(err, "negative.json: segments.upper_arm.mass_kg = -2.1") != NULL,
           "a negative mass names the file and the field");
    char loop[600];
    write_file(loop, sizeof loop, "broken.urdf", "<robot name=\"r\"><link name=\"a\"/><joint");
    model = aw_arm_create(arm, loop, device, err, sizeof err);
    expect(model == NULL && strstr(err, "broken.urdf: not a readable URDF") != NULL &&
               strchr(err, '\n') == NULL,
           "a broken URDF in one line");
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s FOLDER URDF DEVICE_TOML\n", argv[0]);
        return 2;
    }
    snprintf(folder, sizeof folder, "%s", argv[1]);
    write_law_files();
    settings_rows();
    period_rows();
    joint_range_rows();
    run_time_rows();
    file_rows();
    arm_rows(argv[2], argv[3]);
    printf("%d checks; %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
