/* dfq_alloc.h: the one allocator every lib/ allocation goes through.
 *
 * By default it is the C library's malloc/free. Tests can make the N-th allocation from
 * now fail (dfq_alloc_fail_after) to prove that every failure path returns DFQ_ERR_NOMEM
 * and leaks nothing; dfq_alloc_live() counts blocks not yet freed. Memory is 64-byte
 * aligned, so kernels may use aligned vector loads on any buffer it returns. dfq_grow is the
 * one growth step of an array filled element by element (amortised doubling).
 */
#ifndef DFQ_ALLOC_H
#define DFQ_ALLOC_H

#include <stddef.h>

/* 64-byte aligned block of `bytes` bytes (bytes == 0 gives a valid, freeable block), or NULL. */
void *dfq_alloc(size_t bytes);
/* Like dfq_alloc, then zero-filled. Returns NULL also when count * size overflows. */
void *dfq_calloc(size_t count, size_t size);
/* Frees a block from dfq_alloc/dfq_calloc; NULL is allowed. */
void dfq_free(void *ptr);

/* Make allocations fail: the n-th allocation from now (n >= 1) and every later one fails,
 * until dfq_alloc_fail_after(0) switches failure off again. Process-wide. */
void dfq_alloc_fail_after(long n);
/* Number of blocks allocated and not yet freed (process-wide). */
long dfq_alloc_live(void);
/* Number of calls to dfq_alloc/dfq_calloc so far, failed ones included (process-wide): an
 * allocation-failure test counts the allocations of a run to know which n to fail. */
long dfq_alloc_calls(void);

/* Makes *array, a block from dfq_alloc of *capacity elements of elem_size bytes each (NULL
 * while *capacity is 0), hold at least `needed` elements. If needed <= *capacity it does
 * nothing. Otherwise the new capacity is *capacity (or `first` while *capacity is 0; 1 if
 * first is 0) doubled until it reaches `needed`; a block of that capacity is allocated, the
 * old *capacity elements are copied into it, the old block is freed, and *array and
 * *capacity are set to the new ones. The array's type is any object pointer: pass
 * (void **)&ptr. Returns DFQ_OK, or DFQ_ERR_NOMEM when the allocation fails or the capacity
 * or its size in bytes would overflow size_t; then *array and *capacity are unchanged and
 * the old block is still valid (and the caller's to free). */
int dfq_grow(void **array, size_t *capacity, size_t needed, size_t first, size_t elem_size);

/* One of several arrays that share one capacity (struct-of-arrays storage). */
typedef struct dfq_grow_array {
    void **array;     /* the array's pointer; NULL: no such array now, skipped */
    size_t elem_size; /* bytes per element */
} dfq_grow_array;

#define DFQ_GROW_MAX_ARRAYS 8

/* dfq_grow for n arrays (at most DFQ_GROW_MAX_ARRAYS, else DFQ_ERR_INVALID) that share
 * *capacity, all or nothing: the new blocks are allocated first (in the order given), and
 * only when all of them are there are the elements copied and the old blocks freed. On
 * failure nothing has changed and nothing is left allocated. */
int dfq_grow_arrays(const dfq_grow_array *arrays, size_t n, size_t *capacity, size_t needed,
                    size_t first);

#endif
