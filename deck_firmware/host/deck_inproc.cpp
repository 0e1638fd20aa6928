// deck_inproc: the deck's app logic (deck_firmware/app + core, the code deck_sim runs) in a shared library,
// so the simulator can step it in its own process in lock step without two pty hops per 2 ms period.
//
// Same DeckApp, same compiled-in default weights (deck_firmware's generated header), same lock-step clock as `deck_sim --lockstep STEP_US`
// (the microsecond clock starts at 0 and advances by STEP_US when a request frame arrives); the nanosecond
// clock is virtual too (micros * 1000), so the loop-overrun flag cannot depend on the host's load. Flash
// is two slots in memory with NOR semantics (erased at creation). Built by groundstation/sim/snn_deck/
// inproc.py with -ffp-contract=off like every parity-relevant deck build.
//
// C API (ctypes): dk_create(step_us) -> handle; dk_uart / dk_usb feed bytes in and copy what the deck
// wrote on that line into out (returns the byte count, or -1 if out is too small); dk_destroy.
#include <stdint.h>
#include <string.h>

#include <new>

#include "../app/deck_app.h"
#include "../app/ram_files.h"
#include "default_weights.h"  // deck_firmware/build/generated: the project's default model, as deck_sim

namespace {

constexpr uint32_t kOutCapacity = 8192;
constexpr uint32_t kLogCapacity = 15360;  // the Teensy's: 30.7 s at 500 Hz

class InprocHal final : public deck::Hal {
 public:
  explicit InprocHal(uint32_t step_us) : step_us_(step_us) {}
  uint32_t micros() override { return virtual_us_; }
  uint32_t nanos() override { return virtual_us_ * 1000u; }
  void uart_write(const uint8_t* d, uint32_t n) override { append(uart_out_, uart_len_, d, n); }
  void usb_write(const uint8_t* d, uint32_t n) override { append(usb_out_, usb_len_, d, n); }
  bool file_create(const char* p) override { return files_.create(p); }
  bool file_append(const uint8_t* d, uint32_t n) override { return files_.append(d, n); }
  bool file_close() override { return files_.close(); }
  int32_t file_size(const char* p) override { return files_.size(p); }
  bool file_read(const char* p, uint32_t off, uint8_t* d, uint32_t n) override { return files_.read(p, off, d, n); }
  bool file_rename(const char* a, const char* b) override { return files_.rename(a, b); }
  bool file_remove(const char* p) override { return files_.remove(p); }
  void watchdog_kick() override {}
  void reboot_to_bootloader() override { reboot_requested = true; }
  void on_request_frame() override { virtual_us_ += step_us_; }

  // Moves what the deck wrote on a line into out; -1 when it does not fit.
  int32_t take(bool usb, uint8_t* out, uint32_t cap) {
    uint8_t* buf = usb ? usb_out_ : uart_out_;
    uint32_t& len = usb ? usb_len_ : uart_len_;
    if (len > cap) return -1;
    memcpy(out, buf, len);
    const int32_t n = static_cast<int32_t>(len);
    len = 0;
    return n;
  }
  bool overflowed = false;
  bool reboot_requested = false;

 private:
  void append(uint8_t* buf, uint32_t& len, const uint8_t* d, uint32_t n) {
    if (n > kOutCapacity - len) {
      overflowed = true;  // more than a period's worth unread: the bytes are lost, as on a full FIFO
      return;
    }
    memcpy(buf + len, d, n);
    len += n;
  }
  uint32_t step_us_;
  uint32_t virtual_us_ = 0;
  deck::RamFiles<3, deck::kStoreFileMaxBytes> files_;
  uint8_t uart_out_[kOutCapacity];
  uint8_t usb_out_[kOutCapacity];
  uint32_t uart_len_ = 0, usb_len_ = 0;
};

struct Deck {
  explicit Deck(uint32_t step_us)
      : hal(step_us), log(log_storage, kLogCapacity), app(hal, log, snn_default_blob, SNN_DEFAULT_BLOB_SIZE) {}
  InprocHal hal;
  uint8_t log_storage[kLogCapacity * deck::kLogRecordBytes];
  deck::FlightLog log;
  deck::DeckApp app;
};

void after_input(Deck* d) {
  d->app.poll();
  if (d->hal.reboot_requested) {  // as deck_sim: the board boots again from its flash
    d->hal.reboot_requested = false;
    d->app.boot();
  }
}

}  // namespace

extern "C" {

void* dk_create(uint32_t step_us) {
  Deck* d = new (std::nothrow) Deck(step_us);
  if (d && !d->app.boot()) {
    delete d;
    return nullptr;
  }
  return d;
}

void dk_destroy(void* handle) { delete static_cast<Deck*>(handle); }

int32_t dk_uart(void* handle, const uint8_t* in, uint32_t len, uint8_t* out, uint32_t cap) {
  Deck* d = static_cast<Deck*>(handle);
  d->app.feed_uart(in, len);
  after_input(d);
  return d->hal.take(false, out, cap);
}

int32_t dk_usb(void* handle, const uint8_t* in, uint32_t len, uint8_t* out, uint32_t cap) {
  Deck* d = static_cast<Deck*>(handle);
  d->app.feed_usb(in, len);
  after_input(d);
  return d->hal.take(true, out, cap);
}

}  // extern "C"
