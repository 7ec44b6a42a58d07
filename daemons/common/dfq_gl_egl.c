/* dfq_gl_egl.c: the EGL back end of the renderer (dfq_gl_backend.h), for Mesa without OSMesa
 * (25.1 and later): a desktop-GL (compatibility profile) context on Mesa's surfaceless platform
 * (EGL_MESA_platform_surfaceless), made current with no surface (EGL_KHR_surfaceless_context,
 * EGL_KHR_no_config_context), drawing into a framebuffer object with one 32-bit float red
 * renderbuffer, read back with glReadPixels. Needs no display, no GPU and no /dev/dri: unless
 * LIBGL_ALWAYS_SOFTWARE is set already it is set to 1, so Mesa takes llvmpipe, the rasterizer
 * of the OSMesa back end, even where a GPU exists.
 *
 * All renderers of the process share one EGLDisplay, initialised with the first and kept
 * until the process ends: eglTerminate would end every context of the display, and it
 * unloads Mesa's driver, which leaves a few hundred bytes behind on each cycle.
 */
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_gl_backend.h"

typedef struct egl_state {
    EGLContext ctx;
    float *frame; /* height x width red values, row 0 at the bottom: glReadPixels' output */
} egl_state;

static pthread_once_t display_once = PTHREAD_ONCE_INIT;
static EGLDisplay display = EGL_NO_DISPLAY; /* stays EGL_NO_DISPLAY if it cannot be made */

/* 1 if the space-separated list has the word. */
static int has_extension(const char *list, const char *word)
{
    size_t n = strlen(word);
    for (const char *p = list; p && (p = strstr(p, word)) != NULL; p += n)
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0'))
            return 1;
    return 0;
}

static void display_init(void)
{
    setenv("LIBGL_ALWAYS_SOFTWARE", "1", 0);
    if (!has_extension(eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS),
                       "EGL_MESA_platform_surfaceless"))
        return;
    EGLDisplay d = eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL);
    if (d == EGL_NO_DISPLAY || !eglInitialize(d, NULL, NULL))
        return;
    const char *ext = eglQueryString(d, EGL_EXTENSIONS);
    if (has_extension(ext, "EGL_KHR_surfaceless_context") &&
        has_extension(ext, "EGL_KHR_no_config_context"))
        display = d;
    else
        eglTerminate(d);
}

static int egl_make_current(dfq_gl_render *r)
{
    egl_state *e = r->impl;
    return eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, e->ctx) ? 0 : DFQ_ERR_RENDER;
}

static dfq_gl_proc egl_proc(const char *name) { return (dfq_gl_proc)eglGetProcAddress(name); }

/* The off-screen target in the current context: a framebuffer object whose colour attachment
 * is a width x height GL_R32F renderbuffer. Context-owned, freed with the context. */
static int make_target(dfq_gl_render *r)
{
    const dfq_gl_api *gl = &r->gl;
    GLuint rb = 0, fbo = 0;
    gl->GenRenderbuffers(1, &rb);
    gl->BindRenderbuffer(GL_RENDERBUFFER, rb);
    gl->RenderbufferStorage(GL_RENDERBUFFER, GL_R32F, r->width, r->height);
    gl->GenFramebuffers(1, &fbo);
    gl->BindFramebuffer(GL_FRAMEBUFFER, fbo);
    gl->FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb);
    gl->PixelStorei(GL_PACK_ALIGNMENT, 1);
    if (gl->CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE ||
        gl->GetError() != GL_NO_ERROR)
        return DFQ_ERR_RENDER;
    return 0;
}

static int egl_open(dfq_gl_render *r)
{
    egl_state *e = dfq_calloc(1, sizeof *e);
    if (!e)
        return DFQ_ERR_NOMEM;
    r->impl = e;
    e->ctx = EGL_NO_CONTEXT;
    e->frame = dfq_alloc((size_t)r->width * (size_t)r->height * sizeof(float));
    if (!e->frame)
        return DFQ_ERR_NOMEM;
    if (pthread_once(&display_once, display_init) != 0 || display == EGL_NO_DISPLAY)
        return DFQ_ERR_RENDER;
    if (!eglBindAPI(EGL_OPENGL_API) ||
        (e->ctx = eglCreateContext(display, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, NULL)) ==
            EGL_NO_CONTEXT ||
        egl_make_current(r))
        return DFQ_ERR_RENDER;
    int rc = dfq_gl_api_load(&r->gl, egl_proc);
    return rc ? rc : make_target(r);
}

static int egl_frame(dfq_gl_render *r, const float **bottom_up, size_t *stride)
{
    egl_state *e = r->impl;
    r->gl.ReadPixels(0, 0, r->width, r->height, GL_RED, GL_FLOAT, e->frame);
    *bottom_up = e->frame;
    *stride = 1;
    return r->gl.GetError() == GL_NO_ERROR ? 0 : DFQ_ERR_RENDER;
}

static void egl_close(dfq_gl_render *r)
{
    egl_state *e = r->impl;
    if (!e)
        return;
    if (e->ctx != EGL_NO_CONTEXT) {
        if (eglGetCurrentContext() == e->ctx)
            eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        eglDestroyContext(display, e->ctx);
    }
    dfq_free(e->frame);
    dfq_free(e);
    r->impl = NULL;
}

const dfq_gl_backend_ops dfq_gl_egl_ops = {egl_open, egl_make_current, egl_frame, egl_close};
