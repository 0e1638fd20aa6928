// Compile-check stand-in: the few Teensyduino 1.59 (teensy4 core) declarations the board file uses, with
// the documented signatures. Not an implementation; `make teensy-check` only compiles against it.
#ifndef DECK_STANDIN_ARDUINO_H
#define DECK_STANDIN_ARDUINO_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define HIGH 1
#define LOW 0
#define OUTPUT 1
#define SERIAL_8N1 0x00
#define DMAMEM __attribute__((section(".dmabuffers"), used))

extern volatile uint32_t ARM_DEMCR_reg, ARM_DWT_CTRL_reg, ARM_DWT_CYCCNT_reg;
#define ARM_DEMCR ARM_DEMCR_reg
#define ARM_DEMCR_TRCENA (1u << 24)
#define ARM_DWT_CTRL ARM_DWT_CTRL_reg
#define ARM_DWT_CTRL_CYCCNTENA (1u << 0)
#define ARM_DWT_CYCCNT ARM_DWT_CYCCNT_reg

uint32_t micros(void);
uint32_t millis(void);
void pinMode(uint8_t pin, uint8_t mode);
void digitalWriteFast(uint8_t pin, uint8_t val);
void _reboot_Teensyduino_(void) __attribute__((noreturn));

class Stream {
 public:
  virtual int available() = 0;
  virtual int read() = 0;
  size_t readBytes(char* buffer, size_t length);
  virtual size_t write(const uint8_t* buffer, size_t size) = 0;
  virtual void flush() = 0;
};

class HardwareSerialIMXRT : public Stream {
 public:
  void begin(uint32_t baud, uint16_t format = 0);
  void addMemoryForRead(void* buffer, size_t length);
  void addMemoryForWrite(void* buffer, size_t length);
  int available() override;
  int read() override;
  size_t write(const uint8_t* buffer, size_t size) override;
  void flush() override;
};
extern HardwareSerialIMXRT Serial1;

class usb_serial_class : public Stream {
 public:
  void begin(long baud);
  int available() override;
  int read() override;
  size_t write(const uint8_t* buffer, size_t size) override;
  void flush() override;
};
extern usb_serial_class Serial;

class IntervalTimer {
 public:
  bool begin(void (*funct)(), unsigned int microseconds);
  void end();
};

#endif
