/* dfq_alloc.c: aligned allocation with an injectable failure, for allocation-failure tests,
 * and the growth step of arrays (dfq_grow). */
#include "dfq_alloc.h"

#include "dfq_error.h"

#include <stdatomic.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define DFQ_ALIGNMENT 64

static atomic_long fail_countdown; /* 0: never fail; k > 0: the k-th call from now fails */
static atomic_long live_blocks;
static atomic_long alloc_calls;  /* dfq_alloc calls (dfq_calloc's included) */

void dfq_alloc_fail_after(long n)
{
    atomic_store(&fail_countdown, n > 0 ? n : 0);
}

long dfq_alloc_live(void)
{
    return atomic_load(&live_blocks);
}

long dfq_alloc_calls(void)
{
    return atomic_load(&alloc_calls);
}

static int injected_failure(void)
{
    long k = atomic_load(&fail_countdown);
    while (k > 0) {
        if (k == 1)
            return 1; /* stays at 1: every later allocation fails too */
        if (atomic_compare_exchange_weak(&fail_countdown, &k, k - 1))
            return 0;
    }
    return 0;
}

void *dfq_alloc(size_t bytes)
{
    atomic_fetch_add(&alloc_calls, 1);
    if (injected_failure())
        return NULL;
    size_t rounded = (bytes + DFQ_ALIGNMENT - 1) / DFQ_ALIGNMENT * DFQ_ALIGNMENT;
    if (rounded < bytes)
        return NULL;
    if (rounded == 0)
        rounded = DFQ_ALIGNMENT;
    void *ptr = aligned_alloc(DFQ_ALIGNMENT, rounded);
    if (ptr)
        atomic_fetch_add(&live_blocks, 1);
    return ptr;
}

void *dfq_calloc(size_t count, size_t size)
{
    if (size != 0 && count > SIZE_MAX / size)
        return NULL;
    size_t bytes = count * size;
    unsigned char *ptr = dfq_alloc(bytes);
    if (ptr)
        memset(ptr, 0, bytes);
    return ptr;
}

void dfq_free(void *ptr)
{
    if (!ptr)
        return;
    atomic_fetch_sub(&live_blocks, 1);
    free(ptr);
}

/* The capacity dfq_grow moves to from `capacity` for `needed` elements; 0 on overflow. */
static size_t grown_capacity(size_t capacity, size_t needed, size_t first)
{
    size_t cap = capacity ? capacity : (first ? first : 1);
    while (cap < needed) {
        if (cap > SIZE_MAX / 2)
            return 0;
        cap *= 2;
    }
    return cap;
}

int dfq_grow_arrays(const dfq_grow_array *arrays, size_t n, size_t *capacity, size_t needed,
                    size_t first)
{
    if (n > DFQ_GROW_MAX_ARRAYS)
        return DFQ_ERR_INVALID;
    if (needed <= *capacity)
        return DFQ_OK;
    size_t cap = grown_capacity(*capacity, needed, first);
    if (cap == 0)
        return DFQ_ERR_NOMEM;
    for (size_t i = 0; i < n; i++)
        if (arrays[i].array && arrays[i].elem_size && cap > SIZE_MAX / arrays[i].elem_size)
            return DFQ_ERR_NOMEM;
    void *blocks[DFQ_GROW_MAX_ARRAYS] = {NULL};
    for (size_t i = 0; i < n; i++) {
        if (arrays[i].array && !(blocks[i] = dfq_alloc(cap * arrays[i].elem_size))) {
            for (size_t j = 0; j < i; j++)
                dfq_free(blocks[j]);
            return DFQ_ERR_NOMEM;
        }
    }
    for (size_t i = 0; i < n; i++) {
        if (!arrays[i].array)
            continue;
        /* through memcpy: *array is an object pointer of the caller's type, not a void * */
        void *old;
        memcpy(&old, arrays[i].array, sizeof old);
        if (*capacity && arrays[i].elem_size)
            memcpy(blocks[i], old, *capacity * arrays[i].elem_size);
        dfq_free(old);
        memcpy(arrays[i].array, &blocks[i], sizeof blocks[i]);
    }
    *capacity = cap;
    return DFQ_OK;
}

int dfq_grow(void **array, size_t *capacity, size_t needed, size_t first, size_t elem_size)
{
    const dfq_grow_array one = {array, elem_size};
    return dfq_grow_arrays(&one, 1, capacity, needed, first);
}
