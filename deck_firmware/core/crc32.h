// CRC-32 as zlib.crc32 computes it (IEEE 802.3: reflected polynomial 0xEDB88320, init and final xor
// 0xFFFFFFFF). Incremental: crc32_update(crc32_update(0, a), b) == crc32 of a then b.
#ifndef SNN_CRC32_H
#define SNN_CRC32_H

#include <stddef.h>
#include <stdint.h>

namespace snn {

uint32_t crc32_update(uint32_t crc, const uint8_t* data, size_t len);
inline uint32_t crc32(const uint8_t* data, size_t len) { return crc32_update(0, data, len); }

}  // namespace snn

#endif
