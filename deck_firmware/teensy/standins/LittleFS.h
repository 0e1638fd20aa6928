// Compile-check stand-in for Teensyduino's LittleFS library (PaulStoffregen/LittleFS) with the FS.h
// File class of the teensy4 core and the littlefs types it exposes: only what the board file uses, each
// declaration as the real headers have it (real_signatures.txt; tests/deck/test_deck_standins.py).
#ifndef DECK_STANDIN_LITTLEFS_H
#define DECK_STANDIN_LITTLEFS_H

#include <Arduino.h>
#include <stddef.h>
#include <stdint.h>

#define FILE_READ  0
#define FILE_WRITE_BEGIN 2

enum SeekMode {
  SeekSet = 0,
};

typedef uint32_t lfs_size_t;
typedef uint32_t lfs_off_t;
typedef uint32_t lfs_block_t;

struct lfs_config {
  int (*prog)(const struct lfs_config *c, lfs_block_t block, lfs_off_t off, const void *buffer, lfs_size_t size);
  int (*erase)(const struct lfs_config *c, lfs_block_t block);
};

class FileImpl;

class File final : public Stream {
 public:
  constexpr File() : f(nullptr) { }
  size_t read(void *buf, size_t nbyte);
  virtual size_t write(const uint8_t *buf, size_t size);
  size_t write(const void *buf, size_t size);
  bool seek(uint64_t pos, int mode);
  uint64_t size();
  void close();
  operator bool();

 private:
  FileImpl *f;
};

class FS {
};

class LittleFS : public FS {
 public:
  File open(const char *filepath, uint8_t mode = FILE_READ);
  bool exists(const char *filepath);
  bool rename(const char *oldfilepath, const char *newfilepath);
  bool remove(const char *filepath);

 protected:
  lfs_config config = {};
};

class LittleFS_Program : public LittleFS {
 public:
  bool begin(uint32_t size);
};

#endif
