// dfq_capture.cpp: OpenCV's videoio behind the C interface of dfq_capture.h: open a source,
// read frames as 8-bit grey, write grey video files. Kept small on purpose: everything else
// of the camera daemon is C.
#include "dfq_capture.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sys/stat.h>

struct dfq_capture {
    cv::VideoCapture cap;
    cv::Mat frame, grey;
    std::string backend;
    double fps;
    int is_file;
};

struct dfq_video_writer {
    cv::VideoWriter w;
    int width, height;
};

static void set_err(char *err, size_t size, const std::string &msg)
{
    if (err && size)
        std::snprintf(err, size, "%s", msg.c_str());
}

void dfq_capture_quiet(void)
{
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
}

static int api_of(dfq_capture_backend b)
{
    switch (b) {
    case DFQ_CAPTURE_V4L2:
        return cv::CAP_V4L2;
    case DFQ_CAPTURE_GSTREAMER:
        return cv::CAP_GSTREAMER;
    case DFQ_CAPTURE_FFMPEG:
        return cv::CAP_FFMPEG;
    default:
        return cv::CAP_ANY;
    }
}

int dfq_capture_open(dfq_capture **out, const char *source, dfq_capture_backend backend,
                     const dfq_capture_request *req, char *err, size_t err_size)
{
    *out = nullptr;
    if (!source || !*source) {
        set_err(err, err_size, "no source given");
        return -1;
    }
    dfq_capture *c = new (std::nothrow) dfq_capture();
    if (!c) {
        set_err(err, err_size, "out of memory");
        return -1;
    }
    std::string src(source);
    struct stat st;
    bool ok = false;
    try {
        bool digits = src.find_first_not_of("0123456789") == std::string::npos;
        if (digits) {
            int api = backend == DFQ_CAPTURE_AUTO ? cv::CAP_V4L2 : api_of(backend);
            ok = c->cap.open(std::stoi(src), api);
        } else if (src.find('!') != std::string::npos) {
            if (src.find("appsink") == std::string::npos)
                src += " ! videoconvert ! video/x-raw,format=BGR ! appsink max-buffers=1 drop=true sync=false";
            ok = c->cap.open(src, cv::CAP_GSTREAMER);
        } else if (src.find("://") == std::string::npos && src.find('%') == std::string::npos &&
                   stat(source, &st) != 0) {
            /* a file or device path (not a URL, not an image-sequence pattern) that is not
             * there: the operating system's reason, before OpenCV tries its backends */
            set_err(err, err_size, std::strerror(errno));
            delete c;
            return -1;
        } else {
            ok = c->cap.open(src, api_of(backend));
        }
        if (ok && req) {
            if (req->fourcc[0])
                c->cap.set(cv::CAP_PROP_FOURCC,
                           cv::VideoWriter::fourcc(req->fourcc[0], req->fourcc[1], req->fourcc[2], req->fourcc[3]));
            if (req->width > 0)
                c->cap.set(cv::CAP_PROP_FRAME_WIDTH, req->width);
            if (req->height > 0)
                c->cap.set(cv::CAP_PROP_FRAME_HEIGHT, req->height);
            if (req->fps > 0)
                c->cap.set(cv::CAP_PROP_FPS, req->fps);
        }
        if (ok) {
            c->backend = c->cap.getBackendName();
            c->fps = c->cap.get(cv::CAP_PROP_FPS);
            if (!(c->fps > 0 && c->fps < 10000))
                c->fps = 0;
            double frames = c->cap.get(cv::CAP_PROP_FRAME_COUNT);
            c->is_file = !digits && src.find('!') == std::string::npos && frames > 0 && frames < 1e12;
        }
    } catch (const std::exception &e) {
        set_err(err, err_size, std::string("OpenCV: ") + e.what());
        delete c;
        return -1;
    }
    if (!ok) {
        set_err(err, err_size, "OpenCV cannot open it (no such device or file, no backend for it, or a bad pipeline)");
        delete c;
        return -1;
    }
    *out = c;
    return 0;
}

void dfq_capture_close(dfq_capture *c)
{
    delete c; // releases the capture
}

int dfq_capture_read(dfq_capture *c, const uint8_t **pixels, int *width, int *height, size_t *stride,
                     double *stamp_ms)
{
    try {
        if (!c->cap.read(c->frame) || c->frame.empty())
            return 0;
        double pos = c->cap.get(cv::CAP_PROP_POS_MSEC);
        *stamp_ms = pos >= 0 && pos < 1e15 ? pos : NAN;
        cv::Mat *m = &c->frame;
        if (m->depth() != CV_8U) { // e.g. 16-bit grey sensors: keep the high byte
            double scale = m->depth() == CV_16U ? 1.0 / 256.0 : 1.0;
            m->convertTo(c->grey, CV_MAKETYPE(CV_8U, m->channels()), scale);
            m = &c->grey;
        }
        if (m->channels() == 3) {
            cv::cvtColor(*m, c->grey, cv::COLOR_BGR2GRAY);
            m = &c->grey;
        } else if (m->channels() == 4) {
            cv::cvtColor(*m, c->grey, cv::COLOR_BGRA2GRAY);
            m = &c->grey;
        } else if (m->channels() != 1) {
            return 0;
        }
        *pixels = m->ptr<uint8_t>(0);
        *width = m->cols;
        *height = m->rows;
        *stride = m->step[0];
        return 1;
    } catch (const std::exception &) {
        return 0;
    }
}

double dfq_capture_fps(const dfq_capture *c)
{
    return c->fps;
}

int dfq_capture_is_file(const dfq_capture *c)
{
    return c->is_file;
}

const char *dfq_capture_backend_name(const dfq_capture *c)
{
    return c->backend.c_str();
}

int dfq_video_writer_open(dfq_video_writer **out, const char *path, const char *fourcc, double fps, int width,
                          int height, char *err, size_t err_size)
{
    *out = nullptr;
    const char *cc = fourcc && std::strlen(fourcc) == 4 ? fourcc : "FFV1";
    dfq_video_writer *w = new (std::nothrow) dfq_video_writer();
    if (!w) {
        set_err(err, err_size, "out of memory");
        return -1;
    }
    w->width = width;
    w->height = height;
    try {
        w->w.open(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc(cc[0], cc[1], cc[2], cc[3]), fps,
                  cv::Size(width, height), false);
    } catch (const std::exception &e) {
        set_err(err, err_size, std::string("OpenCV: ") + e.what());
        delete w;
        return -1;
    }
    if (!w->w.isOpened()) {
        set_err(err, err_size, std::string("OpenCV cannot write ") + path + " with codec " + cc);
        delete w;
        return -1;
    }
    *out = w;
    return 0;
}

int dfq_video_writer_write(dfq_video_writer *w, const uint8_t *grey)
{
    try {
        cv::Mat m(w->height, w->width, CV_8UC1, const_cast<uint8_t *>(grey));
        w->w.write(m);
        return 0;
    } catch (const std::exception &) {
        return -1;
    }
}

void dfq_video_writer_close(dfq_video_writer *w)
{
    delete w; // finishes the file
}
