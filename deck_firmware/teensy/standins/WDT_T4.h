// Compile-check stand-in for the WDT_T4 library bundled with Teensyduino.
#ifndef DECK_STANDIN_WDT_T4_H
#define DECK_STANDIN_WDT_T4_H

enum WDT_DEV_TYPE { WDT1, WDT2, WDT3 };

struct WDT_timings_t {
  float trigger = 5;
  float timeout = 10;
  double lp_frequency = 0;
  void (*callback)() = nullptr;
  uint8_t pin = 0;
  bool window = false;
};

template <WDT_DEV_TYPE WDT>
class WDT_T4 {
 public:
  void begin(WDT_timings_t config);
  void feed();
};

#endif
