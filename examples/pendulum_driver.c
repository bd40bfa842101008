/* A driver library for the session host (armweight/device.h), as a lab writes one for its
 * EtherCAT, CAN or vendor SDK: the four functions of aw_driver, exported through
 * aw_driver_entry. This one drives no hardware: its "device" is a pendulum integrated inside
 * the driver (1.5 kg, centre of mass 0.2 m, 0.08 kg m^2, viscous 0.05 N m s/rad, the angle from
 * the horizontal), with one force channel reading 0. It is host-clocked (AW_CLOCK_HOST): the
 * host sleeps to its own deadlines and polls read_state, as over a fieldbus master of one's own.
 *
 *   cc -std=c99 -shared -fPIC -O2 -Icpp/include examples/pendulum_driver.c -lm \
 *      -o libpendulum_driver.so
 *   armweight session run v-calibration --driver ./libpendulum_driver.so \
 *      --device "pendulum:q0=0.3" --set poses=4 --set hold_s=1 --out calib.parquet
 *
 * The device string after "pendulum:" may set q0=ANGLE, the starting angle [rad].
 * read_state and write_command run on the host's real-time thread: they allocate nothing,
 * take no lock and never block. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "armweight/device.h"

#if defined(__GNUC__)
#define EXPORT __attribute__((visibility("default")))
#else
#define EXPORT
#endif

typedef struct pendulum {
    double q, dq, tau;     /* state [rad, rad/s] and the applied torque [N m] */
    double period_s;       /* the host's period: one integration step per read */
    uint64_t sequence;
    uint32_t boot_id;
    int armed;             /* the host's boot_id matched ours at least once */
} pendulum;

static void *pendulum_open(const char *uri, char *error, size_t error_size) {
    pendulum *p;
    const char *options;
    if (uri == NULL || strncmp(uri, "pendulum:", 9) != 0) {
        snprintf(error, error_size, "device '%s': give it as pendulum:[q0=ANGLE]",
                 uri ? uri : "");
        return NULL;
    }
    p = calloc(1, sizeof *p);
    if (p == NULL) {
        snprintf(error, error_size, "pendulum: out of memory");
        return NULL;
    }
    p->period_s = 1e-3;
    p->boot_id = 0x5eed0001u;
    options = uri + 9;
    if (strncmp(options, "q0=", 3) == 0) p->q = atof(options + 3);
    return p;
}

static int pendulum_read(void *device, aw_device_state *state, int64_t timeout_ns) {
    pendulum *p = device;
    const int substeps = 10;
    const double h = p->period_s / substeps;
    int k;
    (void)timeout_ns; /* host-clocked: a fresh state is always there */
    for (k = 0; k < substeps; ++k) {
        const double ddq = (p->tau - 1.5 * 9.81 * 0.2 * cos(p->q) - 0.05 * p->dq) / 0.08;
        p->dq += ddq * h;
        p->q += p->dq * h;
    }
    memset(state, 0, sizeof *state);
    state->boot_id = p->boot_id;
    state->sequence = ++p->sequence;
    state->device_time_s = (double)p->sequence * p->period_s;
    state->status = p->armed ? AW_STATUS_ENABLED : AW_STATUS_TORQUE_OFF;
    state->joints = 1;
    state->forces = 1;
    state->q[0] = p->q;
    state->dq[0] = p->dq;
    state->tau[0] = p->tau;
    state->force[0] = 0.0;
    return AW_DRIVER_OK;
}

static int pendulum_write(void *device, const aw_device_command *command) {
    pendulum *p = device;
    const int armed = command->boot_id == p->boot_id && command->mode == AW_COMMAND_TORQUE;
    double tau = armed && command->joints >= 1 ? command->tau[0] : 0.0;
    if (!(tau == tau)) tau = 0.0; /* never a NaN into the drive */
    if (tau > 10.0) tau = 10.0;
    if (tau < -10.0) tau = -10.0;
    p->tau = tau;
    p->armed = armed;
    return AW_DRIVER_OK;
}

static void pendulum_close(void *device) { free(device); }

EXPORT int aw_driver_entry(aw_driver *driver) {
    if (driver == NULL || driver->struct_size < sizeof(aw_driver)) return AW_DRIVER_ERROR;
    driver->clock = AW_CLOCK_HOST;
    driver->name = "pendulum";
    driver->open = pendulum_open;
    driver->read_state = pendulum_read;
    driver->write_command = pendulum_write;
    driver->counters = NULL;
    driver->close = pendulum_close;
    return AW_DRIVER_OK;
}
