/* c_loop_1khz: armweight's C ABI in a 1 kHz loop to absolute deadlines, as a device runs it.
 *
 * benchmarks/bench_c_loop.py compiles this file against the installed library, writes the
 * parameter files and reads the one JSON object this program prints (issue 25).
 *
 * Two loops of the same number of periods, one after the other, each woken by
 * clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) on deadlines 1 ms apart:
 *   - the law loop calls, every period, aw_law_step of a BC law, aw_law_step of an FFCM law and
 *     aw_arm_torque of an arm model, each timed alone with clock_gettime(CLOCK_MONOTONIC);
 *   - the empty loop calls, in place of each of the three, an empty function through a volatile
 *     function pointer (so the compiler keeps the call), timed the same way: the cost of the
 *     call and of the timing itself.
 * In both, the wake-up latency of every period is measured: the time clock_nanosleep returned
 * minus its deadline. A period whose wake-up is later than one period is an overrun; the
 * deadlines that then passed are skipped (counted, never run in a burst).
 *
 * Inputs per period, computed before the loops: q = -0.4 + 0.5 sin(2 pi 0.3 t) [rad] (inside the
 * laws' range), dq its derivative, F the law's own target force alpha V(7) at q (read from a probe
 * law built from the same files) plus a deterministic noise of +-0.1 N, so that the laws stay in
 * their normal mode; the arm's joints move on slow sines about a mid-range pose. Each law is
 * stepped with the nominal period (1 ms).
 *
 * Before the loops the program asks for SCHED_FIFO (priority 80) and mlockall(MCL_CURRENT |
 * MCL_FUTURE), says in one line on stderr when either is refused and goes on; it allocates and
 * touches every sample array, so that the loops allocate nothing and do no I/O. The library is
 * linked with -Wl,-z,now by the benchmark, so no call resolves its symbol inside the loop. The
 * first period of each loop is measured like the others (cold caches count in the max).
 *
 * Usage: c_loop_1khz FOLDER URDF DEVICE_TOML [SECONDS]   (SECONDS of each loop, default 20)
 *   FOLDER holds bc_params.json, bc_robot.json (the BC law), ffcm_params.json, ffcm_robot.json,
 *   ffcm_ff.json (the FFCM law) and arm.json (an arm_weight file for URDF and DEVICE_TOML); both
 *   laws use alpha = 1 and aw_settings_default().
 * Output (stdout, times in seconds):
 *   {"period_s", "seconds", "periods", "sched_fifo", "mlockall",
 *    "law_loop": {"wakeup": {"p50_s", "p999_s", "max_s", "n"}, "overruns", "skipped",
 *                 "calls": {"bc_step": {...}, "ffcm_step": {...}, "arm_torque": {...}}},
 *    "empty_loop": {"wakeup": {...}, "overruns", "skipped",
 *                   "calls": {"empty": {...}, "empty_1": {...}, "empty_2", "empty_3"}},
 *    "final_mode": {"bc": 0, "ffcm": 0}, "arm_nq", "finite_outputs"}
 *   where "empty_1" to "empty_3" are the empty calls in the places of bc_step, ffcm_step and
 *   arm_torque (the first call after the wake-up pays for refilling the caches: compare each call
 *   with the empty call in its place), "empty" pools the three, and "finite_outputs" says that
 *   the sum of every torque returned was finite. Exit code 2 on a bad argument or
 *   file (one line on stderr), 0 otherwise, whatever the laws' modes.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <sched.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "armweight/armweight.h"

#define PERIOD_NS INT64_C(1000000)
#define PERIOD_S 1e-3
#define MAX_NQ 16
#define CALLS 3
#define PI 3.14159265358979323846

typedef double (*step_fn)(aw_law *, double, double, double, double);

/* The baseline's callee: the same signature as aw_law_step, no work. */
static double empty_step(aw_law *law, double q, double dq, double F, double dt) {
    (void)law;
    (void)dq;
    (void)F;
    (void)dt;
    return q;
}

/* The pointer is volatile: the compiler must load it and call through it every time. */
static step_fn volatile g_empty = empty_step;
static volatile double g_sink = 0.0;

static int64_t now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * INT64_C(1000000000) + (int64_t)t.tv_nsec;
}

static struct timespec to_timespec(int64_t ns) {
    struct timespec t;
    t.tv_sec = (time_t)(ns / INT64_C(1000000000));
    t.tv_nsec = (long)(ns % INT64_C(1000000000));
    return t;
}

/* Sleep until the absolute time deadline_ns (CLOCK_MONOTONIC), through signals. */
static void sleep_until(int64_t deadline_ns) {
    const struct timespec t = to_timespec(deadline_ns);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, NULL) == EINTR) {
    }
}

/* Deterministic noise in [-1, 1) (xorshift64*): no libc state, same stream every run. */
static double noise(uint64_t *state) {
    uint64_t x = *state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *state = x;
    return (double)((x * UINT64_C(2685821657736338717)) >> 11) / 4503599627370496.0 - 1.0;
}

static int compare_int64(const void *a, const void *b) {
    const int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

typedef struct {
    double p50_s, p999_s, max_s;
    size_t n;
} stats;

/* numpy.quantile's default (linear between order statistics) of sorted ns values, in s. */
static double quantile_s(const int64_t *sorted, size_t n, double p) {
    const double position = p * (double)(n - 1);
    const size_t below = (size_t)position;
    const size_t above = below + 1 < n ? below + 1 : n - 1;
    const double fraction = position - (double)below;
    return ((double)sorted[below] + fraction * (double)(sorted[above] - sorted[below])) * 1e-9;
}

/* The statistics of n samples [ns]; sorts them. */
static stats summarise(int64_t *ns, size_t n) {
    stats s;
    qsort(ns, n, sizeof *ns, compare_int64);
    s.p50_s = quantile_s(ns, n, 0.5);
    s.p999_s = quantile_s(ns, n, 0.999);
    s.max_s = (double)ns[n - 1] * 1e-9;
    s.n = n;
    return s;
}

static void print_stats(const char *key, stats s) {
    printf("\"%s\": {\"p50_s\": %.12g, \"p999_s\": %.12g, \"max_s\": %.12g, \"n\": %zu}", key,
           s.p50_s, s.p999_s, s.max_s, s.n);
}

/* Every array the loops write, allocated and touched before them. */
typedef struct {
    size_t periods;
    int nq;
    double *q, *dq, *F_bc, *F_ffcm; /* per period */
    double *q_arm;                   /* periods x nq */
    int64_t *wakeup_ns;              /* per period */
    int64_t *call_ns[CALLS];         /* per period, one array per call */
    int64_t overruns, skipped;
} samples;

static void *allocate(size_t count, size_t size) {
    void *p = calloc(count, size);
    if (p == NULL) {
        fprintf(stderr, "c_loop_1khz: out of memory for %zu samples\n", count);
        exit(2);
    }
    memset(p, 0, count * size); /* touch every page before the loop */
    return p;
}

/* The first period's deadline: the next whole millisecond at least 10 ms from now. */
static int64_t first_deadline(void) {
    const int64_t start = now_ns() + 10 * PERIOD_NS;
    return (start / PERIOD_NS + 1) * PERIOD_NS;
}

/* The wake-up of period k: its latency, and the next deadline, past any missed ones. */
static int64_t woke(samples *s, size_t k, int64_t deadline) {
    const int64_t wake = now_ns();
    const int64_t late = wake - deadline;
    s->wakeup_ns[k] = late;
    deadline += PERIOD_NS;
    if (late > PERIOD_NS) {
        s->overruns += 1;
        while (deadline <= wake) {
            deadline += PERIOD_NS;
            s->skipped += 1;
        }
    }
    return deadline;
}

static void law_loop(samples *s, aw_law *bc, aw_law *ffcm, aw_arm *arm) {
    double tau[MAX_NQ];
    int64_t deadline = first_deadline();
    for (size_t k = 0; k < s->periods; ++k) {
        sleep_until(deadline);
        deadline = woke(s, k, deadline);
        int64_t t0 = now_ns();
        const double tau_bc = aw_law_step(bc, s->q[k], s->dq[k], s->F_bc[k], PERIOD_S);
        int64_t t1 = now_ns();
        const double tau_ffcm = aw_law_step(ffcm, s->q[k], s->dq[k], s->F_ffcm[k], PERIOD_S);
        int64_t t2 = now_ns();
        aw_arm_torque(arm, &s->q_arm[k * (size_t)s->nq], tau);
        int64_t t3 = now_ns();
        s->call_ns[0][k] = t1 - t0;
        s->call_ns[1][k] = t2 - t1;
        s->call_ns[2][k] = t3 - t2;
        g_sink = g_sink + tau_bc + tau_ffcm + tau[0];
    }
}

static void empty_loop(samples *s) {
    int64_t deadline = first_deadline();
    for (size_t k = 0; k < s->periods; ++k) {
        sleep_until(deadline);
        deadline = woke(s, k, deadline);
        int64_t t0 = now_ns();
        const double a = g_empty(NULL, s->q[k], s->dq[k], s->F_bc[k], PERIOD_S);
        int64_t t1 = now_ns();
        const double b = g_empty(NULL, s->q[k], s->dq[k], s->F_ffcm[k], PERIOD_S);
        int64_t t2 = now_ns();
        const double c = g_empty(NULL, s->q_arm[k * (size_t)s->nq], 0.0, 0.0, PERIOD_S);
        int64_t t3 = now_ns();
        s->call_ns[0][k] = t1 - t0;
        s->call_ns[1][k] = t2 - t1;
        s->call_ns[2][k] = t3 - t2;
        g_sink = g_sink + a + b + c;
    }
}

static samples make_samples(size_t periods, int nq) {
    samples s;
    memset(&s, 0, sizeof s);
    s.periods = periods;
    s.nq = nq;
    s.q = allocate(periods, sizeof(double));
    s.dq = allocate(periods, sizeof(double));
    s.F_bc = allocate(periods, sizeof(double));
    s.F_ffcm = allocate(periods, sizeof(double));
    s.q_arm = allocate(periods * (size_t)nq, sizeof(double));
    s.wakeup_ns = allocate(periods, sizeof(int64_t));
    for (int c = 0; c < CALLS; ++c) s.call_ns[c] = allocate(periods, sizeof(int64_t));
    return s;
}

/* The target force alpha V(7) at each q, read from a probe law of the same files. */
static void target_forces(aw_law *probe, const double *q, double *F, size_t periods,
                          uint64_t *state) {
    for (size_t k = 0; k < periods; ++k) {
        aw_law_reset(probe);
        aw_law_step(probe, q[k], 0.0, 0.0, PERIOD_S);
        F[k] = aw_law_target(probe) + 0.1 * noise(state);
    }
}

static aw_law *law_or_exit(const char *name, const char *params, const char *robot,
                           const char *ff) {
    char err[512];
    aw_law *law = aw_law_create(name, params, robot, ff, 1.0, err, sizeof err);
    if (law == NULL) {
        fprintf(stderr, "c_loop_1khz: %s law: %s\n", name, err);
        exit(2);
    }
    return law;
}

static void path(char *out, size_t size, const char *folder, const char *name) {
    if ((size_t)snprintf(out, size, "%s/%s", folder, name) >= size) {
        fprintf(stderr, "c_loop_1khz: the folder name is too long: %s\n", folder);
        exit(2);
    }
}

static void print_loop(const char *key, samples *s, const char *const *names, int pooled) {
    printf("\"%s\": {", key);
    print_stats("wakeup", summarise(s->wakeup_ns, s->periods));
    printf(", \"overruns\": %lld, \"skipped\": %lld, \"calls\": {", (long long)s->overruns,
           (long long)s->skipped);
    if (pooled) {
        /* The three empty calls of each period are one distribution: copy them into one array
         * (after the loop, so allocating is allowed here). */
        int64_t *all = allocate(CALLS * s->periods, sizeof(int64_t));
        for (int c = 0; c < CALLS; ++c)
            memcpy(all + (size_t)c * s->periods, s->call_ns[c], s->periods * sizeof(int64_t));
        print_stats(names[0], summarise(all, CALLS * s->periods));
        free(all);
        printf(", ");
    }
    for (int c = 0; c < CALLS; ++c) {
        if (c > 0) printf(", ");
        print_stats(names[pooled + c], summarise(s->call_ns[c], s->periods));
    }
    printf("}}");
}

int main(int argc, char **argv) {
    if (argc < 4 || argc > 5) {
        fprintf(stderr, "usage: %s FOLDER URDF DEVICE_TOML [SECONDS]\n", argv[0]);
        return 2;
    }
    const double seconds = argc == 5 ? strtod(argv[4], NULL) : 20.0;
    if (!(seconds >= 0.01 && seconds <= 3600.0)) {
        fprintf(stderr, "c_loop_1khz: SECONDS must be in [0.01, 3600], not '%s'\n", argv[4]);
        return 2;
    }
    const size_t periods = (size_t)llround(seconds / PERIOD_S);

    char bc_params[4096], bc_robot[4096], ffcm_params[4096], ffcm_robot[4096], ffcm_ff[4096],
        arm_json[4096], err[512];
    path(bc_params, sizeof bc_params, argv[1], "bc_params.json");
    path(bc_robot, sizeof bc_robot, argv[1], "bc_robot.json");
    path(ffcm_params, sizeof ffcm_params, argv[1], "ffcm_params.json");
    path(ffcm_robot, sizeof ffcm_robot, argv[1], "ffcm_robot.json");
    path(ffcm_ff, sizeof ffcm_ff, argv[1], "ffcm_ff.json");
    path(arm_json, sizeof arm_json, argv[1], "arm.json");

    aw_law *bc = law_or_exit("bc", bc_params, bc_robot, NULL);
    aw_law *ffcm = law_or_exit("ffcm", ffcm_params, ffcm_robot, ffcm_ff);
    aw_law *bc_probe = law_or_exit("bc", bc_params, bc_robot, NULL);
    aw_law *ffcm_probe = law_or_exit("bc", ffcm_params, ffcm_robot, NULL);
    aw_arm *arm = aw_arm_create(arm_json, argv[2], argv[3], err, sizeof err);
    if (arm == NULL) {
        fprintf(stderr, "c_loop_1khz: arm: %s\n", err);
        return 2;
    }
    const int nq = aw_arm_nq(arm);
    if (nq < 1 || nq > MAX_NQ) {
        fprintf(stderr, "c_loop_1khz: the arm has %d joints; this program takes 1 to %d\n", nq,
                MAX_NQ);
        return 2;
    }

    /* Ask for the real-time conditions; say in one line when refused, and go on. */
    int sched_fifo = 1, locked = 1;
    struct sched_param priority;
    memset(&priority, 0, sizeof priority);
    priority.sched_priority = 80;
    if (sched_setscheduler(0, SCHED_FIFO, &priority) != 0) {
        sched_fifo = 0;
        fprintf(stderr, "c_loop_1khz: SCHED_FIFO refused (%s); running at normal priority\n",
                strerror(errno));
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        locked = 0;
        fprintf(stderr, "c_loop_1khz: mlockall refused (%s); memory may be paged\n",
                strerror(errno));
    }

    /* Inputs and samples, before the loops: nothing is allocated inside them. */
    samples law_s = make_samples(periods, nq);
    samples empty_s = make_samples(periods, nq);
    const double omega = 2.0 * PI * 0.3; /* [rad/s] */
    uint64_t state = UINT64_C(0x9E3779B97F4A7C15);
    for (size_t k = 0; k < periods; ++k) {
        const double t = (double)k * PERIOD_S;
        law_s.q[k] = -0.4 + 0.5 * sin(omega * t);
        law_s.dq[k] = 0.5 * omega * cos(omega * t);
        for (int j = 0; j < nq; ++j) {
            law_s.q_arm[k * (size_t)nq + (size_t)j] = 0.3 + 0.3 * sin(omega * t + (double)j);
        }
    }
    target_forces(bc_probe, law_s.q, law_s.F_bc, periods, &state);
    target_forces(ffcm_probe, law_s.q, law_s.F_ffcm, periods, &state);
    aw_law_destroy(bc_probe);
    aw_law_destroy(ffcm_probe);
    memcpy(empty_s.q, law_s.q, periods * sizeof(double));
    memcpy(empty_s.dq, law_s.dq, periods * sizeof(double));
    memcpy(empty_s.F_bc, law_s.F_bc, periods * sizeof(double));
    memcpy(empty_s.F_ffcm, law_s.F_ffcm, periods * sizeof(double));
    memcpy(empty_s.q_arm, law_s.q_arm, periods * (size_t)nq * sizeof(double));

    law_loop(&law_s, bc, ffcm, arm);
    empty_loop(&empty_s);

    const int bc_mode = aw_law_mode(bc), ffcm_mode = aw_law_mode(ffcm);
    if (bc_mode != 0) fprintf(stderr, "c_loop_1khz: bc left normal mode: %s\n", aw_law_reason(bc));
    if (ffcm_mode != 0)
        fprintf(stderr, "c_loop_1khz: ffcm left normal mode: %s\n", aw_law_reason(ffcm));

    static const char *const law_names[CALLS] = {"bc_step", "ffcm_step", "arm_torque"};
    static const char *const empty_names[1 + CALLS] = {"empty", "empty_1", "empty_2", "empty_3"};
    printf("{\"period_s\": %.12g, \"seconds\": %.12g, \"periods\": %zu, \"sched_fifo\": %s, "
           "\"mlockall\": %s, ",
           PERIOD_S, seconds, periods, sched_fifo ? "true" : "false", locked ? "true" : "false");
    print_loop("law_loop", &law_s, law_names, 0);
    printf(", ");
    print_loop("empty_loop", &empty_s, empty_names, 1);
    printf(", \"final_mode\": {\"bc\": %d, \"ffcm\": %d}, \"arm_nq\": %d, "
           "\"finite_outputs\": %s}\n",
           bc_mode, ffcm_mode, nq, isfinite(g_sink) ? "true" : "false");

    aw_law_destroy(bc);
    aw_law_destroy(ffcm);
    aw_arm_destroy(arm);
    return 0;
}
