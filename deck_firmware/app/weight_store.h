// The uploaded weights on the deck's file system (deck::Hal's files; LittleFS on the Teensy).
//
// One stored file, kWeightsPath: a 64-byte header, then the blob.
//   0 "DKWS"   4 u32 generation   8 u32 blob_size   12 u32 crc32 of the blob (all blob_size bytes)
//  16 u32 crc32 of bytes 0..15    20..63 zero
// Upload: begin creates kUploadPath and writes the header (size and CRC come with UPLOAD_BEGIN,
// generation = stored + 1); chunks append in order (a RAM staging copy is kept); commit checks the
// whole-blob CRC and validates the blob (format and compiled shape) on the staging copy, closes the
// file, reads it all back and checks header and CRC again, and only then renames it over kWeightsPath.
// The rename is the commit: the file system replaces the name atomically, so after a power cut at any
// moment the name holds either the previous file or the new one, never neither.
// Flash work per upload: one file written sequentially and one rename, no pre-fill, no rewrite.
// Boot: kWeightsPath runs if its header, length, CRC and blob validate; otherwise the compiled-in
// default runs and weights_source() says why (docs/usb-protocol.md, IDENTIFY).
#ifndef DECK_WEIGHT_STORE_H
#define DECK_WEIGHT_STORE_H

#include <stdint.h>

#include "../core/blob.h"
#include "hal.h"

namespace deck {

constexpr uint32_t kStoreHeaderBytes = 64;
constexpr uint32_t kStoreFileMaxBytes = kStoreHeaderBytes + snn::kBlobMaxSize;
constexpr uint8_t kSlotDefault = 0xFF;  // active_slot() when the compiled-in default runs
constexpr uint8_t kSlotStored = 0;      // active_slot() when the stored (uploaded) weights run
extern const char* const kWeightsPath;
extern const char* const kUploadPath;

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
  void abort();  // drops an upload in progress and its file

  // Reads `len` bytes of a blob (kSlotStored, DECKUSB_SLOT_ACTIVE or DECKUSB_SLOT_DEFAULT).
  uint8_t read_blob(uint8_t slot, uint32_t offset, uint8_t* out, uint32_t len, uint32_t* total);

  uint8_t active_slot() const { return active_; }
  const snn::BlobInfo& active_info() const { return active_info_; }
  uint32_t active_generation() const { return active_ == kSlotDefault ? 0 : stored_generation_; }
  // Why these weights run: DECKUSB_WEIGHTS_*, and for DECKUSB_WEIGHTS_STORED_BAD the failed check
  // (a blob status, or DECKUSB_STORED_BAD_HEADER).
  uint8_t weights_source() const { return source_; }
  uint8_t weights_detail() const { return detail_; }
  bool uploading() const { return uploading_; }
  uint32_t received() const { return received_; }
  uint8_t upload_slot() const { return kSlotStored; }

 private:
  // Reads `path` into staging_ and checks it; returns a DECKUSB_WEIGHTS_* code (UPLOADED when good).
  uint8_t check_file(const char* path, uint32_t* generation, uint32_t* size, uint8_t* detail);
  void drop_upload();
  Hal& hal_;
  const uint8_t* default_blob_;
  uint32_t default_size_;
  uint8_t staging_[snn::kBlobMaxSize];
  snn::BlobInfo active_info_ = {};
  uint8_t active_ = kSlotDefault;
  uint8_t source_ = 0;
  uint8_t detail_ = 0;
  bool stored_valid_ = false;
  uint32_t stored_generation_ = 0;
  uint32_t stored_size_ = 0;
  bool uploading_ = false;
  uint32_t total_ = 0;
  uint32_t expected_crc_ = 0;
  uint32_t received_ = 0;
  uint32_t upload_generation_ = 0;
};

}  // namespace deck

#endif
