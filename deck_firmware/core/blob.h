// The weight blob, format version 1 (docs/weights-format.md): validation and decoding into Weights.
// Validation runs completely before anything is written, so a rejected blob leaves the target untouched.
#ifndef SNN_BLOB_H
#define SNN_BLOB_H

#include <stddef.h>
#include <stdint.h>

#include "network.h"

namespace snn {

constexpr uint32_t kBlobHeaderSize = 64;
constexpr uint32_t kBlobMinSize = 68;
constexpr uint32_t kBlobPathwayFixed = 24;
constexpr uint32_t kBlobPerUnit = 36;
// The largest blob this build accepts: 3 parameter sets of the compiled shape.
constexpr uint32_t kBlobMaxSize =
    kBlobHeaderSize + kMaxParamSets * (kPathways * kBlobPathwayFixed + kBlobPerUnit * kUnitsPerAxis) + 4;

// Status codes, shared with the USB protocol (docs/usb-protocol.md lists them). Values are stable.
enum BlobStatus : uint8_t {
  kBlobOk = 0,
  kBlobTooShort = 1,
  kBlobBadMagic = 2,
  kBlobBadVersion = 3,
  kBlobBadHeaderSize = 4,
  kBlobSizeMismatch = 5,    // total_size differs from the byte count
  kBlobBadCrc = 6,
  kBlobLayoutMismatch = 7,  // n_units and n_param_sets do not add up to total_size
  kBlobBadRngKind = 8,
  kBlobBadAxisMask = 9,
  kBlobBadParamSetCount = 10,
  kBlobBadAxisParamSet = 11,
  kBlobBadInputKind = 12,
  kBlobBadUnits = 13,
  kBlobReservedNonZero = 14,
  kBlobNotFinite = 15,
  kBlobBadDecay = 16,
  kBlobBadCounterBound = 17,
  kBlobWrongShape = 18,  // valid blob, but not the shape this firmware is compiled for
  kBlobBadIwtaMask = 19,
};

const char* blob_status_name(uint8_t status);

// Summary of a blob that passed validation.
struct BlobInfo {
  uint32_t total_size;
  uint32_t crc;
  uint8_t rng_kind;
  uint8_t axis_mask;
  uint8_t n_param_sets;
  uint16_t n_units[kPathways];
  uint32_t rng_seed;
  uint8_t model_id[16];
};

// Every check of docs/weights-format.md; the compiled shape is checked after the header fields and before
// the per-value checks (a blob for another build says "wrong shape"). Writes info only on success.
BlobStatus blob_validate(const uint8_t* blob, size_t len, BlobInfo* info);
// Validates, then decodes into *out (untouched on failure).
BlobStatus blob_load(const uint8_t* blob, size_t len, Weights* out, BlobInfo* info);

}  // namespace snn

#endif
