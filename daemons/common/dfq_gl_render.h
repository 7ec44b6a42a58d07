/* dfq_gl_render.h: the grid world drawn with OpenGL through OSMesa (off-screen, software
 * rasterizer, no display), shared by the render daemon and the tools.
 *
 * The noise-free picture equals lib's reference dfq_world_render() pixel for pixel (the
 * scene is drawn into a float RGBA buffer, so the reference intensities (docs/world.md) 0, 0.25, 0.5, 1 come out
 * exactly); noise and 8-bit quantisation are lib's dfq_world_add_noise/dfq_world_quantize.
 * A renderer owns one OSMesa context and must be used from one thread at a time (it makes
 * its context current on every draw).
 */
#ifndef DFQ_GL_RENDER_H
#define DFQ_GL_RENDER_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_rng.h"
#include "dfq_world.h"

typedef struct dfq_gl_render dfq_gl_render;

/* Largest width or height accepted (the observation message's limit). */
#define DFQ_GL_RENDER_MAX_SIDE 4096

/* Creates a renderer of width x height pixels at pixels_per_metre (the world at the
 * bottom-left corner, as dfq_world_render). Returns 0 and *out, DFQ_ERR_INVALID for
 * sizes outside 1..DFQ_GL_RENDER_MAX_SIDE or ppm < 1, DFQ_ERR_NOMEM, or DFQ_ERR_RENDER if
 * OSMesa cannot make a float RGBA context. On failure *out is NULL and nothing leaks.
 * Unless LP_NUM_THREADS is already set, small images (<= 256 x 256) set it to 0 before
 * the first context is made: llvmpipe's worker threads cost more than they save there. */
int dfq_gl_render_create(int width, int height, int pixels_per_metre, dfq_gl_render **out);
/* Destroys the renderer and its context; NULL is allowed. */
void dfq_gl_render_destroy(dfq_gl_render *r);

int dfq_gl_render_width(const dfq_gl_render *r);
int dfq_gl_render_height(const dfq_gl_render *r);
int dfq_gl_render_ppm(const dfq_gl_render *r);

/* Noise-free image of s: pixels gets width * height floats, row 0 at the top.
 * Returns 0 or DFQ_ERR_RENDER (the context could not be made current). */
int dfq_gl_render_draw(dfq_gl_render *r, dfq_state s, float *pixels);

/* The sensor: draw s, add N(0, sigma^2) per pixel from rng in pixel order (sigma <= 0: no
 * noise, no draws), clip, quantise to bytes (width * height). Returns 0 or DFQ_ERR_RENDER. */
int dfq_gl_render_observe(dfq_gl_render *r, dfq_state s, double sigma, dfq_rng *rng,
                          uint8_t *bytes);

#endif
