/*
 * The host tests' one assertion: CHECK(cond, printf-style message) counts every check, and on a failure
 * prints where and why and counts it, without stopping (a test binary reports all failures at once and
 * exits non-zero when failures > 0). Each test file includes this once; the counters are its own.
 */
#ifndef SNN_HOST_CHECK_H
#define SNN_HOST_CHECK_H

#include <stdio.h>

static int failures = 0;
static int checks = 0;
#define CHECK(cond, ...)                                      \
  do {                                                        \
    checks++;                                                 \
    if (!(cond)) {                                            \
      failures++;                                             \
      printf("FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond); \
      printf(__VA_ARGS__);                                    \
      printf("\n");                                           \
    }                                                         \
  } while (0)

#endif
