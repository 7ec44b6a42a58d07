/* dfq_frames.c: two consecutive frames as one input (dfq_frames.h). */
#include "dfq_frames.h"

#include <string.h>

size_t dfq_frames_per_input(size_t inputs, size_t pixels)
{
    if (pixels == 0)
        return 0;
    if (inputs == pixels)
        return 1;
    return inputs == 2 * pixels ? 2 : 0;
}

void dfq_frames_stack(const uint8_t *previous, const uint8_t *current, size_t pixels, uint8_t *input)
{
    memcpy(input, previous ? previous : current, pixels);
    memcpy(input + pixels, current, pixels);
}
