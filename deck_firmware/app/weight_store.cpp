#include "weight_store.h"

#include <string.h>

#include "../core/crc32.h"
#include "../protocol/deck_usb.h"

namespace deck {

const char* const kWeightsPath = "/weights.bin";
const char* const kUploadPath = "/upload.tmp";

namespace {

constexpr uint8_t kMagic[4] = {'D', 'K', 'W', 'S'};

void encode_header(uint8_t out[kStoreHeaderBytes], uint32_t generation, uint32_t size, uint32_t crc) {
  memset(out, 0, kStoreHeaderBytes);
  memcpy(out, kMagic, 4);
  deckusb_put_u32(out + 4, generation);
  deckusb_put_u32(out + 8, size);
  deckusb_put_u32(out + 12, crc);
  deckusb_put_u32(out + 16, snn::crc32(out, 16));
}

}  // namespace

uint8_t WeightStore::check_file(const char* path, uint32_t* generation, uint32_t* size, uint8_t* detail) {
  *detail = 0;
  const int32_t file_bytes = hal_.file_size(path);
  if (file_bytes == kFileSystemDown) return DECKUSB_WEIGHTS_NO_FILE_SYSTEM;
  if (file_bytes == kFileAbsent) return DECKUSB_WEIGHTS_NONE_STORED;
  *detail = DECKUSB_STORED_BAD_HEADER;
  uint8_t hdr[kStoreHeaderBytes];
  if (file_bytes < static_cast<int32_t>(kStoreHeaderBytes) || !hal_.file_read(path, 0, hdr, sizeof(hdr))) {
    return DECKUSB_WEIGHTS_STORED_BAD;
  }
  if (memcmp(hdr, kMagic, 4) != 0 || snn::crc32(hdr, 16) != deckusb_get_u32(hdr + 16)) {
    return DECKUSB_WEIGHTS_STORED_BAD;
  }
  const uint32_t n = deckusb_get_u32(hdr + 8);
  if (n < snn::kBlobMinSize || n > snn::kBlobMaxSize || static_cast<uint32_t>(file_bytes) != kStoreHeaderBytes + n ||
      !hal_.file_read(path, kStoreHeaderBytes, staging_, n) || snn::crc32(staging_, n) != deckusb_get_u32(hdr + 12)) {
    return DECKUSB_WEIGHTS_STORED_BAD;
  }
  snn::BlobInfo info;
  const snn::BlobStatus st = snn::blob_validate(staging_, n, &info);
  if (st != snn::kBlobOk) {
    *detail = st;
    return DECKUSB_WEIGHTS_STORED_BAD;
  }
  *detail = 0;
  *generation = deckusb_get_u32(hdr + 4);
  *size = n;
  return DECKUSB_WEIGHTS_UPLOADED;
}

bool WeightStore::boot(snn::Weights& weights) {
  uploading_ = false;
  uint32_t generation = 0, size = 0;
  source_ = check_file(kWeightsPath, &generation, &size, &detail_);
  stored_valid_ = source_ == DECKUSB_WEIGHTS_UPLOADED;
  stored_generation_ = stored_valid_ ? generation : 0;
  stored_size_ = stored_valid_ ? size : 0;
  if (stored_valid_ && snn::blob_load(staging_, size, &weights, &active_info_) == snn::kBlobOk) {
    active_ = kSlotStored;
    return true;
  }
  active_ = kSlotDefault;
  return snn::blob_load(default_blob_, default_size_, &weights, &active_info_) == snn::kBlobOk;
}

void WeightStore::drop_upload() {
  uploading_ = false;
  hal_.file_close();
  hal_.file_remove(kUploadPath);
}

void WeightStore::abort() {
  if (uploading_) drop_upload();
}

uint8_t WeightStore::begin(uint32_t total_size, uint32_t blob_crc) {
  if (uploading_) drop_upload();
  if (total_size < snn::kBlobMinSize || total_size > snn::kBlobMaxSize) return DECKUSB_ST_BAD_ARGUMENT;
  upload_generation_ = stored_generation_ + 1;
  uint8_t hdr[kStoreHeaderBytes];
  encode_header(hdr, upload_generation_, total_size, blob_crc);
  if (!hal_.file_create(kUploadPath) || !hal_.file_append(hdr, sizeof(hdr))) {
    hal_.file_close();
    return DECKUSB_ST_FLASH_ERROR;
  }
  total_ = total_size;
  expected_crc_ = blob_crc;
  received_ = 0;
  uploading_ = true;
  return DECKUSB_ST_OK;
}

uint8_t WeightStore::chunk(uint32_t offset, uint32_t chunk_crc, const uint8_t* data, uint32_t len) {
  if (!uploading_) return DECKUSB_ST_BAD_STATE;
  if (snn::crc32(data, len) != chunk_crc) return DECKUSB_ST_BAD_CRC;
  // A resent chunk (its acknowledgement was lost) is accepted when it matches what is stored.
  if (offset < received_ && offset + len <= received_) {
    return memcmp(staging_ + offset, data, len) == 0 ? DECKUSB_ST_OK : DECKUSB_ST_BAD_OFFSET;
  }
  if (offset != received_ || len == 0 || len > total_ - received_) return DECKUSB_ST_BAD_OFFSET;
  if (!hal_.file_append(data, len)) {
    drop_upload();
    return DECKUSB_ST_FLASH_ERROR;
  }
  memcpy(staging_ + offset, data, len);
  received_ += len;
  return DECKUSB_ST_OK;
}

uint8_t WeightStore::commit(uint32_t blob_crc, snn::Weights& weights, uint8_t* blob_status) {
  *blob_status = snn::kBlobOk;
  if (!uploading_ || received_ != total_) return DECKUSB_ST_BAD_STATE;
  if (blob_crc != expected_crc_ || snn::crc32(staging_, total_) != blob_crc) {
    drop_upload();
    return DECKUSB_ST_BAD_CRC;
  }
  snn::BlobInfo info;
  const snn::BlobStatus st = snn::blob_validate(staging_, total_, &info);
  if (st != snn::kBlobOk) {
    drop_upload();
    *blob_status = st;
    return DECKUSB_ST_BLOB_REJECTED;
  }
  uploading_ = false;
  if (!hal_.file_close()) {
    hal_.file_remove(kUploadPath);
    return DECKUSB_ST_FLASH_ERROR;
  }
  // Read the whole file back (this overwrites staging_ with the flash's bytes): it must hold exactly what
  // was sent before it may replace the stored weights.
  uint32_t generation = 0, size = 0;
  uint8_t detail = 0;
  if (check_file(kUploadPath, &generation, &size, &detail) != DECKUSB_WEIGHTS_UPLOADED || size != total_ ||
      generation != upload_generation_ || snn::crc32(staging_, size) != blob_crc) {
    hal_.file_remove(kUploadPath);
    return DECKUSB_ST_FLASH_ERROR;
  }
  if (!hal_.file_rename(kUploadPath, kWeightsPath)) return DECKUSB_ST_FLASH_ERROR;
  stored_valid_ = true;
  stored_generation_ = generation;
  stored_size_ = size;
  snn::blob_load(staging_, size, &weights, &active_info_);
  active_ = kSlotStored;
  source_ = DECKUSB_WEIGHTS_UPLOADED;
  detail_ = 0;
  return DECKUSB_ST_OK;
}

uint8_t WeightStore::read_blob(uint8_t slot, uint32_t offset, uint8_t* out, uint32_t len, uint32_t* total) {
  if (slot == DECKUSB_SLOT_ACTIVE) slot = active_;
  if (slot == kSlotDefault) {
    *total = default_size_;
    if (offset > default_size_ || len > default_size_ - offset) return DECKUSB_ST_BAD_OFFSET;
    memcpy(out, default_blob_ + offset, len);
    return DECKUSB_ST_OK;
  }
  if (slot != kSlotStored) return DECKUSB_ST_BAD_ARGUMENT;
  if (!stored_valid_) return DECKUSB_ST_BAD_STATE;
  *total = stored_size_;
  if (offset > *total || len > *total - offset) return DECKUSB_ST_BAD_OFFSET;
  return hal_.file_read(kWeightsPath, kStoreHeaderBytes + offset, out, len) ? DECKUSB_ST_OK
                                                                              : DECKUSB_ST_FLASH_ERROR;
}

}  // namespace deck
