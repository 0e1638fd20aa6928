// The Teensy 4.0 board file: the only code that knows Teensyduino. It implements deck::Hal with
//   UART      Serial1 (pins 0 RX / 1 TX) at 460 800 baud 8N1, with enlarged buffers
//   USB       Serial (USB CDC; the baud rate is ignored)
//   clocks    micros() and the DWT cycle counter (600 MHz -> ns)
//   files     the weight store's files in a LittleFS_Program (program flash) of fixed size kFsBytes, so at
//             a fixed place: LittleFS puts it at the top of program flash, kFsBytes below its end
//   watchdog  WDT_T4 (WDOG1), 0.5 s (its shortest timeout), fed from DeckApp::poll; the Crazyflie itself
//             falls back to its PID within two periods of a silent deck, so the watchdog only has to
//             bring a hung deck back. During a file call the timeout is kFlashWdtSeconds and the
//             watchdog is also fed before every erase and program the file system issues (FlashWatch)
//   bootloader _reboot_Teensyduino_()
// and runs the app: loop() moves bytes in, an IntervalTimer raises a 1 kHz tick for link supervision
// and the LED. The flight log lives in RAM2 (DMAMEM), everything else in RAM1.
#include <Arduino.h>
#include <LittleFS.h>
#include <Watchdog_t4.h>

#include "../../app/deck_app.h"
#include "default_weights.h"  // generated from models/default into build/generated (Makefile)
static_assert(SNN_DEFAULT_BLOB_UNITS_P == SNN_UNITS_P && SNN_DEFAULT_BLOB_UNITS_I == SNN_UNITS_I &&
                  SNN_DEFAULT_BLOB_UNITS_D == SNN_UNITS_D,
              "the default model's shape is not the compiled SNN_UNITS_*: the deck could not load it");

namespace {

constexpr uint32_t kBaud = CFDECK_BAUD_DEFAULT;
// The file system: a constant, never derived from the weights' size, because LittleFS_Program places it
// at the end of program flash minus its size (rounded up to 64 KB) and formats whatever does not mount:
// another size would mean another place and the stored weights wiped. 512 KB is 16 of the 32 KB blocks
// LittleFS_Program uses on the Teensy 4.0: room for the stored file and an upload (2 blocks each at
// most), the metadata pairs and wear levelling.
constexpr uint32_t kFsBytes = 512u * 1024u;
static_assert(kFsBytes % 65536u == 0, "LittleFS_Program rounds its size up to 64 KB: keep it a multiple");
static_assert(2 * deck::kStoreFileMaxBytes + 4 * 32768u <= kFsBytes, "the store's two files must fit");
// The watchdog's timeout while the file system works. Flash erase and program run with interrupts off
// inside one library call; the longest is a 32 KB block erase (W25Q16JV: 120 ms typical, 1.6 s maximum),
// longer than the 0.5 s normal timeout. FlashWatch feeds before each erase and program, so the time
// between two feeds is one flash operation plus the file system's own work between two of them (reads
// of memory-mapped flash and CRCs over at most a block: well under 10 ms at 600 MHz): < 1.61 s < 2.5 s.
constexpr double kNormalWdtSeconds = 0.5;
constexpr double kFlashWdtSeconds = 2.5;
constexpr uint32_t kLogRecords = 15360;  // 30.7 s at 500 Hz, 491 520 bytes of RAM2
constexpr int kLedPin = 13;
const char* const kSlotFiles[2] = {"/slot0.bin", "/slot1.bin"};

DMAMEM uint8_t g_log_storage[kLogRecords * deck::kLogRecordBytes];
uint8_t g_uart_rx_extra[1024];
uint8_t g_uart_tx_extra[256];

WDT_T4<WDT1> g_wdt;

// WDOG1's timeout field (WCR.WT, 0.5 s steps from 0.5 s) may be rewritten while it runs; the new value is
// loaded by the next feed, which follows at once.
void watchdog_timeout(double seconds) {
  const uint8_t wt = static_cast<uint8_t>((seconds - 0.5) / 0.5);
  WDOG1_WCR = static_cast<uint16_t>((WDOG1_WCR & ~WDOG_WCR_WT(0xFF)) | WDOG_WCR_WT(wt));
  g_wdt.feed();
}

// LittleFS_Program with a watchdog feed in front of every block erase and program it issues (a single
// file call may erase several blocks: compaction, relocation at block_cycles).
class DeckFs final : public LittleFS_Program {
 public:
  bool mount() {
    if (!LittleFS_Program::begin(kFsBytes)) return false;
    erase_ = config.erase;
    prog_ = config.prog;
    config.erase = &fed_erase;
    config.prog = &fed_prog;
    return true;
  }

 private:
  static int fed_erase(const struct lfs_config* c, lfs_block_t block) {
    g_wdt.feed();
    return erase_(c, block);
  }
  static int fed_prog(const struct lfs_config* c, lfs_block_t block, lfs_off_t off, const void* buf, lfs_size_t n) {
    g_wdt.feed();
    return prog_(c, block, off, buf, n);
  }
  static int (*erase_)(const struct lfs_config*, lfs_block_t);
  static int (*prog_)(const struct lfs_config*, lfs_block_t, lfs_off_t, const void*, lfs_size_t);
};
int (*DeckFs::erase_)(const struct lfs_config*, lfs_block_t) = nullptr;
int (*DeckFs::prog_)(const struct lfs_config*, lfs_block_t, lfs_off_t, const void*, lfs_size_t) = nullptr;

DeckFs g_fs;
bool g_fs_ok = false;
bool g_wdt_running = false;

// For the duration of one file call: the long timeout (the watchdog runs only after setup()).
class FlashWatch {
 public:
  FlashWatch() {
    if (g_wdt_running) watchdog_timeout(kFlashWdtSeconds);
  }
  ~FlashWatch() {
    if (g_wdt_running) watchdog_timeout(kNormalWdtSeconds);
  }
};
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

  bool file_create(const char* path) override {
    if (!g_fs_ok) return false;
    FlashWatch watch;
    file_ = File();
    g_fs.remove(path);
    file_ = g_fs.open(path, FILE_WRITE_BEGIN);  // a new, empty file: LittleFS creates it
    return static_cast<bool>(file_);
  }
  bool file_append(const uint8_t* data, uint32_t len) override {
    if (!file_) return false;
    FlashWatch watch;
    return file_.write(data, len) == len;
  }
  bool file_close() override {
    // File::close reports nothing; the store reads the file back before it relies on it.
    FlashWatch watch;
    file_.close();
    file_ = File();
    return true;
  }
  int32_t file_size(const char* path) override {
    if (!g_fs_ok) return deck::kFileSystemDown;
    if (!g_fs.exists(path)) return deck::kFileAbsent;
    File f = g_fs.open(path, FILE_READ);
    return f ? static_cast<int32_t>(f.size()) : deck::kFileAbsent;
  }
  bool file_read(const char* path, uint32_t offset, uint8_t* data, uint32_t len) override {
    if (!g_fs_ok) return false;
    File f = g_fs.open(path, FILE_READ);
    if (!f) return false;
    const bool ok = f.seek(offset, SeekSet) && f.read(data, len) == len;
    f.close();
    return ok;
  }
  bool file_rename(const char* from, const char* to) override {
    if (!g_fs_ok) return false;
    FlashWatch watch;
    return g_fs.rename(from, to);
  }
  bool file_remove(const char* path) override {
    if (!g_fs_ok) return false;
    FlashWatch watch;
    return g_fs.remove(path) || !g_fs.exists(path);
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
  File file_;  // the file being written (file_create .. file_close)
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
  // Mounted (or, on a blank or foreign flash region, formatted) before the watchdog starts: a format
  // erases blocks with no feed.
  g_fs_ok = g_fs.mount();
  g_app.boot();
  WDT_timings_t wdt_config;
  wdt_config.timeout = kNormalWdtSeconds;  // seconds without a feed before the reset (0.5 s steps)
  g_wdt.begin(wdt_config);
  g_wdt_running = true;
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
