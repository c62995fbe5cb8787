/* SPDX-License-Identifier: MIT */
/*
 * The calibration CRC written by the generator (tools/brakecal/crc.py, over
 * its model of the struct layout) against the firmware's (calib_check_crc32,
 * over the bytes in memory), for every generated vehicle; and the copies the
 * host tools make keep it valid.
 */
#include <string.h>

#include "calib_check.h"
#include "unity.h"
#include "vehicle_load.h"
#include "vehicles.h"

void setUp(void) {}
void tearDown(void) {}

static void test_calib_check_crc_every_generated_vehicle_gives_ok(void)
{
    TEST_ASSERT_TRUE(vehicle_table_count >= 2u);
    for (unsigned i = 0; i < vehicle_table_count; i++) {
        const brake_calib_t *c = vehicle_table[i].calib;
        TEST_ASSERT_EQUAL_HEX32_MESSAGE(calib_check_crc32(c), c->crc32, vehicle_table[i].name);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check_crc(c));
    }
}

static void test_vehicle_load_by_name_copy_keeps_crc_valid(void)
{
    static vehicle_load_t v;
    char err[256] = "";
    TEST_ASSERT_EQUAL_INT_MESSAGE(VEHICLE_LOAD_OK, vehicle_load("ma2020", &v, err, sizeof err), err);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check_crc(&v.calib));
}

static void test_vehicle_load_reseal_after_override_crc_valid_again(void)
{
    static vehicle_load_t v;
    char err[256] = "";
    TEST_ASSERT_EQUAL_INT_MESSAGE(VEHICLE_LOAD_OK, vehicle_load("ma2020", &v, err, sizeof err), err);
    v.calib.strategy = CALIB_STRATEGY_IDEAL_MOTOR_FIRST;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check_crc(&v.calib));
    vehicle_load_reseal(&v);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check_crc(&v.calib));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_calib_check_crc_every_generated_vehicle_gives_ok);
    RUN_TEST(test_vehicle_load_by_name_copy_keeps_crc_valid);
    RUN_TEST(test_vehicle_load_reseal_after_override_crc_valid_again);
    return UNITY_END();
}
