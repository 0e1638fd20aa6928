// Compile-check stand-in for the Teensyduino teensy4 core (PaulStoffregen/cores): only what the board
// file uses, each declaration as the real header has it (the list, with sources: real_signatures.txt;
// tests/deck/test_deck_standins.py holds this file to it). Not an implementation: `make teensy-check`
// only compiles against it.
#ifndef DECK_STANDIN_ARDUINO_H
#define DECK_STANDIN_ARDUINO_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define HIGH 1
#define LOW 0
#define OUTPUT 1
#define SERIAL_8N1 0x00
#define DMAMEM __attribute__ ((section(".dmabuffers"), used))

// Registers: the real macros dereference fixed addresses; here each is a variable of the same width.
extern volatile uint32_t ARM_DEMCR_reg, ARM_DWT_CTRL_reg, ARM_DWT_CYCCNT_reg;
extern volatile uint16_t WDOG1_WCR_reg;
#define ARM_DEMCR ARM_DEMCR_reg
#define ARM_DEMCR_TRCENA (1 << 24)
#define ARM_DWT_CTRL ARM_DWT_CTRL_reg
#define ARM_DWT_CTRL_CYCCNTENA (1 << 0)
#define ARM_DWT_CYCCNT ARM_DWT_CYCCNT_reg
#define WDOG1_WCR WDOG1_WCR_reg
#define WDOG_WCR_WT(n) ((uint16_t)(((n) & 0xFF) << 8))

uint32_t micros(void);
void pinMode(uint8_t pin, uint8_t mode);
void digitalWriteFast(uint8_t pin, uint8_t val);
void _reboot_Teensyduino_(void) __attribute__((noreturn));

class Print {
 public:
  virtual size_t write(const uint8_t *buffer, size_t size);
};

class Stream : public Print {
 public:
  size_t readBytes(char *buffer, size_t length);
};

class HardwareSerial : public Stream {
 public:
  virtual void begin(uint32_t baud, uint16_t format=0) = 0;
  virtual int available(void) = 0;
  virtual void flush(void) = 0;
};

class HardwareSerialIMXRT : public HardwareSerial {
 public:
  void begin(uint32_t baud, uint16_t format=0);
  virtual int available(void);
  virtual void flush(void);
  void addMemoryForRead(void *buffer, size_t length);
  void addMemoryForWrite(void *buffer, size_t length);
};
extern HardwareSerialIMXRT Serial1;

class usb_serial_class : public Stream {
 public:
  void begin(long baud_unused);
  virtual int available();
  virtual void flush();
  virtual size_t write(const uint8_t *buffer, size_t size);
};
extern usb_serial_class Serial;

class IntervalTimer {
 public:
  using callback_t = void (*)(void);
  template <typename period_t>
  bool begin(callback_t funct, period_t period);
  void end();
};

#endif
