// Runs every registered native firmware test and prints the totals; exit status 1 on a failure.
#include <stdio.h>
#include <stdlib.h>

#include "check.h"

namespace test {
namespace {

struct Entry {
    const char* name;
    TestFn fn;
};

Entry g_tests[128];
int g_count = 0;
long g_checks = 0;
long g_failures = 0;
const char* g_current = "";

}  // namespace

// See check.h.
int add_test(const char* name, TestFn fn) {
    if (g_count < 128) g_tests[g_count++] = Entry{name, fn};
    return g_count;
}

// See check.h.
bool check(bool ok, const char* what, const char* file, int line) {
    ++g_checks;
    if (!ok) {
        ++g_failures;
        if (g_failures <= 50) fprintf(stderr, "FAIL %s: %s:%d: %s\n", g_current, file, line, what);
    }
    return ok;
}

// See check.h.
bool check_eq(long long a, long long b, const char* what, const char* file, int line) {
    if (a != b && g_failures < 50) {
        fprintf(stderr, "     (%lld != %lld)\n", a, b);
    }
    return check(a == b, what, file, line);
}

}  // namespace test

// Run all tests.
int main() {
    for (int i = 0; i < test::g_count; ++i) {
        test::g_current = test::g_tests[i].name;
        test::g_tests[i].fn();
    }
    printf("firmware unit tests: %d tests, %ld checks, %ld failures\n", test::g_count,
           test::g_checks, test::g_failures);
    return test::g_failures ? 1 : 0;
}
