/* A device's control loop in C over armweight's C ABI (armweight/armweight.h).
 *
 * Build (the paths come from Python: armweight.get_include(), armweight.get_library()):
 *
 *   cc law_example.c -I"$INCLUDE" "$LIBRARY" -Wl,-rpath,"$(dirname "$LIBRARY")" -lm -o law_example
 *
 * Run: law_example LAW PARAMS.json ROBOT.json FF.json ALPHA [KEY=VALUE ...] < inputs.csv
 *
 * LAW is transparent, bc, fftf or ffcm; give "-" for a file the law does not need. KEY=VALUE
 * pairs set the law's gains and limits (kp, ki, torque_limit, rate_limit, force_range,
 * max_speed, lever_m, stuck_samples, hold_samples, fallback=zero|transparent, partial,
 * partial_speed_rad_s, partial_floor, partial_time_s, period_s, period_ratio, q_min_rad,
 * q_max_rad: aw_settings's fields, the names of armweight.control.LawSettings). Each input
 * line is "q,dq,F,dt" (rad, rad/s, N, s; a header line is skipped); each output line is
 * "tau,mode" (N m; 0 normal, 1 holding, 2 fallback), as the law commands them one period after
 * the other. A file that is missing or malformed ends the program with the law's one-line
 * message on stderr and exit code 2.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "armweight/armweight.h"

static const char *optional_path(const char *arg) { return strcmp(arg, "-") == 0 ? NULL : arg; }

/* One KEY=VALUE setting into *s; 0 when KEY is unknown. */
static int set(aw_settings *s, const char *pair) {
    const char *eq = strchr(pair, '=');
    if (eq == NULL) return 0;
    size_t n = (size_t)(eq - pair);
    const char *value = eq + 1;
    double x = strtod(value, NULL);
#define IS(key) (n == strlen(key) && strncmp(pair, key, n) == 0)
    if (IS("kp")) s->kp = x;
    else if (IS("ki")) s->ki = x;
    else if (IS("torque_limit")) s->torque_limit = x;
    else if (IS("rate_limit")) s->rate_limit = x;
    else if (IS("force_range")) s->force_range = x;
    else if (IS("max_speed")) s->max_speed = x;
    else if (IS("lever_m")) s->lever_m = x;
    else if (IS("stuck_samples")) s->stuck_samples = (int)x;
    else if (IS("hold_samples")) s->hold_samples = (int)x;
    else if (IS("fallback"))
        s->fallback = strcmp(value, "transparent") == 0 ? AW_FALLBACK_TRANSPARENT : AW_FALLBACK_ZERO;
    else if (IS("partial")) s->partial = (int)x;
    else if (IS("partial_speed_rad_s")) s->partial_speed_rad_s = x;
    else if (IS("partial_floor")) s->partial_floor = x;
    else if (IS("partial_time_s")) s->partial_time_s = x;
    else if (IS("period_s")) s->period_s = x;
    else if (IS("period_ratio")) s->period_ratio = x;
    else if (IS("q_min_rad")) s->q_min_rad = x;
    else if (IS("q_max_rad")) s->q_max_rad = x;
    else return 0;
#undef IS
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s LAW PARAMS.json ROBOT.json FF.json ALPHA [KEY=VALUE ...]\n",
                argv[0]);
        return 2;
    }
    aw_settings settings = aw_settings_default();
    for (int k = 6; k < argc; ++k) {
        if (!set(&settings, argv[k])) {
            fprintf(stderr, "unknown setting '%s'; see the comment at the top of the file\n",
                    argv[k]);
            return 2;
        }
    }
    char err[512];
    aw_law *law = aw_law_create_with(argv[1], optional_path(argv[2]), optional_path(argv[3]),
                                     optional_path(argv[4]), strtod(argv[5], NULL), &settings,
                                     err, sizeof err);
    if (law == NULL) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    char line[512];
    while (fgets(line, sizeof line, stdin) != NULL) {
        double q, dq, F, dt;
        /* strtod reads nan and inf, which a faulty sensor may send. */
        char *p = line, *end;
        q = strtod(p, &end);
        if (end == p) continue; /* a header or an empty line */
        dq = strtod(end + 1, &end);
        F = strtod(end + 1, &end);
        dt = strtod(end + 1, &end);
        double tau = aw_law_step(law, q, dq, F, dt);
        printf("%.17g,%d\n", tau, aw_law_mode(law));
    }
    aw_law_destroy(law);
    return 0;
}
