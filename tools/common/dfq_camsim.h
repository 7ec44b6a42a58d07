/* dfq_camsim.h: the camera experiment's image formation in process, without an X display or a
 * camera: the labyrinth server's picture (lib/dfq_screen.h) through the screen-filming
 * emulation (lib/dfq_optics.h), exactly what dfq-screen draws and dfq-camera makes of a
 * capture of it: a sensor (dfq_task.h) for dfq-experiment --sensor camera. */
#ifndef DFQ_CAMSIM_H
#define DFQ_CAMSIM_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_eval.h"
#include "dfq_optics.h"
#include "dfq_policy.h"
#include "dfq_rng.h"
#include "dfq_screen.h"
#include "dfq_world.h"

/* The autoencoder of the camera experiment: lange2010's layers scaled to the 80 x 60 grid
 * (30x30 -> 80x60, 22x22 -> 59x44, 15x15 -> 40x30, 11x11 -> 29x22), the same 9 x 9 receptive
 * fields between the five outermost layers, the same dense layers from 113 units in. */
#define DFQ_CAMSIM_TOPOLOGY "80x60,r9:80x60,r9:59x44,r9:40x30,r9:29x22,113,57,29,15,8,2"

typedef struct dfq_camsim dfq_camsim;

/* A simulated camera filming the whole picture of `layout`: the optics' input size must be
 * the layout's (DFQ_ERR_SIZE otherwise). Both are copied. DFQ_ERR_INVALID, DFQ_ERR_NOMEM. */
int dfq_camsim_create(dfq_camsim **out, const dfq_screen_layout *layout, const dfq_optics_config *optics);
void dfq_camsim_destroy(dfq_camsim *c);
/* Pixels of one observation (out_width * out_height). */
size_t dfq_camsim_pixels(const dfq_camsim *c);
const dfq_optics_config *dfq_camsim_optics(const dfq_camsim *c);

/* One observation of s: pixels [out_height][out_width], noise drawn from rng (unused when the
 * optics have no noise). */
int dfq_camsim_observe(dfq_camsim *c, dfq_state s, dfq_rng *rng, uint8_t *pixels);

/* The simulated camera as a sensor of the maze (dfq_task.h), for dfq_eval_run: images of
 * dfq_camsim_pixels pixels; c must outlive it. */
dfq_sensor dfq_camsim_sensor(dfq_camsim *c);

/* Eight example observations (noise from seed) as a 4 x 2 image grid at png_path, with its
 * .svg (the paper's Fig. 13, left). */
int dfq_camsim_examples(dfq_camsim *c, uint64_t seed, const char *png_path);

#endif
