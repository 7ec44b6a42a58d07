/* dfq_video.c: dfq-video, the observations of an LCM log (dfq-render's, dfq-camera's or
 * dfq-dataset's, recorded with lcm-logger) as a grey video file, through OpenCV
 * (daemons/camera/dfq_capture.h): a recording to look at, or a source for dfq-camera. FFV1
 * (lossless) by default, so that dfq-camera gets the very pixels back. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_capture.h"
#include "dfq_cli.h"
#include "dfq_obslog.h"
#include "dfq_options.h"
#include "dfq_rundir.h"

#define PROGRAM "dfq-video"

typedef struct video_options {
    const char *log, *out, *channel, *fourcc;
    double fps;
    long scale;
} video_options;

#define S video_options
static const dfq_opt video_table[] = {
    DFQ_OPT_STRING_ENTRY(S, log, "log", "LOG", "LCM log with observation_t events (required)"),
    DFQ_OPT_STRING_ENTRY(S, channel, "channel", "CH", "their channel (default DFQ_OBSERVATION)"),
    DFQ_OPT_STRING_ENTRY(S, out, "out", "FILE", "the video file (required)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, S, fps, "fps", 0.1, 1000, "F", "frame rate"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, scale, "scale", 1, 64, "N", "enlarge every pixel to N x N"),
    DFQ_OPT_STRING_ENTRY(S, fourcc, "fourcc", "CODE",
                         "codec, 4 characters (FFV1: lossless; MJPG, XVID ... lossy)"),
};
#undef S

/* Writes the video of o->log into o->out (checked writable first; a damaged log is refused,
 * as dfq-train-ae refuses it): 0, or 1 with the reason on stderr. */
static int write_video(const video_options *o)
{
    const char *logp = o->log, *out = o->out, *channel = o->channel, *fourcc = o->fourcc;
    const double fps = o->fps;
    const long scale = o->scale;
    dfq_obslog log;
    if (dfq_rundir_check_writable(PROGRAM, out) || dfq_obslog_read_whole(PROGRAM, logp, channel, &log))
        return 1;
    int rc = 0;
    const int w = log.width * (int)scale, h = log.height * (int)scale;
    uint8_t *frame = malloc((size_t)w * (size_t)h);
    dfq_video_writer *vw = NULL;
    char err[256];
    if (!frame || dfq_video_writer_open(&vw, out, fourcc, fps, w, h, err, sizeof err)) {
        fprintf(stderr, PROGRAM ": %s\n", frame ? err : "out of memory");
        free(frame);
        dfq_obslog_free(&log);
        return 1;
    }
    const size_t n = (size_t)log.width * (size_t)log.height;
    for (size_t k = 0; k < log.count && !rc; k++) {
        const uint8_t *src = log.pixels + k * n;
        for (int r = 0; r < h; r++)
            for (int c = 0; c < w; c++)
                frame[(size_t)r * (size_t)w + (size_t)c] = src[(size_t)(r / scale) * (size_t)log.width + (size_t)(c / scale)];
        if (dfq_video_writer_write(vw, frame)) {
            fprintf(stderr, PROGRAM ": writing frame %zu failed\n", k);
            rc = 1;
        }
    }
    dfq_video_writer_close(vw);
    printf("%s: %zu frames of %dx%d at %.1f fps (%s)%s\n", out, log.count, w, h, fps, fourcc,
           log.malformed ? " (some events skipped)" : "");
    free(frame);
    dfq_obslog_free(&log);
    return rc ? 1 : 0;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-video");
    video_options o = {.fourcc = "FFV1", .fps = 30, .scale = 1};
    const dfq_opt_group groups[] = {{NULL, video_table, DFQ_OPT_COUNT(video_table), &o}};
    dfq_opts p = {.program = PROGRAM,
                  .usage = "--log LOG --out FILE [options]",
                  .about = "Writes the observations of an LCM log as a grey video file (container "
                           "from FILE's\nextension: .avi, .mkv ...).",
                  .groups = groups,
                  .ngroups = 1};
    int rc = dfq_opts_parse(&p, argc, argv, NULL);
    if (rc)
        rc = dfq_opts_exit_status(rc);
    else if (!o.log || !o.out) {
        fprintf(stderr, PROGRAM ": --log LOG and --out FILE are required (try --help)\n");
        rc = 2;
    } else if (strlen(o.fourcc) != 4) {
        rc = dfq_cli_bad(PROGRAM, "--fourcc", o.fourcc);
    } else {
        rc = write_video(&o);
    }
    dfq_opts_free(&p); /* after the last use of o: config-file values live in p */
    return rc;
}
