/* dfq_gl_render.h: the grid world drawn with OpenGL off-screen (Mesa's llvmpipe software
 * rasterizer, no display, no GPU), shared by the render daemon and the tools. Two back ends,
 * chosen when the build is configured (DFQ_GL_BACKEND, see docs/render.md) and, among those
 * built, at run time by the environment variable DFQ_GL: OSMesa ("osmesa", the default where
 * it is built) and EGL surfaceless with a framebuffer object ("egl", for Mesa 25.1 and later,
 * which have no OSMesa).
 *
 * The noise-free picture equals lib's reference dfq_world_render() pixel for pixel (the
 * scene is drawn into a 32-bit float framebuffer, so the reference intensities (docs/world.md)
 * 0, 0.25, 0.5, 1 come out exactly), with either back end; noise and 8-bit quantisation are
 * lib's dfq_world_add_noise/dfq_world_quantize. A renderer owns one GL context and must be
 * used from the thread that created it (EGL cannot make a context current in a second thread
 * while the first holds it); a draw makes its context current when another renderer's is.
 */
#ifndef DFQ_GL_RENDER_H
#define DFQ_GL_RENDER_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_rng.h"
#include "dfq_world.h"

typedef struct dfq_gl_render dfq_gl_render;

/* The back ends. DFQ_GL_AUTO: the one DFQ_GL names ("osmesa" or "egl"), or the build's default
 * (OSMesa if built, else EGL) when DFQ_GL is unset or empty. */
typedef enum dfq_gl_backend { DFQ_GL_AUTO = 0, DFQ_GL_OSMESA = 1, DFQ_GL_EGL = 2 } dfq_gl_backend;

/* 1 if back end b (DFQ_GL_OSMESA or DFQ_GL_EGL) is built into this program, else 0. */
int dfq_gl_backend_built(dfq_gl_backend b);
/* "osmesa", "egl", or "auto". */
const char *dfq_gl_backend_name(dfq_gl_backend b);
/* Resolves DFQ_GL_AUTO as described above. Returns 0, or DFQ_ERR_INVALID (and *out
 * DFQ_GL_AUTO) if the result is not built into this program (DFQ_GL names no back end of
 * this build, or b is one that is not built). */
int dfq_gl_backend_resolve(dfq_gl_backend b, dfq_gl_backend *out);
/* For messages: which back end dfq_gl_render_create() takes ("osmesa", "egl"), or a sentence
 * saying that DFQ_GL names none of this build's. A static string. */
const char *dfq_gl_backend_chosen(void);

/* Largest width or height accepted (the observation message's limit). */
#define DFQ_GL_RENDER_MAX_SIDE 4096

/* Creates a renderer of width x height pixels at pixels_per_metre (the world at the
 * bottom-left corner, as dfq_world_render) with back end DFQ_GL_AUTO. Returns 0 and *out,
 * DFQ_ERR_INVALID for sizes outside 1..DFQ_GL_RENDER_MAX_SIDE, ppm < 1 or a DFQ_GL naming no
 * back end of this build, DFQ_ERR_NOMEM, or DFQ_ERR_RENDER if the back end cannot make a
 * context with a float framebuffer. On failure *out is NULL and nothing leaks.
 * Unless LP_NUM_THREADS is already set, small images (<= 256 x 256) set it to 0 before
 * the first context is made: llvmpipe's worker threads cost more than they save there. */
int dfq_gl_render_create(int width, int height, int pixels_per_metre, dfq_gl_render **out);
/* The same with a given back end (DFQ_ERR_INVALID if it is not built). */
int dfq_gl_render_create_with(dfq_gl_backend backend, int width, int height, int pixels_per_metre,
                              dfq_gl_render **out);
/* Destroys the renderer and its context; NULL is allowed. */
void dfq_gl_render_destroy(dfq_gl_render *r);

int dfq_gl_render_width(const dfq_gl_render *r);
int dfq_gl_render_height(const dfq_gl_render *r);
int dfq_gl_render_ppm(const dfq_gl_render *r);
/* DFQ_GL_OSMESA or DFQ_GL_EGL. */
dfq_gl_backend dfq_gl_render_backend(const dfq_gl_render *r);

/* Noise-free image of s: pixels gets width * height floats, row 0 at the top.
 * Returns 0 or DFQ_ERR_RENDER (the context could not be made current). */
int dfq_gl_render_draw(dfq_gl_render *r, dfq_state s, float *pixels);

/* The sensor: draw s, add N(0, sigma^2) per pixel from rng in pixel order (sigma <= 0: no
 * noise, no draws), clip, quantise to bytes (width * height). Returns 0 or DFQ_ERR_RENDER. */
int dfq_gl_render_observe(dfq_gl_render *r, dfq_state s, double sigma, dfq_rng *rng,
                          uint8_t *bytes);

#endif
