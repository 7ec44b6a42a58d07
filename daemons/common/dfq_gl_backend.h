/* dfq_gl_backend.h: inside the renderer (not for its users): what dfq_gl_render.c asks of an
 * OpenGL back end (OSMesa in dfq_gl_osmesa.c, EGL surfaceless in dfq_gl_egl.c) and the table
 * of GL functions the scene is drawn with.
 *
 * The GL functions are loaded through the back end's GetProcAddress rather than linked: both
 * back ends can then live in one program (libOSMesa exports its own gl* symbols, which would
 * clash with libOpenGL's), and neither needs a GL library at link time.
 */
#ifndef DFQ_GL_BACKEND_H
#define DFQ_GL_BACKEND_H

#include <GL/gl.h>
#include <GL/glext.h>
#include <stddef.h>

#include "dfq_gl_render.h"

typedef void (*dfq_gl_proc)(void);
typedef dfq_gl_proc (*dfq_gl_proc_loader)(const char *name);

/* X(return type, name without "gl", parameter list): every GL function the renderer uses. The
 * framebuffer-object ones (GL 3.0) serve the EGL back end's off-screen target. */
#define DFQ_GL_FUNCTIONS(X)                                                              \
    X(void, Viewport, (GLint, GLint, GLsizei, GLsizei))                                  \
    X(void, MatrixMode, (GLenum))                                                        \
    X(void, LoadIdentity, (void))                                                        \
    X(void, Ortho, (GLdouble, GLdouble, GLdouble, GLdouble, GLdouble, GLdouble))         \
    X(void, Disable, (GLenum))                                                           \
    X(void, ShadeModel, (GLenum))                                                        \
    X(void, ClearColor, (GLfloat, GLfloat, GLfloat, GLfloat))                            \
    X(void, Clear, (GLbitfield))                                                         \
    X(void, Begin, (GLenum))                                                             \
    X(void, End, (void))                                                                 \
    X(void, Color3f, (GLfloat, GLfloat, GLfloat))                                        \
    X(void, Vertex2d, (GLdouble, GLdouble))                                              \
    X(void, Finish, (void))                                                              \
    X(GLenum, GetError, (void))                                                          \
    X(void, PixelStorei, (GLenum, GLint))                                                \
    X(void, ReadPixels, (GLint, GLint, GLsizei, GLsizei, GLenum, GLenum, void *))        \
    X(void, GenRenderbuffers, (GLsizei, GLuint *))                                       \
    X(void, BindRenderbuffer, (GLenum, GLuint))                                          \
    X(void, RenderbufferStorage, (GLenum, GLenum, GLsizei, GLsizei))                     \
    X(void, GenFramebuffers, (GLsizei, GLuint *))                                        \
    X(void, BindFramebuffer, (GLenum, GLuint))                                           \
    X(void, FramebufferRenderbuffer, (GLenum, GLenum, GLenum, GLuint))                   \
    X(GLenum, CheckFramebufferStatus, (GLenum))

typedef struct dfq_gl_api {
#define DFQ_GL_FIELD(ret, name, params) ret (*name) params;
    DFQ_GL_FUNCTIONS(DFQ_GL_FIELD)
#undef DFQ_GL_FIELD
} dfq_gl_api;

/* Fills api through get ("glViewport", ...); 0, or DFQ_ERR_RENDER if one is missing. */
int dfq_gl_api_load(dfq_gl_api *api, dfq_gl_proc_loader get);

typedef struct dfq_gl_backend_ops dfq_gl_backend_ops;

struct dfq_gl_render {
    int width, height, ppm;
    dfq_gl_backend backend;
    const dfq_gl_backend_ops *ops;
    void *impl;  /* the back end's state */
    dfq_gl_api gl;
    float *grey; /* height x width, row 0 at the top: scratch for observe() */
};

struct dfq_gl_backend_ops {
    /* Makes a context current whose framebuffer is r->width x r->height floats (at least the
     * red channel), loads r->gl and keeps its state in r->impl. Returns 0, DFQ_ERR_NOMEM or
     * DFQ_ERR_RENDER; after a failure close() releases what was made. */
    int (*open)(dfq_gl_render *r);
    /* Makes r's context current again (another renderer's may have been); 0 or DFQ_ERR_RENDER. */
    int (*make_current)(dfq_gl_render *r);
    /* The frame just drawn (r current), finished: *bottom_up points at the red value of pixel (0, 0), row 0
     * at the bottom, *stride floats from one pixel's red to the next. 0 or DFQ_ERR_RENDER. */
    int (*frame)(dfq_gl_render *r, const float **bottom_up, size_t *stride);
    /* Releases the context (unbinding it first if it is current) and r->impl; r->impl may be
     * NULL or half made. */
    void (*close)(dfq_gl_render *r);
};

#ifdef DFQ_GL_HAVE_OSMESA
extern const dfq_gl_backend_ops dfq_gl_osmesa_ops;
#endif
#ifdef DFQ_GL_HAVE_EGL
extern const dfq_gl_backend_ops dfq_gl_egl_ops;
#endif

#endif
