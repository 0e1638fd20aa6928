// The deck firmware's own footprint on the M7 (everything but the board support): the app with its
// weights, network, staging buffer and a 30 s flight log, over a HAL that does nothing. `make bench`
// reports its flash (text + data) and RAM (data + bss) from this image; the Teensy build adds the
// Teensyduino core and the board file on top.
#include "../app/deck_app.h"
#include "default_weights.h"  // generated from models/default into build/generated (Makefile)
static_assert(SNN_DEFAULT_BLOB_UNITS_P == SNN_UNITS_P && SNN_DEFAULT_BLOB_UNITS_I == SNN_UNITS_I &&
                  SNN_DEFAULT_BLOB_UNITS_D == SNN_UNITS_D,
              "the default model's shape is not the compiled SNN_UNITS_*: the deck could not load it");

namespace {

class NullHal final : public deck::Hal {
 public:
  uint32_t micros() override { return ++t_; }
  uint32_t nanos() override { return ++t_; }
  void uart_write(const uint8_t*, uint32_t) override {}
  void usb_write(const uint8_t*, uint32_t) override {}
  bool file_create(const char*) override { return true; }
  bool file_append(const uint8_t*, uint32_t) override { return true; }
  bool file_close() override { return true; }
  int32_t file_size(const char*) override { return deck::kFileAbsent; }
  bool file_read(const char*, uint32_t, uint8_t*, uint32_t) override { return false; }
  bool file_rename(const char*, const char*) override { return true; }
  bool file_remove(const char*) override { return true; }
  void watchdog_kick() override {}
  void reboot_to_bootloader() override {}

 private:
  uint32_t t_ = 0;
};

constexpr uint32_t kLogRecords = 15360;  // 30.7 s at 500 Hz
uint8_t g_log_storage[kLogRecords * deck::kLogRecordBytes];
NullHal g_hal;
deck::FlightLog g_log(g_log_storage, kLogRecords);
deck::DeckApp g_app(g_hal, g_log, snn_default_blob, SNN_DEFAULT_BLOB_SIZE);

}  // namespace

int main() {
  g_app.boot();
  uint8_t frame[CFDECK_REQUEST_LEN];
  cfdeck_request_t req = {0, CFDECK_FLAG_ARMED, {10, 20, 30}, {1, 2, 3}};
  cfdeck_encode_request(&req, frame);
  g_app.feed_uart(frame, sizeof(frame));
  g_app.poll();
  return g_app.stats().steps == 1 ? 0 : 1;
}
