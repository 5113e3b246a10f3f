/* KUKA RSI (rig/rsi.h; docs/RIG.md "RSI"), all over 127.0.0.1 and quick:
 *  - packets: seeded random <Rob> and <Sen> written and parsed back through
 *    expat equal the originals to the printed precision; every strict
 *    prefix of a packet, a wrong root, a non-number, a DOCTYPE are refused;
 *  - the axis conversion and KUKA's A, B, C against independent rotations,
 *    and back;
 *  - the emulator counts late answers (none, a wrong IPOC, one past the
 *    cycle) and stops past the late limit, and stops on a correction past
 *    its envelope;
 *  - the whole chain: the rig on a scripted approach serving two emulated
 *    robots over UDP: each robot's joints are the emulated rig's, one cycle
 *    later (the same servo model, commands through the XML); a robot that
 *    falls silent, a command out of the envelope, a robot off its start
 *    pose put the rig in its safe state with the reason; a second sender
 *    is refused and counted, and the robot it imitated is not disturbed;
 *    the same chain with Cartesian corrections (receive = RKorr): the
 *    robots, through their inverse kinematics, follow the same joints;
 *  - the rules on made-up server states: late answers up to the limit
 *    tolerated, one more is safe; a robot that never speaks; a reset's
 *    re-check before a held link follows again. */
#include <arpa/inet.h>
#include <check.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "common/hil_time.h"
#include "rig/rsi.h"
#include "tests/testrand.h"

static double urand(double lo, double hi) { return lo + (rnd() + 1.0) * 0.5 * (hi - lo); }

START_TEST(test_packet_roundtrip)
{
    rng_seed(22);
    char buf[RIG_RSI_PACKET_MAX], why[160];
    for (int trial = 0; trial < 3000; trial++) {
        rig_rsi_rob_t a = {.have = RIG_RSI_HAVE_RIST | RIG_RSI_HAVE_AIPOS | RIG_RSI_HAVE_DELAY | RIG_RSI_HAVE_IPOC};
        g_strlcpy(a.type, trial % 7 == 0 ? "K<&\"'>" : "KUKA", sizeof a.type);
        for (int j = 0; j < 6; j++) {
            a.rist[j] = urand(-5000.0, 5000.0);
            a.aipos[j] = urand(-400.0, 400.0);
        }
        a.delay = (long)urand(0.0, 1e6);
        a.ipoc = (uint64_t)urand(0.0, 9e15);
        int n = rig_rsi_write_rob(&a, buf, sizeof buf);
        ck_assert_int_gt(n, 0);
        rig_rsi_rob_t b;
        ck_assert_msg(rig_rsi_parse_rob(buf, (size_t)n, &b, why, sizeof why) == 0, "%s: %s", why, buf);
        ck_assert_str_eq(a.type, b.type);
        ck_assert_uint_eq(a.have, b.have);
        ck_assert(a.ipoc == b.ipoc && a.delay == b.delay);
        for (int j = 0; j < 6; j++)
            ck_assert(fabs(a.rist[j] - b.rist[j]) <= 5.1e-7 && fabs(a.aipos[j] - b.aipos[j]) <= 5.1e-7);
        /* any strict prefix is no packet (expat sees the document unfinished) */
        size_t cut = (size_t)urand(0.0, (double)n - 0.5);
        ck_assert_int_ne(rig_rsi_parse_rob(buf, cut, &b, why, sizeof why), 0);

        rig_rsi_sen_t s = {.ak_mask = (unsigned)urand(1.0, 63.99), .ipoc = a.ipoc};
        if (trial % 2) { /* RKorr instead */
            s.rkorr_mask = s.ak_mask;
            s.ak_mask = 0;
        }
        g_strlcpy(s.type, "ImFree", sizeof s.type);
        for (int j = 0; j < 6; j++) {
            s.ak[j] = urand(-90.0, 90.0);
            s.rkorr[j] = urand(-900.0, 900.0);
        }
        n = rig_rsi_write_sen(&s, buf, sizeof buf);
        rig_rsi_sen_t t;
        ck_assert_msg(rig_rsi_parse_sen(buf, (size_t)n, &t, why, sizeof why) == 0, "%s", why);
        ck_assert_uint_eq(s.ak_mask, t.ak_mask);
        ck_assert_uint_eq(s.rkorr_mask, t.rkorr_mask);
        ck_assert(t.ipoc == s.ipoc && ((t.have & RIG_RSI_HAVE_AK) != 0) == (s.ak_mask == 0x3fu) &&
                  ((t.have & RIG_RSI_HAVE_RKORR) != 0) == (s.rkorr_mask == 0x3fu));
        for (int j = 0; j < 6; j++) {
            if (s.ak_mask & (1u << j))
                ck_assert(fabs(s.ak[j] - t.ak[j]) <= 5.1e-7);
            if (s.rkorr_mask & (1u << j))
                ck_assert(fabs(s.rkorr[j] - t.rkorr[j]) <= 5.1e-7);
        }
    }
    /* what is refused, and why it says */
    static const char *const bad[] = {
        "<Sen Type=\"x\"><IPOC>1</IPOC></Sen>", /* wrong root */
        "<Rob TYPE=\"KUKA\"><AIPos A1=\"1\" A2=\"2\" A3=\"x\" A4=\"4\" A5=\"5\" A6=\"6\"/><IPOC>1</IPOC></Rob>",
        "<Rob TYPE=\"KUKA\"><AIPos A1=\"1\" A2=\"2\"/><IPOC>1</IPOC></Rob>",           /* axes missing */
        "<Rob TYPE=\"KUKA\"><IPOC>-1</IPOC></Rob>",                                    /* not a count */
        "<Rob TYPE=\"KUKA\"></Rob>",                                                   /* no IPOC */
        "<!DOCTYPE Rob [<!ENTITY a \"aaaa\">]><Rob TYPE=\"&a;\"><IPOC>1</IPOC></Rob>", /* DTD */
        "<Rob TYPE=\"KUKA\"><IPOC>1</IPOC></Rob><Rob/>",                               /* two documents */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        rig_rsi_rob_t b;
        why[0] = '\0';
        ck_assert_msg(rig_rsi_parse_rob(bad[i], strlen(bad[i]), &b, why, sizeof why) != 0, "accepted %s", bad[i]);
        ck_assert(strlen(why) > 0);
    }
    printf("rsi packets: 3000 random <Rob> and <Sen> round trips through expat, %zu malformed refused\n",
           sizeof bad / sizeof bad[0]);
}
END_TEST

static hil_mat3_t rot(int axis, double a)
{
    double c = cos(a), s = sin(a);
    hil_mat3_t R = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
    int i = (axis + 1) % 3, k = (axis + 2) % 3;
    R.m[i][i] = c;
    R.m[i][k] = -s;
    R.m[k][i] = s;
    R.m[k][k] = c;
    return R;
}

START_TEST(test_axes_and_abc)
{
    rng_seed(5);
    for (int trial = 0; trial < 2000; trial++) {
        double q[RIG_NJ], a[RIG_NJ], q2[RIG_NJ];
        for (int j = 0; j < RIG_NJ; j++)
            q[j] = urand(-6.0, 6.0);
        rig_rsi_q_to_axes(q, a);
        /* kr16.ini: q1 = -A1, q2 = A2 + 90 deg, q3 = A3, q4 = -A4, q5 = A5, q6 = -A6 */
        const double d = M_PI / 180.0;
        ck_assert(fabs(q[0] + a[0] * d) < 1e-12 && fabs(q[1] - (a[1] + 90.0) * d) < 1e-12 &&
                  fabs(q[2] - a[2] * d) < 1e-12 && fabs(q[3] + a[3] * d) < 1e-12 && fabs(q[4] - a[4] * d) < 1e-12 &&
                  fabs(q[5] + a[5] * d) < 1e-12);
        rig_rsi_axes_to_q(a, q2);
        for (int j = 0; j < RIG_NJ; j++)
            ck_assert(fabs(q[j] - q2[j]) < 1e-12);
        double A = urand(-179.0, 179.0), B = urand(-89.0, 89.0), C = urand(-179.0, 179.0), v[6];
        hil_xform_t T = hil_xform(hil_m3_mul(rot(2, A * d), hil_m3_mul(rot(1, B * d), rot(0, C * d))),
                                  hil_v3(urand(-2, 2), urand(-2, 2), urand(-2, 2)));
        rig_rsi_xform_to_xyzabc(T, v);
        ck_assert(fabs(v[0] - T.p.x * 1e3) < 1e-9 && fabs(v[3] - A) < 1e-7 && fabs(v[4] - B) < 1e-7 &&
                  fabs(v[5] - C) < 1e-7);
        /* and back: the same pose */
        hil_xform_t T2 = rig_rsi_xyzabc_to_xform(v);
        ck_assert(hil_v3_norm(hil_v3_sub(T2.p, T.p)) < 1e-12);
        for (int i = 0; i < 3; i++)
            for (int k = 0; k < 3; k++)
                ck_assert(fabs(T2.R.m[i][k] - T.R.m[i][k]) < 1e-12);
    }
}
END_TEST

static void load_cfgs(rig_config_t *rc, rig_rsi_config_t *sc)
{
    GError *err = NULL;
    ck_assert_msg(rig_config_load("config/rig/rig.ini", "config/rig/kr16.ini", "config/frames.ini",
                                  "config/scenario/paper.ini", rc, &err) == 0,
                  "%s", err ? err->message : "");
    ck_assert_msg(rig_rsi_config_load("config/rig/rsi.ini", &rc->robot[0], sc, &err) == 0, "%s",
                  err ? err->message : "");
    sc->robot[0].port = sc->robot[1].port = 0; /* tests take free ports */
    sc->rt_priority = 0;
}

START_TEST(test_emulator_late_and_stop)
{
    rig_config_t rc;
    rig_rsi_config_t sc;
    load_cfgs(&rc, &sc);
    static rig_rsi_robot_t e;
    const double start[6] = {10, -90, 100, 0, 30, 0};
    char pkt[RIG_RSI_PACKET_MAX], ans[RIG_RSI_PACKET_MAX];
    rig_rsi_robot_init(&e, &sc, 0, &rc.servo, &rc.robot[0], start, 1000);
    /* no answer before the sensor's first: not late */
    for (int k = 0; k < 3 * sc.late_limit; k++) {
        rig_rsi_robot_packet(&e, pkt, sizeof pkt);
        ck_assert(rig_rsi_robot_cycle_end(&e));
    }
    ck_assert_int_eq(e.late, 0);
    rng_seed(9);
    int64_t late = 0;
    int run = 0, run_max = 0;
    for (int k = 0; k < 400 && !e.stopped; k++) {
        int n = rig_rsi_robot_packet(&e, pkt, sizeof pkt);
        rig_rsi_rob_t p;
        char why[160];
        ck_assert(rig_rsi_parse_rob(pkt, (size_t)n, &p, why, sizeof why) == 0);
        rig_rsi_sen_t s = {.ipoc = p.ipoc, .ak_mask = 0x3fu};
        g_strlcpy(s.type, sc.sentype, sizeof s.type);
        /* what this cycle's answer is: 0 right, 1 none, 2 wrong IPOC, 3 past the cycle */
        /* below the limit until cycle 300, then silence */
        int kind = k == 0 || (k < 300 && run >= sc.late_limit) ? 0 : k >= 300 ? 1 : (int)urand(0.0, 3.99);
        if (kind == 2)
            s.ipoc += 4;
        n = rig_rsi_write_sen(&s, ans, sizeof ans);
        if (kind != 1)
            rig_rsi_robot_answer(&e, ans, (size_t)n, kind == 3 ? llround(sc.cycle * 1e6) + 1 : 100);
        int on = rig_rsi_robot_cycle_end(&e);
        if (kind == 0) {
            run = 0;
        } else {
            late++;
            run_max = ++run > run_max ? run : run_max;
        }
        ck_assert_int_eq(e.late, late);
        ck_assert_int_eq(e.late_run_max, run_max); /* the longest run of late answers so far */
        ck_assert_int_eq(on, run <= sc.late_limit);
    }
    ck_assert(e.stopped && strstr(e.stop_text, "late"));
    ck_assert_int_eq(e.late_run, sc.late_limit + 1);
    ck_assert_int_eq(e.late_run_max, sc.late_limit + 1);
    /* a correction beyond the envelope stops the robot */
    rig_rsi_robot_init(&e, &sc, 1, &rc.servo, &rc.robot[1], start, 0);
    rig_rsi_robot_packet(&e, pkt, sizeof pkt);
    rig_rsi_sen_t s = {.ipoc = 0, .ak_mask = 0x3fu};
    g_strlcpy(s.type, sc.sentype, sizeof s.type);
    s.ak[2] = sc.ak_max_deg[2] + 0.01;
    int n = rig_rsi_write_sen(&s, ans, sizeof ans);
    ck_assert_int_eq(rig_rsi_robot_answer(&e, ans, (size_t)n, 50), 0);
    ck_assert(e.stopped && strstr(e.stop_text, "A3"));
    printf("rsi emulator: %lld late of 400 cycles counted, stop after %d in a row; envelope stop: %s\n",
           (long long)late, sc.late_limit + 1, e.stop_text);
}
END_TEST

/* ---- the chain over UDP --------------------------------------------------------- */

typedef struct chain {
    rig_config_t rc;
    rig_rsi_config_t sc;
    rig_t *rig, *ref; /* RSI, and the emulated rig on the same truth */
    rig_rsi_server_t *srv;
    rig_rsi_link_t link[2];
    rig_rsi_robot_t emu[2];
    int fd[2], alive[2];
    rig_script_t script;
    int64_t t;
    int fault;
    char text[256];
    double dq_max; /* largest |emulated robot - reference robot one cycle before|, rad */
    double ref_prev[2][RIG_NJ];
    double seen_max; /* largest |axes the rig read - reference robot two cycles before|, rad */
    double ref_prev2[2][RIG_NJ];
    int n_seen;
} chain_t;

static int connect_to(int port)
{
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    ck_assert(fd >= 0 && connect(fd, (struct sockaddr *)&a, sizeof a) == 0);
    return fd;
}

/* receive: RIG_RSI_HAVE_AK or RIG_RSI_HAVE_RKORR, the robots' <RECEIVE>. */
static void chain_init(chain_t *c, const double start_off_deg, unsigned receive)
{
    memset(c, 0, sizeof *c);
    load_cfgs(&c->rc, &c->sc);
    c->sc.receive = receive;
    c->rig = rig_create(&c->rc);
    c->ref = rig_create(&c->rc);
    GError *err = NULL;
    c->srv = rig_rsi_server_create(&c->sc, &err);
    ck_assert_msg(c->srv, "%s", err ? err->message : "");
    c->script = rig_script_default(&c->rc);
    /* the start pose: where the reference rig places the robots */
    rig_truth_t tr;
    rig_script_truth(&c->script, 0, &tr);
    rig_set_truth(c->ref, &tr);
    rig_set_truth(c->rig, &tr);
    rig_out_t o, o2;
    rig_step(c->ref, 0, &o);
    rig_step(c->rig, 0, &o2); /* both placed at t = 0; the robots are served from the next cycle */
    double q0[2][RIG_NJ];
    ck_assert(rig_start_pose(c->ref, q0));
    for (int r = 0; r < 2; r++) {
        double a[6];
        rig_rsi_q_to_axes(q0[r], a);
        a[1] += start_off_deg;
        rig_rsi_robot_init(&c->emu[r], &c->sc, r, &c->rc.servo, &c->rc.robot[r], a, 0);
        c->fd[r] = connect_to(rig_rsi_server_port(c->srv, r));
        c->alive[r] = 1;
        rig_rsi_link_init(&c->link[r], hil_mono_us());
        memcpy(c->ref_prev[r], o.q[r], sizeof o.q[r]);
        memcpy(c->ref_prev2[r], o.q[r], sizeof o.q[r]);
    }
    c->fault = RIG_FAULT_NONE;
}

static void chain_free(chain_t *c)
{
    for (int r = 0; r < 2; r++)
        close(c->fd[r]);
    rig_rsi_server_destroy(c->srv);
    rig_destroy(c->rig);
    rig_destroy(c->ref);
}

/* One cycle: each live robot sends, waits for its answer (up to 1 s: the
 * chain is timed by the test, not the wall clock), integrates; then the
 * rig's cycle on the axes the server saw, its corrections served. */
static rig_out_t chain_cycle(chain_t *c)
{
    char buf[RIG_RSI_PACKET_MAX + 1];
    for (int r = 0; r < 2; r++) {
        if (!c->alive[r])
            continue;
        int n = rig_rsi_robot_packet(&c->emu[r], buf, sizeof buf);
        ck_assert(send(c->fd[r], buf, (size_t)n, 0) == n);
        struct pollfd pf = {.fd = c->fd[r], .events = POLLIN};
        ck_assert_msg(poll(&pf, 1, 1000) == 1, "no answer within 1 s");
        ssize_t m = recv(c->fd[r], buf, sizeof buf - 1, 0);
        ck_assert(m > 0);
        ck_assert_int_eq(rig_rsi_robot_answer(&c->emu[r], buf, (size_t)m, 100), 1);
        ck_assert(rig_rsi_robot_cycle_end(&c->emu[r]));
    }
    c->t += 4000;
    if (c->t % 10000 < 4000) {
        rig_truth_t tr;
        rig_script_truth(&c->script, c->t / 10000 * 10000, &tr);
        rig_set_truth(c->rig, &tr);
        rig_set_truth(c->ref, &tr);
    }
    rig_rsi_status_t st[2];
    for (int r = 0; r < 2; r++) {
        double q[RIG_NJ], qd[RIG_NJ];
        /* the server answered before the robot read it: its state is there */
        rig_rsi_server_poll(c->srv, r, &st[r]);
        if (rig_rsi_actual(&st[r], q, qd) == 0) {
            rig_set_actual(c->rig, r, q, qd);
            /* what the rig reads at this cycle is the reference's robot two cycles before: the command of
             * cycle c - 2 reached the robot with its packet of cycle c - 1, which reports the axes it moved
             * to with its packet of cycle c (rig_app.c predicts over these two cycles) */
            if (c->fault == RIG_FAULT_NONE && c->alive[r]) {
                for (int j = 0; j < RIG_NJ; j++)
                    c->seen_max = fmax(c->seen_max, fabs(q[j] - c->ref_prev2[r][j]));
                c->n_seen++;
            }
        }
    }
    rig_out_t o, oref;
    rig_step(c->rig, c->t, &o);
    rig_step(c->ref, c->t, &oref);
    for (int r = 0; r < 2; r++) {
        double ak[RIG_NJ];
        char text[256];
        int f = rig_rsi_link_step(&c->link[r], &c->sc, r, o.q_cmd[r], o.state != RIG_SUP_IDLE, &st[r], hil_mono_us(),
                                  ak, text, sizeof text);
        double corr[RIG_NJ];
        rig_rsi_correction(&c->sc, &c->rc.robot[r], &c->link[r], ak, corr);
        rig_rsi_server_set(c->srv, r, corr);
        if (f != RIG_FAULT_NONE) {
            rig_raise_fault(c->rig, f, r, text);
            if (c->fault == RIG_FAULT_NONE) {
                c->fault = f;
                g_strlcpy(c->text, text, sizeof c->text);
            }
        }
        /* the emulated robot took the command of the cycle before: it is where
         * the reference robot was a cycle ago (same servo model) */
        if (c->fault == RIG_FAULT_NONE && c->alive[r])
            for (int j = 0; j < RIG_NJ; j++)
                c->dq_max = fmax(c->dq_max, fabs(c->emu[r].servo.q[j] - c->ref_prev[r][j]));
        memcpy(c->ref_prev2[r], c->ref_prev[r], sizeof c->ref_prev2[r]);
        memcpy(c->ref_prev[r], oref.q[r], sizeof oref.q[r]);
    }
    return o;
}

START_TEST(test_chain_follows_reference)
{
    static chain_t c;
    chain_init(&c, 0.0, RIG_RSI_HAVE_AK);
    rig_out_t o;
    double err_peak = 0.0;
    for (int k = 0; k < 1500; k++) { /* 6 s of the approach */
        o = chain_cycle(&c);
        ck_assert_msg(c.fault == RIG_FAULT_NONE, "fault: %s", c.text);
        if (k > 10)
            err_peak = fmax(err_peak, o.track_err_m);
    }
    ck_assert_int_eq(o.state, RIG_SUP_TRACKING);
    /* the XML carries 1e-6 deg: the robot is the reference a cycle late to that */
    ck_assert_msg(c.dq_max < 1e-6 * M_PI / 180.0 * 4, "emulated robot off the reference by %g rad", c.dq_max);
    ck_assert_msg(c.seen_max < 1e-6 * M_PI / 180.0 * 4, "the rig's robot off the reference two cycles before by %g rad",
                  c.seen_max);
    ck_assert_int_ge(c.n_seen, 2 * 1400);
    rig_rsi_status_t st;
    rig_rsi_server_poll(c.srv, 0, &st);
    ck_assert_int_eq(st.packets, 1500);
    ck_assert_int_eq(st.answers, 1500);
    ck_assert_int_eq(st.foreign + st.bad, 0);
    printf("rsi chain: 1500 cycles, robots within %.2g rad of the emulated rig one cycle earlier, the rig's view of "
           "them within %.2g rad of it two cycles earlier, equivalence error peak %.4f mm, answer p50 %lld us max %lld "
           "us\n",
           c.dq_max, c.seen_max, err_peak * 1e3, (long long)st.answer_us[0], (long long)st.answer_us[2]);

    /* a second sender on the robot's port: refused, counted, not answered */
    int rogue = connect_to(rig_rsi_server_port(c.srv, 0));
    rig_rsi_rob_t fake = {.have = RIG_RSI_HAVE_AIPOS | RIG_RSI_HAVE_IPOC, .ipoc = 7};
    for (int j = 0; j < 6; j++)
        fake.aipos[j] = 33.0;
    char buf[RIG_RSI_PACKET_MAX];
    int n = rig_rsi_write_rob(&fake, buf, sizeof buf);
    for (int i = 0; i < 5; i++)
        ck_assert(send(rogue, buf, (size_t)n, 0) == n);
    for (int k = 0; k < 10; k++)
        chain_cycle(&c);
    struct pollfd pf = {.fd = rogue, .events = POLLIN};
    ck_assert_int_eq(poll(&pf, 1, 50), 0);
    rig_rsi_server_poll(c.srv, 0, &st);
    ck_assert_int_eq(st.foreign, 5);
    ck_assert(fabs(st.last.aipos[0] - 33.0) > 1.0);
    ck_assert_int_eq(c.fault, RIG_FAULT_NONE);
    close(rogue);

    /* robot B falls silent: lost within lost_cycles, the rig goes safe */
    c.alive[1] = 0;
    int k = 0;
    rig_rsi_server_poll(c.srv, 1, &st);
    const int64_t t0 = st.last_rx_us; /* silent since its last packet */
    while (c.fault == RIG_FAULT_NONE && k++ < 10000) {
        o = chain_cycle(&c);
        usleep(1000);
    }
    const double waited = (double)(hil_mono_us() - t0) * 1e-6;
    ck_assert_msg(c.fault == RIG_FAULT_RSI && strstr(c.text, "robot B lost"), "%s", c.text);
    ck_assert_msg(waited >= c.sc.lost_cycles * c.sc.cycle && waited < c.sc.lost_cycles * c.sc.cycle + 0.5,
                  "safe after %.3f s", waited);
    o = chain_cycle(&c);
    ck_assert_int_eq(o.state, RIG_SUP_SAFE);
    printf("rsi chain: second sender refused 5 of 5; robot B silent: safe after %.3f s (%s)\n", waited, c.text);
    chain_free(&c);
}
END_TEST

/* The same chain with Cartesian corrections: the rig sends RKorr (the
 * flange's correction from the start pose), each robot takes it back
 * through its inverse kinematics nearest its joints: the same joints as the
 * axis corrections give, to the XML's 1e-6 mm and 1e-6 deg carried through
 * the kinematics. */
START_TEST(test_chain_rkorr)
{
    static chain_t c;
    chain_init(&c, 0.0, RIG_RSI_HAVE_RKORR);
    rig_out_t o;
    double err_peak = 0.0;
    for (int k = 0; k < 1500; k++) {
        o = chain_cycle(&c);
        ck_assert_msg(c.fault == RIG_FAULT_NONE, "fault: %s", c.text);
        ck_assert_msg(!c.emu[0].stopped && !c.emu[1].stopped, "robot stopped: %s%s", c.emu[0].stop_text,
                      c.emu[1].stop_text);
        if (k > 10)
            err_peak = fmax(err_peak, o.track_err_m);
    }
    ck_assert_int_eq(o.state, RIG_SUP_TRACKING);
    /* the robots really moved: the corrections were not zero */
    double moved = 0.0;
    for (int r = 0; r < 2; r++)
        for (int j = 0; j < 6; j++)
            moved = fmax(moved, fabs(c.emu[r].ak[j]));
    ck_assert(moved > 0.1); /* deg: 1e4 times the bound below */
    ck_assert_msg(c.dq_max < 1e-6 * M_PI / 180.0 * 4, "emulated robot off the reference by %g rad", c.dq_max);
    ck_assert_msg(c.seen_max < 1e-6 * M_PI / 180.0 * 4, "the rig's robot off the reference two cycles before by %g rad",
                  c.seen_max);
    printf("rsi chain RKorr: 1500 cycles, robots within %.2g rad of the emulated rig one cycle earlier (%.2g rad as "
           "the rig read them), largest axis correction %.1f deg, equivalence error peak %.4f mm\n",
           c.dq_max, c.seen_max, moved, err_peak * 1e3);
    chain_free(&c);
}
END_TEST

START_TEST(test_chain_envelope_and_start)
{
    static chain_t c;
    /* a robot 1 deg off the start pose on A2: safe at the first motion, no correction sent */
    chain_init(&c, 1.0, RIG_RSI_HAVE_AK);
    rig_out_t o = chain_cycle(&c);
    ck_assert_msg(c.fault == RIG_FAULT_RSI && strstr(c.text, "off the rig's start pose on A2"), "%s", c.text);
    o = chain_cycle(&c);
    ck_assert_int_eq(o.state, RIG_SUP_SAFE);
    for (int j = 0; j < 6; j++)
        ck_assert(c.emu[0].ak[j] == 0.0 && c.emu[1].ak[j] == 0.0);
    chain_free(&c);

    /* an envelope smaller than the approach: safe when the command leaves it, the last correction held */
    chain_init(&c, 0.0, RIG_RSI_HAVE_AK);
    for (int j = 0; j < 6; j++)
        c.sc.ak_max_deg[j] = 0.5;
    int k = 0;
    while (c.fault == RIG_FAULT_NONE && k++ < 2000)
        o = chain_cycle(&c);
    ck_assert_msg(c.fault == RIG_FAULT_RSI && strstr(c.text, "out of the envelope"), "%s", c.text);
    o = chain_cycle(&c);
    ck_assert_int_eq(o.state, RIG_SUP_SAFE);
    double held[2][6];
    memcpy(held[0], c.emu[0].ak, sizeof held[0]);
    memcpy(held[1], c.emu[1].ak, sizeof held[1]);
    for (int i = 0; i < 20; i++)
        chain_cycle(&c);
    for (int r = 0; r < 2; r++)
        for (int j = 0; j < 6; j++)
            ck_assert(fabs(c.emu[r].ak[j]) <= 0.5 + 1e-6);
    printf("rsi chain: off the start pose and out of the envelope both safe: %s\n", c.text);
    chain_free(&c);
}
END_TEST

/* The rules on a link with made-up server states: late answers past the
 * limit, a robot that never speaks, a reset's re-check. */
START_TEST(test_link_rules)
{
    rig_config_t rc;
    rig_rsi_config_t sc;
    load_cfgs(&rc, &sc);
    rig_rsi_link_t l;
    rig_rsi_status_t st;
    double q[RIG_NJ], ak[RIG_NJ];
    char text[256];
    memcpy(q, rc.home[0], sizeof q);
    const int64_t t0 = 1000000000;
    /* never connected: fine while idle, safe connect_timeout s into tracking */
    memset(&st, 0, sizeof st);
    rig_rsi_link_init(&l, t0);
    ck_assert_int_eq(rig_rsi_link_step(&l, &sc, 0, q, 0, &st, t0 + 100000000, ak, text, sizeof text), RIG_FAULT_NONE);
    ck_assert_int_eq(rig_rsi_link_step(&l, &sc, 0, q, 1, &st, t0 + 1000, ak, text, sizeof text), RIG_FAULT_NONE);
    ck_assert_int_eq(
        rig_rsi_link_step(&l, &sc, 0, q, 1, &st, t0 + llround(sc.connect_timeout * 1e6) + 1000, ak, text, sizeof text),
        RIG_FAULT_RSI);
    ck_assert(strstr(text, "sent no packet"));
    /* connected at the command: moving; late answers up to the limit are tolerated, one more is not */
    rig_rsi_link_init(&l, t0);
    st.connected = 1;
    st.packets = 10;
    rig_rsi_q_to_axes(q, st.first_aipos);
    memcpy(st.last.aipos, st.first_aipos, sizeof st.last.aipos);
    st.last_rx_us = t0;
    for (int n = 0; n <= sc.late_limit; n++) {
        st.late_run = n;
        ck_assert_int_eq(rig_rsi_link_step(&l, &sc, 0, q, 1, &st, t0 + 1000, ak, text, sizeof text), RIG_FAULT_NONE);
        for (int j = 0; j < RIG_NJ; j++)
            ck_assert(fabs(ak[j]) < 1e-9);
    }
    st.late_run = sc.late_limit + 1;
    ck_assert_int_eq(rig_rsi_link_step(&l, &sc, 0, q, 1, &st, t0 + 1000, ak, text, sizeof text), RIG_FAULT_RSI);
    ck_assert(strstr(text, "late in a row"));
    /* held: a new command is not followed until a reset, then re-checked against the robot */
    q[0] += 0.002;
    st.late_run = 0;
    ck_assert_int_eq(rig_rsi_link_step(&l, &sc, 0, q, 1, &st, t0 + 2000, ak, text, sizeof text), RIG_FAULT_NONE);
    ck_assert(fabs(ak[0]) < 1e-9);
    rig_rsi_link_reset(&l, t0 + 3000);
    ck_assert_int_eq(rig_rsi_link_step(&l, &sc, 0, q, 1, &st, t0 + 3000, ak, text, sizeof text), RIG_FAULT_NONE);
    ck_assert(fabs(ak[0] + 0.002 * 180.0 / M_PI) < 1e-9); /* A1 = -q1 */
}
END_TEST

START_TEST(test_config_errors)
{
    rig_robot_t rb;
    memset(&rb, 0, sizeof rb);
    GError *err = NULL;
    const char *path = "/tmp/test_rsi_bad.ini";
    FILE *f = fopen(path, "w");
    ck_assert(f);
    fputs(
        "[rsi]\nbind = 127.0.0.1\nsentype = ImFree\ncycle = 0.004\nlate_limit = 10\nlost_cycles = 25\n"
        "connect_timeout = 10\nstart_tol_deg = 0.5\nrt_priority = 0\nholdon = true\nsend = AIPos; IPOC\nreceive = AK\n"
        "bogus_key = 1\n[envelope]\nak_max_deg = 9;9;9;9;9;9\n"
        "[robot_a]\nport = 0\nhost = 127.0.0.1\n[robot_b]\nport = 0\nhost = 127.0.0.1\n",
        f);
    fclose(f);
    ck_assert_int_ne(rig_rsi_config_load(path, &rb, &(rig_rsi_config_t){0}, &err), 0);
    ck_assert_msg(strstr(err->message, "test_rsi_bad.ini:13") && strstr(err->message, "bogus_key"), "%s", err->message);
    g_clear_error(&err);
    /* receive: AK or RKorr, anything else one line FILE:LINE */
    static const char *const rcv[3] = {"RKorr", "AK", "Korr"};
    for (int i = 0; i < 3; i++) {
        f = fopen(path, "w");
        ck_assert(f);
        fprintf(f,
                "[rsi]\nbind = 127.0.0.1\nsentype = ImFree\ncycle = 0.004\nlate_limit = 10\nlost_cycles = 25\n"
                "connect_timeout = 10\nstart_tol_deg = 0.5\nrt_priority = 0\nholdon = true\nsend = AIPos; IPOC\n"
                "receive = %s\n[envelope]\nak_max_deg = 9;9;9;9;9;9\n"
                "[robot_a]\nport = 0\nhost = 127.0.0.1\n[robot_b]\nport = 0\nhost = 127.0.0.1\n",
                rcv[i]);
        fclose(f);
        rig_rsi_config_t cfg = {0};
        int rc = rig_rsi_config_load(path, &rb, &cfg, &err);
        if (i < 2) {
            ck_assert_msg(rc == 0, "%s", err ? err->message : "");
            ck_assert_uint_eq(cfg.receive, i == 0 ? RIG_RSI_HAVE_RKORR : RIG_RSI_HAVE_AK);
        } else {
            ck_assert_int_ne(rc, 0);
            ck_assert_msg(strstr(err->message, "test_rsi_bad.ini:12") && strstr(err->message, "RKorr"), "%s",
                          err->message);
            g_clear_error(&err);
        }
    }
    unlink(path);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("rsi");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_packet_roundtrip);
    tcase_add_test(tc, test_axes_and_abc);
    tcase_add_test(tc, test_emulator_late_and_stop);
    tcase_add_test(tc, test_chain_follows_reference);
    tcase_add_test(tc, test_chain_rkorr);
    tcase_add_test(tc, test_chain_envelope_and_start);
    tcase_add_test(tc, test_link_rules);
    tcase_add_test(tc, test_config_errors);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}
