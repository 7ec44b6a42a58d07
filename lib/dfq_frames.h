/* dfq_frames.h: the autoencoder's input with two frames (dfq_loop_config.frames = 2): the
 * pair (previous, current) of one episode's consecutive images, stacked vertically into one
 * image twice as tall, the previous frame on top. Images are row-major, so the stacked image
 * is the two buffers one after the other, and a W x H sensor gives a W x 2H input that the
 * topology's layers (receptive fields included) take as one taller image, with no change to
 * the layer code. An episode's first image has no previous frame: it is paired with itself
 * (the first image repeated). The pair then shows no motion, as the velocity features give
 * a zero change at an episode's start: the speed is unknown at the first step either way
 * (the slot car starts at a random speed), and the input stays a pair of real images of the
 * track rather than one with a blank half that no later step shows and that the
 * autoencoder would have to learn to reconstruct too.
 */
#ifndef DFQ_FRAMES_H
#define DFQ_FRAMES_H

#include <stddef.h>
#include <stdint.h>

/* The frames per input of a net taking `inputs` for images of `pixels`: 1 or 2, or 0 if it
 * is neither (a size mismatch). */
size_t dfq_frames_per_input(size_t inputs, size_t pixels);

/* input [2 x pixels] = previous then current (previous NULL: current twice, an episode's
 * first step). */
void dfq_frames_stack(const uint8_t *previous, const uint8_t *current, size_t pixels, uint8_t *input);

#endif
