/* dfq_crc32.h: the CRC-32 that every checksummed byte format of the library uses.
 *
 * IEEE 802.3 / zlib CRC-32: polynomial 0x04C11DB7 in its reflected form 0xEDB88320,
 * initial value and final XOR 0xFFFFFFFF. The check value of "123456789" is 0xCBF43926.
 */
#ifndef DFQ_CRC32_H
#define DFQ_CRC32_H

#include <stddef.h>
#include <stdint.h>

/* Continues the CRC `crc` over n bytes of data and returns the new CRC. Start with crc = 0;
 * chaining is exact: dfq_crc32(dfq_crc32(0, a, na), b, nb) is the CRC of a followed by b.
 * data may be NULL when n == 0. Same convention as zlib's crc32(). */
uint32_t dfq_crc32(uint32_t crc, const void *data, size_t n);

#endif
