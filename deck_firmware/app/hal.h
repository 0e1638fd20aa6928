// The board interface the deck logic runs on: the Teensy file (teensy/src/main.cpp), the host simulator
// (host/deck_sim.cpp) and the unit tests each implement it. Bytes come in by the board calling DeckApp;
// everything going out, the clocks and the flash go through here.
#ifndef DECK_HAL_H
#define DECK_HAL_H

#include <stdint.h>

namespace deck {

// Two weight slots of this many bytes each (slot header + the largest blob, rounded to 4 KiB sectors).
constexpr uint32_t kSlotBytes = 36864;

class Hal {
 public:
  virtual uint32_t micros() = 0;  // wrapping microsecond clock (link timeouts, log timestamps)
  virtual uint32_t nanos() = 0;   // wrapping nanosecond clock (loop timing)
  virtual void uart_write(const uint8_t* data, uint32_t len) = 0;
  virtual void usb_write(const uint8_t* data, uint32_t len) = 0;
  // Flash slot access with NOR semantics: erase sets every byte of the slot to 0xFF, program can only
  // clear bits. Each returns false on a hardware failure.
  virtual bool flash_erase(int slot) = 0;
  virtual bool flash_program(int slot, uint32_t offset, const uint8_t* data, uint32_t len) = 0;
  virtual bool flash_read(int slot, uint32_t offset, uint8_t* data, uint32_t len) = 0;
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
