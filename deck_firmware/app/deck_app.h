// The deck logic, board-independent: UART request in -> network step -> reply out, the USB command
// server, modes, link supervision, statistics and the flight log. The board calls feed_uart/feed_usb with
// whatever bytes arrived and poll() often (at least every millisecond); everything else goes through Hal.
//
// Per request frame (docs/uart-protocol.md):
//   armed flag set  -> inputs = wire values / 10 (deg/s), one network step
//   armed flag clear -> network reset, then one step with zero inputs (docs/network.md "Reset")
//   mode run: terms = sat_i16(term), status RUNNING; bypass: the network steps and is logged, the reply
//   carries zero terms and BYPASS; standby: the network is held in reset, zero terms, BYPASS.
// Link supervision: no valid request for link_timeout_us -> reset the network, count a timeout, and flag
// RESET on the next reply. A request more than late_us after the previous one counts as late.
#ifndef DECK_APP_H
#define DECK_APP_H

#include <stdint.h>

#include "../core/network.h"
#include "../protocol/cf_deck_uart.h"
#include "../protocol/deck_usb.h"
#include "flight_log.h"
#include "hal.h"
#include "weight_store.h"

namespace deck {

constexpr uint8_t kFirmwareMajor = 0;
constexpr uint8_t kFirmwareMinor = 1;
// USB line quiet this long -> abandon a partial frame. Measured on the real-time ns clock (the host
// simulator's microsecond clock may be a lock-step one that only UART frames move).
constexpr uint32_t kUsbIdleNs = 20000000;

struct DeckConfig {
  uint32_t link_timeout_us = 100000;  // 50 missed frames at 500 Hz
  uint32_t late_us = 4000;            // two 2 ms periods
  uint32_t overrun_ns = 1000000;      // half a period: past this the reply risks missing the next frame
};

struct DeckStats {
  uint32_t frames_late;
  uint32_t timeouts;
  uint32_t resets;    // reset events (entering reset from a running state)
  uint32_t steps;     // network steps
  uint32_t overruns;  // requests whose handling took longer than overrun_ns
  uint32_t loop_min_ns;
  uint32_t loop_max_ns;
  uint64_t loop_sum_ns;
  uint32_t loop_count;
};

class DeckApp {
 public:
  DeckApp(Hal& hal, FlightLog& log, const uint8_t* default_blob, uint32_t default_size);
  // Loads the weights (newest valid slot, else the default); false if even the default is invalid.
  bool boot();
  void feed_uart(const uint8_t* data, uint32_t len);
  void feed_usb(const uint8_t* data, uint32_t len);
  void poll();

  uint8_t mode() const { return mode_; }
  bool link_up() const { return link_up_; }
  const DeckStats& stats() const { return stats_; }
  const cfdeck_parser_t& uart_parser() const { return uart_; }
  const deckusb_parser_t& usb_parser() const { return usb_; }
  const WeightStore& store() const { return store_; }
  const snn::Network& network() const { return net_; }
  DeckConfig& config() { return cfg_; }

 private:
  void handle_request(const uint8_t* frame);
  void handle_usb(const uint8_t* frame);
  uint32_t usb_command(uint8_t cmd, const uint8_t* in, uint32_t in_len, uint8_t* out);
  void reset_network();
  void reset_stats();

  Hal& hal_;
  FlightLog& log_;
  WeightStore store_;
  snn::Weights weights_;
  snn::Network net_;
  cfdeck_parser_t uart_;
  deckusb_parser_t usb_;
  DeckConfig cfg_;
  DeckStats stats_;
  uint8_t mode_ = DECKUSB_MODE_RUN;
  bool link_up_ = false;
  bool report_reset_ = false;  // flag RESET on the next reply (link was lost)
  bool in_reset_ = true;       // network state is the reset state
  bool armed_ = false;
  bool prev_overrun_ = false;
  bool reboot_pending_ = false;
  uint32_t last_frame_us_ = 0;
  uint32_t last_usb_ns_ = 0;
  uint32_t boot_us_ = 0;
  uint8_t usb_frame_out_[DECKUSB_MAX_FRAME];
  uint8_t usb_payload_out_[DECKUSB_MAX_PAYLOAD];
};

}  // namespace deck

#endif
