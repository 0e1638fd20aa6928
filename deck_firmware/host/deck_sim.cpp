// deck_sim: the deck's app logic on the host, over a host HAL. This is the simulated deck that the
// simulated Crazyflie and the ground-station tests talk to.
//
//   deck_sim --flash DIR [--lockstep STEP_US] [--link-timeout-ms MS] [--log-capacity N]
//
// - UART and USB serial are two pseudo-terminals (raw mode). On start it prints one JSON line on stdout:
//     {"event": "ready", "uart": "/dev/pts/N", "usb": "/dev/pts/M", "flash": DIR, "clock": "real"|"lockstep",
//      "step_us": S, "pid": P}
//   and later {"event": "reboot", "reason": "bootloader"} when asked to reboot into the bootloader (the
//   simulated deck then boots again from its flash, as the board would after re-flashing).
// - Flash is DIR, a directory standing for the deck's file system (the weight store's files; created empty
//   when absent). Create, append and rename map onto POSIX calls (rename(2) replaces atomically, as
//   LittleFS's does). Survives restarts, so boot-time weight selection can be tested.
// - Clock: "real" uses CLOCK_MONOTONIC. With --lockstep STEP_US the microsecond clock is virtual: it
//   starts at 0 and advances by STEP_US each time a request frame arrives, before that frame is handled;
//   nothing else moves it, so link timeouts never fire and runs are reproducible. Loop timing (ns) is
//   always real.
// Exits on SIGINT/SIGTERM, and when its parent dies (PR_SET_PDEATHSIG), so tests never leak it.
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "../app/deck_app.h"
#include "default_weights.h"  // generated from models/default into build/generated (Makefile)
static_assert(SNN_DEFAULT_BLOB_UNITS_P == SNN_UNITS_P && SNN_DEFAULT_BLOB_UNITS_I == SNN_UNITS_I &&
                  SNN_DEFAULT_BLOB_UNITS_D == SNN_UNITS_D,
              "the default model's shape is not the compiled SNN_UNITS_*: the deck could not load it");

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

uint64_t monotonic_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<uint64_t>(ts.tv_nsec);
}

struct Pty {
  int master = -1;
  int slave = -1;  // kept open so the master never sees EIO when a client closes its end
  char name[128] = {};
};

bool open_pty(Pty& p) {
  if (openpty(&p.master, &p.slave, p.name, nullptr, nullptr) != 0) return false;
  termios t;
  tcgetattr(p.slave, &t);
  cfmakeraw(&t);
  tcsetattr(p.slave, TCSANOW, &t);
  fcntl(p.master, F_SETFL, fcntl(p.master, F_GETFL) | O_NONBLOCK);
  return true;
}

// Writes everything, waiting at most ~20 ms for a reader; after that the rest is dropped, as bytes on a
// wire nobody listens to are (a pty whose client stopped reading must not stall the deck).
void write_all(int fd, const uint8_t* data, uint32_t len) {
  for (int waits = 0; len && waits < 20;) {
    const ssize_t n = write(fd, data, len);
    if (n > 0) {
      data += n;
      len -= static_cast<uint32_t>(n);
    } else if (n < 0 && errno != EAGAIN && errno != EINTR) {
      return;
    } else {
      pollfd pfd = {fd, POLLOUT, 0};
      poll(&pfd, 1, 1);
      ++waits;
    }
  }
}

class HostHal final : public deck::Hal {
 public:
  HostHal(int uart_fd, int usb_fd, const char* dir, uint32_t step_us)
      : uart_fd_(uart_fd), usb_fd_(usb_fd), dir_(dir), step_us_(step_us), t0_(monotonic_ns()) {}
  uint32_t micros() override {
    return step_us_ ? virtual_us_ : static_cast<uint32_t>((monotonic_ns() - t0_) / 1000u);
  }
  uint32_t nanos() override { return static_cast<uint32_t>(monotonic_ns() - t0_); }
  void uart_write(const uint8_t* d, uint32_t n) override { write_all(uart_fd_, d, n); }
  void usb_write(const uint8_t* d, uint32_t n) override { write_all(usb_fd_, d, n); }
  bool file_create(const char* p) override {
    file_close();
    unlink(path(p));
    wfd_ = open(path(p), O_WRONLY | O_CREAT | O_EXCL, 0644);
    return wfd_ >= 0;
  }
  bool file_append(const uint8_t* data, uint32_t len) override {
    while (wfd_ >= 0 && len) {
      const ssize_t n = write(wfd_, data, len);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      data += n;
      len -= static_cast<uint32_t>(n);
    }
    return wfd_ >= 0;
  }
  bool file_close() override {
    if (wfd_ < 0) return true;
    const bool ok = fsync(wfd_) == 0;
    close(wfd_);
    wfd_ = -1;
    return ok;
  }
  int32_t file_size(const char* p) override {
    struct stat st;
    if (stat(path(p), &st) != 0) return deck::kFileAbsent;
    return static_cast<int32_t>(st.st_size);
  }
  bool file_read(const char* p, uint32_t off, uint8_t* data, uint32_t len) override {
    const int fd = open(path(p), O_RDONLY);
    if (fd < 0) return false;
    const bool ok = pread(fd, data, len, off) == static_cast<ssize_t>(len);
    close(fd);
    return ok;
  }
  bool file_rename(const char* from, const char* to) override {
    char src[sizeof(path_)];
    snprintf(src, sizeof(src), "%s", path(from));
    return rename(src, path(to)) == 0;
  }
  bool file_remove(const char* p) override { return unlink(path(p)) == 0 || errno == ENOENT; }
  void watchdog_kick() override {}
  void reboot_to_bootloader() override { reboot_requested = true; }
  void on_request_frame() override { virtual_us_ += step_us_; }
  bool reboot_requested = false;

 private:
  const char* path(const char* name) {
    snprintf(path_, sizeof(path_), "%s%s", dir_, name);
    return path_;
  }
  int uart_fd_, usb_fd_;
  const char* dir_;
  char path_[4096];
  int wfd_ = -1;
  uint32_t step_us_;
  uint64_t t0_;
  uint32_t virtual_us_ = 0;
};

// The flash directory: created when absent; an existing non-directory (the old two-slot image) is refused.
bool open_flash(const char* path) {
  struct stat st;
  if (stat(path, &st) == 0) {
    if (S_ISDIR(st.st_mode)) return true;
    fprintf(stderr, "deck_sim: %s is not a directory: the deck's flash is a directory of files now; delete it\n",
            path);
    return false;
  }
  if (mkdir(path, 0755) == 0) return true;
  fprintf(stderr, "deck_sim: cannot create the flash directory %s: %s\n", path, strerror(errno));
  return false;
}

uint8_t g_log_storage[16384 * deck::kLogRecordBytes];

}  // namespace

int main(int argc, char** argv) {
  const char* flash_path = nullptr;
  uint32_t step_us = 0;
  long timeout_ms = -1;
  uint32_t log_capacity = 15360;  // the Teensy's: 30.7 s at 500 Hz
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!strcmp(argv[i], "--flash") && has_value) {
      flash_path = argv[++i];
    } else if (!strcmp(argv[i], "--lockstep") && has_value) {
      step_us = static_cast<uint32_t>(strtoul(argv[++i], nullptr, 10));
      if (!step_us) {
        fprintf(stderr, "deck_sim: --lockstep needs a step in microseconds > 0\n");
        return 2;
      }
    } else if (!strcmp(argv[i], "--link-timeout-ms") && has_value) {
      timeout_ms = strtol(argv[++i], nullptr, 10);
    } else if (!strcmp(argv[i], "--log-capacity") && has_value) {
      log_capacity = static_cast<uint32_t>(strtoul(argv[++i], nullptr, 10));
      if (!log_capacity || log_capacity > sizeof(g_log_storage) / deck::kLogRecordBytes) {
        fprintf(stderr, "deck_sim: --log-capacity must be 1..%zu records\n", sizeof(g_log_storage) / deck::kLogRecordBytes);
        return 2;
      }
    } else {
      fprintf(stderr,
              "usage: deck_sim --flash DIR [--lockstep STEP_US] [--link-timeout-ms MS] [--log-capacity N]\n");
      return 2;
    }
  }
  if (!flash_path) {
    fprintf(stderr, "deck_sim: --flash DIR is required (created empty when absent)\n");
    return 2;
  }
  if (!open_flash(flash_path)) return 2;
  Pty uart, usb;
  if (!open_pty(uart) || !open_pty(usb)) {
    fprintf(stderr, "deck_sim: cannot open pseudo-terminals: %s\n", strerror(errno));
    return 2;
  }
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGPIPE, SIG_IGN);

  static HostHal hal(uart.master, usb.master, flash_path, step_us);
  static deck::FlightLog flight_log(g_log_storage, log_capacity);
  static deck::DeckApp app(hal, flight_log, snn_default_blob, SNN_DEFAULT_BLOB_SIZE);
  if (timeout_ms > 0) app.config().link_timeout_us = static_cast<uint32_t>(timeout_ms) * 1000u;
  if (!app.boot()) {
    fprintf(stderr, "deck_sim: the compiled-in default blob is invalid\n");
    return 1;
  }
  printf("{\"event\": \"ready\", \"uart\": \"%s\", \"usb\": \"%s\", \"flash\": \"%s\", \"clock\": \"%s\", "
         "\"step_us\": %u, \"pid\": %d}\n",
         uart.name, usb.name, flash_path, step_us ? "lockstep" : "real", step_us, static_cast<int>(getpid()));
  fflush(stdout);

  uint8_t buf[4096];
  while (!g_stop) {
    pollfd fds[2] = {{uart.master, POLLIN, 0}, {usb.master, POLLIN, 0}};
    const int ready = poll(fds, 2, 1);
    if (ready < 0 && errno != EINTR) break;
    if (fds[0].revents & POLLIN) {
      const ssize_t n = read(uart.master, buf, sizeof(buf));
      if (n > 0) app.feed_uart(buf, static_cast<uint32_t>(n));
    }
    if (fds[1].revents & POLLIN) {
      const ssize_t n = read(usb.master, buf, sizeof(buf));
      if (n > 0) app.feed_usb(buf, static_cast<uint32_t>(n));
    }
    app.poll();
    if (hal.reboot_requested) {
      hal.reboot_requested = false;
      printf("{\"event\": \"reboot\", \"reason\": \"bootloader\"}\n");
      fflush(stdout);
      app.boot();
    }
  }
  hal.file_close();
  return 0;
}
