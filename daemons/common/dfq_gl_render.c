/* dfq_gl_render.c: the renderer of the grid world (see dfq_gl_render.h): the choice of back
 * end, the scene, and the read-back; the contexts are the back ends' (dfq_gl_backend.h).
 *
 * An orthographic projection maps one unit to one pixel, with pixel (c, b) (column c,
 * row b counted from the bottom) covering [c, c+1) x [b, b+1). Every quad has integer
 * corners, so GL's pixel-centre sampling rule covers exactly the pixels whose centres lie
 * inside it, with no ambiguity. GL's framebuffer has row 0 at the bottom; the output flips
 * it so that row 0 is the top of the world, as dfq_world_render.
 */
#include "dfq_gl_render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_gl_backend.h"

#if !defined(DFQ_GL_HAVE_OSMESA) && !defined(DFQ_GL_HAVE_EGL)
#error "no GL back end: define DFQ_GL_HAVE_OSMESA and/or DFQ_GL_HAVE_EGL (daemons/common/CMakeLists.txt)"
#endif

/* The renderer whose context this thread made current last (NULL: none of ours). OSMesa and
 * Mesa's EGL share one current-context slot (libglapi), so a draw re-binds its own context
 * whenever another renderer, of either back end, drew in between. */
static _Thread_local const dfq_gl_render *current;

int dfq_gl_backend_built(dfq_gl_backend b)
{
#ifdef DFQ_GL_HAVE_OSMESA
    if (b == DFQ_GL_OSMESA)
        return 1;
#endif
#ifdef DFQ_GL_HAVE_EGL
    if (b == DFQ_GL_EGL)
        return 1;
#endif
    return 0;
}

const char *dfq_gl_backend_name(dfq_gl_backend b)
{
    return b == DFQ_GL_OSMESA ? "osmesa" : b == DFQ_GL_EGL ? "egl" : "auto";
}

int dfq_gl_backend_resolve(dfq_gl_backend b, dfq_gl_backend *out)
{
    *out = DFQ_GL_AUTO;
    if (b == DFQ_GL_AUTO) {
        const char *env = getenv("DFQ_GL");
        if (!env || !*env)
            b = dfq_gl_backend_built(DFQ_GL_OSMESA) ? DFQ_GL_OSMESA : DFQ_GL_EGL;
        else if (!strcmp(env, "osmesa"))
            b = DFQ_GL_OSMESA;
        else if (!strcmp(env, "egl"))
            b = DFQ_GL_EGL;
    }
    if (!dfq_gl_backend_built(b))
        return DFQ_ERR_INVALID;
    *out = b;
    return 0;
}

/* The back ends built, as dfq_gl_backend_chosen() lists them. */
#if defined(DFQ_GL_HAVE_OSMESA) && defined(DFQ_GL_HAVE_EGL)
#define DFQ_GL_BUILT "osmesa egl"
#elif defined(DFQ_GL_HAVE_OSMESA)
#define DFQ_GL_BUILT "osmesa"
#else
#define DFQ_GL_BUILT "egl"
#endif

const char *dfq_gl_backend_chosen(void)
{
    dfq_gl_backend b;
    if (dfq_gl_backend_resolve(DFQ_GL_AUTO, &b))
        return "DFQ_GL names no back end of this build, which has: " DFQ_GL_BUILT;
    return dfq_gl_backend_name(b);
}

int dfq_gl_api_load(dfq_gl_api *api, dfq_gl_proc_loader get)
{
#define DFQ_GL_LOAD(ret, name, params)                                                        \
    if (!(api->name = (ret(*) params)get("gl" #name)))                                        \
        return DFQ_ERR_RENDER;
    DFQ_GL_FUNCTIONS(DFQ_GL_LOAD)
#undef DFQ_GL_LOAD
    return 0;
}

static const dfq_gl_backend_ops *backend_ops(dfq_gl_backend b)
{
#ifdef DFQ_GL_HAVE_OSMESA
    if (b == DFQ_GL_OSMESA)
        return &dfq_gl_osmesa_ops;
#endif
#ifdef DFQ_GL_HAVE_EGL
    if (b == DFQ_GL_EGL)
        return &dfq_gl_egl_ops;
#endif
    return NULL;
}

/* The fixed state of the scene, set once in the new (current) context. */
static int setup_scene(dfq_gl_render *r)
{
    const dfq_gl_api *gl = &r->gl;
    gl->Viewport(0, 0, r->width, r->height);
    gl->MatrixMode(GL_PROJECTION);
    gl->LoadIdentity();
    gl->Ortho(0.0, (double)r->width, 0.0, (double)r->height, -1.0, 1.0);
    gl->MatrixMode(GL_MODELVIEW);
    gl->LoadIdentity();
    gl->Disable(GL_DITHER);
    gl->Disable(GL_BLEND);
    gl->Disable(GL_DEPTH_TEST);
    gl->Disable(GL_LIGHTING);
    gl->ShadeModel(GL_FLAT);
    gl->ClearColor(DFQ_WORLD_FLOOR, DFQ_WORLD_FLOOR, DFQ_WORLD_FLOOR, 1.0f);
    return gl->GetError() == GL_NO_ERROR ? 0 : DFQ_ERR_RENDER;
}

int dfq_gl_render_create_with(dfq_gl_backend backend, int width, int height, int pixels_per_metre,
                              dfq_gl_render **out)
{
    *out = NULL;
    if (width < 1 || height < 1 || width > DFQ_GL_RENDER_MAX_SIDE ||
        height > DFQ_GL_RENDER_MAX_SIDE || pixels_per_metre < 1)
        return DFQ_ERR_INVALID;
    dfq_gl_backend b;
    if (dfq_gl_backend_resolve(backend, &b))
        return DFQ_ERR_INVALID;
    if ((long)width * height <= 256L * 256L)
        setenv("LP_NUM_THREADS", "0", 0);
    dfq_gl_render *r = dfq_calloc(1, sizeof *r);
    if (!r)
        return DFQ_ERR_NOMEM;
    r->width = width;
    r->height = height;
    r->ppm = pixels_per_metre;
    r->backend = b;
    r->ops = backend_ops(b);
    r->grey = dfq_alloc((size_t)width * (size_t)height * sizeof(float));
    int rc = r->grey ? r->ops->open(r) : DFQ_ERR_NOMEM;
    if (!rc) {
        current = r;
        rc = setup_scene(r);
    }
    if (rc) {
        dfq_gl_render_destroy(r);
        return rc;
    }
    *out = r;
    return 0;
}

int dfq_gl_render_create(int width, int height, int pixels_per_metre, dfq_gl_render **out)
{
    return dfq_gl_render_create_with(DFQ_GL_AUTO, width, height, pixels_per_metre, out);
}

void dfq_gl_render_destroy(dfq_gl_render *r)
{
    if (!r)
        return;
    if (r->ops)
        r->ops->close(r);
    current = NULL; /* closing may have unbound the shared slot, whoever held it */
    dfq_free(r->grey);
    dfq_free(r);
}

int dfq_gl_render_width(const dfq_gl_render *r) { return r->width; }
int dfq_gl_render_height(const dfq_gl_render *r) { return r->height; }
int dfq_gl_render_ppm(const dfq_gl_render *r) { return r->ppm; }
dfq_gl_backend dfq_gl_render_backend(const dfq_gl_render *r) { return r->backend; }

/* An axis-aligned quad [x0, x1) x [y0, y1) in pixel units, in one grey intensity. */
static void quad(const dfq_gl_api *gl, double x0, double y0, double x1, double y1, float v)
{
    gl->Color3f(v, v, v);
    gl->Vertex2d(x0, y0);
    gl->Vertex2d(x1, y0);
    gl->Vertex2d(x1, y1);
    gl->Vertex2d(x0, y1);
}

int dfq_gl_render_draw(dfq_gl_render *r, dfq_state s, float *pixels)
{
    if (current != r) {
        if (r->ops->make_current(r))
            return DFQ_ERR_RENDER;
        current = r;
    }
    const dfq_gl_api *gl = &r->gl;
    const double ppm = r->ppm;
    gl->Clear(GL_COLOR_BUFFER_BIT);
    gl->Begin(GL_QUADS);
    for (int row = 0; row < DFQ_WORLD_CELLS; row++)
        for (int col = 0; col < DFQ_WORLD_CELLS; col++) {
            if (dfq_world_cell_is_wall(col, row))
                quad(gl, col * ppm, row * ppm, (col + 1) * ppm, (row + 1) * ppm, DFQ_WORLD_WALL);
            else if (dfq_world_cell_is_goal(col, row))
                quad(gl, col * ppm, row * ppm, (col + 1) * ppm, (row + 1) * ppm, DFQ_WORLD_GOAL);
        }
    /* The agent last: 3 x 3 pixels centred on pixel (floor(ppm x), floor(ppm y)). */
    double ax = floor(ppm * s.x), ay = floor(ppm * s.y);
    if (ax > -2.0 && ax < r->width + 1.0 && ay > -2.0 && ay < r->height + 1.0)
        quad(gl, ax - 1.0, ay - 1.0, ax + 2.0, ay + 2.0, DFQ_WORLD_AGENT);
    gl->End();
    const float *src;
    size_t stride;
    if (gl->GetError() != GL_NO_ERROR || r->ops->frame(r, &src, &stride))
        return DFQ_ERR_RENDER;
    /* src: height x width pixels of stride floats, bottom row first -> pixels: height x
     * width, top row first */
    const size_t w = (size_t)r->width, h = (size_t)r->height;
    for (size_t row = 0; row < h; row++) {
        const float *line = src + (h - 1 - row) * w * stride;
        float *dst = pixels + row * w;
        for (size_t c = 0; c < w; c++)
            dst[c] = line[stride * c];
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
