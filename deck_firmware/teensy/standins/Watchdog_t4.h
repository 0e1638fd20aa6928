// Compile-check stand-in for tonton81/WDT_T4 (header Watchdog_t4.h): only what the board file uses,
// each declaration as the real header has it (real_signatures.txt; tests/deck/test_deck_standins.py).
#ifndef DECK_STANDIN_WATCHDOG_T4_H
#define DECK_STANDIN_WATCHDOG_T4_H

#include <stdint.h>

typedef enum WDT_DEV_TABLE {
  WDT1 = (uint32_t)0x400B8000,
} WDT_DEV_TABLE;

typedef struct WDT_timings_t {
  double trigger = 5;
  double timeout = 10;
} WDT_timings_t;

class WDT_T4_Base {
};

template<WDT_DEV_TABLE _device>
class WDT_T4 : public WDT_T4_Base {
 public:
  void begin(WDT_timings_t config);
  void feed();
};

#endif
