/* SPDX-License-Identifier: MIT */
/* sensors_round_sat_i32 against its definition: round() (halves away from
 * zero) saturated to int32, NaN 0, on the edges and on many doubles. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "sensors.h"
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

/* The definition, with the library's round. */
static int32_t reference(double x)
{
    if (isnan(x)) {
        return 0;
    }
    const double r = round(x);
    if (r >= 2147483647.0) {
        return INT32_MAX;
    }
    if (r <= -2147483648.0) {
        return INT32_MIN;
    }
    return (int32_t)r;
}

static void check(double x)
{
    char msg[64];
    snprintf(msg, sizeof msg, "x = %.17g", x);
    TEST_ASSERT_EQUAL_INT32_MESSAGE(reference(x), sensors_round_sat_i32(x), msg);
}

static void test_sensors_round_sat_i32_edges_same_as_round(void)
{
    const double edges[] = {0.0, -0.0, 0.5, -0.5, 0.49999999999999994, -0.49999999999999994, 1.5, -1.5, 2.5, -2.5,
                            1e-300, -1e-300, 4503599627370495.5, 2147483646.5, 2147483646.4999998, 2147483647.0,
                            2147483647.5, 2147483648.0, -2147483647.5, -2147483647.4999998, -2147483648.0,
                            -2147483648.5, -2147483649.0, 1e300, -1e300, INFINITY, -INFINITY, NAN};
    for (size_t i = 0; i < sizeof edges / sizeof edges[0]; i++) {
        check(edges[i]);
        check(nextafter(edges[i], INFINITY));
        check(nextafter(edges[i], -INFINITY));
    }
}

/* Doubles of every magnitude up to 2^33, from a fixed 64-bit xorshift. */
static void test_sensors_round_sat_i32_many_doubles_same_as_round(void)
{
    uint64_t s = 0x9e3779b97f4a7c15u;
    for (int i = 0; i < 2000000; i++) {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        const double unit = (double)(s >> 11) / 9007199254740992.0; /* [0, 1) */
        const double x = ldexp(unit, (int)(s % 35u)) * ((s >> 8) & 1u ? -1.0 : 1.0);
        check(x);
        check(floor(x) + 0.5); /* the halves */
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sensors_round_sat_i32_edges_same_as_round);
    RUN_TEST(test_sensors_round_sat_i32_many_doubles_same_as_round);
    return UNITY_END();
}
