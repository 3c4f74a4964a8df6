// A tiny test harness for the native firmware tests: TEST registers a function, CHECK counts.
#ifndef UK_TEST_CHECK_H
#define UK_TEST_CHECK_H

#include <stdint.h>
#include <stdio.h>

namespace test {

typedef void (*TestFn)();

// Register a test (called by the TEST macro at static-initialisation time).
int add_test(const char* name, TestFn fn);
// Record one check; prints the failure with its location.
bool check(bool ok, const char* what, const char* file, int line);
// Record one integer equality check.
bool check_eq(long long a, long long b, const char* what, const char* file, int line);

}  // namespace test

#define TEST(name)                                                    \
    static void name();                                               \
    static const int name##_registered = test::add_test(#name, name); \
    static void name()

#define CHECK(cond) test::check((cond), #cond, __FILE__, __LINE__)
#define CHECK_EQ(a, b)                                                                           \
    test::check_eq(static_cast<long long>(a), static_cast<long long>(b), #a " == " #b, __FILE__, \
                   __LINE__)

#endif  // UK_TEST_CHECK_H
