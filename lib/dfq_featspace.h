/* dfq_featspace.h: numbers for the paper's criteria b (robustness) and d (topology) of a
 * feature space (§V), from the codes an encoder gives to images of known agent positions.
 *
 * Positions are points of an integer lattice (the agent's pixel (px, py), 775 of them in the
 * 30 x 30 world); two positions are grid neighbours when they differ by one step along one
 * axis (4-neighbourhood), so walls and the border cut neighbourhoods as they cut the maze.
 *
 * Robustness (criterion b): several noisy images of each position. For position p, c_p is the
 * centroid of its codes, its spread s_p = sqrt(mean ||z - c_p||^2) over its codes z, and its
 * neighbour distance d_p = mean ||c_p - c_q|| over its grid neighbours q. The figure is the
 * median over positions of s_p / d_p: below 1, the cloud of one position under noise is
 * narrower than the step to the next position. Also: the fraction of codes that lie closer to
 * their own position's centroid than to the centroid of every grid neighbour (how often noise
 * alone would move an image to a neighbouring position).
 *
 * Topology (criterion d): one code per position (e.g. the centroid above). For position p with
 * n_p grid neighbours, the n_p nearest other positions in feature space are compared with its
 * grid neighbours: the k-NN preservation is the mean fraction of them that are grid
 * neighbours (1: every position's nearest codes are its neighbours' codes; a random map gives
 * about n_p / (n - 1), reported as `chance`). Globally, the Spearman rank correlation of all
 * pairwise distances in the world with the same pairs' distances in feature space (ties get
 * average ranks): 1 when the feature space keeps the order of all distances.
 */
#ifndef DFQ_FEATSPACE_H
#define DFQ_FEATSPACE_H

#include <stddef.h>

/* neighbours [n][4]: the indices of the grid neighbours of each of n lattice points (gx, gy)
 * (ascending index, -1 after the last). Points must be distinct. DFQ_ERR_INVALID,
 * DFQ_ERR_NOMEM. */
int dfq_featspace_grid_neighbours(const int *gx, const int *gy, size_t n, int *neighbours);

/* Centroids [n_positions][dim] of codes [count][dim] by position[count] (0 .. n_positions-1;
 * others ignored); counts [n_positions] (may be NULL) gets the codes per position. A position
 * without codes gets NaN. DFQ_ERR_INVALID, DFQ_ERR_NOMEM. */
int dfq_featspace_centroids(const float *codes, size_t count, size_t dim, const int *position,
                            size_t n_positions, double *centroids, size_t *counts);

typedef struct dfq_featspace_robustness {
    double ratio;              /* median of s_p / d_p */
    double spread;             /* mean s_p */
    double neighbour_distance; /* mean d_p */
    double identification;     /* fraction of codes nearest to their own centroid */
    size_t positions;          /* positions counted: >= 2 codes and >= 1 neighbour with codes */
} dfq_featspace_robustness;

/* Robustness of codes [count][dim] of images of position[count] among n_positions lattice
 * points with grid neighbours [n_positions][4]. DFQ_ERR_INVALID, DFQ_ERR_EMPTY (no position
 * counted), DFQ_ERR_NOMEM. */
int dfq_featspace_robustness_of(const float *codes, size_t count, size_t dim, const int *position,
                                size_t n_positions, const int *neighbours,
                                dfq_featspace_robustness *out);

typedef struct dfq_featspace_topology {
    double knn_preservation; /* mean fraction of the n_p nearest codes that are grid neighbours */
    double chance;           /* its expected value for a random map: mean n_p / (n - 1) */
    double rank_correlation; /* Spearman, all pairs: world distance vs feature distance */
    size_t positions;        /* positions with at least one grid neighbour */
} dfq_featspace_topology;

/* Topology of one code per position, codes [n][dim] (double), at world coordinates
 * states [n][2], lattice neighbours [n][4]. n >= 3. DFQ_ERR_INVALID, DFQ_ERR_EMPTY,
 * DFQ_ERR_NOMEM. */
int dfq_featspace_topology_of(const double *codes, size_t n, size_t dim, const double *states,
                              const int *neighbours, dfq_featspace_topology *out);

#endif
