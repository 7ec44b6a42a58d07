/* dfq_gl_render.c: OSMesa renderer of the grid world (see dfq_gl_render.h).
 *
 * An orthographic projection maps one unit to one pixel, with pixel (c, b) (column c,
 * row b counted from the bottom) covering [c, c+1) x [b, b+1). Every quad has integer
 * corners, so GL's pixel-centre sampling rule covers exactly the pixels whose centres lie
 * inside it, with no ambiguity. OSMesa's buffer has row 0 at the bottom; the output flips
 * it so that row 0 is the top of the world, as dfq_world_render.
 */
#include "dfq_gl_render.h"

#include <GL/gl.h>
#include <GL/osmesa.h>
#include <math.h>
#include <stdlib.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

struct dfq_gl_render {
    int width, height, ppm;
    OSMesaContext ctx;
    float *rgba;  /* height x width x 4, row 0 at the bottom (OSMesa's framebuffer) */
    float *grey;  /* height x width, row 0 at the top: scratch for observe() */
};

int dfq_gl_render_create(int width, int height, int pixels_per_metre, dfq_gl_render **out)
{
    *out = NULL;
    if (width < 1 || height < 1 || width > DFQ_GL_RENDER_MAX_SIDE ||
        height > DFQ_GL_RENDER_MAX_SIDE || pixels_per_metre < 1)
        return DFQ_ERR_INVALID;
    if ((long)width * height <= 256L * 256L)
        setenv("LP_NUM_THREADS", "0", 0);
    dfq_gl_render *r = dfq_calloc(1, sizeof *r);
    if (!r)
        return DFQ_ERR_NOMEM;
    r->width = width;
    r->height = height;
    r->ppm = pixels_per_metre;
    size_t n = (size_t)width * (size_t)height;
    r->rgba = dfq_alloc(n * 4 * sizeof(float));
    r->grey = dfq_alloc(n * sizeof(float));
    if (!r->rgba || !r->grey) {
        dfq_gl_render_destroy(r);
        return DFQ_ERR_NOMEM;
    }
    r->ctx = OSMesaCreateContextExt(OSMESA_RGBA, 0, 0, 0, NULL);
    if (!r->ctx || !OSMesaMakeCurrent(r->ctx, r->rgba, GL_FLOAT, width, height)) {
        dfq_gl_render_destroy(r);
        return DFQ_ERR_RENDER;
    }
    glViewport(0, 0, width, height);
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glOrtho(0.0, (double)width, 0.0, (double)height, -1.0, 1.0);
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glDisable(GL_DITHER);
    glDisable(GL_BLEND);
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_LIGHTING);
    glShadeModel(GL_FLAT);
    glClearColor(DFQ_WORLD_FLOOR, DFQ_WORLD_FLOOR, DFQ_WORLD_FLOOR, 1.0f);
    if (glGetError() != GL_NO_ERROR) {
        dfq_gl_render_destroy(r);
        return DFQ_ERR_RENDER;
    }
    *out = r;
    return 0;
}

void dfq_gl_render_destroy(dfq_gl_render *r)
{
    if (!r)
        return;
    if (r->ctx) {
        if (OSMesaGetCurrentContext() == r->ctx) /* unbind first, so Mesa frees the framebuffer */
            OSMesaMakeCurrent(NULL, NULL, 0, 0, 0);
        OSMesaDestroyContext(r->ctx);
    }
    dfq_free(r->rgba);
    dfq_free(r->grey);
    dfq_free(r);
}

int dfq_gl_render_width(const dfq_gl_render *r) { return r->width; }
int dfq_gl_render_height(const dfq_gl_render *r) { return r->height; }
int dfq_gl_render_ppm(const dfq_gl_render *r) { return r->ppm; }

/* An axis-aligned quad [x0, x1) x [y0, y1) in pixel units, in one grey intensity. */
static void quad(double x0, double y0, double x1, double y1, float v)
{
    glColor3f(v, v, v);
    glVertex2d(x0, y0);
    glVertex2d(x1, y0);
    glVertex2d(x1, y1);
    glVertex2d(x0, y1);
}

int dfq_gl_render_draw(dfq_gl_render *r, dfq_state s, float *pixels)
{
    if (OSMesaGetCurrentContext() != r->ctx &&
        !OSMesaMakeCurrent(r->ctx, r->rgba, GL_FLOAT, r->width, r->height))
        return DFQ_ERR_RENDER;
    const double ppm = r->ppm;
    glClear(GL_COLOR_BUFFER_BIT);
    glBegin(GL_QUADS);
    for (int row = 0; row < DFQ_WORLD_CELLS; row++)
        for (int col = 0; col < DFQ_WORLD_CELLS; col++) {
            if (dfq_world_cell_is_wall(col, row))
                quad(col * ppm, row * ppm, (col + 1) * ppm, (row + 1) * ppm, DFQ_WORLD_WALL);
            else if (dfq_world_cell_is_goal(col, row))
                quad(col * ppm, row * ppm, (col + 1) * ppm, (row + 1) * ppm, DFQ_WORLD_GOAL);
        }
    /* The agent last: 3 x 3 pixels centred on pixel (floor(ppm x), floor(ppm y)). */
    double ax = floor(ppm * s.x), ay = floor(ppm * s.y);
    if (ax > -2.0 && ax < r->width + 1.0 && ay > -2.0 && ay < r->height + 1.0)
        quad(ax - 1.0, ay - 1.0, ax + 2.0, ay + 2.0, DFQ_WORLD_AGENT);
    glEnd();
    glFinish();
    if (glGetError() != GL_NO_ERROR)
        return DFQ_ERR_RENDER;
    /* rgba: height x width x 4, bottom row first -> pixels: height x width, top row first */
    const size_t w = (size_t)r->width, h = (size_t)r->height;
    for (size_t row = 0; row < h; row++) {
        const float *src = r->rgba + (h - 1 - row) * w * 4;
        float *dst = pixels + row * w;
        for (size_t c = 0; c < w; c++)
            dst[c] = src[4 * c];
    }
    return 0;
}

int dfq_gl_render_observe(dfq_gl_render *r, dfq_state s, double sigma, dfq_rng *rng,
                          uint8_t *bytes)
{
    int rc = dfq_gl_render_draw(r, s, r->grey);
    if (rc)
        return rc;
    size_t n = (size_t)r->width * (size_t)r->height;
    dfq_world_add_noise(r->grey, n, sigma, rng);
    dfq_world_quantize(r->grey, n, bytes);
    return 0;
}
