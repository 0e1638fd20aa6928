// The flight log: a RAM ring buffer of fixed 32-byte records, one per logged step (every `decimation`-th
// step while logging). When full, the oldest records are overwritten; records keep a global index so a
// download can tell what it missed.
//
// Record (little-endian, DECKUSB_LOG_RECORD_LEN = 32 bytes; docs/usb-protocol.md "Flight log"):
//   0 u32 t_us   arrival time of the request          4 u16 loop_us  request in -> reply out (saturated)
//   6 u8  seq                                          7 u8  status   the reply's status bits
//   8 i16 setpoint[3]  14 i16 measured[3]  (wire units, 0.1 deg/s)
//  20 i16 command[3]  axis P+I+D, each term and the sum saturated to int16 (what the Crazyflie applies)
//  26 u16 spikes[3]   hidden spikes per term P, I, D summed over the active axes
#ifndef DECK_FLIGHT_LOG_H
#define DECK_FLIGHT_LOG_H

#include <stdint.h>

namespace deck {

constexpr uint32_t kLogRecordBytes = 32;

struct LogRecord {
  uint32_t t_us;
  uint16_t loop_us;
  uint8_t seq;
  uint8_t status;
  int16_t setpoint[3];
  int16_t measured[3];
  int16_t command[3];
  uint16_t spikes[3];
};

void log_record_encode(const LogRecord& r, uint8_t out[kLogRecordBytes]);

class FlightLog {
 public:
  // storage: capacity * kLogRecordBytes bytes, owned by the board (on the Teensy it lives in RAM2).
  FlightLog(uint8_t* storage, uint32_t capacity) : storage_(storage), capacity_(capacity) {}
  void start(uint8_t decimation);  // clears the log
  void stop() { running_ = false; }
  void clear() {
    running_ = false;
    next_ = 0;
  }
  // Offers one step; stored when running and the decimation counter says so.
  void offer(const LogRecord& r);
  bool running() const { return running_; }
  uint8_t decimation() const { return decimation_; }
  uint32_t capacity() const { return capacity_; }
  uint32_t next_index() const { return next_; }  // index the next record will get (= records ever written)
  uint32_t first_index() const { return next_ > capacity_ ? next_ - capacity_ : 0; }
  uint32_t count() const { return next_ - first_index(); }
  // Copies the record with global index `index` (first_index() <= index < next_index()); false otherwise.
  bool read(uint32_t index, uint8_t out[kLogRecordBytes]) const;

 private:
  uint8_t* storage_;
  uint32_t capacity_;
  uint32_t next_ = 0;
  uint8_t decimation_ = 1;
  uint8_t phase_ = 0;
  bool running_ = false;
};

}  // namespace deck

#endif
