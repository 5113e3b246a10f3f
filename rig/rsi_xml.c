/* The RSI packets (rig/rsi.h): parsed with libexpat, written with GLib's
 * markup escaping (expat has no writer; the only text a packet carries is
 * the type name, every other value a number). */
#include <expat.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "rig/rsi.h"

typedef struct parse {
    XML_Parser xp;
    const char *root; /* "Rob" or "Sen" */
    int depth;
    int in_ipoc;
    GString *text; /* IPOC's character data */
    rig_rsi_rob_t *rob;
    rig_rsi_sen_t *sen;
    char why[160];
} parse_t;

static void fail(parse_t *p, const char *fmt, ...) G_GNUC_PRINTF(2, 3);
static void fail(parse_t *p, const char *fmt, ...)
{
    if (p->why[0] == '\0') {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(p->why, sizeof p->why, fmt, ap);
        va_end(ap);
    }
    XML_StopParser(p->xp, XML_FALSE);
}

static int num(const char *s, double *out)
{
    char *end;
    double v = g_ascii_strtod(s, &end);
    if (end == s || *end != '\0' || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

/* The six attributes names[] of an element into v; mask: which came. -1 on a bad number. */
static int attrs6(const XML_Char **at, const char *const names[6], double v[6], unsigned *mask)
{
    *mask = 0;
    for (int i = 0; at[i]; i += 2)
        for (int k = 0; k < 6; k++)
            if (strcmp(at[i], names[k]) == 0) {
                if (num(at[i + 1], &v[k]) != 0)
                    return -1;
                *mask |= 1u << k;
            }
    return 0;
}

static void copy_type(char dst[RIG_RSI_TYPE_MAX], const XML_Char **at, const char *key)
{
    for (int i = 0; at[i]; i += 2)
        if (strcmp(at[i], key) == 0)
            g_strlcpy(dst, at[i + 1], RIG_RSI_TYPE_MAX);
}

static const char *const XYZABC[6] = {"X", "Y", "Z", "A", "B", "C"};
static const char *const AXES[6] = {"A1", "A2", "A3", "A4", "A5", "A6"};

static void XMLCALL on_start(void *user, const XML_Char *name, const XML_Char **at)
{
    parse_t *p = user;
    if (p->depth++ == 0) {
        if (strcmp(name, p->root) != 0)
            fail(p, "root element is not <%s>", p->root);
        else if (p->rob)
            copy_type(p->rob->type, at, "TYPE");
        else
            copy_type(p->sen->type, at, "Type");
        return;
    }
    if (p->depth != 2)
        return; /* nothing RSI defines sits deeper */
    unsigned mask = 0;
    if (strcmp(name, "IPOC") == 0) {
        p->in_ipoc = 1;
        g_string_truncate(p->text, 0);
    } else if (p->rob && strcmp(name, "RIst") == 0) {
        if (attrs6(at, XYZABC, p->rob->rist, &mask) != 0 || mask != 0x3fu)
            fail(p, "<%s>: X, Y, Z, A, B, C must be numbers", name);
        p->rob->have |= RIG_RSI_HAVE_RIST;
    } else if (p->rob && strcmp(name, "AIPos") == 0) {
        if (attrs6(at, AXES, p->rob->aipos, &mask) != 0 || mask != 0x3fu)
            fail(p, "<%s>: A1..A6 must be numbers", name);
        p->rob->have |= RIG_RSI_HAVE_AIPOS;
    } else if (p->rob && strcmp(name, "Delay") == 0) {
        double d = 0.0;
        for (int i = 0; at[i]; i += 2)
            if (strcmp(at[i], "D") == 0 && (num(at[i + 1], &d) != 0 || d < 0.0 || d > 1e15 || d != floor(d)))
                fail(p, "<%s D>: not a count", name);
        p->rob->delay = (long)d;
        p->rob->have |= RIG_RSI_HAVE_DELAY;
    } else if (p->sen && strcmp(name, "AK") == 0) {
        if (attrs6(at, AXES, p->sen->ak, &mask) != 0)
            fail(p, "<%s>: A1..A6 must be numbers", name);
        p->sen->ak_mask = mask;
        if (mask == 0x3fu)
            p->sen->have |= RIG_RSI_HAVE_AK;
    } else if (p->sen && strcmp(name, "RKorr") == 0) {
        if (attrs6(at, XYZABC, p->sen->rkorr, &mask) != 0)
            fail(p, "<%s>: X, Y, Z, A, B, C must be numbers", name);
        p->sen->rkorr_mask = mask;
        if (mask == 0x3fu)
            p->sen->have |= RIG_RSI_HAVE_RKORR;
    }
}

static void XMLCALL on_end(void *user, const XML_Char *name)
{
    parse_t *p = user;
    p->depth--;
    if (p->in_ipoc && strcmp(name, "IPOC") == 0) {
        p->in_ipoc = 0;
        char *end;
        const char *s = g_strstrip(p->text->str);
        guint64 v = g_ascii_strtoull(s, &end, 10);
        if (end == s || *end != '\0' || s[0] == '-')
            fail(p, "<%s>: not a count", name);
        if (p->rob) {
            p->rob->ipoc = v;
            p->rob->have |= RIG_RSI_HAVE_IPOC;
        } else {
            p->sen->ipoc = v;
            p->sen->have |= RIG_RSI_HAVE_IPOC;
        }
    }
}

static void XMLCALL on_text(void *user, const XML_Char *s, int len)
{
    parse_t *p = user;
    if (p->in_ipoc && p->text->len < 64)
        g_string_append_len(p->text, s, len);
}

/* A document type declaration could define entities: refused. */
static void XMLCALL on_doctype(void *user, const XML_Char *name, const XML_Char *sys, const XML_Char *pub, int internal)
{
    (void)sys;
    (void)pub;
    (void)internal;
    fail(user, "a document type declaration (<!DOCTYPE %s>) is refused", name);
}

static int run(parse_t *p, const char *buf, size_t len, char *why, size_t why_len)
{
    int rc = -1;
    if (len > RIG_RSI_PACKET_MAX) {
        snprintf(why, why_len, "%zu bytes, more than %d", len, RIG_RSI_PACKET_MAX);
        return -1;
    }
    p->xp = XML_ParserCreate("UTF-8");
    p->text = g_string_new(NULL);
    if (!p->xp) {
        snprintf(why, why_len, "out of memory");
        g_string_free(p->text, TRUE);
        return -1;
    }
    XML_SetUserData(p->xp, p);
    XML_SetElementHandler(p->xp, on_start, on_end);
    XML_SetCharacterDataHandler(p->xp, on_text);
    XML_SetStartDoctypeDeclHandler(p->xp, on_doctype);
    if (XML_Parse(p->xp, buf, (int)len, XML_TRUE) != XML_STATUS_OK) {
        if (p->why[0] == '\0')
            snprintf(p->why, sizeof p->why, "not XML: %s at line %lu column %lu",
                     XML_ErrorString(XML_GetErrorCode(p->xp)), (unsigned long)XML_GetCurrentLineNumber(p->xp),
                     (unsigned long)XML_GetCurrentColumnNumber(p->xp));
    } else if (p->why[0] == '\0') {
        unsigned have = p->rob ? p->rob->have : p->sen->have;
        if (!(have & RIG_RSI_HAVE_IPOC))
            snprintf(p->why, sizeof p->why, "no <IPOC>");
        else
            rc = 0;
    }
    if (rc != 0)
        snprintf(why, why_len, "%s", p->why);
    XML_ParserFree(p->xp);
    g_string_free(p->text, TRUE);
    return rc;
}

int rig_rsi_parse_rob(const char *buf, size_t len, rig_rsi_rob_t *out, char *why, size_t why_len)
{
    memset(out, 0, sizeof *out);
    parse_t p = {.root = "Rob", .rob = out};
    return run(&p, buf, len, why, why_len);
}

int rig_rsi_parse_sen(const char *buf, size_t len, rig_rsi_sen_t *out, char *why, size_t why_len)
{
    memset(out, 0, sizeof *out);
    parse_t p = {.root = "Sen", .sen = out};
    return run(&p, buf, len, why, why_len);
}

static void put6(GString *s, const char *tag, const char *const names[6], const double v[6], unsigned mask)
{
    g_string_append_printf(s, "<%s", tag);
    for (int k = 0; k < 6; k++)
        if (mask & (1u << k)) {
            char b[G_ASCII_DTOSTR_BUF_SIZE];
            g_string_append_printf(s, " %s=\"%s\"", names[k], g_ascii_formatd(b, sizeof b, "%.6f", v[k]));
        }
    g_string_append(s, "/>");
}

static int finish(GString *s, char *buf, size_t cap)
{
    int n = (int)s->len;
    if (s->len + 1 > cap)
        n = -1;
    else
        memcpy(buf, s->str, s->len + 1);
    g_string_free(s, TRUE);
    return n;
}

int rig_rsi_write_rob(const rig_rsi_rob_t *p, char *buf, size_t cap)
{
    GString *s = g_string_new(NULL);
    gchar *type = g_markup_escape_text(p->type[0] ? p->type : "KUKA", -1);
    g_string_append_printf(s, "<Rob TYPE=\"%s\">", type);
    g_free(type);
    if (p->have & RIG_RSI_HAVE_RIST)
        put6(s, "RIst", XYZABC, p->rist, 0x3fu);
    if (p->have & RIG_RSI_HAVE_AIPOS)
        put6(s, "AIPos", AXES, p->aipos, 0x3fu);
    if (p->have & RIG_RSI_HAVE_DELAY)
        g_string_append_printf(s, "<Delay D=\"%ld\"/>", p->delay);
    g_string_append_printf(s, "<IPOC>%" G_GUINT64_FORMAT "</IPOC></Rob>", p->ipoc);
    return finish(s, buf, cap);
}

int rig_rsi_write_sen(const rig_rsi_sen_t *p, char *buf, size_t cap)
{
    GString *s = g_string_new(NULL);
    gchar *type = g_markup_escape_text(p->type, -1);
    g_string_append_printf(s, "<Sen Type=\"%s\">", type);
    g_free(type);
    if (p->ak_mask)
        put6(s, "AK", AXES, p->ak, p->ak_mask);
    if (p->rkorr_mask)
        put6(s, "RKorr", XYZABC, p->rkorr, p->rkorr_mask);
    g_string_append_printf(s, "<IPOC>%" G_GUINT64_FORMAT "</IPOC></Sen>", p->ipoc);
    return finish(s, buf, cap);
}

/* ---- axes ---------------------------------------------------------------------- */

static const double AX_SIGN[6] = {-1, 1, 1, -1, 1, -1};
static const double AX_OFFSET_DEG[6] = {0, 90, 0, 0, 0, 0};

void rig_rsi_q_to_axes(const double q[RIG_NJ], double a_deg[RIG_NJ])
{
    for (int j = 0; j < RIG_NJ; j++)
        a_deg[j] = AX_SIGN[j] * (q[j] * (180.0 / M_PI) - AX_OFFSET_DEG[j]);
}

void rig_rsi_axes_to_q(const double a_deg[RIG_NJ], double q[RIG_NJ])
{
    for (int j = 0; j < RIG_NJ; j++)
        q[j] = (AX_SIGN[j] * a_deg[j] + AX_OFFSET_DEG[j]) * (M_PI / 180.0);
}

void rig_rsi_xform_to_xyzabc(hil_xform_t T, double v[6])
{
    const double d = 180.0 / M_PI;
    v[0] = T.p.x * 1e3;
    v[1] = T.p.y * 1e3;
    v[2] = T.p.z * 1e3;
    /* R = Rz(A) Ry(B) Rx(C): r20 = -sin B, r10 / r00 = tan A, r21 / r22 = tan C */
    v[3] = atan2(T.R.m[1][0], T.R.m[0][0]) * d;
    v[4] = atan2(-T.R.m[2][0], hypot(T.R.m[0][0], T.R.m[1][0])) * d;
    v[5] = atan2(T.R.m[2][1], T.R.m[2][2]) * d;
}

hil_xform_t rig_rsi_xyzabc_to_xform(const double v[6])
{
    const double r = M_PI / 180.0;
    const double ca = cos(v[3] * r), sa = sin(v[3] * r), cb = cos(v[4] * r), sb = sin(v[4] * r), cc = cos(v[5] * r),
                 sc = sin(v[5] * r);
    hil_mat3_t R = {{{ca * cb, ca * sb * sc - sa * cc, ca * sb * cc + sa * sc},
                     {sa * cb, sa * sb * sc + ca * cc, sa * sb * cc - ca * sc},
                     {-sb, cb * sc, cb * cc}}};
    return hil_xform(R, hil_v3(v[0] * 1e-3, v[1] * 1e-3, v[2] * 1e-3));
}
