/* dfq_evaluate_pca.h: principal component analysis for dfq-evaluate (paper §V-D), a thin C
 * interface to OpenCV's cv::PCA (dfq_evaluate_pca.cpp, the only C++ in the project). */
#ifndef DFQ_EVALUATE_PCA_H
#define DFQ_EVALUATE_PCA_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Fits a PCA of `components` components on the rows of train [n_train][dim] and projects
 * train and test [n_test][dim] onto them: train_proj [n_train][components], test_proj
 * [n_test][components] (test may be NULL when n_test is 0). explained [components] gets the
 * fraction of the training data's total variance that each component explains.
 * Returns 0, or -1 (bad arguments, an OpenCV error, out of memory). */
int dfq_evaluate_pca(const float *train, size_t n_train, size_t dim, const float *test,
                     size_t n_test, int components, float *train_proj, float *test_proj,
                     double *explained);

#ifdef __cplusplus
}
#endif

#endif
