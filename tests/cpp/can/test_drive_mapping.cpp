// Motor-side <-> joint-side conversions of one drive.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "armloop/can/drive_mapping.hpp"

namespace armloop::can {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string validation_error(const DriveMapping& mapping) {
  try {
    mapping.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(DriveMapping, KnownValues) {
  const DriveMapping m{9.0, -1, 0.25};
  EXPECT_DOUBLE_EQ(m.joint_position_rad(0.25), 0.0);
  EXPECT_DOUBLE_EQ(m.joint_position_rad(0.25 + 9.0), -2.0 * kPi);  // 9 motor turns = -1 joint turn
  EXPECT_DOUBLE_EQ(m.joint_velocity_rad_s(4.5), -kPi);
  EXPECT_DOUBLE_EQ(m.motor_torque_nm(9.0), -1.0);                  // torque divides by the ratio
  EXPECT_DOUBLE_EQ(m.joint_torque_nm(-1.0), 9.0);
}

TEST(DriveMapping, RoundTrips) {
  for (const DriveMapping m : {DriveMapping{}, DriveMapping{9.0, -1, 0.25}, DriveMapping{50.0, 1, -3.5}}) {
    m.validate();
    for (double x : {-7.3, -0.1, 0.0, 0.4, 12.0}) {
      EXPECT_NEAR(m.joint_position_rad(m.motor_position_rev(x)), x, 1e-12);
      EXPECT_NEAR(m.motor_position_rev(m.joint_position_rad(x)), x, 1e-12);
      EXPECT_NEAR(m.joint_velocity_rad_s(m.motor_velocity_rev_s(x)), x, 1e-12);
      EXPECT_NEAR(m.joint_torque_nm(m.motor_torque_nm(x)), x, 1e-12);
    }
  }
}

TEST(DriveMapping, ValidateNamesTheBadField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(validation_error(DriveMapping{9.0, -1, 0.25}), "");
  for (double ratio : {0.0, -2.0, nan, inf}) {
    EXPECT_NE(validation_error(DriveMapping{ratio, 1, 0.0}).find("gear_ratio"), std::string::npos) << ratio;
  }
  for (int direction : {0, 2, -2}) {
    EXPECT_NE(validation_error(DriveMapping{1.0, direction, 0.0}).find("direction"), std::string::npos)
        << direction;
  }
  for (double offset : {nan, inf}) {
    EXPECT_NE(validation_error(DriveMapping{1.0, 1, offset}).find("zero_offset_rev"), std::string::npos);
  }
}

}  // namespace
}  // namespace armloop::can
