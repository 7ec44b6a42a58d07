/* dfq_video.c: dfq-video, the observations of an LCM log (dfq-render's, dfq-camera's or
 * dfq-dataset's, recorded with lcm-logger) as a grey video file, through OpenCV
 * (daemons/camera/dfq_capture.h): a recording to look at, or a source for dfq-camera. FFV1
 * (lossless) by default, so that dfq-camera gets the very pixels back. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_capture.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_obslog.h"

#define PROGRAM "dfq-video"

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROGRAM " --log LOG --out FILE [options]\n"
            "Writes the observations of an LCM log as a grey video file (container from FILE's\n"
            "extension: .avi, .mkv ...).\n\n"
            "  --log LOG              LCM log with observation_t events\n"
            "  --channel CH           their channel (default DFQ_OBSERVATION)\n"
            "  --out FILE             the video file\n"
            "  --fps F                frame rate (default 30)\n"
            "  --scale N              enlarge every pixel to N x N (default 1)\n"
            "  --fourcc CODE          codec (default FFV1, lossless; MJPG, XVID ... lossy)\n"
            "  --help                 this text\n");
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-video");
    const char *logp = NULL, *out = NULL, *channel = NULL, *fourcc = "FFV1";
    double fps = 30;
    long scale = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        }
        if (!v) {
            fprintf(stderr, PROGRAM ": unknown option or missing value: %s (try --help)\n", a);
            return 2;
        }
        i++;
        int bad = 0;
        if (!strcmp(a, "--log"))
            logp = v;
        else if (!strcmp(a, "--out"))
            out = v;
        else if (!strcmp(a, "--channel"))
            channel = v;
        else if (!strcmp(a, "--fourcc"))
            bad = strlen(v) != 4, fourcc = v;
        else if (!strcmp(a, "--fps"))
            bad = dfq_cli_double(v, 0.1, 1000, &fps);
        else if (!strcmp(a, "--scale"))
            bad = dfq_cli_long(v, 1, 64, &scale);
        else {
            fprintf(stderr, PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
        if (bad)
            return dfq_cli_bad(PROGRAM, a, v);
    }
    if (!logp || !out) {
        fprintf(stderr, PROGRAM ": --log LOG and --out FILE are required (try --help)\n");
        return 2;
    }
    dfq_obslog log;
    int rc = dfq_obslog_read(logp, channel, &log);
    if (rc) {
        fprintf(stderr, PROGRAM ": %s: %s\n", logp, dfq_strerror(rc));
        dfq_obslog_free(&log);
        return 1;
    }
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
