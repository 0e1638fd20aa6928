#include "deck_app.h"

#include <string.h>

namespace deck {

DeckApp::DeckApp(Hal& hal, FlightLog& log, const uint8_t* default_blob, uint32_t default_size)
    : hal_(hal), log_(log), store_(hal, default_blob, default_size) {
  cfdeck_parser_init(&uart_, CFDECK_TYPE_REQUEST);
  deckusb_parser_init(&usb_, 0);
  reset_stats();
}

void DeckApp::reset_stats() {
  memset(&stats_, 0, sizeof(stats_));
  stats_.loop_min_ns = 0xFFFFFFFFu;
}

bool DeckApp::boot() {
  // Everything a power-up starts afresh (RAM): parsers, statistics, mode, flags, the flight log.
  cfdeck_parser_init(&uart_, CFDECK_TYPE_REQUEST);
  deckusb_parser_init(&usb_, 0);
  reset_stats();
  log_.clear();
  mode_ = DECKUSB_MODE_RUN;
  report_reset_ = armed_ = prev_overrun_ = reboot_pending_ = false;
  memset(&weights_, 0, sizeof(weights_));
  const bool ok = store_.boot(weights_);
  snn::network_init(net_, weights_);
  in_reset_ = true;
  link_up_ = false;
  boot_us_ = hal_.micros();
  return ok;
}

void DeckApp::reset_network() {
  snn::network_reset(net_);
  if (!in_reset_) ++stats_.resets;
  in_reset_ = true;
}

void DeckApp::feed_uart(const uint8_t* data, uint32_t len) {
  uint8_t frame[CFDECK_MAX_FRAME_LEN];
  for (uint32_t i = 0; i < len; ++i) {
    if (cfdeck_parser_feed(&uart_, data[i], frame)) handle_request(frame);
  }
}

void DeckApp::feed_usb(const uint8_t* data, uint32_t len) {
  if (len) last_usb_ns_ = hal_.nanos();
  for (uint32_t i = 0; i < len; ++i) {
    if (deckusb_parser_feed(&usb_, data[i])) handle_usb(usb_.buf);
  }
}

void DeckApp::poll() {
  if (link_up_ && hal_.micros() - last_frame_us_ > cfg_.link_timeout_us) {
    link_up_ = false;
    ++stats_.timeouts;
    reset_network();
    report_reset_ = true;
  }
  // A quiet USB line with a partial frame buffered: a corrupted length field is waiting for bytes that
  // will not come; abandon it and look at what followed.
  if (deckusb_parser_pending(&usb_) && hal_.nanos() - last_usb_ns_ > kUsbIdleNs) {
    for (uint32_t n = deckusb_parser_idle(&usb_); n; n = deckusb_parser_next(&usb_)) handle_usb(usb_.buf);
  }
  hal_.watchdog_kick();
  if (reboot_pending_) {
    reboot_pending_ = false;
    hal_.reboot_to_bootloader();
  }
}

static int16_t sum_terms_i16(const int16_t* t) {
  const int32_t s = static_cast<int32_t>(t[0]) + t[1] + t[2];
  return static_cast<int16_t>(s > 32767 ? 32767 : (s < -32768 ? -32768 : s));
}

void DeckApp::handle_request(const uint8_t* frame) {
  hal_.on_request_frame();
  const uint32_t t0 = hal_.nanos();
  const uint32_t now = hal_.micros();
  cfdeck_request_t req;
  cfdeck_decode_request(frame, &req);
  if (link_up_ && now - last_frame_us_ > cfg_.late_us) ++stats_.frames_late;
  link_up_ = true;
  last_frame_us_ = now;
  armed_ = (req.flags & CFDECK_FLAG_ARMED) != 0;

  cfdeck_reply_t rep = {};
  rep.seq = req.seq;
  uint8_t status = 0;
  int16_t computed[9] = {};
  snn::StepOutput out = {};
  if (report_reset_) {
    status |= CFDECK_STATUS_RESET;
    report_reset_ = false;
  }
  if (mode_ == DECKUSB_MODE_STANDBY) {
    reset_network();
    status |= CFDECK_STATUS_BYPASS;
  } else {
    snn::StepInput in = {};
    if (armed_) {
      for (int a = 0; a < 3; ++a) {
        in.setpoint[a] = cfdeck_rate_from_wire(req.setpoint[a]);
        in.measured[a] = cfdeck_rate_from_wire(req.measured[a]);
      }
      in_reset_ = false;
    } else {
      reset_network();
      status |= CFDECK_STATUS_RESET;
    }
    snn::network_step(net_, in, out);
    ++stats_.steps;
    status |= CFDECK_STATUS_RUNNING;
    for (int a = 0; a < 3; ++a) {
      for (int k = 0; k < 3; ++k) {
        const float v = out.terms[a][k];
        if (v > 32767.0f || v < -32768.0f) status |= CFDECK_STATUS_SATURATED;
        computed[3 * a + k] = cfdeck_sat_i16(v);
      }
    }
    if (mode_ == DECKUSB_MODE_RUN) {
      memcpy(rep.terms, computed, sizeof(rep.terms));
    } else {
      status |= CFDECK_STATUS_BYPASS;
    }
  }
  if (store_.active_slot() == kSlotDefault) status |= CFDECK_STATUS_DEFAULT_WTS;
  if (prev_overrun_) status |= CFDECK_STATUS_OVERRUN;
  rep.status = status;
  uint8_t reply[CFDECK_REPLY_LEN];
  cfdeck_encode_reply(&rep, reply);
  hal_.uart_write(reply, sizeof(reply));

  const uint32_t loop_ns = hal_.nanos() - t0;
  prev_overrun_ = loop_ns > cfg_.overrun_ns;
  if (prev_overrun_) ++stats_.overruns;
  if (loop_ns < stats_.loop_min_ns) stats_.loop_min_ns = loop_ns;
  if (loop_ns > stats_.loop_max_ns) stats_.loop_max_ns = loop_ns;
  stats_.loop_sum_ns += loop_ns;
  ++stats_.loop_count;

  LogRecord rec;
  rec.t_us = now;
  const uint32_t loop_us = loop_ns / 1000u;
  rec.loop_us = static_cast<uint16_t>(loop_us > 0xFFFFu ? 0xFFFFu : loop_us);
  rec.seq = req.seq;
  rec.status = status;
  for (int a = 0; a < 3; ++a) {
    rec.setpoint[a] = req.setpoint[a];
    rec.measured[a] = req.measured[a];
    rec.command[a] = sum_terms_i16(computed + 3 * a);
    uint32_t spikes = 0;
    for (int b = 0; b < 3; ++b) spikes += out.spikes[b][a];
    rec.spikes[a] = static_cast<uint16_t>(spikes);
  }
  log_.offer(rec);
}

void DeckApp::handle_usb(const uint8_t* frame) {
  const uint8_t cmd = frame[3];
  const uint8_t seq = frame[4];
  const uint32_t len = deckusb_get_u16(frame + 5);
  const uint32_t out_len = usb_command(cmd, frame + DECKUSB_HEADER_LEN, len, usb_payload_out_);
  const uint32_t n = deckusb_encode(static_cast<uint8_t>(cmd | DECKUSB_RESPONSE), seq, usb_payload_out_, out_len,
                                    usb_frame_out_);
  hal_.usb_write(usb_frame_out_, n);
}

}  // namespace deck
