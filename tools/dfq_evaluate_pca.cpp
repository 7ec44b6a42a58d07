// dfq_evaluate_pca.cpp: dfq_evaluate_pca() on OpenCV's cv::PCA (see dfq_evaluate_pca.h).
#include "dfq_evaluate_pca.h"

#include <opencv2/core.hpp>

// Copies a projection (rows x components, CV_32F) into out [rows][components].
static void copy_rows(const cv::Mat &m, size_t rows, int components, float *out)
{
    cv::Mat f;
    m.convertTo(f, CV_32F);
    for (size_t i = 0; i < rows; i++)
        for (int k = 0; k < components; k++)
            out[i * (size_t)components + (size_t)k] = f.at<float>((int)i, k);
}

extern "C" int dfq_evaluate_pca(const float *train, size_t n_train, size_t dim, const float *test,
                                size_t n_test, int components, float *train_proj,
                                float *test_proj, double *explained)
{
    if (!train || n_train < 2 || dim < 1 || components < 1 || (size_t)components > dim ||
        !train_proj || !explained || (n_test && (!test || !test_proj)))
        return -1;
    try {
        // Wraps the caller's arrays without copying (cv::Mat does not take ownership).
        cv::Mat data((int)n_train, (int)dim, CV_32F, const_cast<float *>(train));
        cv::PCA pca(data, cv::noArray(), cv::PCA::DATA_AS_ROW, components);
        if (pca.eigenvalues.rows < components)
            return -1;
        // Total variance: the trace of the covariance (divisor n, as cv::PCA's eigenvalues).
        cv::Mat mean, sd;
        double total = 0.0;
        for (size_t j = 0; j < dim; j++) {
            cv::meanStdDev(data.col((int)j), mean, sd);
            total += sd.at<double>(0) * sd.at<double>(0);
        }
        cv::Mat eig;
        pca.eigenvalues.convertTo(eig, CV_64F);
        for (int k = 0; k < components; k++)
            explained[k] = total > 0.0 ? eig.at<double>(k) / total : 0.0;
        copy_rows(pca.project(data), n_train, components, train_proj);
        if (n_test) {
            cv::Mat tdata((int)n_test, (int)dim, CV_32F, const_cast<float *>(test));
            copy_rows(pca.project(tdata), n_test, components, test_proj);
        }
        return 0;
    } catch (...) {
        return -1;
    }
}
