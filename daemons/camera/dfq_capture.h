/* dfq_capture.h: the C face of the camera daemon's only C++ (dfq_capture.cpp, OpenCV's videoio):
 * frames from whatever OpenCV opens, converted to 8-bit grey, and grey video files written for
 * tests and recordings. Nothing else in the project sees OpenCV.
 *
 * Sources: a string of digits is a device index (V4L2 by default); a string containing '!'
 * is a GStreamer pipeline (" ! videoconvert ! video/x-raw,format=BGR ! appsink max-buffers=1
 * drop=true sync=false" is appended when it names no appsink: colour frames, converted to grey
 * here at full range; GStreamer's own GRAY8 conversion gives limited-range luma, 16..235);
 * anything else is a path (a video file, /dev/videoN) or a URL, opened by the backend OpenCV
 * picks (or the one asked for).
 *
 * A capture is used from one thread at a time. Functions that can fail fill `err` (may be
 * NULL) with a one-line reason.
 */
#ifndef DFQ_CAPTURE_H
#define DFQ_CAPTURE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum dfq_capture_backend {
    DFQ_CAPTURE_AUTO = 0,
    DFQ_CAPTURE_V4L2,
    DFQ_CAPTURE_GSTREAMER,
    DFQ_CAPTURE_FFMPEG
} dfq_capture_backend;

/* What to ask a device for; 0 leaves a setting as the device has it. */
typedef struct dfq_capture_request {
    int width, height;
    double fps;
    char fourcc[5]; /* e.g. "MJPG"; empty: the device's */
} dfq_capture_request;

typedef struct dfq_capture dfq_capture;

/* Silences OpenCV's own logging below errors (its GStreamer backend warns about properties
 * a live source does not have). Call once before opening. */
void dfq_capture_quiet(void);

/* Opens source with backend; req may be NULL. Returns 0 and *out, or -1 (*out NULL) with the
 * reason in err (for a file or device path that does not exist, the operating system's). */
int dfq_capture_open(dfq_capture **out, const char *source, dfq_capture_backend backend,
                     const dfq_capture_request *req, char *err, size_t err_size);
/* Closes and frees; NULL is allowed. */
void dfq_capture_close(dfq_capture *c);

/* Blocks for the next frame and converts it to 8-bit grey: *pixels (valid until the next
 * read or close) holds *height rows of *width bytes, *stride bytes apart; *stamp_ms gets the
 * frame's own timestamp in milliseconds as the backend reports it (GStreamer: the running
 * time at which the source took it; V4L2: the driver's buffer time; files: the position in
 * the file), or NaN if it reports none. Returns 1, or 0 when the source has ended or failed
 * (then it should be closed and opened again). */
int dfq_capture_read(dfq_capture *c, const uint8_t **pixels, int *width, int *height, size_t *stride,
                     double *stamp_ms);

/* The frame rate the source reports (0 if it does not), whether it is a file with a known
 * number of frames, and the name of the backend OpenCV used ("V4L2", "GSTREAMER", ...). */
double dfq_capture_fps(const dfq_capture *c);
int dfq_capture_is_file(const dfq_capture *c);
const char *dfq_capture_backend_name(const dfq_capture *c);


typedef struct dfq_video_writer dfq_video_writer;

/* A grey video file of width x height at fps, codec fourcc ("FFV1", lossless, by default
 * when NULL; "MJPG" ...), container from the path's extension (.avi, .mkv ...). 0 or -1. */
int dfq_video_writer_open(dfq_video_writer **out, const char *path, const char *fourcc, double fps, int width,
                          int height, char *err, size_t err_size);
/* Appends one frame: grey [height][width]. 0 or -1. */
int dfq_video_writer_write(dfq_video_writer *w, const uint8_t *grey);
/* Finishes the file and frees; NULL is allowed. */
void dfq_video_writer_close(dfq_video_writer *w);

#ifdef __cplusplus
}
#endif

#endif
