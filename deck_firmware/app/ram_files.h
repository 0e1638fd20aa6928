// The weight store's files in RAM, with the semantics deck::Hal specifies (create replaces, append is
// sequential, rename replaces atomically). The host boards (unit tests, the in-process simulator deck,
// the M7 footprint build, the store-trace tool) forward their Hal file methods here.
//
// For power-cut tests, `mutations_left` counts the mutating calls (create, append, close, rename,
// remove) still allowed: at 0 the "power is cut" and every later mutating call fails without effect,
// as if the board were off. -1 never cuts.
#ifndef DECK_RAM_FILES_H
#define DECK_RAM_FILES_H

#include <stdint.h>
#include <string.h>

#include "hal.h"

namespace deck {

template <uint32_t kFiles, uint32_t kFileBytes>
class RamFiles {
 public:
  int64_t mutations_left = -1;
  bool down = false;  // pretend the file system did not mount

  bool create(const char* path) {
    if (!mutate()) return false;
    remove_now(path);
    File* f = free_slot();
    if (!f || strlen(path) >= sizeof(f->name)) return false;
    strcpy(f->name, path);
    f->size = 0;
    open_ = f;
    return true;
  }
  bool append(const uint8_t* data, uint32_t len) {
    if (!mutate() || !open_ || len > kFileBytes - open_->size) return false;
    memcpy(open_->bytes + open_->size, data, len);
    open_->size += len;
    return true;
  }
  bool close() {
    if (!open_) return true;
    if (!mutate()) return false;
    open_ = nullptr;
    return true;
  }
  int32_t size(const char* path) const {
    if (down) return kFileSystemDown;
    const File* f = find(path);
    return f ? static_cast<int32_t>(f->size) : kFileAbsent;
  }
  bool read(const char* path, uint32_t offset, uint8_t* data, uint32_t len) const {
    const File* f = down ? nullptr : find(path);
    if (!f || offset > f->size || len > f->size - offset) return false;
    memcpy(data, f->bytes + offset, len);
    return true;
  }
  bool rename(const char* from, const char* to) {
    if (!mutate()) return false;
    File* f = find(from);
    if (!f || strlen(to) >= sizeof(f->name)) return false;
    if (strcmp(from, to) == 0) return true;
    remove_now(to);
    strcpy(f->name, to);
    return true;
  }
  bool remove(const char* path) {
    if (!mutate()) return false;
    remove_now(path);
    return true;
  }
  // Test access to a stored file's bytes (nullptr if absent).
  uint8_t* bytes(const char* path) {
    File* f = find(path);
    return f ? f->bytes : nullptr;
  }
  void wipe() {
    for (File& f : files_) f.name[0] = 0;
    open_ = nullptr;
  }

 private:
  struct File {
    char name[24];
    uint32_t size;
    uint8_t bytes[kFileBytes];
  };
  bool mutate() {
    if (down) return false;
    if (mutations_left == 0) return false;
    if (mutations_left > 0) --mutations_left;
    return true;
  }
  File* find(const char* path) {
    for (File& f : files_)
      if (f.name[0] && strcmp(f.name, path) == 0) return &f;
    return nullptr;
  }
  const File* find(const char* path) const {
    for (const File& f : files_)
      if (f.name[0] && strcmp(f.name, path) == 0) return &f;
    return nullptr;
  }
  File* free_slot() {
    for (File& f : files_)
      if (!f.name[0]) return &f;
    return nullptr;
  }
  void remove_now(const char* path) {
    File* f = find(path);
    if (!f) return;
    if (open_ == f) open_ = nullptr;
    f->name[0] = 0;
  }
  File files_[kFiles] = {};
  File* open_ = nullptr;
};

}  // namespace deck

#endif
