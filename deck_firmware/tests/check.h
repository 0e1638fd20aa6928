// A minimal test harness for the deck's C++ unit tests: TEST(name) registers a function, CHECK records
// a failure with file and line and carries on, main() in test_main.cpp runs everything.
#ifndef DECK_TESTS_CHECK_H
#define DECK_TESTS_CHECK_H

#include <stdio.h>

namespace check {

using TestFn = void (*)();
struct TestCase {
  const char* name;
  TestFn fn;
  TestCase* next;
};
TestCase*& registry_head();
int& failures();
struct Registrar {
  TestCase node;
  Registrar(const char* name, TestFn fn) : node{name, fn, registry_head()} { registry_head() = &node; }
};

}  // namespace check

#define TEST(name)                                               \
  static void test_##name();                                     \
  static check::Registrar registrar_##name(#name, &test_##name); \
  static void test_##name()

#define CHECK(cond)                                                                 \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      ++check::failures();                                                          \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);      \
    }                                                                               \
  } while (0)

#define CHECK_EQ(a, b)                                                                             \
  do {                                                                                             \
    const auto va_ = (a);                                                                          \
    const auto vb_ = (b);                                                                          \
    if (!(va_ == vb_)) {                                                                           \
      ++check::failures();                                                                         \
      fprintf(stderr, "%s:%d: CHECK_EQ failed: %s == %s (%lld vs %lld)\n", __FILE__, __LINE__, #a, #b, \
              static_cast<long long>(va_), static_cast<long long>(vb_));                           \
    }                                                                                              \
  } while (0)

#endif
