// The board interface the deck logic runs on: the Teensy file (teensy/src/main.cpp), the host simulator
// (host/deck_sim.cpp) and the unit tests each implement it. Bytes come in by the board calling DeckApp;
// everything going out, the clocks and the flash go through here.
#ifndef DECK_HAL_H
#define DECK_HAL_H

#include <stdint.h>

namespace deck {

// A file result: a size in bytes, or one of these.
constexpr int32_t kFileAbsent = -1;      // no file of that name
constexpr int32_t kFileSystemDown = -2;  // the board has no working file system (mount failed)

class Hal {
 public:
  virtual uint32_t micros() = 0;  // wrapping microsecond clock (link timeouts, log timestamps)
  virtual uint32_t nanos() = 0;   // wrapping nanosecond clock (loop timing)
  virtual void uart_write(const uint8_t* data, uint32_t len) = 0;
  virtual void usb_write(const uint8_t* data, uint32_t len) = 0;
  // The weight store's files (app/weight_store.h). On the Teensy a LittleFS in program flash
  // (teensy/src/main.cpp), on the host a directory or RAM (app/ram_files.h). Paths are short absolute
  // names ("/weights.bin"); one file at a time is open for writing.
  // Creates `path` empty (a file of that name is removed first) and opens it for appending.
  virtual bool file_create(const char* path) = 0;
  // Appends to the file file_create opened; false on a write error (the file is then left open).
  virtual bool file_append(const uint8_t* data, uint32_t len) = 0;
  // Closes the file file_create opened; when true its bytes are on the medium. No-op without one.
  virtual bool file_close() = 0;
  // Size of `path`, kFileAbsent, or kFileSystemDown.
  virtual int32_t file_size(const char* path) = 0;
  // Reads exactly `len` bytes at `offset` of `path`; false if absent or shorter.
  virtual bool file_read(const char* path, uint32_t offset, uint8_t* data, uint32_t len) = 0;
  // Renames `from` to `to`, atomically replacing `to` (LittleFS's lfs_rename, POSIX rename): after a
  // power cut at any moment `to` names either its old or its new content.
  virtual bool file_rename(const char* from, const char* to) = 0;
  // Removes `path`; true also if there was none.
  virtual bool file_remove(const char* path) = 0;
  virtual void watchdog_kick() = 0;
  virtual void reboot_to_bootloader() = 0;
  // Called when a request frame has arrived, before it is processed (the host simulator's lock-step
  // clock advances here).
  virtual void on_request_frame() {}

 protected:
  ~Hal() = default;
};

}  // namespace deck

#endif
