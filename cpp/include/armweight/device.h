/* armweight: the device side of a session, in C: the UDP device protocol's packets and the
 * driver interface through which the session host talks to any device.
 *
 * The host (armweight session run; cpp/include/armweight/host.hpp) reads the device's state,
 * runs a controller and writes a torque command, once per period, through an aw_driver: a
 * struct of function pointers. armweight ships one driver, the UDP device protocol below
 * (udp://HOST:PORT); a lab loads its own (EtherCAT, CAN, a vendor SDK) as a shared library by
 * path: the library exports
 *
 *     int aw_driver_entry(aw_driver *driver);
 *
 * which fills the struct (struct_size first, as every public struct of armweight) and returns
 * AW_DRIVER_OK. docs/session.md walks through writing one.
 *
 * The UDP device protocol (docs/device-protocol.md): two fixed-size little-endian datagrams.
 * The device sends an aw_state_packet every period to the address of the last valid command it
 * received (before the first command it sends nothing); the host sends an aw_command_packet in
 * answer. Each starts with a magic number, the protocol version, its kind and its size, and
 * ends with a CRC-32 (IEEE 802.3, the polynomial of zlib's crc32) of every byte before it,
 * then a reserved word that must be 0. The magic tells a state from a command.
 * A receiver drops, and counts, any datagram that is short, oversized, of another version or
 * kind, or whose CRC does not match, and never acts on it. The host says hello (IDLE commands
 * with boot_id 0) at every session start; a device starts counting a session's command
 * sequence anew on a hello. Sequences start at 1.
 *
 * Arming: the state carries the device's boot_id, a random non-zero number drawn when the
 * device starts. A command applies torque only if its boot_id is the device's own: a device
 * that restarts draws a new one, ignores the host's commands until the host re-arms, and the
 * host (seeing the boot_id change) ends the session instead of going on.
 *
 * Units: SI and radians; times in seconds. Sizes are fixed (AW_DEVICE_MAX_*): unused joints
 * and force channels are sent as 0.
 */
#ifndef ARMWEIGHT_DEVICE_H
#define ARMWEIGHT_DEVICE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* --- The UDP device protocol ------------------------------------------------------------- */

#define AW_DEVICE_PROTOCOL_VERSION 1
#define AW_DEVICE_MAX_JOINTS 8
#define AW_DEVICE_MAX_FORCES 12
#define AW_STATE_MAGIC 0x54535741u   /* "AWST" as little-endian bytes */
#define AW_COMMAND_MAGIC 0x4d435741u /* "AWCM" */
#define AW_STATE_PACKET_SIZE 344
#define AW_COMMAND_PACKET_SIZE 120

/* The state's status bits. */
enum {
    AW_STATUS_ENABLED = 1u << 0, /* the drives are powered and apply the commanded torque */
    AW_STATUS_ESTOP = 1u << 1,   /* the emergency stop is pressed: the host stops at once */
    AW_STATUS_FAULT = 1u << 2,   /* the device reports a fault of its own */
    AW_STATUS_TORQUE_OFF = 1u << 3 /* the device's watchdog zeroed the torque (no command) */
};

/* A drive's own watchdog: no valid command for this long zeroes the torque [s]. */
#define AW_DEVICE_WATCHDOG_S 0.020

/* The command's mode. */
enum {
    AW_COMMAND_IDLE = 0,  /* no torque: the drives are off or at zero */
    AW_COMMAND_TORQUE = 1 /* apply tau */
};

/* The command's cue: what the device shows or says to its user. */
enum {
    AW_CUE_NONE = 0,
    AW_CUE_RELAX = 1,    /* "relax your arm": the robot holds it (V's and J's calibrations) */
    AW_CUE_HOLD = 2,     /* "hold your arm where it is" (J's holds) */
    AW_CUE_TARGET = 16   /* AW_CUE_TARGET + k: target LED k is lit (V: 0 T_bot, 1 T_mid, 2 T_up) */
};

/* Device -> host, AW_STATE_PACKET_SIZE bytes, little-endian, no padding (offsets in
 * docs/device-protocol.md). */
typedef struct aw_state_packet {
    uint32_t magic;          /*   0: AW_STATE_MAGIC */
    uint16_t version;        /*   4: AW_DEVICE_PROTOCOL_VERSION */
    uint16_t size;           /*   6: AW_STATE_PACKET_SIZE */
    uint32_t boot_id;        /*   8: drawn at the device's start, never 0 */
    uint32_t status;         /*  12: AW_STATUS_* bits */
    uint64_t sequence;       /*  16: +1 per state sent since the device started */
    double device_time_s;    /*  24: the device's clock [s] */
    uint64_t command_sequence; /* 32: the last valid command's sequence the device applies */
    uint16_t joints;         /*  40: joints used, <= AW_DEVICE_MAX_JOINTS */
    uint16_t forces;         /*  42: force channels used, <= AW_DEVICE_MAX_FORCES */
    uint32_t reserved;       /*  44: 0 */
    double q[AW_DEVICE_MAX_JOINTS];      /*  48: joint angles [rad] */
    double dq[AW_DEVICE_MAX_JOINTS];     /* 112: joint rates [rad/s] */
    double force[AW_DEVICE_MAX_FORCES];  /* 176: force channels [N] or cuff wrenches [N, N m] */
    double tau[AW_DEVICE_MAX_JOINTS];    /* 272: the motor torques applied now [N m] */
    uint32_t crc32;          /* 336: CRC-32 of bytes [0, 336) */
    uint32_t reserved2;      /* 340: 0 */
} aw_state_packet;

/* Host -> device, AW_COMMAND_PACKET_SIZE bytes. */
typedef struct aw_command_packet {
    uint32_t magic;          /*   0: AW_COMMAND_MAGIC */
    uint16_t version;        /*   4 */
    uint16_t size;           /*   6: AW_COMMAND_PACKET_SIZE */
    uint32_t boot_id;        /*   8: the device boot_id the host armed to (0: not armed) */
    uint16_t mode;           /*  12: AW_COMMAND_* */
    uint16_t joints;         /*  14: joints commanded */
    uint64_t sequence;       /*  16: +1 per command sent in this session */
    uint64_t state_sequence; /*  24: the state this command answers */
    double host_time_s;      /*  32: the host's clock [s] since the session started */
    int32_t cue;             /*  40: AW_CUE_* */
    uint32_t reserved;       /*  44: 0 */
    double tau[AW_DEVICE_MAX_JOINTS]; /* 48: motor torques [N m] */
    uint32_t crc32;          /* 112: CRC-32 of bytes [0, 112) */
    uint32_t reserved2;      /* 116: 0 */
} aw_command_packet;

/* --- The driver interface --------------------------------------------------------------- */

/* What the driver returns. */
enum {
    AW_DRIVER_OK = 0,      /* a fresh state (read_state), the command is sent (write_command) */
    AW_DRIVER_NO_DATA = 1, /* read_state: no new state before the timeout */
    AW_DRIVER_ERROR = -1   /* the device is gone or the call failed: the host stops */
};

/* Who paces the loop (aw_driver.clock). */
enum {
    AW_CLOCK_HOST = 0,  /* the host sleeps to its own deadlines, then polls read_state */
    AW_CLOCK_DEVICE = 1 /* the host waits in read_state for each of the device's states, with a
                           deadline (EtherCAT's distributed clock, a Simulink Real-Time target) */
};

/* One state of the device, as a driver hands it to the host. */
typedef struct aw_device_state {
    uint32_t boot_id;
    uint32_t status;          /* AW_STATUS_* */
    uint64_t sequence;        /* increasing from 1; the host counts gaps as lost states */
    double device_time_s;
    uint64_t command_sequence; /* the last valid command's sequence the device applies */
    int joints, forces;
    double q[AW_DEVICE_MAX_JOINTS];
    double dq[AW_DEVICE_MAX_JOINTS];
    double force[AW_DEVICE_MAX_FORCES];
    double tau[AW_DEVICE_MAX_JOINTS];  /* applied motor torques [N m] */
} aw_device_state;

/* One command, as the host hands it to a driver. */
typedef struct aw_device_command {
    uint32_t boot_id;         /* the device's boot_id the host is armed to (0: not yet) */
    int mode;                 /* AW_COMMAND_* */
    int cue;                  /* AW_CUE_* */
    int joints;
    uint64_t sequence;
    uint64_t state_sequence;
    double host_time_s;
    double tau[AW_DEVICE_MAX_JOINTS];
} aw_device_command;

/* What a driver has counted since it opened (any field it does not count stays 0). */
typedef struct aw_driver_counters {
    uint64_t received;        /* datagrams or frames received */
    uint64_t accepted;        /* fresh, valid states handed to the host */
    uint64_t sent;            /* commands sent */
    uint64_t dropped_short;   /* shorter than a state */
    uint64_t dropped_oversized;
    uint64_t dropped_version; /* another magic, kind or protocol version */
    uint64_t dropped_corrupt; /* CRC mismatch, or values out of their type's range */
    uint64_t dropped_stale;   /* a sequence not newer than the last accepted one */
    uint64_t send_errors;
    uint64_t dropped_foreign; /* from another address than the device's */
    uint64_t superseded;      /* valid, fresh states that a newer one arrived with in the same
                                 read (the host was late): skipped, not lost */
} aw_driver_counters;

typedef struct aw_driver {
    uint32_t struct_size;     /* sizeof(aw_driver) of the driver's header */
    int clock;                /* AW_CLOCK_* */
    const char *name;         /* e.g. "udp" (static storage) */
    /* Open the device at `uri`; on failure return NULL with one line in `error`. Not on the
     * real-time path. */
    void *(*open)(const char *uri, char *error, size_t error_size);
    /* The newest state not yet read, waiting at most timeout_ns (0: do not wait). Real time:
     * no allocation, lock or blocking beyond the timeout. */
    int (*read_state)(void *device, aw_device_state *state, int64_t timeout_ns);
    /* Send one command. Real time. */
    int (*write_command)(void *device, const aw_device_command *command);
    /* Optional (may be NULL): the driver's counters. */
    void (*counters)(void *device, aw_driver_counters *out);
    /* Close; the device is gone afterwards. Not on the real-time path. */
    void (*close)(void *device);
} aw_driver;

/* The entry point a driver library exports (dlsym name "aw_driver_entry"). */
typedef int (*aw_driver_entry_fn)(aw_driver *driver);

#ifdef __cplusplus
}
#endif

#endif /* ARMWEIGHT_DEVICE_H */
