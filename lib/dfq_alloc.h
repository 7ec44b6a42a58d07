/* dfq_alloc.h: the one allocator every lib/ allocation goes through.
 *
 * By default it is the C library's malloc/free. Tests can make the N-th allocation from
 * now fail (dfq_alloc_fail_after) to prove that every failure path returns DFQ_ERR_NOMEM
 * and leaks nothing; dfq_alloc_live() counts blocks not yet freed. Memory is 64-byte
 * aligned, so kernels may use aligned vector loads on any buffer it returns.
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

#endif
