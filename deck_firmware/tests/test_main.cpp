#include <string.h>

#include "check.h"

namespace check {
TestCase*& registry_head() {
  static TestCase* head = nullptr;
  return head;
}
int& failures() {
  static int n = 0;
  return n;
}
}  // namespace check

// unit_tests [NAME_SUBSTRING]: runs every test (or those whose name contains the argument).
int main(int argc, char** argv) {
  int run = 0;
  for (check::TestCase* t = check::registry_head(); t; t = t->next) {
    if (argc > 1 && !strstr(t->name, argv[1])) continue;
    const int before = check::failures();
    t->fn();
    ++run;
    printf("%-40s %s\n", t->name, check::failures() == before ? "ok" : "FAILED");
  }
  printf("%d tests, %d failed checks\n", run, check::failures());
  return check::failures() ? 1 : 0;
}
