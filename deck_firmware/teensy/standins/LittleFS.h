// Compile-check stand-in for Teensyduino's LittleFS (LittleFS_Program and the FS.h File interface).
#ifndef DECK_STANDIN_LITTLEFS_H
#define DECK_STANDIN_LITTLEFS_H

#include <stddef.h>
#include <stdint.h>

#define FILE_READ 0
#define FILE_WRITE 1
#define FILE_WRITE_BEGIN 2

class File {
 public:
  int read(void* buf, size_t nbyte);
  size_t write(const void* buf, size_t size);
  bool seek(uint64_t pos, int mode = 0);
  uint64_t size();
  void close();
  operator bool() const;
};

class LittleFS_Program {
 public:
  bool begin(uint32_t size);
  File open(const char* filepath, uint8_t mode = FILE_READ);
  bool remove(const char* filepath);
};

#endif
