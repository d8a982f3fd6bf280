/* spherebot bus messages, format version 1 (see bus/README.md).
 * Little-endian, no implicit padding; checked against the Rust layout by
 * tests/tests/bus_layout.rs. iceoryx2 type names: "spherebot::Command",
 * "spherebot::State". */
#ifndef SPHEREBOT_BUS_H
#define SPHEREBOT_BUS_H

#include <stdint.h>

#define SPHEREBOT_COMMAND_MAGIC 0x4D434253u /* "SBCM" little-endian */
#define SPHEREBOT_STATE_MAGIC 0x54534253u   /* "SBST" little-endian */
#define SPHEREBOT_FORMAT_VERSION 1u
#define SPHEREBOT_N_INITIAL 12
#define SPHEREBOT_N_PARAMS 16
#define SPHEREBOT_N_OUTPUTS 27
#define SPHEREBOT_STATE_FLAG_PERIODIC 1u

/* Command.kind */
enum spherebot_kind { SPHEREBOT_STEP = 1, SPHEREBOT_RESET = 2, SPHEREBOT_SET_INPUTS = 3, SPHEREBOT_GET = 4 };

/* State.status */
enum spherebot_status {
    SPHEREBOT_OK = 0,
    SPHEREBOT_WARNING_CONTACT = 1,
    SPHEREBOT_MALFORMED = 10,
    SPHEREBOT_BAD_VERSION = 11,
    SPHEREBOT_NON_FINITE = 12,
    SPHEREBOT_INVALID_DT = 13,
    SPHEREBOT_SINGULARITY = 14,
    SPHEREBOT_TOLERANCE = 15,
    SPHEREBOT_TOO_MANY_STEPS = 16,
    SPHEREBOT_STALE_SEQ = 17,
    SPHEREBOT_SEQ_GAP = 18,
    SPHEREBOT_SESSION_MISMATCH = 19,
    SPHEREBOT_NEEDS_RESET = 20,
    SPHEREBOT_BAD_RESET = 21
};

/* Controller -> plant, 336 bytes, alignment 8. */
typedef struct spherebot_command {
    uint32_t magic;              /*   0 SPHEREBOT_COMMAND_MAGIC */
    uint16_t version;            /*   4 SPHEREBOT_FORMAT_VERSION */
    uint16_t kind;               /*   6 enum spherebot_kind */
    uint32_t flags;              /*   8 0 */
    uint32_t pad0;               /*  12 0 */
    uint64_t seq;                /*  16 */
    uint64_t session;            /*  24 plant session (0 = any, resets only) */
    uint64_t client;             /*  32 controller id, non-zero */
    double dt;                   /*  40 s */
    double tau_drive;            /*  48 N*m */
    double tau_steer;            /*  56 N*m */
    double initial[SPHEREBOT_N_INITIAL]; /*  64 x0..tilt_rate0 */
    double params[SPHEREBOT_N_PARAMS];   /* 160 R..friction_coefficient */
    int32_t solver_integrator;   /* 288 0 = dopri5, 1 = rk4 */
    uint32_t pad1;               /* 292 0 */
    double solver_rtol;          /* 296 */
    double solver_atol;          /* 304 */
    double solver_max_step;      /* 312 s */
    double solver_min_step;      /* 320 s */
    uint64_t solver_max_steps;   /* 328 */
} spherebot_command;

/* Plant -> controller, 288 bytes, alignment 8. */
typedef struct spherebot_state {
    uint32_t magic;              /*   0 SPHEREBOT_STATE_MAGIC */
    uint16_t version;            /*   4 */
    uint16_t status;             /*   6 enum spherebot_status */
    uint32_t detail;             /*   8 */
    uint32_t flags;              /*  12 bit 0: periodic (realtime) */
    uint64_t seq;                /*  16 seq answered */
    uint64_t session;            /*  24 plant session */
    uint64_t client;             /*  32 controller answered */
    double time;                 /*  40 s */
    uint64_t internal_steps;     /*  48 */
    uint64_t overruns;           /*  56 */
    double outputs[SPHEREBOT_N_OUTPUTS]; /*  64 MODEL.md public outputs, in order */
    double value;                /* 280 status value */
} spherebot_state;

#ifdef __cplusplus
static_assert(sizeof(spherebot_command) == 336, "spherebot_command layout");
static_assert(sizeof(spherebot_state) == 288, "spherebot_state layout");
#else
_Static_assert(sizeof(spherebot_command) == 336, "spherebot_command layout");
_Static_assert(sizeof(spherebot_state) == 288, "spherebot_state layout");
#endif

#endif /* SPHEREBOT_BUS_H */
