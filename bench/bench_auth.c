/* Cost of authenticated buses (common/hil_auth.h, docs/OPERATIONS.md
 * "Authenticated buses"): hil_auth_seal() and hil_auth_verify() per message
 * of each of the project's types the real-time capture set sends, at its
 * encoded size, against the cost of encoding it (what every publish pays
 * already), and the whole set's MAC CPU per second at the rates of
 * docs/ARCHITECTURE.md's channel table (each message sealed once by its
 * publisher and verified by each of its typed receivers; the recorder
 * records as is).
 *
 * Prints "name value" lines:
 *   auth_<type>_bytes          encoded size
 *   auth_<type>_seal_us, auth_<type>_verify_us   per message (median of 5 rounds)
 *   auth_<type>_encode_us      lcm-gen's encode of the same message
 *   auth_<type>_publish_us     lcm_publish of it (udpm, loopback, ttl=0): what
 *                              every message costs its publisher already
 *   auth_<type>_seal_vs_publish  seal / publish
 *   auth_set_cpu_us_per_s      the capture set's MAC work per second of run
 *   auth_set_cpu_share         the same as a share of one CPU
 *   auth_unkeyed_vs_keyed      crypto_auth from the key each time / the keyed
 *                              state copied (why hil_auth keys once: > 1)
 * Run from anywhere (no files; the publish on a loopback URL of its own,
 * $HIL_BENCH_LCM_URL overrides it). */
#include <glib.h>
#include <sodium.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/hil_auth.h"
#include "common/hil_node.h"
#include "hil/hil_camera_pose_t.h"
#include "hil/hil_controller_status_t.h"
#include "hil/hil_gyro_t.h"
#include "hil/hil_joint_cmd_t.h"
#include "hil/hil_joint_state_t.h"
#include "hil/hil_joint_torque_t.h"
#include "hil/hil_plant_truth_t.h"
#include "hil/hil_rig_state_t.h"
#include "hil/hil_robot_cmd_t.h"
#include "hil/hil_robot_state_t.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

enum { ROUNDS = 5, REPS = 20000 };

typedef enum { OP_SEAL, OP_VERIFY, OP_ENCODE, OP_UNKEYED, OP_PUBLISH } op_t;

static lcm_t *g_lcm; /* OP_PUBLISH: a loopback bus of its own, nobody listening */

/* Median over ROUNDS of the us per operation. */
static double time_op(op_t op, const hil_auth_key_t *key, const uint8_t kb[32], const char *channel,
                      const hil_msg_type_t *t, const void *msg, uint8_t *buf, int n)
{
    /* a UDP send is a system call: fewer of them */
    const int reps = op == OP_PUBLISH ? REPS / 10 : REPS;
    double r[ROUNDS];
    volatile int sink = 0;
    uint8_t mac[crypto_auth_BYTES];
    for (int k = 0; k < ROUNDS; k++) {
        double t0 = now_s();
        for (int i = 0; i < reps; i++) {
            switch (op) {
            case OP_SEAL: sink += hil_auth_seal(key, channel, buf, (size_t)n); break;
            case OP_VERIFY: sink += hil_auth_verify(key, channel, buf, (size_t)n); break;
            case OP_ENCODE: sink += t->encode(buf, 0, n, msg); break;
            case OP_UNKEYED: sink += crypto_auth(mac, buf, (unsigned long long)n, kb); break;
            case OP_PUBLISH: sink += lcm_publish(g_lcm, channel, buf, (unsigned)n); break;
            }
        }
        r[k] = (now_s() - t0) / reps * 1e6;
    }
    (void)sink;
    qsort(r, ROUNDS, sizeof r[0], cmp_d);
    return r[ROUNDS / 2];
}

typedef struct chan {
    const char *channel;
    const hil_msg_type_t *type;
    const void *msg;
    double rate_hz; /* docs/ARCHITECTURE.md's channel table, real time */
    int receivers;  /* typed subscribers (the recorder excluded) */
} chan_t;

int main(void)
{
    uint8_t kb[32];
    for (int i = 0; i < 32; i++)
        kb[i] = (uint8_t)(i * 73 + 5);
    hil_auth_key_t *key = hil_auth_key_from_bytes(kb);
    if (!key) {
        fprintf(stderr, "bench_auth: libsodium cannot start\n");
        return 1;
    }
    const char *url = getenv("HIL_BENCH_LCM_URL");
    g_lcm = lcm_create(url && *url ? url : "udpm://239.255.76.70:7672?ttl=0");
    if (!g_lcm) {
        fprintf(stderr, "bench_auth: cannot create LCM\n");
        return 1;
    }
    hil_joint_cmd_t cmd = {0};
    hil_joint_torque_t tq = {0};
    hil_joint_state_t js = {0};
    hil_plant_truth_t pt = {0};
    hil_gyro_t gy = {0};
    hil_robot_cmd_t rc = {0};
    hil_robot_state_t rs = {0};
    hil_rig_state_t rg = {0};
    hil_controller_status_t cs = {0};
    hil_camera_pose_t cp = {0};
    int32_t tags[4] = {0, 1, 2, 3}; /* a bundle of four tags in view */
    cp.n_tags = 4;
    cp.tag_ids = tags;
    /* the real-time capture set (config/sets/capture.ini): who reads what */
    const chan_t chans[] = {
        {"JOINT_CMD", HIL_MSG(hil_joint_cmd_t), &cmd, 4, 1},
        {"JOINT_TORQUE", HIL_MSG(hil_joint_torque_t), &tq, 40, 1},
        {"JOINT_STATE", HIL_MSG(hil_joint_state_t), &js, 40, 1},
        {"PLANT_TRUTH", HIL_MSG(hil_plant_truth_t), &pt, 100, 3},
        {"GYRO", HIL_MSG(hil_gyro_t), &gy, 100, 1},
        {"ROBOT_A_CMD", HIL_MSG(hil_robot_cmd_t), &rc, 250, 1},
        {"ROBOT_B_CMD", HIL_MSG(hil_robot_cmd_t), &rc, 250, 1},
        {"ROBOT_A_STATE", HIL_MSG(hil_robot_state_t), &rs, 250, 1},
        {"ROBOT_B_STATE", HIL_MSG(hil_robot_state_t), &rs, 250, 1},
        {"RIG_STATE", HIL_MSG(hil_rig_state_t), &rg, 250, 1},
        {"CAMERA_POSE", HIL_MSG(hil_camera_pose_t), &cp, 4, 1},
        {"CONTROLLER_STATUS", HIL_MSG(hil_controller_status_t), &cs, 4, 1},
    };
    double set_us = 0.0;
    uint8_t *buf = g_malloc(65536);
    for (size_t c = 0; c < G_N_ELEMENTS(chans); c++) {
        const chan_t *ch = &chans[c];
        int n = ch->type->encoded_size(ch->msg);
        if (n < HIL_AUTH_HEADER_BYTES || n > 65536 || ch->type->encode(buf, 0, n, ch->msg) != n) {
            fprintf(stderr, "bench_auth: %s: cannot encode (%d bytes)\n", ch->channel, n);
            return 1;
        }
        double seal = time_op(OP_SEAL, key, kb, ch->channel, ch->type, ch->msg, buf, n);
        hil_auth_seal(key, ch->channel, buf, (size_t)n);
        double verify = time_op(OP_VERIFY, key, kb, ch->channel, ch->type, ch->msg, buf, n);
        double enc = time_op(OP_ENCODE, key, kb, ch->channel, ch->type, ch->msg, buf, n);
        double pub = time_op(OP_PUBLISH, key, kb, ch->channel, ch->type, ch->msg, buf, n);
        set_us += ch->rate_hz * (seal + ch->receivers * verify);
        /* one line set per type (the robot channels share theirs) */
        if (c > 0 && chans[c - 1].type == ch->type)
            continue;
        char *lc = g_ascii_strdown(ch->channel, -1);
        printf("auth_%s_bytes %d\n", lc, n);
        printf("auth_%s_seal_us %.3f\n", lc, seal);
        printf("auth_%s_verify_us %.3f\n", lc, verify);
        printf("auth_%s_encode_us %.3f\n", lc, enc);
        printf("auth_%s_publish_us %.3f\n", lc, pub);
        printf("auth_%s_seal_vs_publish %.3f\n", lc, seal / pub);
        g_free(lc);
        if (strcmp(ch->channel, "PLANT_TRUTH") == 0) {
            double unkeyed = time_op(OP_UNKEYED, key, kb, ch->channel, ch->type, ch->msg, buf, n);
            printf("auth_unkeyed_vs_keyed %.2f\n", unkeyed / seal);
        }
    }
    printf("auth_set_cpu_us_per_s %.1f\n", set_us);
    printf("auth_set_cpu_share %.5f\n", set_us * 1e-6);
    g_free(buf);
    lcm_destroy(g_lcm);
    hil_auth_key_destroy(key);
    return 0;
}
