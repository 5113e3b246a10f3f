/* The sensor's noise (camera.h, "sensor noise"): the frame's signal, shot
 * and read noise from the seeded generator, on the whole image or on a box
 * of it with the same values there (camera_noise_apply_region, issue 21
 * item 2), quantised to 8 bits. */
#include <math.h>
#include <string.h>

#include "camera/camera.h"

/* ---- sensor noise -------------------------------------------------------------- */

/* Standard normal quantiles at the centres of 4096 equal-probability bins
 * (Acklam's rational approximation of the inverse normal CDF, relative
 * error 1e-9), for drawing four deviates per 64-bit random number: the
 * noise of a 1.2 Mpx frame costs a few ms instead of tens with Box-Muller.
 * Binning the tails at 1/4096 caps |z| at 3.5, far beyond what 8-bit
 * quantisation of a few-DN noise resolves. */
#define NOISE_BINS 4096
static double inv_norm(double p)
{
    static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                               1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
    static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                               6.680131188771972e+01, -1.328068155288572e+01};
    static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                               -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
    static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                               3.754408661907416e+00};
    double q, r;
    if (p < 0.02425) {
        q = sqrt(-2 * log(p));
        return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
               ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    }
    if (p > 1 - 0.02425)
        return -inv_norm(1 - p);
    q = p - 0.5;
    r = q * q;
    return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
           (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

static inline uint8_t noisy(uint8_t v, const float *mu, const float *sig, const float *z, unsigned bits)
{
    int q = (int)(mu[v] + sig[v] * z[bits & (NOISE_BINS - 1)] + 256.5f) - 256;
    return (uint8_t)(q < 0 ? 0 : q > 255 ? 255 : q);
}

double camera_sensor_scale(const camera_sensor_t *s) { return s->gain_dn_e * s->flux_e_s * s->exposure_s / 255.0; }

/* The sensor's tables: mu[v], the mean signal in DN at rendered level v
 * (electrons clipped at the full well); sig[v], the noise in DN there (a
 * saturated pixel has only its read noise); lut[v], the noise-free DN.
 * Returns 1 when the noise-free image is the rendered one (mu[v] = v). */
static int sensor_tables(const camera_sensor_t *s, float mu[256], float sig[256], uint8_t lut[256])
{
    const double scale = camera_sensor_scale(s), e_per_dn = 1.0 / s->gain_dn_e;
    int identity = 1;
    for (int v = 0; v < 256; v++) {
        double e = v * scale * e_per_dn, shot = e;
        if (e > s->full_well_e * (1 + 1e-9))
            e = s->full_well_e, shot = 0;
        mu[v] = (float)(e / e_per_dn);
        sig[v] = (float)(sqrt(shot + s->read_noise_e * s->read_noise_e) / e_per_dn);
        identity = identity && mu[v] == (float)v;
        lut[v] = (uint8_t)fminf(floorf(mu[v] + 0.5f), 255.0f);
    }
    return identity;
}

/* z[k]: the quantile of bin k, computed once (the same for every frame). */
static float noise_z[NOISE_BINS];
static gpointer noise_z_init(gpointer unused)
{
    (void)unused;
    for (int k = 0; k < NOISE_BINS; k++)
        noise_z[k] = (float)inv_norm((k + 0.5) / NOISE_BINS);
    return NULL;
}
static const float *noise_quantiles(void)
{
    static GOnce once = G_ONCE_INIT;
    g_once(&once, noise_z_init, NULL);
    return noise_z;
}

void camera_noise_apply(const camera_sensor_t *s, uint8_t *img, int n, hil_rand_t *rng)
{
    camera_noise_apply_region(s, img, n, 1, 0, 0, n, 1, rng);
}

/* Skipping numbers of the generator: xoshiro256's state update is linear
 * over GF(2), s' = M s, so d numbers on are M^d s. jump[k] holds the
 * columns of M^(2^k) (column i: the state after 2^k updates of the state
 * with bit i alone), made once by squaring; a skip of d numbers applies
 * those of d's set bits (a 10 x 10 px box of a 1280 x 960 frame: 0.05 ms
 * in all; the frame's 307 200 numbers drawn: about 0.5 ms). */
#define JUMP_LEVELS 32
#define JUMP_MIN 4096 /* numbers: fewer are drawn */
typedef struct gf2_matrix {
    uint64_t col[256][4];
} gf2_matrix_t;
static gf2_matrix_t *jump_levels;

static void gf2_apply(const gf2_matrix_t *m, const uint64_t v[4], uint64_t out[4])
{
    uint64_t o[4] = {0, 0, 0, 0};
    for (int w = 0; w < 4; w++)
        for (uint64_t bits = v[w]; bits; bits &= bits - 1) {
            const uint64_t *c = m->col[64 * w + __builtin_ctzll(bits)];
            o[0] ^= c[0], o[1] ^= c[1], o[2] ^= c[2], o[3] ^= c[3];
        }
    memcpy(out, o, sizeof o);
}

static gpointer jump_init(gpointer unused)
{
    (void)unused;
    gf2_matrix_t *j = g_new(gf2_matrix_t, JUMP_LEVELS);
    for (int i = 0; i < 256; i++) {
        hil_rand_t r = {{0, 0, 0, 0}, 0, 0};
        r.s[i / 64] = 1ull << (i % 64);
        (void)hil_rand_u64(&r);
        memcpy(j[0].col[i], r.s, sizeof r.s);
    }
    for (int k = 1; k < JUMP_LEVELS; k++)
        for (int i = 0; i < 256; i++)
            gf2_apply(&j[k - 1], j[k - 1].col[i], j[k].col[i]);
    jump_levels = j;
    return NULL;
}

/* rng d numbers on, as d calls of hil_rand_u64() leave it. */
static void rand_skip(hil_rand_t *rng, uint64_t d)
{
    if (d < JUMP_MIN || d >> JUMP_LEVELS) {
        for (; d > 0; d--)
            (void)hil_rand_u64(rng);
        return;
    }
    static GOnce once = G_ONCE_INIT;
    g_once(&once, jump_init, NULL);
    for (int k = 0; d; k++, d >>= 1)
        if (d & 1)
            gf2_apply(&jump_levels[k], rng->s, rng->s);
}

/* Pixels [k0, k1) of the image noised with the numbers of their frame:
 * pixel k takes 16 bits of number k / 4 (as camera_noise_apply() on the
 * whole image). *next: the index of the number rng gives next (those
 * before the span's first are skipped), *r the last one drawn. */
static void noise_span(uint8_t *img, size_t k0, size_t k1, const float *mu, const float *sig, const float *z,
                       hil_rand_t *rng, size_t *next, uint64_t *r)
{
    size_t k = k0;
    while (k < k1) {
        if (k / 4 + 1 != *next) { /* not the number drawn last: the spans come in pixel order */
            rand_skip(rng, k / 4 - *next);
            *r = hil_rand_u64(rng);
            *next = k / 4 + 1;
        }
        if (k % 4 || k + 4 > k1) {
            img[k] = noisy(img[k], mu, sig, z, (unsigned)(*r >> (16 * (k % 4))));
            k++;
            continue;
        }
        for (int j = 0; j < 4; j++)
            img[k + j] = noisy(img[k + j], mu, sig, z, (unsigned)(*r >> (16 * j)));
        for (k += 4; k + 4 <= k1; k += 4) {
            *r = hil_rand_u64(rng);
            ++*next;
            for (int j = 0; j < 4; j++)
                img[k + j] = noisy(img[k + j], mu, sig, z, (unsigned)(*r >> (16 * j)));
        }
    }
}

void camera_noise_apply_region(const camera_sensor_t *s, uint8_t *img, int width, int height, int x0, int y0, int x1,
                               int y1, hil_rand_t *rng)
{
    float mu[256], sig[256];
    uint8_t lut[256];
    const int identity = sensor_tables(s, mu, sig, lut);
    x0 = x0 < 0 ? 0 : x0;
    y0 = y0 < 0 ? 0 : y0;
    x1 = x1 > width ? width : x1;
    y1 = y1 > height ? height : y1;
    if (!s->noise) {
        if (!identity)
            for (int y = y0; y < y1; y++)
                for (int x = x0; x < x1; x++)
                    img[(size_t)y * (size_t)width + (size_t)x] = lut[img[(size_t)y * (size_t)width + (size_t)x]];
        return;
    }
    const float *z = noise_quantiles();
    /* Rounding to nearest as floor(dn + 0.5) on dn + 256 > 0 (|noise| <
     * 3.5 sigma, far below 256 DN): a truncating conversion, where lrintf()
     * is a libm call per pixel that cost more than the rest of the loop.
     * The frame's numbers are drawn in pixel order whatever the region, so
     * that a pixel's noise and the generator's state after the frame do
     * not depend on it. */
    const size_t n = (size_t)width * (size_t)height, n_draws = (n + 3) / 4;
    size_t next = 0;
    uint64_t r = 0;
    if (x1 > x0)
        for (int y = y0; y < y1; y++) {
            size_t row = (size_t)y * (size_t)width;
            noise_span(img, row + (size_t)x0, row + (size_t)x1, mu, sig, z, rng, &next, &r);
        }
    rand_skip(rng, n_draws - next);
}
