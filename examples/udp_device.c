/* A device for the UDP device protocol (docs/device-protocol.md), in C99 and POSIX: the side
 * a lab implements on its target so that `armweight session run --device udp://HOST:PORT`
 * can drive it. Copy it and replace the pendulum by the robot's drives and sensors.
 *
 *   cc -std=c99 -D_POSIX_C_SOURCE=200809L -Wall -Wextra -Wpedantic -Werror -Icpp/include \
 *      examples/udp_device.c -lm -o udp_device
 *
 * Run: udp_device PORT [ESTOP_AFTER_S]
 *
 * The "robot" is a simulated 1-DoF pendulum: a link of 1.5 kg whose centre of mass is 0.2 m
 * from the axis, inertia 0.08 kg m^2 about the axis, viscous friction 0.05 N m s/rad, its angle
 * q measured from the horizontal (up is positive), under gravity:
 *
 *     I ddq = tau - m g c cos(q) - b dq
 *
 * integrated at 1 kHz (10 semi-implicit Euler substeps per period) from q = 0, dq = 0. It has
 * one force channel, always 0 N (no user). The loop sleeps to absolute deadlines
 * (clock_nanosleep, CLOCK_MONOTONIC, TIMER_ABSTIME); when it is late it catches up period by
 * period, so the device's time stays whole periods since the start.
 *
 * It binds UDP on 127.0.0.1:PORT (0: any free port) and prints one line to stdout,
 * "listening on udp://127.0.0.1:PORT". Each period it reads every datagram waiting, applies
 * the last valid command, integrates, and sends one state to the address of the last valid
 * command (nothing before the first). Torque (clamped to +-10 N m) is applied only for a
 * TORQUE command that carries this device's boot_id; after 20 ms without a valid command the
 * torque is zero and AW_STATUS_TORQUE_OFF is set. Each state reports, in tau, the torque
 * applied over the period it ends (0 when the torque is off). ESTOP_AFTER_S (for tests) raises
 * AW_STATUS_ESTOP that many seconds of device time after the start, for good.
 *
 * On SIGINT or SIGTERM it prints its counters to stderr as one line of key=value pairs and
 * exits 0. Exit code 2: bad arguments; 1: the socket or the clock failed (one line on stderr).
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/types.h>

#include "armweight/device.h"

/* --- The wire format, as docs/device-protocol.md documents it ------------------------------
 * The packets are encoded byte by byte, little-endian, at these offsets; the structs of
 * armweight/device.h are only checked against them, at compile time, never copied onto the
 * wire (their layout would follow the compiler's and the CPU's, the wire's does not). */

/* A C99 static assertion: an array type of negative size if the condition fails. */
#define AW_CAT_(a, b) a##b
#define AW_CAT(a, b) AW_CAT_(a, b)
#define STATIC_CHECK(condition) typedef char AW_CAT(static_check_line_, __LINE__)[(condition) ? 1 : -1]

enum { /* aw_state_packet, device -> host */
    ST_MAGIC = 0, ST_VERSION = 4, ST_SIZE = 6, ST_BOOT_ID = 8, ST_STATUS = 12, ST_SEQUENCE = 16,
    ST_DEVICE_TIME = 24, ST_COMMAND_SEQUENCE = 32, ST_JOINTS = 40, ST_FORCES = 42,
    ST_RESERVED = 44, ST_Q = 48, ST_DQ = 112, ST_FORCE = 176, ST_TAU = 272, ST_CRC = 336,
    ST_RESERVED2 = 340
};
enum { /* aw_command_packet, host -> device */
    CM_MAGIC = 0, CM_VERSION = 4, CM_SIZE = 6, CM_BOOT_ID = 8, CM_MODE = 12, CM_JOINTS = 14,
    CM_SEQUENCE = 16, CM_STATE_SEQUENCE = 24, CM_HOST_TIME = 32, CM_CUE = 40, CM_RESERVED = 44,
    CM_TAU = 48, CM_CRC = 112, CM_RESERVED2 = 116
};

STATIC_CHECK(sizeof(double) == 8 && sizeof(uint64_t) == 8); /* IEEE 754 binary64 assumed */
STATIC_CHECK(sizeof(aw_state_packet) == AW_STATE_PACKET_SIZE && AW_STATE_PACKET_SIZE == 344);
STATIC_CHECK(offsetof(aw_state_packet, magic) == ST_MAGIC);
STATIC_CHECK(offsetof(aw_state_packet, version) == ST_VERSION);
STATIC_CHECK(offsetof(aw_state_packet, size) == ST_SIZE);
STATIC_CHECK(offsetof(aw_state_packet, boot_id) == ST_BOOT_ID);
STATIC_CHECK(offsetof(aw_state_packet, status) == ST_STATUS);
STATIC_CHECK(offsetof(aw_state_packet, sequence) == ST_SEQUENCE);
STATIC_CHECK(offsetof(aw_state_packet, device_time_s) == ST_DEVICE_TIME);
STATIC_CHECK(offsetof(aw_state_packet, command_sequence) == ST_COMMAND_SEQUENCE);
STATIC_CHECK(offsetof(aw_state_packet, joints) == ST_JOINTS);
STATIC_CHECK(offsetof(aw_state_packet, forces) == ST_FORCES);
STATIC_CHECK(offsetof(aw_state_packet, reserved) == ST_RESERVED);
STATIC_CHECK(offsetof(aw_state_packet, q) == ST_Q);
STATIC_CHECK(offsetof(aw_state_packet, dq) == ST_DQ);
STATIC_CHECK(offsetof(aw_state_packet, force) == ST_FORCE);
STATIC_CHECK(offsetof(aw_state_packet, tau) == ST_TAU);
STATIC_CHECK(offsetof(aw_state_packet, crc32) == ST_CRC);
STATIC_CHECK(offsetof(aw_state_packet, reserved2) == ST_RESERVED2);
STATIC_CHECK(ST_DQ - ST_Q == 8 * AW_DEVICE_MAX_JOINTS);
STATIC_CHECK(ST_FORCE - ST_DQ == 8 * AW_DEVICE_MAX_JOINTS);
STATIC_CHECK(ST_TAU - ST_FORCE == 8 * AW_DEVICE_MAX_FORCES);
STATIC_CHECK(ST_CRC - ST_TAU == 8 * AW_DEVICE_MAX_JOINTS);
STATIC_CHECK(ST_RESERVED2 == ST_CRC + 4 && AW_STATE_PACKET_SIZE == ST_RESERVED2 + 4);
STATIC_CHECK(sizeof(aw_command_packet) == AW_COMMAND_PACKET_SIZE && AW_COMMAND_PACKET_SIZE == 120);
STATIC_CHECK(offsetof(aw_command_packet, magic) == CM_MAGIC);
STATIC_CHECK(offsetof(aw_command_packet, version) == CM_VERSION);
STATIC_CHECK(offsetof(aw_command_packet, size) == CM_SIZE);
STATIC_CHECK(offsetof(aw_command_packet, boot_id) == CM_BOOT_ID);
STATIC_CHECK(offsetof(aw_command_packet, mode) == CM_MODE);
STATIC_CHECK(offsetof(aw_command_packet, joints) == CM_JOINTS);
STATIC_CHECK(offsetof(aw_command_packet, sequence) == CM_SEQUENCE);
STATIC_CHECK(offsetof(aw_command_packet, state_sequence) == CM_STATE_SEQUENCE);
STATIC_CHECK(offsetof(aw_command_packet, host_time_s) == CM_HOST_TIME);
STATIC_CHECK(offsetof(aw_command_packet, cue) == CM_CUE);
STATIC_CHECK(offsetof(aw_command_packet, reserved) == CM_RESERVED);
STATIC_CHECK(offsetof(aw_command_packet, tau) == CM_TAU);
STATIC_CHECK(offsetof(aw_command_packet, crc32) == CM_CRC);
STATIC_CHECK(offsetof(aw_command_packet, reserved2) == CM_RESERVED2);
STATIC_CHECK(CM_CRC - CM_TAU == 8 * AW_DEVICE_MAX_JOINTS);

static void put_u16(unsigned char *p, uint16_t v) {
    p[0] = (unsigned char)(v & 0xffu);
    p[1] = (unsigned char)(v >> 8);
}

static void put_u32(unsigned char *p, uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = (unsigned char)((v >> (8 * i)) & 0xffu);
}

static void put_u64(unsigned char *p, uint64_t v) {
    for (int i = 0; i < 8; ++i) p[i] = (unsigned char)((v >> (8 * i)) & 0xffu);
}

static void put_f64(unsigned char *p, double v) {
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits); /* the value's IEEE 754 bits, then little-endian bytes */
    put_u64(p, bits);
}

static uint16_t get_u16(const unsigned char *p) {
    return (uint16_t)(p[0] | (p[1] << 8));
}

static uint32_t get_u32(const unsigned char *p) {
    uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
    return v;
}

static uint64_t get_u64(const unsigned char *p) {
    uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
    return v;
}

static int32_t get_i32(const unsigned char *p) {
    const uint32_t u = get_u32(p); /* two's complement on the wire, whatever the CPU's */
    return u <= 0x7fffffffu ? (int32_t)u : (int32_t)(u - 0x80000000u) - 0x7fffffff - 1;
}

static double get_f64(const unsigned char *p) {
    const uint64_t bits = get_u64(p);
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

/* CRC-32 as zlib's crc32(): polynomial 0xEDB88320 (reflected), initial value 0xFFFFFFFF,
 * final xor 0xFFFFFFFF. Bit by bit: 344 bytes a period need no table. */
static uint32_t crc32_ieee(const unsigned char *p, size_t n) {
    uint32_t crc = 0xffffffffu;
    for (size_t i = 0; i < n; ++i) {
        crc ^= p[i];
        for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return crc ^ 0xffffffffu;
}

/* --- The device ---------------------------------------------------------------------------- */

#define PERIOD_NS 1000000L      /* 1 kHz */
#define PERIOD_S 1e-3
#define SUBSTEPS 10
#define WATCHDOG_PERIODS 20     /* 20 ms without a valid command: torque off */
#define TAU_LIMIT_NM 10.0
#define LINK_MASS_KG 1.5
#define COM_M 0.2               /* axis to centre of mass */
#define INERTIA_KGM2 0.08       /* about the axis */
#define VISCOUS_NMS_PER_RAD 0.05
#define GRAVITY_M_S2 9.81

typedef struct {
    uint64_t received, accepted, unarmed, dropped_short, dropped_oversized, dropped_version,
        dropped_corrupt, dropped_stale, sent, send_errors;
} counters;

typedef struct {
    uint32_t boot_id;
    int mode, joints, cue;
    uint64_t sequence;
    double tau[AW_DEVICE_MAX_JOINTS];
} command;

typedef enum { VALID, SHORT, OVERSIZED, OTHER_VERSION, CORRUPT } verdict;

static volatile sig_atomic_t stop_requested = 0;

static void on_signal(int signal_number) {
    (void)signal_number;
    stop_requested = 1;
}

/* A command datagram's verdict; `out` is filled only when it is VALID. The checks run in the
 * documented order: length, magic and version, size field, CRC, then the values. */
static verdict decode_command(const unsigned char *b, size_t n, command *out) {
    if (n < AW_COMMAND_PACKET_SIZE) return SHORT;
    if (n > AW_COMMAND_PACKET_SIZE) return OVERSIZED;
    if (get_u32(b + CM_MAGIC) != AW_COMMAND_MAGIC) return OTHER_VERSION;
    if (get_u16(b + CM_VERSION) != AW_DEVICE_PROTOCOL_VERSION) return OTHER_VERSION;
    if (get_u16(b + CM_SIZE) != AW_COMMAND_PACKET_SIZE) return CORRUPT;
    if (get_u32(b + CM_CRC) != crc32_ieee(b, CM_CRC)) return CORRUPT;
    if (get_u32(b + CM_RESERVED2) != 0) return CORRUPT; /* outside the CRC: must be 0 */
    const uint16_t mode = get_u16(b + CM_MODE);
    const uint16_t joints = get_u16(b + CM_JOINTS);
    if ((mode != AW_COMMAND_IDLE && mode != AW_COMMAND_TORQUE) || joints > AW_DEVICE_MAX_JOINTS)
        return CORRUPT;
    for (int i = 0; i < AW_DEVICE_MAX_JOINTS; ++i) {
        out->tau[i] = get_f64(b + CM_TAU + 8 * i);
        if (!isfinite(out->tau[i])) return CORRUPT;
    }
    out->boot_id = get_u32(b + CM_BOOT_ID);
    out->mode = mode;
    out->joints = joints;
    out->sequence = get_u64(b + CM_SEQUENCE);
    out->cue = get_i32(b + CM_CUE);
    return VALID;
}

static void encode_state(unsigned char *b, uint32_t boot_id, uint32_t status, uint64_t sequence,
                         double device_time_s, uint64_t command_sequence, double q, double dq,
                         double force, double tau) {
    memset(b, 0, AW_STATE_PACKET_SIZE); /* reserved fields and unused slots are 0 */
    put_u32(b + ST_MAGIC, AW_STATE_MAGIC);
    put_u16(b + ST_VERSION, AW_DEVICE_PROTOCOL_VERSION);
    put_u16(b + ST_SIZE, AW_STATE_PACKET_SIZE);
    put_u32(b + ST_BOOT_ID, boot_id);
    put_u32(b + ST_STATUS, status);
    put_u64(b + ST_SEQUENCE, sequence);
    put_f64(b + ST_DEVICE_TIME, device_time_s);
    put_u64(b + ST_COMMAND_SEQUENCE, command_sequence);
    put_u16(b + ST_JOINTS, 1);
    put_u16(b + ST_FORCES, 1);
    put_f64(b + ST_Q, q);
    put_f64(b + ST_DQ, dq);
    put_f64(b + ST_FORCE, force);
    put_f64(b + ST_TAU, tau); /* the torque applied this period: 0 when the torque is off */
    put_u32(b + ST_CRC, crc32_ieee(b, ST_CRC));
}

/* A non-zero id that differs from one start to the next (the clocks and the pid, mixed by
 * splitmix64's finalizer). It is NOT cryptographic: it tells a restart from a glitch, it does
 * not authenticate anyone. A device with a hardware random source should use that. */
static uint32_t draw_boot_id(void) {
    struct timespec wall, mono;
    clock_gettime(CLOCK_REALTIME, &wall);
    clock_gettime(CLOCK_MONOTONIC, &mono);
    uint64_t x = (uint64_t)wall.tv_sec * 1000000000u + (uint64_t)wall.tv_nsec;
    x ^= ((uint64_t)mono.tv_nsec << 17) ^ ((uint64_t)getpid() << 40);
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9u;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebu;
    x ^= x >> 31;
    const uint32_t id = (uint32_t)(x ^ (x >> 32));
    return id != 0 ? id : 1u;
}

/* Where a lab's device shows the cue (AW_CUE_*): a display, a voice, V's target LEDs
 * (AW_CUE_TARGET + 0 T_bot, + 1 T_mid, + 2 T_up). The pendulum has none. */
static void show_cue(int cue) {
    (void)cue;
}

/* One period of the pendulum under the torque tau [N m]. */
static void step_pendulum(double *q, double *dq, double tau) {
    const double h = PERIOD_S / SUBSTEPS;
    for (int k = 0; k < SUBSTEPS; ++k) {
        const double gravity = LINK_MASS_KG * GRAVITY_M_S2 * COM_M * cos(*q);
        const double ddq = (tau - gravity - VISCOUS_NMS_PER_RAD * *dq) / INERTIA_KGM2;
        *dq += h * ddq; /* semi-implicit Euler: the new rate moves the angle */
        *q += h * *dq;
    }
}

static int parse_args(int argc, char **argv, long *port, double *estop_after_s) {
    char *end = NULL;
    if (argc < 2 || argc > 3) return 0;
    errno = 0;
    *port = strtol(argv[1], &end, 10);
    if (errno != 0 || end == argv[1] || *end != '\0' || *port < 0 || *port > 65535) return 0;
    *estop_after_s = -1.0; /* never */
    if (argc == 3) {
        errno = 0;
        *estop_after_s = strtod(argv[2], &end);
        if (errno != 0 || end == argv[2] || *end != '\0' || !isfinite(*estop_after_s) ||
            *estop_after_s < 0.0)
            return 0;
    }
    return 1;
}

static int open_socket(long port) {
    const int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) return -1;
    struct sockaddr_in address;
    memset(&address, 0, sizeof address);
    address.sin_family = AF_INET;
    address.sin_port = htons((uint16_t)port);
    if (inet_pton(AF_INET, "127.0.0.1", &address.sin_addr) != 1 ||
        bind(fd, (struct sockaddr *)&address, sizeof address) != 0 ||
        fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

int main(int argc, char **argv) {
    long port = 0;
    double estop_after_s = -1.0;
    if (!parse_args(argc, argv, &port, &estop_after_s)) {
        fprintf(stderr, "usage: %s PORT [ESTOP_AFTER_S] (PORT 0..65535, 0: any free port)\n",
                argv[0]);
        return 2;
    }
    struct sigaction action;
    memset(&action, 0, sizeof action);
    action.sa_handler = on_signal;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, NULL);
    sigaction(SIGTERM, &action, NULL);

    const int fd = open_socket(port);
    if (fd < 0) {
        fprintf(stderr, "udp_device: cannot bind udp://127.0.0.1:%ld: %s\n", port,
                strerror(errno));
        return 1;
    }
    struct sockaddr_in bound;
    socklen_t bound_size = sizeof bound;
    if (getsockname(fd, (struct sockaddr *)&bound, &bound_size) != 0) {
        fprintf(stderr, "udp_device: getsockname failed: %s\n", strerror(errno));
        close(fd);
        return 1;
    }
    printf("listening on udp://127.0.0.1:%u\n", (unsigned)ntohs(bound.sin_port));
    fflush(stdout);

    const uint32_t boot_id = draw_boot_id();
    counters count;
    memset(&count, 0, sizeof count);
    struct sockaddr_in peer; /* the last valid command's sender: where states go */
    memset(&peer, 0, sizeof peer);
    int have_peer = 0;
    command last; /* the last valid command */
    memset(&last, 0, sizeof last);
    uint64_t last_valid_tick = 0, sequence = 0, tick = 0;
    double q = 0.0, dq = 0.0;
    int estop = 0;

    struct timespec deadline;
    if (clock_gettime(CLOCK_MONOTONIC, &deadline) != 0) {
        fprintf(stderr, "udp_device: no monotonic clock: %s\n", strerror(errno));
        close(fd);
        return 1;
    }
    while (!stop_requested) {
        deadline.tv_nsec += PERIOD_NS;
        if (deadline.tv_nsec >= 1000000000L) {
            deadline.tv_nsec -= 1000000000L;
            deadline.tv_sec += 1;
        }
        int slept;
        while ((slept = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, NULL)) ==
                   EINTR &&
               !stop_requested) {
        }
        if (stop_requested) break;
        if (slept != 0) {
            fprintf(stderr, "udp_device: clock_nanosleep failed: %s\n", strerror(slept));
            close(fd);
            return 1;
        }
        ++tick;
        const double device_time_s = (double)tick * PERIOD_S;

        /* 1. Every datagram waiting. The buffer is larger than a command so that an oversized
         * datagram is seen as one (a longer one is truncated to the buffer, still oversized). */
        for (;;) {
            unsigned char datagram[2 * AW_COMMAND_PACKET_SIZE];
            struct sockaddr_in from;
            socklen_t from_size = sizeof from;
            const ssize_t n = recvfrom(fd, datagram, sizeof datagram, 0,
                                       (struct sockaddr *)&from, &from_size);
            if (n < 0) break; /* EAGAIN: none left (or an error: try again next period) */
            ++count.received;
            command c;
            switch (decode_command(datagram, (size_t)n, &c)) {
            case SHORT: ++count.dropped_short; continue;
            case OVERSIZED: ++count.dropped_oversized; continue;
            case OTHER_VERSION: ++count.dropped_version; continue;
            case CORRUPT: ++count.dropped_corrupt; continue;
            case VALID: break;
            }
            const int same_peer = have_peer && from.sin_addr.s_addr == peer.sin_addr.s_addr &&
                                  from.sin_port == peer.sin_port;
            /* Stale: an armed command from the current commander that is not newer than the
             * last one. A hello (boot_id 0) or a new sender starts a new sequence. */
            if (same_peer && c.boot_id != 0 && c.sequence <= last.sequence) {
                ++count.dropped_stale;
                continue;
            }
            ++count.accepted;
            if (c.mode == AW_COMMAND_TORQUE && c.boot_id != boot_id) ++count.unarmed;
            last = c;
            last_valid_tick = tick;
            peer = from;
            have_peer = 1;
        }

        /* 2. The torque: the last valid command if it is armed to this boot, fresh, and the
         * emergency stop is not pressed; else zero. */
        if (estop_after_s >= 0.0 && device_time_s >= estop_after_s) estop = 1; /* latched */
        const int torque_off = have_peer && tick - last_valid_tick > WATCHDOG_PERIODS;
        const int enabled = have_peer && !torque_off && !estop &&
                            last.mode == AW_COMMAND_TORQUE && last.boot_id == boot_id;
        double tau = 0.0;
        if (enabled && last.joints >= 1) tau = fmax(-TAU_LIMIT_NM, fmin(TAU_LIMIT_NM, last.tau[0]));
        show_cue(have_peer && !torque_off ? last.cue : AW_CUE_NONE);

        /* 3. The plant (a lab's device: write tau to the drive, read the encoder and the
         * force sensor). */
        step_pendulum(&q, &dq, tau);

        /* 4. The state, to the last valid commander. */
        if (!have_peer) continue;
        const uint32_t status = (enabled ? AW_STATUS_ENABLED : 0u) |
                                (estop ? AW_STATUS_ESTOP : 0u) |
                                (torque_off ? AW_STATUS_TORQUE_OFF : 0u);
        unsigned char packet[AW_STATE_PACKET_SIZE];
        ++sequence; /* the first state is 1 */
        encode_state(packet, boot_id, status, sequence, device_time_s, last.sequence, q, dq, 0.0,
                     tau);
        if (sendto(fd, packet, sizeof packet, 0, (struct sockaddr *)&peer, sizeof peer) ==
            (ssize_t)sizeof packet)
            ++count.sent;
        else
            ++count.send_errors;
    }

    fprintf(stderr,
            "received=%llu accepted=%llu unarmed=%llu dropped_short=%llu dropped_oversized=%llu "
            "dropped_version=%llu dropped_corrupt=%llu dropped_stale=%llu sent=%llu "
            "send_errors=%llu\n",
            (unsigned long long)count.received, (unsigned long long)count.accepted,
            (unsigned long long)count.unarmed, (unsigned long long)count.dropped_short,
            (unsigned long long)count.dropped_oversized,
            (unsigned long long)count.dropped_version, (unsigned long long)count.dropped_corrupt,
            (unsigned long long)count.dropped_stale, (unsigned long long)count.sent,
            (unsigned long long)count.send_errors);
    close(fd);
    return 0;
}
