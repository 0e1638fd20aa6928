// Weight storage in two flash slots, so that an upload can never leave the deck without weights.
//
// Slot layout (kSlotBytes each): a 64-byte header, then the blob.
//   0 "DKSL"   4 u32 generation   8 u32 blob_size   12 u32 blob_crc (the blob's own CRC field)
//  16 u32 crc32 of bytes 0..15    20..63 left erased
// Upload: begin erases the inactive slot; chunks program the blob area (and fill a RAM staging copy);
// commit checks the whole-blob CRC on the staging copy *and* on a read-back of the flash, validates the
// blob completely (format and compiled shape), and only then programs the header with generation =
// newest + 1. The header is the commit record: a power cut before it is complete leaves the slot
// invalid (erased magic or failing header CRC), so the previous weights stay active.
// Boot: every slot whose header and blob validate is a candidate; the highest generation wins; with none
// the compiled-in default blob runs.
#ifndef DECK_WEIGHT_STORE_H
#define DECK_WEIGHT_STORE_H

#include <stdint.h>

#include "../core/blob.h"
#include "hal.h"

namespace deck {

constexpr uint32_t kSlotHeaderBytes = 64;
constexpr uint8_t kSlotDefault = 0xFF;
static_assert(kSlotHeaderBytes + snn::kBlobMaxSize <= kSlotBytes, "a slot must hold the largest blob");

struct SlotInfo {
  bool valid;
  uint32_t generation;
  uint32_t blob_size;
  uint32_t blob_crc;
};

class WeightStore {
 public:
  WeightStore(Hal& hal, const uint8_t* default_blob, uint32_t default_size)
      : hal_(hal), default_blob_(default_blob), default_size_(default_size) {}

  // Chooses and decodes the weights to run. Returns false only if even the default blob is invalid.
  bool boot(snn::Weights& weights);

  // Upload steps; each returns a DECKUSB_ST_* status.
  uint8_t begin(uint32_t total_size, uint32_t blob_crc);
  uint8_t chunk(uint32_t offset, uint32_t chunk_crc, const uint8_t* data, uint32_t len);
  // On DECKUSB_ST_BLOB_REJECTED, *blob_status says why; the running weights are then untouched.
  uint8_t commit(uint32_t blob_crc, snn::Weights& weights, uint8_t* blob_status);
  void abort() { uploading_ = false; }

  // Reads `len` bytes of a stored blob (slot 0/1, DECKUSB_SLOT_ACTIVE or DECKUSB_SLOT_DEFAULT).
  uint8_t read_blob(uint8_t slot, uint32_t offset, uint8_t* out, uint32_t len, uint32_t* total);

  uint8_t active_slot() const { return active_; }
  const snn::BlobInfo& active_info() const { return active_info_; }
  uint32_t active_generation() const { return active_ == kSlotDefault ? 0 : slots_[active_].generation; }
  bool uploading() const { return uploading_; }
  uint32_t received() const { return received_; }
  uint8_t upload_slot() const { return target_; }
  SlotInfo slot(int i) const { return slots_[i]; }

 private:
  SlotInfo scan_slot(int slot);  // reads the slot into staging_ and validates header and blob
  Hal& hal_;
  const uint8_t* default_blob_;
  uint32_t default_size_;
  uint8_t staging_[snn::kBlobMaxSize];
  SlotInfo slots_[2] = {};
  snn::BlobInfo active_info_ = {};
  uint8_t active_ = kSlotDefault;
  bool uploading_ = false;
  uint8_t target_ = 0;
  uint32_t total_ = 0;
  uint32_t expected_crc_ = 0;
  uint32_t received_ = 0;
};

}  // namespace deck

#endif
