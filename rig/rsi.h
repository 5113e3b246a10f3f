/* KUKA RSI (Robot Sensor Interface) over UDP for the rig (docs/RIG.md,
 * "RSI"): hil-rig as the robots' sensor, and the robot side that
 * hil-rsi-robot emulates. Protocol facts: ../shared/reference/kuka-rsi.md.
 *
 * Pieces, each usable alone (and the file that holds it):
 *  - the packets: the robot's <Rob> and the sensor's <Sen>, parsed with
 *    libexpat and written with GLib's markup escaping, and the axis
 *    conversion between the model's joints and KUKA's A1..A6 (rsi_xml.c);
 *  - the configuration, config/rig/rsi.ini (rsi.c);
 *  - the lab's rules on each robot's link, a pure state machine: start
 *    pose, envelope, late answers, lost robot, HOLDON (rsi.c);
 *  - the sensor's UDP server: one thread answering both robots within the
 *    cycle from the last correction the rig gave it (rsi_server.c);
 *  - the robot emulator's core, one robot's controller side (rsi_robot.c)
 *    and its process (rsi_robot_run.c, rig/main_rsi_robot.c).
 * Angles on the wire are degrees in KUKA's axes; everything else SI. */
#pragma once

#include <glib.h>
#include <stddef.h>
#include <stdint.h>

#include "rig/rig.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- packets (rsi_xml.c) ------------------------------------------------------ */

#define RIG_RSI_PACKET_MAX 2048 /* bytes: one datagram, either way */
#define RIG_RSI_TYPE_MAX 32     /* <Sen Type="..."> and <Rob TYPE="..."> */

/* Which elements a packet held (rig_rsi_rob_t.have, rig_rsi_sen_t.have). */
#define RIG_RSI_HAVE_RIST 0x1u
#define RIG_RSI_HAVE_AIPOS 0x2u
#define RIG_RSI_HAVE_DELAY 0x4u
#define RIG_RSI_HAVE_IPOC 0x8u
#define RIG_RSI_HAVE_AK 0x10u    /* all six AK attributes */
#define RIG_RSI_HAVE_RKORR 0x20u /* all six RKorr attributes */

/* Robot to sensor, every cycle. */
typedef struct rig_rsi_rob {
    char type[RIG_RSI_TYPE_MAX]; /* <Rob TYPE> */
    double rist[6];              /* mm, deg: X Y Z A B C of the flange in the robot's base */
    double aipos[6];             /* deg, A1..A6 */
    long delay;                  /* late packets the robot counted so far */
    uint64_t ipoc;               /* the cycle's timestamp (ms counter) */
    unsigned have;               /* RIG_RSI_HAVE_* */
} rig_rsi_rob_t;

/* Sensor to robot, within the cycle: axis corrections (AK) or Cartesian
 * ones (RKorr), as the robot's <RECEIVE> names. ak_mask (rkorr_mask): bit i
 * set when the i-th attribute was given (HOLDON: a robot keeps the last
 * value of the others). */
typedef struct rig_rsi_sen {
    char type[RIG_RSI_TYPE_MAX]; /* <Sen Type>, the robot's SENTYPE */
    double ak[6];                /* deg, axis corrections from the start pose */
    unsigned ak_mask;
    double rkorr[6]; /* mm, deg: X Y Z A B C, the flange's correction from the start pose (rig_rsi_correction) */
    unsigned rkorr_mask;
    uint64_t ipoc; /* the robot's, echoed */
    unsigned have;
} rig_rsi_sen_t;

/* Parse one datagram with expat. 0, or -1 with why (one line) filled: not
 * XML, not the expected root, a number that is not one, a missing IPOC. */
int rig_rsi_parse_rob(const char *buf, size_t len, rig_rsi_rob_t *out, char *why, size_t why_len);
int rig_rsi_parse_sen(const char *buf, size_t len, rig_rsi_sen_t *out, char *why, size_t why_len);
/* Write one datagram (the elements of have; numbers with %.6f, the type
 * escaped): its length, or -1 when it does not fit in cap. */
int rig_rsi_write_rob(const rig_rsi_rob_t *p, char *buf, size_t cap);
int rig_rsi_write_sen(const rig_rsi_sen_t *p, char *buf, size_t cap);

/* Model joints (rad, rig/rig.h's convention) to KUKA's axes (deg) and back
 * (config/rig/kr16.ini: q1 = -A1, q2 = A2 + 90 deg, q3 = A3, q4 = -A4,
 * q5 = A5, q6 = -A6). */
void rig_rsi_q_to_axes(const double q[RIG_NJ], double a_deg[RIG_NJ]);
void rig_rsi_axes_to_q(const double a_deg[RIG_NJ], double q[RIG_NJ]);
/* KUKA's A, B, C (deg: R = Rz(A) Ry(B) Rx(C)) and mm of a flange pose, and back. */
void rig_rsi_xform_to_xyzabc(hil_xform_t T, double xyzabc[6]);
hil_xform_t rig_rsi_xyzabc_to_xform(const double xyzabc[6]);

/* ---- configuration (rsi.c; config/rig/rsi.ini) ------------------------------------ */

typedef struct rig_rsi_robot_config {
    int port;            /* the sensor's UDP port for this robot (0: any free one, tests) */
    char host[64];       /* the robot controller's address: packets from elsewhere are refused */
    int robot_port;      /* its source port, 0: any (the first packet's is then the robot's) */
    double start_deg[6]; /* the emulator's start pose (hil-rsi-robot), KUKA axes */
    int have_start;      /* start_deg given */
} rig_rsi_robot_config_t;

typedef struct rig_rsi_config {
    char bind[64];                  /* the sensor's address (127.0.0.1) */
    char sentype[RIG_RSI_TYPE_MAX]; /* <SENTYPE> of the robot's config */
    double cycle;                   /* s: 0.004 (IPO_FAST) or 0.012 */
    int late_limit;                 /* consecutive late answers a robot tolerates */
    int lost_cycles;                /* cycles without a packet: the robot is lost */
    double connect_timeout;         /* s from the start: tracking without a packet from a robot that never spoke */
    double start_tol_deg;           /* largest axis difference to the start pose at the start */
    int holdon;                     /* HOLDON="1": an AK attribute not sent keeps its last value */
    unsigned send;                  /* RIG_RSI_HAVE_* the robot sends (its <SEND><ELEMENTS>) */
    unsigned receive;               /* RIG_RSI_HAVE_AK or RIG_RSI_HAVE_RKORR: what it takes (<RECEIVE>) */
    int rt_priority;                /* SCHED_FIFO priority of the answering thread and the emulator, 0: normal */
    double ak_max_deg[6];           /* the robot's limit on the total correction, per axis */
    double ak_step_max_deg[6];      /* per cycle: the axis speed limit x cycle (kr16.ini qd_max) */
    rig_rsi_robot_config_t robot[2];
} rig_rsi_config_t;

/* Load path; robot (kr16.ini, loaded) gives the per-cycle step limit
 * qd_max x cycle. 0, or -1 with *err "FILE:LINE: [group] key: ...". */
int rig_rsi_config_load(const char *path, const rig_robot_t *robot, rig_rsi_config_t *cfg, GError **err);

/* ---- the lab's rules on one robot's link (rsi.c) ------------------------------------ */

/* What the sensor saw of one robot (rig_rsi_server_poll()). */
typedef struct rig_rsi_status {
    int connected;         /* a packet came */
    rig_rsi_rob_t last;    /* the last accepted packet */
    double first_aipos[6]; /* the first's axes: the start pose the corrections count from */
    double aipos_prev[6];  /* the one before (rate), deg */
    uint64_t ipoc_prev;
    int64_t last_rx_us; /* hil_mono_us() of the last packet */
    int64_t first_rx_us;
    int64_t packets, answers, late, bad, foreign;
    int late_run;          /* consecutive late answers */
    int64_t answer_us[3];  /* answer latency p50, p99, max (us) */
    char foreign_from[64]; /* the last refused sender */
} rig_rsi_status_t;

typedef enum rig_rsi_link_state {
    RIG_RSI_WAITING = 0, /* no packet yet, or the rig not tracking yet: AK 0 */
    RIG_RSI_MOVING = 1,  /* start pose checked: corrections follow the rig */
    RIG_RSI_HOLDING = 2, /* a rule tripped: the last correction is held */
    RIG_RSI_RECHECK = 3, /* after a reset: the start check again, against the robot's pose */
} rig_rsi_link_state_t;

typedef struct rig_rsi_link {
    rig_rsi_link_state_t state;
    double ref_deg[6]; /* the start pose: AIPos of the first packet */
    int have_ref;
    double ak[6]; /* the last correction given (held) */
    int64_t started_us;
    int64_t held_cycles;
} rig_rsi_link_t;

void rig_rsi_link_init(rig_rsi_link_t *l, int64_t now_us);
/* After the rig's reset: a held link checks the robot against the rig's
 * command again before it follows (the start reference is kept). */
void rig_rsi_link_reset(rig_rsi_link_t *l, int64_t now_us);
/* One rig cycle for robot r: q_cmd the rig's command (rad), tracking 1
 * once the rig is placed (tracking, aligning or braking), st what the
 * server saw.
 * Fills ak (deg) with the correction to serve and returns RIG_FAULT_NONE,
 * or RIG_FAULT_RSI with text filled: the robot is not at the rig's start
 * pose, lost (no packet within lost_cycles), past the late limit, never
 * connected within connect_timeout, or the command out of the envelope
 * (total or per-cycle). After a fault the link holds its last correction
 * (or follows a command still inside the envelope: the supervisor's
 * braking). */
int rig_rsi_link_step(rig_rsi_link_t *l, const rig_rsi_config_t *cfg, int r, const double q_cmd[RIG_NJ], int tracking,
                      const rig_rsi_status_t *st, int64_t now_us, double ak[RIG_NJ], char *text, size_t text_len);
/* What robot r is answered with for the axis correction ak (deg) of its
 * link: ak itself (receive = AK), or (receive = RKorr) the Cartesian
 * correction of the flange from the start pose (the link's reference) to
 * start + ak: X Y Z its displacement in the robot's base (mm), A B C those
 * of R(start + ak) R(start)^T (deg, Rz(A) Ry(B) Rx(C): a rotation in the
 * base about the flange's point). Zero before the link has its reference.
 * The robot side (rig_rsi_robot_answer) takes it back through the inverse
 * kinematics, nearest to its joints. */
void rig_rsi_correction(const rig_rsi_config_t *cfg, const rig_robot_t *robot, const rig_rsi_link_t *l,
                        const double ak[6], double corr[6]);
/* The robot's actual joints (rad) and their rate (rad/s, from the last two
 * packets' IPOC) of st: 0, or -1 without a packet. */
int rig_rsi_actual(const rig_rsi_status_t *st, double q[RIG_NJ], double qd[RIG_NJ]);

/* ---- the sensor's server (rsi_server.c) -------------------------------------------- */

typedef struct rig_rsi_server rig_rsi_server_t;

/* Bind both robots' ports and start the answering thread. NULL with *err
 * set. The caller must call rig_rsi_server_destroy(). */
rig_rsi_server_t *rig_rsi_server_create(const rig_rsi_config_t *cfg, GError **err);
void rig_rsi_server_destroy(rig_rsi_server_t *s);
/* Whether the answering thread got its rt_priority (1), or runs at
 * normal priority (0: none asked, or refused without CAP_SYS_NICE). */
int rig_rsi_server_realtime(rig_rsi_server_t *s);
/* SCHED_FIFO at prio for the calling thread: 0, or -1 (errno). */
int rig_rsi_set_realtime(int prio);
/* The port robot r's packets go to (the bound one when the config said 0). */
int rig_rsi_server_port(const rig_rsi_server_t *s, int r);
/* The correction to answer robot r's next packets with (held until the next
 * call): rig_rsi_correction()'s, AK or RKorr as the config's receive says. */
void rig_rsi_server_set(rig_rsi_server_t *s, int r, const double ak[RIG_NJ]);
/* A copy of what the server saw of robot r. */
void rig_rsi_server_poll(rig_rsi_server_t *s, int r, rig_rsi_status_t *st);

/* ---- the robot emulator (rsi_robot.c) ------------------------------------------------ */

/* Answer latency histogram: 10 us bins up to 100 ms. */
#define RIG_RSI_HIST_BINS 10000
#define RIG_RSI_HIST_US 10

typedef struct rig_rsi_robot {
    const rig_rsi_config_t *cfg;
    int r;
    rig_servo_t servo;   /* the KR16's joints: config/rig/rig.ini [servo], kr16.ini limits */
    double start_deg[6]; /* its start pose, A1..A6 */
    double ak[6];        /* the last correction taken (HOLDON), deg; with RKorr the axes it came to */
    double rkorr[6];     /* receive = RKorr: the last Cartesian correction taken (HOLDON) */
    uint64_t ipoc;       /* this cycle's */
    int answered;        /* this cycle's answer came in time */
    int late_run;        /* consecutive late cycles */
    int late_run_max;    /* the longest run of them so far (the lab's late_limit is against it) */
    int64_t cycles, late, wrong_ipoc, bad, envelope;
    int sensor_seen;  /* the first answer came: late answers count from then */
    int stopped;      /* 1: stopped as a robot does; why in stop_text */
    int stopped_late; /* the stop was the late limit: its last late_run cycles went unanswered */
    char stop_text[160];
    int64_t hist[RIG_RSI_HIST_BINS + 1];
    int64_t lat_n, lat_max_us;
} rig_rsi_robot_t;

/* At rest at start_deg (KUKA axes) with the servo model of servo and the
 * limits of robot (both must outlive e). */
void rig_rsi_robot_init(rig_rsi_robot_t *e, const rig_rsi_config_t *cfg, int r, const rig_servo_config_t *servo,
                        const rig_robot_t *robot, const double start_deg[6], uint64_t ipoc0);
/* This cycle's packet into buf: its length or -1. */
int rig_rsi_robot_packet(rig_rsi_robot_t *e, char *buf, size_t cap);
/* An answer that came latency_us after the packet: 1 taken (IPOC right, in
 * the cycle), 0 ignored (late, wrong IPOC, malformed: counted). */
int rig_rsi_robot_answer(rig_rsi_robot_t *e, const char *buf, size_t len, int64_t latency_us);
/* The end of the cycle: a cycle without a taken answer is late (from the
 * first answer on); past late_limit in a row the robot stops. The servo
 * moves to start + AK within the axis limits. Returns 1 while running. */
int rig_rsi_robot_cycle_end(rig_rsi_robot_t *e);
/* Answer latency percentile (0..1), us; -1 without answers. */
int64_t rig_rsi_robot_latency(const rig_rsi_robot_t *e, double frac);
/* Latency percentile of a histogram of RIG_RSI_HIST_BINS + 1 bins. */
int64_t rig_rsi_hist_percentile(const int64_t *hist, int64_t n, double frac);

/* ---- the emulator's process (rsi_robot_run.c) ------------------------------------------ */

typedef struct rig_rsi_robot_opts {
    gchar *rsi_path, *robot_path, *rig_path, *robot_name, *stats_path, *start;
    gchar *sensor; /* host:port override of the config's */
    gdouble seconds, wait;
    gint64 cycles;
} rig_rsi_robot_opts_t;
/* Run one emulated robot until SIGINT/SIGTERM, --seconds or --cycles, or
 * its stop. Exit status: 0 clean, 1 stopped (late limit, envelope) or a
 * socket error, 2 bad command line or config. */
int rig_rsi_robot_main(const rig_rsi_robot_opts_t *o, const char *prog);

#ifdef __cplusplus
}
#endif
