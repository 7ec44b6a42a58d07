/* dfq_optics.c: the screen-filming emulation (dfq_optics.h): precomputed bilinear sample
 * positions through the barrel distortion, per-pixel gains, seeded sensor noise. */
#include "dfq_optics.h"

#include <math.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_world.h"

/* One bilinear sample: input columns x0, x1 and rows y0, y1 (borders replicated) and the
 * weights of x1 and y1. */
typedef struct sample {
    int x0, x1, y0, y1;
    double fx, fy;
} sample;

struct dfq_optics {
    dfq_optics_config cfg;
    size_t per_pixel;  /* samples^2 */
    sample *samples;   /* [out_height][out_width][per_pixel] */
    double *gain;      /* [out_height][out_width]: vignetting times lighting */
};

static void config(dfq_optics_config *c, int in_width, int in_height, int out_width, int out_height)
{
    *c = (dfq_optics_config){.in_width = in_width, .in_height = in_height, .out_width = out_width,
                             .out_height = out_height, .samples = 4};
}

void dfq_optics_config_plain(dfq_optics_config *cfg, int in_width, int in_height, int out_width,
                             int out_height)
{
    config(cfg, in_width, in_height, out_width, out_height);
}

void dfq_optics_config_emulate(dfq_optics_config *cfg, int in_width, int in_height, int out_width,
                               int out_height)
{
    config(cfg, in_width, in_height, out_width, out_height);
    cfg->barrel = 0.08;
    cfg->samples = 1;
    cfg->vignetting = 0.3;
    cfg->gradient = 0.15;
    cfg->angle = 30.0;
    cfg->noise_sigma = 0.05;
}

static int check(const dfq_optics_config *c)
{
    if (!c || c->in_width < 1 || c->in_height < 1 || c->out_width < 1 || c->out_height < 1 ||
        c->in_width > DFQ_OPTICS_MAX_SIDE || c->in_height > DFQ_OPTICS_MAX_SIDE ||
        c->out_width > DFQ_OPTICS_MAX_SIDE || c->out_height > DFQ_OPTICS_MAX_SIDE)
        return DFQ_ERR_INVALID;
    if (c->samples < 1 || c->samples > DFQ_OPTICS_MAX_SAMPLES || !(c->barrel >= 0.0 && c->barrel <= 1.0) ||
        !(c->vignetting >= 0.0 && c->vignetting <= 1.0) || !(c->gradient >= 0.0 && c->gradient <= 1.0) ||
        !isfinite(c->angle) || !(c->noise_sigma >= 0.0 && c->noise_sigma <= 1.0))
        return DFQ_ERR_INVALID;
    return DFQ_OK;
}

static int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

int dfq_optics_create(dfq_optics **out, const dfq_optics_config *cfg)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (check(cfg))
        return DFQ_ERR_INVALID;
    dfq_optics *o = dfq_calloc(1, sizeof *o);
    if (!o)
        return DFQ_ERR_NOMEM;
    o->cfg = *cfg;
    const int W = cfg->out_width, H = cfg->out_height, S = cfg->samples;
    const size_t pixels = (size_t)W * (size_t)H;
    o->per_pixel = (size_t)S * (size_t)S;
    o->samples = dfq_alloc(pixels * o->per_pixel * sizeof *o->samples);
    o->gain = dfq_alloc(pixels * sizeof *o->gain);
    if (!o->samples || !o->gain) {
        dfq_optics_destroy(o);
        return DFQ_ERR_NOMEM;
    }
    const double k = cfg->barrel, R = 0.5 * sqrt((double)W * W + (double)H * H);
    const double sx = (double)cfg->in_width / W, sy = (double)cfg->in_height / H; /* input px per output px */
    const double a = cfg->angle * acos(-1.0) / 180.0;
    sample *sp = o->samples;
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W; i++) {
            for (int q = 0; q < S; q++)
                for (int p = 0; p < S; p++) {
                    double xo = i + (p + 0.5) / S, yo = j + (q + 0.5) / S;
                    double u = (xo - 0.5 * W) / R, v = (yo - 0.5 * H) / R;
                    double f = (1.0 + k * (u * u + v * v)) / (1.0 + k);
                    /* input position in pixel units, then relative to pixel centres */
                    double xs = 0.5 * cfg->in_width + u * f * R * sx - 0.5;
                    double ys = 0.5 * cfg->in_height + v * f * R * sy - 0.5;
                    double fx0 = floor(xs), fy0 = floor(ys);
                    int x0 = (int)fx0, y0 = (int)fy0;
                    sp->fx = xs - fx0;
                    sp->fy = ys - fy0;
                    sp->x0 = clampi(x0, 0, cfg->in_width - 1);
                    sp->x1 = clampi(x0 + 1, 0, cfg->in_width - 1);
                    sp->y0 = clampi(y0, 0, cfg->in_height - 1);
                    sp->y1 = clampi(y0 + 1, 0, cfg->in_height - 1);
                    sp++;
                }
            double xc = i + 0.5, yc = j + 0.5;
            double u = (xc - 0.5 * W) / R, v = (yc - 0.5 * H) / R;
            double vig = 1.0 - cfg->vignetting * (u * u + v * v);
            double ul = (xc - 0.5 * W) / (0.5 * W), vl = (0.5 * H - yc) / (0.5 * H);
            double light = 1.0 + cfg->gradient * (cos(a) * ul + sin(a) * vl);
            o->gain[(size_t)j * (size_t)W + (size_t)i] = vig * light;
        }
    *out = o;
    return DFQ_OK;
}

void dfq_optics_destroy(dfq_optics *o)
{
    if (!o)
        return;
    dfq_free(o->samples);
    dfq_free(o->gain);
    dfq_free(o);
}

const dfq_optics_config *dfq_optics_config_of(const dfq_optics *o)
{
    return o ? &o->cfg : NULL;
}

/* in: in_height rows of in_width bytes, stride apart; fout [out_height * out_width] floats or
 * bout the same in bytes (one of them non-NULL). */
static int apply(const dfq_optics *o, const uint8_t *in, size_t stride, dfq_rng *rng, float *fout,
                 uint8_t *bout)
{
    if (!o || !in || stride < (size_t)o->cfg.in_width || (o->cfg.noise_sigma > 0.0 && !rng))
        return DFQ_ERR_INVALID;
    const size_t n = (size_t)o->cfg.out_width * (size_t)o->cfg.out_height;
    const double sigma = o->cfg.noise_sigma, inv = 1.0 / (double)o->per_pixel;
    const sample *sp = o->samples;
    for (size_t k = 0; k < n; k++) {
        double sum = 0.0;
        for (size_t s = 0; s < o->per_pixel; s++, sp++) {
            const uint8_t *r0 = in + (size_t)sp->y0 * stride, *r1 = in + (size_t)sp->y1 * stride;
            double top = (1.0 - sp->fx) * r0[sp->x0] + sp->fx * r0[sp->x1];
            double bottom = (1.0 - sp->fx) * r1[sp->x0] + sp->fx * r1[sp->x1];
            sum += (1.0 - sp->fy) * top + sp->fy * bottom;
        }
        double v = sum * inv / 255.0 * o->gain[k];
        if (sigma > 0.0)
            v += sigma * dfq_rng_normal(rng);
        float f = (float)(v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v);
        if (fout)
            fout[k] = f;
        else
            dfq_world_quantize(&f, 1, bout + k);
    }
    return DFQ_OK;
}

int dfq_optics_apply_float(const dfq_optics *o, const uint8_t *in, size_t stride, dfq_rng *rng, float *out)
{
    return out ? apply(o, in, stride, rng, out, NULL) : DFQ_ERR_INVALID;
}

int dfq_optics_apply(const dfq_optics *o, const uint8_t *in, size_t stride, dfq_rng *rng, uint8_t *out)
{
    return out ? apply(o, in, stride, rng, NULL, out) : DFQ_ERR_INVALID;
}
