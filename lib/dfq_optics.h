/* dfq_optics.h: an emulation of filming a computer screen with a camera (paper section VI:
 * "a slight barrel distortion, pixel-aliasing, real image noise, non-uniform lighting
 * conditions"), for running the camera experiment without a physical camera. The camera
 * daemon applies it to every (cropped) frame it captures; the in-process camera experiment
 * applies it to the labyrinth server's picture (dfq_screen.h). With every effect off it is a
 * plain area-averaging resize, what the camera daemon does for a real camera.
 *
 * It is an emulation, not a calibrated camera model. For each output pixel (i, j) of an
 * out_width x out_height image, samples x samples points (i + (p + 0.5) / S, j + (q + 0.5) / S)
 * are taken; a point's position relative to the image centre, divided by the half-diagonal,
 * is (u, v) with r^2 = u^2 + v^2 (r = 1 in the corners):
 *
 *   barrel distortion  the point looks at the input position (u, v) * (1 + k r^2) / (1 + k)
 *                      (k = barrel >= 0), scaled back to input pixels per axis: corners map
 *                      to corners, the centre is magnified by 1 + k, straight lines bow
 *                      outwards;
 *   aliasing           each point is a bilinear sample of the input (pixel centres at
 *                      half-integers, borders replicated); the output pixel is their mean.
 *                      samples = 1 is one point per output pixel: scaling down by point
 *                      sampling, with the aliasing of a sensor grid that does not integrate
 *                      over its pixels; samples = 4 is close to an area average;
 *   vignetting         gain 1 - vignetting * r^2 at the output pixel's centre;
 *   uneven lighting    gain 1 + gradient * (cos(angle) * u' + sin(angle) * v'), where
 *                      u' = (x - W/2) / (W/2) and v' = (H/2 - y) / (H/2) run from -1 to 1
 *                      (angle 0: brighter to the right, 90: brighter at the top);
 *   sensor noise       N(0, noise_sigma^2) added to every output pixel (intensities 0..1),
 *                      one dfq_rng_normal per pixel in pixel order; then clipped to [0, 1]
 *                      and quantised as dfq_world_quantize.
 *
 * So an output pixel is clip(mean of samples / 255 * vignetting gain * lighting gain + noise).
 */
#ifndef DFQ_OPTICS_H
#define DFQ_OPTICS_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_rng.h"

#define DFQ_OPTICS_MAX_SIDE 4096
#define DFQ_OPTICS_MAX_SAMPLES 16

typedef struct dfq_optics_config {
    int in_width, in_height;   /* the frame (after cropping), 1..DFQ_OPTICS_MAX_SIDE */
    int out_width, out_height; /* the observation, 1..DFQ_OPTICS_MAX_SIDE */
    double barrel;             /* k >= 0 (0: none), at most 1 */
    int samples;               /* points per axis per output pixel, 1..DFQ_OPTICS_MAX_SAMPLES */
    double vignetting;         /* 0..1 (0: none) */
    double gradient;           /* 0..1 (0: none) */
    double angle;              /* degrees */
    double noise_sigma;        /* 0..1 (0: none, no draws) */
} dfq_optics_config;

/* A faithful camera: no distortion, 4 x 4 samples, no vignetting, no gradient, no noise. */
void dfq_optics_config_plain(dfq_optics_config *cfg, int in_width, int in_height, int out_width,
                             int out_height);
/* The screen-filming emulation (documented in docs/camera.md): barrel 0.08, 1 sample per
 * pixel (aliasing), vignetting 0.3, gradient 0.15 at 30 degrees, noise 0.05. */
void dfq_optics_config_emulate(dfq_optics_config *cfg, int in_width, int in_height, int out_width,
                               int out_height);

typedef struct dfq_optics dfq_optics;

/* Precomputes the sample positions and gains. DFQ_ERR_INVALID for a field out of range,
 * DFQ_ERR_NOMEM. On failure *out is NULL. */
int dfq_optics_create(dfq_optics **out, const dfq_optics_config *cfg);
void dfq_optics_destroy(dfq_optics *optics);
const dfq_optics_config *dfq_optics_config_of(const dfq_optics *optics);

/* One frame: in [in_height rows of in_width bytes, `stride` bytes apart] (stride >=
 * in_width), 8-bit grey, row 0 at the top -> out [out_height][out_width] intensities in
 * [0, 1] before quantisation. rng is needed (and advanced by out_width * out_height normal
 * draws) only if noise_sigma > 0. DFQ_ERR_INVALID for NULLs or a short stride. */
int dfq_optics_apply_float(const dfq_optics *optics, const uint8_t *in, size_t stride, dfq_rng *rng,
                           float *out);
/* The same, quantised to 8-bit grey (dfq_world_quantize). */
int dfq_optics_apply(const dfq_optics *optics, const uint8_t *in, size_t stride, dfq_rng *rng,
                     uint8_t *out);

#endif
