/* Run-time control of a law over armweight's C ABI (armweight/armweight.h): what a session
 * host does between two control periods. Build as examples/law_example.c (docs/native.md):
 *
 *   cc session_control.c -I"$INCLUDE" "$LIBRARY" -Wl,-rpath,"$(dirname "$LIBRARY")" -lm \
 *      -o session_control
 *
 * Run: session_control PARAMS.json ROBOT.json FF.json
 *
 * It holds an FFCM law at q = -0.3 rad with a user who carries 80 % of the model's weight
 * (a steady force), then, each for a while: ramps alpha from 1 to 0.6 over 0.5 s, lowers the
 * torque limit, resets the law bumplessly, and feeds it a bad period. One line per phase:
 * "phase,time_s,alpha,tau_Nm,mode,saturated,reason". A file that is missing or malformed ends
 * the program with the law's one-line message on stderr and exit code 2.
 */
#include <math.h>
#include <stdio.h>

#include "armweight/armweight.h"

static double time_s = 0.0;
static double last_target = 15.0; /* N, until the law's first target */

/* periods of 1 ms at q = -0.3 rad with the user's steady force; the last torque. */
static double run(aw_law *law, int periods, double dt) {
    double tau = 0.0;
    for (int k = 0; k < periods; ++k) {
        /* The robot carries 80 % of the law's target F^ = alpha V(7) (the last one known: a
         * reset forgets it), with a little sensor noise. */
        if (isfinite(aw_law_target(law))) last_target = aw_law_target(law);
        const double F = 0.8 * last_target + 0.01 * (k % 5);
        tau = aw_law_step(law, -0.3, 0.0, F, dt);
        time_s += 1e-3;
    }
    return tau;
}

static void report(const char *phase, const aw_law *law, double tau) {
    printf("%s,%.3f,%.4f,%.4f,%d,%d,%s\n", phase, time_s, aw_law_alpha(law), tau,
           aw_law_mode(law), aw_law_saturated(law), aw_law_reason(law));
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s PARAMS.json ROBOT.json FF.json\n", argv[0]);
        return 2;
    }
    char err[512];
    aw_settings settings = aw_settings_default();
    settings.period_s = 1e-3; /* the loop's nominal period [s] */
    aw_law *law = aw_law_create_with("ffcm", argv[1], argv[2], argv[3], 1.0, &settings, err,
                                     sizeof err);
    if (law == NULL) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    printf("phase,time_s,alpha,tau_Nm,mode,saturated,reason\n");
    report("settled", law, run(law, 1000, 1e-3));

    if (aw_law_set_alpha(law, 0.6, 0.5) != AW_OK) return 2;
    report("ramp_half", law, run(law, 250, 1e-3));
    report("ramp_done", law, run(law, 500, 1e-3));

    aw_law_get_settings(law, &settings);
    settings.torque_limit = 1.0; /* N m, from the next period */
    if (aw_law_set_settings(law, &settings, err, sizeof err) != AW_OK) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    report("limited", law, run(law, 1, 1e-3));
    settings.torque_limit = 20.0;
    aw_law_set_settings(law, &settings, err, sizeof err);
    const double before = run(law, 500, 1e-3);
    report("before_reset", law, before);
    aw_law_reset(law); /* bumpless: from the torque commanded last */
    report("after_reset", law, run(law, 1, 1e-3));

    report("bad_period", law, run(law, 1, NAN));
    report("fallback", law, run(law, 100, NAN));
    aw_law_destroy(law);
    return 0;
}
