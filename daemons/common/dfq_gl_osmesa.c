/* dfq_gl_osmesa.c: the OSMesa back end of the renderer (dfq_gl_backend.h): a context that
 * draws into a float RGBA buffer in our memory, which is the frame itself (no read-back).
 * OSMesa left Mesa in release 25.1; dfq_gl_egl.c is the back end for systems without it.
 */
#include <GL/osmesa.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_gl_backend.h"

typedef struct osmesa_state {
    OSMesaContext ctx;
    float *rgba; /* height x width x 4, row 0 at the bottom: OSMesa's framebuffer */
} osmesa_state;

static int osmesa_make_current(dfq_gl_render *r)
{
    osmesa_state *o = r->impl;
    return OSMesaMakeCurrent(o->ctx, o->rgba, GL_FLOAT, r->width, r->height) ? 0 : DFQ_ERR_RENDER;
}

static dfq_gl_proc osmesa_proc(const char *name) { return (dfq_gl_proc)OSMesaGetProcAddress(name); }

static int osmesa_open(dfq_gl_render *r)
{
    osmesa_state *o = dfq_calloc(1, sizeof *o);
    if (!o)
        return DFQ_ERR_NOMEM;
    r->impl = o;
    o->rgba = dfq_alloc((size_t)r->width * (size_t)r->height * 4 * sizeof(float));
    if (!o->rgba)
        return DFQ_ERR_NOMEM;
    o->ctx = OSMesaCreateContextExt(OSMESA_RGBA, 0, 0, 0, NULL);
    if (!o->ctx || osmesa_make_current(r))
        return DFQ_ERR_RENDER;
    return dfq_gl_api_load(&r->gl, osmesa_proc);
}

static int osmesa_frame(dfq_gl_render *r, const float **bottom_up, size_t *stride)
{
    r->gl.Finish(); /* the drawing reaches our buffer */
    *bottom_up = ((osmesa_state *)r->impl)->rgba;
    *stride = 4;
    return 0;
}

static void osmesa_close(dfq_gl_render *r)
{
    osmesa_state *o = r->impl;
    if (!o)
        return;
    if (o->ctx) {
        if (OSMesaGetCurrentContext() == o->ctx) /* unbind first, so Mesa frees the framebuffer */
            OSMesaMakeCurrent(NULL, NULL, 0, 0, 0);
        OSMesaDestroyContext(o->ctx);
    }
    dfq_free(o->rgba);
    dfq_free(o);
    r->impl = NULL;
}

const dfq_gl_backend_ops dfq_gl_osmesa_ops = {osmesa_open, osmesa_make_current, osmesa_frame,
                                              osmesa_close};
