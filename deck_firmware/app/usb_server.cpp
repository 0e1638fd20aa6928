// The USB command server of DeckApp: one function per command of docs/usb-protocol.md. Each writes the
// response payload (status byte first) and returns its length.
#include <string.h>

#include "deck_app.h"

namespace deck {

namespace {

uint32_t status_only(uint8_t* out, uint8_t status) {
  out[0] = status;
  return 1;
}

}  // namespace

uint32_t DeckApp::usb_command(uint8_t cmd, const uint8_t* in, uint32_t n, uint8_t* out) {
  out[0] = DECKUSB_ST_OK;
  uint8_t* d = out + 1;
  switch (cmd) {
    case DECKUSB_CMD_IDENTIFY: {
      if (n != 0) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      const snn::BlobInfo& info = store_.active_info();
      d[0] = kFirmwareMajor;
      d[1] = kFirmwareMinor;
      d[2] = DECKUSB_VERSION;
      d[3] = CFDECK_VERSION;
      for (int k = 0; k < 3; ++k) deckusb_put_u16(d + 4 + 2 * k, static_cast<uint16_t>(snn::kUnits[k]));
      deckusb_put_u32(d + 10, snn::kBlobMaxSize);
      d[14] = store_.active_slot();
      d[15] = mode_;
      deckusb_put_u32(d + 16, store_.active_generation());
      deckusb_put_u32(d + 20, info.total_size);
      deckusb_put_u32(d + 24, info.crc);
      memcpy(d + 28, info.model_id, 16);
      d[44] = info.rng_kind;
      d[45] = info.axis_mask;
      d[46] = static_cast<uint8_t>((store_.active_slot() == kSlotDefault ? 1 : 0) | (link_up_ ? 2 : 0) |
                                   (log_.running() ? 4 : 0) | (store_.uploading() ? 8 : 0));
      d[47] = store_.weights_source();
      d[48] = store_.weights_detail();
      return 1 + 49;
    }
    case DECKUSB_CMD_UPLOAD_BEGIN: {
      if (n != 8) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      const uint8_t st = store_.begin(deckusb_get_u32(in), deckusb_get_u32(in + 4));
      if (st != DECKUSB_ST_OK) return status_only(out, st);
      d[0] = store_.upload_slot();
      return 2;
    }
    case DECKUSB_CMD_UPLOAD_CHUNK: {
      if (n < 9 || n - 8 > DECKUSB_MAX_DATA) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      const uint8_t st = store_.chunk(deckusb_get_u32(in), deckusb_get_u32(in + 4), in + 8, n - 8);
      out[0] = st;
      deckusb_put_u32(d, store_.received());
      return 5;
    }
    case DECKUSB_CMD_UPLOAD_COMMIT: {
      if (n != 4) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      // Never swap weights under a Crazyflie the network is flying.
      if (mode_ == DECKUSB_MODE_RUN && link_up_ && armed_) return status_only(out, DECKUSB_ST_BAD_STATE);
      uint8_t blob_status = 0;
      const uint8_t st = store_.commit(deckusb_get_u32(in), weights_, &blob_status);
      if (st == DECKUSB_ST_OK) {
        snn::network_init(net_, weights_);
        in_reset_ = true;
      }
      out[0] = st;
      d[0] = blob_status;
      d[1] = store_.active_slot();
      deckusb_put_u32(d + 2, store_.active_generation());
      return 7;
    }
    case DECKUSB_CMD_UPLOAD_ABORT:
      if (n != 0) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      store_.abort();
      return 1;
    case DECKUSB_CMD_READ_BLOB: {
      if (n != 7) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      const uint32_t len = deckusb_get_u16(in + 5);
      if (len > DECKUSB_MAX_DATA) return status_only(out, DECKUSB_ST_BAD_ARGUMENT);
      uint32_t total = 0;
      const uint8_t st = store_.read_blob(in[0], deckusb_get_u32(in + 1), d + 4, len, &total);
      if (st != DECKUSB_ST_OK) return status_only(out, st);
      deckusb_put_u32(d, total);
      return 5 + len;
    }
    case DECKUSB_CMD_SET_MODE: {
      if (n != 1) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      if (in[0] > DECKUSB_MODE_STANDBY) return status_only(out, DECKUSB_ST_BAD_ARGUMENT);
      if (in[0] != mode_) reset_network();
      mode_ = in[0];
      d[0] = mode_;
      return 2;
    }
    case DECKUSB_CMD_GET_STATS: {
      if (n != 0) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      const uint32_t mean = stats_.loop_count ? static_cast<uint32_t>(stats_.loop_sum_ns / stats_.loop_count) : 0;
      const uint32_t values[15] = {
          uart_.frames_ok,
          uart_.crc_errors + uart_.header_errors,
          uart_.bytes_dropped,
          stats_.frames_late,
          stats_.timeouts,
          stats_.resets,
          stats_.steps,
          stats_.overruns,
          stats_.loop_count ? stats_.loop_min_ns : 0,
          mean,
          stats_.loop_max_ns,
          usb_.frames_ok,
          usb_.crc_errors + usb_.header_errors,
          (hal_.micros() - boot_us_) / 1000u,
          net_.rng.step,
      };
      for (int i = 0; i < 15; ++i) deckusb_put_u32(d + 4 * i, values[i]);
      return 1 + 60;
    }
    case DECKUSB_CMD_RESET_STATS:
      if (n != 0) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      reset_stats();
      {
        // Parser counters restart too; a partly received frame stays buffered.
        uart_.frames_ok = uart_.crc_errors = uart_.header_errors = uart_.bytes_dropped = uart_.bytes_in_frames = 0;
        usb_.frames_ok = usb_.crc_errors = usb_.header_errors = usb_.stalls = usb_.bytes_dropped = usb_.bytes_in_frames = 0;
      }
      return 1;
    case DECKUSB_CMD_LOG_START:
      if (n != 1) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      if (in[0] == 0) return status_only(out, DECKUSB_ST_BAD_ARGUMENT);
      log_.start(in[0]);
      deckusb_put_u32(d, log_.capacity());
      return 5;
    case DECKUSB_CMD_LOG_STOP:
      if (n != 0) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      log_.stop();
      return 1;
    case DECKUSB_CMD_LOG_INFO:
      if (n != 0) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      d[0] = log_.running();
      d[1] = log_.decimation();
      deckusb_put_u16(d + 2, kLogRecordBytes);
      deckusb_put_u32(d + 4, log_.capacity());
      deckusb_put_u32(d + 8, log_.first_index());
      deckusb_put_u32(d + 12, log_.next_index());
      return 17;
    case DECKUSB_CMD_LOG_READ: {
      if (n != 6) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      uint32_t index = deckusb_get_u32(in);
      uint32_t count = deckusb_get_u16(in + 4);
      const uint32_t max_count = DECKUSB_MAX_DATA / kLogRecordBytes;
      if (count > max_count) count = max_count;
      if (index < log_.first_index()) index = log_.first_index();
      uint32_t got = 0;
      while (got < count && log_.read(index + got, d + 6 + got * kLogRecordBytes)) ++got;
      deckusb_put_u32(d, index);
      deckusb_put_u16(d + 4, static_cast<uint16_t>(got));
      return 7 + got * kLogRecordBytes;
    }
    case DECKUSB_CMD_REBOOT_BOOTLOADER:
      if (n != 0) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      reboot_pending_ = true;  // after this response has been written (poll)
      return 1;
    case DECKUSB_CMD_SET_CONFIG: {
      if (n != 12) return status_only(out, DECKUSB_ST_BAD_LENGTH);
      const uint32_t timeout = deckusb_get_u32(in), late = deckusb_get_u32(in + 4), overrun = deckusb_get_u32(in + 8);
      if (!timeout || !late || !overrun) return status_only(out, DECKUSB_ST_BAD_ARGUMENT);
      cfg_.link_timeout_us = timeout;
      cfg_.late_us = late;
      cfg_.overrun_ns = overrun;
      memcpy(d, in, 12);
      return 13;
    }
    default:
      return status_only(out, DECKUSB_ST_UNKNOWN_COMMAND);
  }
}

}  // namespace deck
