#include "weight_store.h"

#include <string.h>

#include "../core/crc32.h"
#include "../protocol/deck_usb.h"

namespace deck {

namespace {

void encode_header(uint8_t out[20], uint32_t generation, uint32_t size, uint32_t crc) {
  memcpy(out, "DKSL", 4);
  deckusb_put_u32(out + 4, generation);
  deckusb_put_u32(out + 8, size);
  deckusb_put_u32(out + 12, crc);
  deckusb_put_u32(out + 16, snn::crc32(out, 16));
}

}  // namespace

SlotInfo WeightStore::scan_slot(int slot) {
  SlotInfo info = {};
  uint8_t hdr[20];
  if (!hal_.flash_read(slot, 0, hdr, sizeof(hdr))) return info;
  if (memcmp(hdr, "DKSL", 4) != 0 || snn::crc32(hdr, 16) != deckusb_get_u32(hdr + 16)) return info;
  const uint32_t size = deckusb_get_u32(hdr + 8);
  if (size < snn::kBlobMinSize || size > snn::kBlobMaxSize) return info;
  if (!hal_.flash_read(slot, kSlotHeaderBytes, staging_, size)) return info;
  snn::BlobInfo blob;
  if (snn::blob_validate(staging_, size, &blob) != snn::kBlobOk) return info;
  if (blob.crc != deckusb_get_u32(hdr + 12)) return info;
  info.valid = true;
  info.generation = deckusb_get_u32(hdr + 4);
  info.blob_size = size;
  info.blob_crc = blob.crc;
  return info;
}

bool WeightStore::boot(snn::Weights& weights) {
  uploading_ = false;
  for (int s = 0; s < 2; ++s) slots_[s] = scan_slot(s);
  int best = -1;
  for (int s = 0; s < 2; ++s) {
    if (slots_[s].valid && (best < 0 || slots_[s].generation > slots_[best].generation)) best = s;
  }
  if (best >= 0) {
    const SlotInfo chosen = scan_slot(best);  // staging_ now holds that slot's blob
    if (chosen.valid && snn::blob_load(staging_, chosen.blob_size, &weights, &active_info_) == snn::kBlobOk) {
      active_ = static_cast<uint8_t>(best);
      return true;
    }
  }
  active_ = kSlotDefault;
  return snn::blob_load(default_blob_, default_size_, &weights, &active_info_) == snn::kBlobOk;
}

uint8_t WeightStore::begin(uint32_t total_size, uint32_t blob_crc) {
  uploading_ = false;
  if (total_size < snn::kBlobMinSize || total_size > snn::kBlobMaxSize) return DECKUSB_ST_BAD_ARGUMENT;
  // The inactive slot; with the default running, the older (or an invalid) one.
  if (active_ == kSlotDefault) {
    target_ = (!slots_[0].valid || (slots_[1].valid && slots_[0].generation < slots_[1].generation)) ? 0 : 1;
  } else {
    target_ = static_cast<uint8_t>(active_ ^ 1);
  }
  slots_[target_] = SlotInfo{};
  if (!hal_.flash_erase(target_)) return DECKUSB_ST_FLASH_ERROR;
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
  if (!hal_.flash_program(target_, kSlotHeaderBytes + offset, data, len)) {
    uploading_ = false;
    return DECKUSB_ST_FLASH_ERROR;
  }
  memcpy(staging_ + offset, data, len);
  received_ += len;
  return DECKUSB_ST_OK;
}

uint8_t WeightStore::commit(uint32_t blob_crc, snn::Weights& weights, uint8_t* blob_status) {
  *blob_status = snn::kBlobOk;
  if (!uploading_ || received_ != total_) return DECKUSB_ST_BAD_STATE;
  uploading_ = false;
  if (blob_crc != expected_crc_ || snn::crc32(staging_, total_) != blob_crc) return DECKUSB_ST_BAD_CRC;
  snn::BlobInfo info;
  const snn::BlobStatus st = snn::blob_validate(staging_, total_, &info);
  if (st != snn::kBlobOk) {
    *blob_status = st;
    return DECKUSB_ST_BLOB_REJECTED;
  }
  // Read the flash back: the slot must hold exactly what was sent.
  uint32_t crc = 0;
  uint8_t buf[256];
  for (uint32_t off = 0; off < total_; off += sizeof(buf)) {
    const uint32_t n = total_ - off < sizeof(buf) ? total_ - off : sizeof(buf);
    if (!hal_.flash_read(target_, kSlotHeaderBytes + off, buf, n)) return DECKUSB_ST_FLASH_ERROR;
    crc = snn::crc32_update(crc, buf, n);
  }
  if (crc != blob_crc) return DECKUSB_ST_FLASH_ERROR;
  uint32_t newest = 0;
  for (const SlotInfo& s : slots_) {
    if (s.valid && s.generation > newest) newest = s.generation;
  }
  uint8_t hdr[20];
  encode_header(hdr, newest + 1, total_, info.crc);
  if (!hal_.flash_program(target_, 0, hdr, sizeof(hdr))) return DECKUSB_ST_FLASH_ERROR;
  slots_[target_] = SlotInfo{true, newest + 1, total_, info.crc};
  snn::blob_load(staging_, total_, &weights, &active_info_);
  active_ = target_;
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
  if (slot > 1) return DECKUSB_ST_BAD_ARGUMENT;
  if (!slots_[slot].valid) return DECKUSB_ST_BAD_STATE;
  *total = slots_[slot].blob_size;
  if (offset > *total || len > *total - offset) return DECKUSB_ST_BAD_OFFSET;
  return hal_.flash_read(slot, kSlotHeaderBytes + offset, out, len) ? DECKUSB_ST_OK : DECKUSB_ST_FLASH_ERROR;
}

}  // namespace deck
