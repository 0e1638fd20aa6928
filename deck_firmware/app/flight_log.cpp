#include "flight_log.h"

#include <string.h>

#include "../protocol/cf_deck_uart.h"
#include "../protocol/deck_usb.h"

namespace deck {

static_assert(kLogRecordBytes == DECKUSB_LOG_RECORD_LEN, "record size is part of the USB protocol");

void log_record_encode(const LogRecord& r, uint8_t out[kLogRecordBytes]) {
  deckusb_put_u32(out, r.t_us);
  deckusb_put_u16(out + 4, r.loop_us);
  out[6] = r.seq;
  out[7] = r.status;
  for (int i = 0; i < 3; ++i) {
    cfdeck_put_i16(out + 8 + 2 * i, r.setpoint[i]);
    cfdeck_put_i16(out + 14 + 2 * i, r.measured[i]);
    cfdeck_put_i16(out + 20 + 2 * i, r.command[i]);
    deckusb_put_u16(out + 26 + 2 * i, r.spikes[i]);
  }
}

void FlightLog::start(uint8_t decimation) {
  decimation_ = decimation ? decimation : 1;
  next_ = 0;
  phase_ = 0;
  running_ = capacity_ > 0;
}

void FlightLog::offer(const LogRecord& r) {
  if (!running_) return;
  const bool take = phase_ == 0;
  phase_ = static_cast<uint8_t>((phase_ + 1) % decimation_);
  if (!take) return;
  log_record_encode(r, storage_ + (next_ % capacity_) * kLogRecordBytes);
  ++next_;
}

bool FlightLog::read(uint32_t index, uint8_t out[kLogRecordBytes]) const {
  if (index < first_index() || index >= next_) return false;
  memcpy(out, storage_ + (index % capacity_) * kLogRecordBytes, kLogRecordBytes);
  return true;
}

}  // namespace deck
