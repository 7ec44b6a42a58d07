/* dfq_png.h: writing 8-bit grey and RGB PNG files (libpng) for raw images: the observations of
 * a data set, reconstructions, the camera's snapshot. Figures are dfq_plot.h's (cairo). */
#ifndef DFQ_PNG_H
#define DFQ_PNG_H

#include <stdint.h>

/* Writes a width x height image, rows top to bottom, `channels` 1 (grey) or 3 (RGB)
 * interleaved bytes per pixel. The file is written to PATH.tmp and renamed into place.
 * Returns 0, or -1 with errno-style failure (nothing left at path on failure). */
int dfq_png_write(const char *path, const uint8_t *pixels, int width, int height, int channels);

#endif
