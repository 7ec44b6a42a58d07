/* dfq_report.h: the pictures and tables of a DFQ run folder, shared by the experiment tool and
 * the launch scripts' report step: the feature space of an encoder with the observations of
 * every free position marked by the 6 x 6 tiling of the maze (the paper's Figs. 5 and 12), and
 * the state-value function over the feature space (Fig. 12). */
#ifndef DFQ_REPORT_H
#define DFQ_REPORT_H

#include <stdint.h>

#include "dfq_approx.h"
#include "dfq_policy.h"

/* Encodes one noisy observation (sigma, seed) of every free agent pixel position (775 at
 * 30 x 30) and writes the codes as CSV (x,y,z1,z2,cell) to csv_path and a scatter plot, each
 * point coloured by the maze cell (6 x 6 tiling) of its true position, to png_path.
 * Either path may be NULL. */
int dfq_report_feature_space(dfq_policy *policy, double sigma, uint64_t seed, const char *title,
                             const char *csv_path, const char *png_path);

/* The state value V(z) = max_a Q(z, a) over an n x n raster of the box lo..hi (2-D codes),
 * cells no transition reached drawn black, as CSV (row 0 at the bottom) and a grey heat map
 * (brightness proportional to the value, as in the paper). */
int dfq_report_value_function(const dfq_approx *q, const float *lo, const float *hi, size_t n,
                              const char *title, const char *csv_path, const char *png_path);

#endif
