// The Teensy 4.0 board file: the only code that knows Teensyduino. It implements deck::Hal with
//   UART      Serial1 (pins 0 RX / 1 TX) at 460 800 baud 8N1, with enlarged buffers
//   USB       Serial (USB CDC; the baud rate is ignored)
//   clocks    micros() and the DWT cycle counter (600 MHz -> ns)
//   flash     two files in LittleFS_Program (the program flash), one per weight slot, holding the NOR
//             image of the slot: erase writes 0xFF, program ANDs the new bytes in, as deck::Hal specifies
//   watchdog  WDT_T4 (WDT1, 0.5 s, its shortest timeout), fed from DeckApp::poll; the Crazyflie itself
//             falls back to its PID within two periods of a silent deck, so the watchdog only has to
//             bring a hung deck back
//   bootloader _reboot_Teensyduino_()
// and runs the app: loop() moves bytes in, an IntervalTimer raises a 1 kHz tick for link supervision
// and the LED. The flight log lives in RAM2 (DMAMEM), everything else in RAM1.
#include <Arduino.h>
#include <LittleFS.h>
#include <WDT_T4.h>

#include "../../app/deck_app.h"
#include "default_weights.h"  // generated from models/default into build/generated (Makefile)
static_assert(SNN_DEFAULT_BLOB_UNITS_P == SNN_UNITS_P && SNN_DEFAULT_BLOB_UNITS_I == SNN_UNITS_I &&
                  SNN_DEFAULT_BLOB_UNITS_D == SNN_UNITS_D,
              "the default model's shape is not the compiled SNN_UNITS_*: the deck could not load it");

namespace {

constexpr uint32_t kBaud = CFDECK_BAUD_DEFAULT;
constexpr uint32_t kLogRecords = 15360;  // 30.7 s at 500 Hz, 491 520 bytes of RAM2
constexpr int kLedPin = 13;
const char* const kSlotFiles[2] = {"/slot0.bin", "/slot1.bin"};

DMAMEM uint8_t g_log_storage[kLogRecords * deck::kLogRecordBytes];
uint8_t g_uart_rx_extra[1024];
uint8_t g_uart_tx_extra[256];

LittleFS_Program g_fs;
bool g_fs_ok = false;
WDT_T4<WDT1> g_wdt;
IntervalTimer g_tick_timer;
volatile uint32_t g_ticks = 0;

void on_tick() { g_ticks = g_ticks + 1; }

class TeensyHal final : public deck::Hal {
 public:
  uint32_t micros() override { return ::micros(); }
  // 600 MHz cycles -> ns (x 5/3), accumulated so that the cycle counter's wrap every 7.2 s is seamless.
  uint32_t nanos() override {
    const uint32_t cycles = ARM_DWT_CYCCNT;
    frac_ += static_cast<uint64_t>(cycles - last_cycles_) * 5u;
    last_cycles_ = cycles;
    ns_ += static_cast<uint32_t>(frac_ / 3u);
    frac_ %= 3u;
    return ns_;
  }
  void uart_write(const uint8_t* data, uint32_t len) override { Serial1.write(data, len); }
  void usb_write(const uint8_t* data, uint32_t len) override { Serial.write(data, len); }

  bool flash_erase(int slot) override {
    if (!g_fs_ok) return false;
    g_fs.remove(kSlotFiles[slot]);
    File f = g_fs.open(kSlotFiles[slot], FILE_WRITE_BEGIN);
    if (!f) return false;
    uint8_t ff[256];
    memset(ff, 0xFF, sizeof(ff));
    bool ok = true;
    for (uint32_t off = 0; off < deck::kSlotBytes && ok; off += sizeof(ff)) ok = f.write(ff, sizeof(ff)) == sizeof(ff);
    f.close();
    return ok;
  }

  bool flash_program(int slot, uint32_t offset, const uint8_t* data, uint32_t len) override {
    if (!g_fs_ok || offset + len > deck::kSlotBytes) return false;
    File f = g_fs.open(kSlotFiles[slot], FILE_WRITE_BEGIN);
    if (!f) return false;
    uint8_t buf[256];
    bool ok = true;
    while (len && ok) {
      const uint32_t n = len < sizeof(buf) ? len : sizeof(buf);
      ok = f.seek(offset) && f.read(buf, n) == static_cast<int>(n);
      for (uint32_t i = 0; ok && i < n; ++i) buf[i] &= data[i];
      ok = ok && f.seek(offset) && f.write(buf, n) == n;
      offset += n;
      data += n;
      len -= n;
    }
    f.close();
    return ok;
  }

  bool flash_read(int slot, uint32_t offset, uint8_t* data, uint32_t len) override {
    if (!g_fs_ok) return false;
    File f = g_fs.open(kSlotFiles[slot], FILE_READ);
    if (!f) {
      memset(data, 0xFF, len);  // never written: reads as erased
      return true;
    }
    const bool ok = f.seek(offset) && f.read(data, len) == static_cast<int>(len);
    f.close();
    return ok;
  }

  void watchdog_kick() override { g_wdt.feed(); }
  void reboot_to_bootloader() override {
    Serial.flush();
    _reboot_Teensyduino_();
  }

 private:
  uint32_t last_cycles_ = 0;
  uint64_t frac_ = 0;
  uint32_t ns_ = 0;
};

TeensyHal g_hal;
deck::FlightLog g_log(g_log_storage, kLogRecords);
deck::DeckApp g_app(g_hal, g_log, snn_default_blob, SNN_DEFAULT_BLOB_SIZE);
uint8_t g_buf[512];

}  // namespace

void setup() {
  pinMode(kLedPin, OUTPUT);
  ARM_DEMCR |= ARM_DEMCR_TRCENA;  // start the cycle counter used for loop timing
  ARM_DWT_CTRL |= ARM_DWT_CTRL_CYCCNTENA;
  Serial1.addMemoryForRead(g_uart_rx_extra, sizeof(g_uart_rx_extra));
  Serial1.addMemoryForWrite(g_uart_tx_extra, sizeof(g_uart_tx_extra));
  Serial1.begin(kBaud, SERIAL_8N1);
  Serial.begin(115200);
  g_fs_ok = g_fs.begin(4 * deck::kSlotBytes);  // two slots plus LittleFS's own blocks
  WDT_timings_t wdt_config;
  wdt_config.timeout = 0.5;  // seconds without a feed before the reset (WDOG1 counts in 0.5 s steps)
  g_wdt.begin(wdt_config);
  g_app.boot();
  g_tick_timer.begin(on_tick, 1000);
}

void loop() {
  int n = Serial1.available();
  if (n > 0) {
    n = Serial1.readBytes(reinterpret_cast<char*>(g_buf), n < static_cast<int>(sizeof(g_buf)) ? n : sizeof(g_buf));
    g_app.feed_uart(g_buf, static_cast<uint32_t>(n));
  }
  n = Serial.available();
  if (n > 0) {
    n = Serial.readBytes(reinterpret_cast<char*>(g_buf), n < static_cast<int>(sizeof(g_buf)) ? n : sizeof(g_buf));
    g_app.feed_usb(g_buf, static_cast<uint32_t>(n));
  }
  static uint32_t last_tick = 0;
  if (g_ticks != last_tick) {
    last_tick = g_ticks;
    g_app.poll();
    // LED: steady while the Crazyflie's link is up, slow blink without it.
    digitalWriteFast(kLedPin, g_app.link_up() || ((last_tick / 500) & 1) ? HIGH : LOW);
  }
}
