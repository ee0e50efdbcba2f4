#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "armloop/core/trajectory.hpp"
#include "temp_dir.hpp"

namespace armloop {
namespace {

using armloop::testing::TempDir;

const char kHeader[] = "t,q1,q2,dq1,dq2,ddq1,ddq2\n";

Reference<2> sample(const Trajectory<2>& trajectory, double t) {
  Reference<2> r;
  trajectory.sample(t, r);
  return r;
}

// The quintic p(t) = sum c_k t^k per joint: Hermite interpolation of its
// own q, qd, qdd must reproduce it exactly, whatever the knot spacing.
struct Quintic {
  double c[2][6] = {{0.1, -0.3, 0.2, 0.05, -0.02, 0.004}, {-0.4, 0.6, -0.1, 0.03, 0.01, -0.003}};
  Reference<2> at(double t) const {
    Reference<2> r;
    for (int j = 0; j < 2; ++j) {
      double q = 0, dq = 0, ddq = 0;
      for (int k = 0; k < 6; ++k) {
        q += c[j][k] * std::pow(t, k);
        if (k >= 1) dq += k * c[j][k] * std::pow(t, k - 1);
        if (k >= 2) ddq += k * (k - 1) * c[j][k] * std::pow(t, k - 2);
      }
      r.q(j) = q;
      r.dq(j) = dq;
      r.ddq(j) = ddq;
    }
    return r;
  }
};

std::string knot_row(double t, const Reference<2>& r) {
  char line[256];
  std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t, r.q(0),
                r.q(1), r.dq(0), r.dq(1), r.ddq(0), r.ddq(1));
  return line;
}

TEST(CsvTrajectory, QuinticHermiteReproducesAQuinticExactly) {
  const TempDir dir;
  const Quintic p;
  std::string csv = kHeader;
  for (double t : {0.0, 0.4, 1.5, 1.6, 3.0}) csv += knot_row(t, p.at(t));
  const auto trajectory = CsvTrajectory<2>::load(dir.write("quintic.csv", csv));
  for (double t = 0.0; t <= 3.0; t += 0.0371) {
    const Reference<2> got = sample(trajectory, t), want = p.at(t);
    EXPECT_LT((got.q - want.q).cwiseAbs().maxCoeff(), 1e-12) << t;
    EXPECT_LT((got.dq - want.dq).cwiseAbs().maxCoeff(), 1e-11) << t;
    EXPECT_LT((got.ddq - want.ddq).cwiseAbs().maxCoeff(), 1e-10) << t;
  }
}

TEST(CsvTrajectory, EndsAtRestAtTheFinalPose) {
  const TempDir dir;
  const Quintic p;
  const auto trajectory = CsvTrajectory<2>::load(
      dir.write("end.csv", std::string(kHeader) + knot_row(0.0, p.at(0.0)) + knot_row(2.0, p.at(2.0))));
  EXPECT_EQ(trajectory.duration(), 2.0);
  EXPECT_EQ(trajectory.name(), "end.csv");
  EXPECT_EQ(trajectory.first().q, p.at(0.0).q);
  const Reference<2> at_end = sample(trajectory, 2.0);  // the knot itself
  EXPECT_EQ(at_end.dq, p.at(2.0).dq);
  for (double t : {2.0 + 1e-9, 5.0, double(INFINITY), double(NAN)}) {
    const Reference<2> after = sample(trajectory, t);
    EXPECT_EQ(after.q, p.at(2.0).q) << t;
    EXPECT_TRUE(after.dq.isZero(0.0)) << t;
    EXPECT_TRUE(after.ddq.isZero(0.0)) << t;
  }
}

// The cursor is an optimisation only: any order of t gives the same samples.
TEST(CsvTrajectory, SamplesDoNotDependOnTheOrderOfQueries) {
  const TempDir dir;
  const std::string path = dir.file("sines.csv");
  write_trajectory_csv(*make_trajectory<2>("sines:4", Vec2(0.1, 0.2)), 50.0, 6.0, path);
  const auto sequential = CsvTrajectory<2>::load(path);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-0.5, 6.5);
  for (int i = 0; i < 2000; ++i) {
    // A fresh copy has its cursor at 0; the long-lived one has wandered.
    const double t = i < 1000 ? i * 0.006 : uniform(rng);
    const auto fresh = CsvTrajectory<2>::load(path);
    const Reference<2> a = sample(sequential, t), b = sample(fresh, t);
    ASSERT_EQ(a.q, b.q) << t;
    ASSERT_EQ(a.dq, b.dq) << t;
    ASSERT_EQ(a.ddq, b.ddq) << t;
  }
}

TEST(CsvTrajectory, RoundTripsTheBuiltInFamilyThroughTheWriter) {
  const TempDir dir;
  const auto sines = make_trajectory<2>("sines:1", Vec2(0.0, 0.0));
  const std::string path = dir.file("sines1.csv");
  write_trajectory_csv(*sines, 1000.0, 10.0, path);
  const auto loaded = make_trajectory<2>(path, Vec2(5.0, 5.0));  // anchor unused for files
  EXPECT_EQ(loaded->duration(), 10.0);
  for (int k = 0; k <= 10000; k += 7) {  // knots: bit for bit
    const double t = k / 1000.0;
    const Reference<2> a = sample(*sines, t), b = sample(*loaded, t);
    ASSERT_EQ(a.q, b.q) << t;
    ASSERT_EQ(a.dq, b.dq) << t;
    ASSERT_EQ(a.ddq, b.ddq) << t;
  }
  for (double t = 0.0005; t < 10.0; t += 0.0931) {  // between knots: the interpolation error
    const Reference<2> a = sample(*sines, t), b = sample(*loaded, t);
    EXPECT_LT((a.q - b.q).cwiseAbs().maxCoeff(), 1e-12) << t;
    EXPECT_LT((a.dq - b.dq).cwiseAbs().maxCoeff(), 1e-10) << t;
    EXPECT_LT((a.ddq - b.ddq).cwiseAbs().maxCoeff(), 1e-7) << t;
  }
}

TEST(CsvTrajectory, WriterEndsExactlyAtTheDuration) {
  const TempDir dir;
  const auto sines = make_trajectory<2>("sines:2", Vec2(0.0, 0.0));
  write_trajectory_csv(*sines, 3.0, 1.0, dir.file("third.csv"));  // 1/3 s grid does not hit 1 s exactly
  const auto loaded = CsvTrajectory<2>::load(dir.file("third.csv"));
  EXPECT_EQ(loaded.duration(), 1.0);
  EXPECT_EQ(sample(loaded, 1.0).q, sample(*sines, 1.0).q);
  write_trajectory_csv(*sines, 10.0, 0.35, dir.file("off_grid.csv"));
  EXPECT_EQ(CsvTrajectory<2>::load(dir.file("off_grid.csv")).duration(), 0.35);
}

TEST(CsvTrajectory, WriterRejectsBadArguments) {
  const TempDir dir;
  const auto sines = make_trajectory<2>("sines:2", Vec2(0.0, 0.0));
  EXPECT_THROW(write_trajectory_csv(*sines, 0.0, 1.0, dir.file("a.csv")), std::invalid_argument);
  EXPECT_THROW(write_trajectory_csv(*sines, 100.0, INFINITY, dir.file("a.csv")),
               std::invalid_argument);
  try {
    write_trajectory_csv(*sines, 100.0, 1.0, dir.file("no_such_dir/a.csv"));
    ADD_FAILURE() << "wrote into a missing directory";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), dir.file("no_such_dir/a.csv") + ": cannot open for writing");
  }
}

TEST(CsvTrajectory, AcceptsCrlfBlankLinesAndSpacesAroundNumbers) {
  const TempDir dir;
  const auto trajectory = CsvTrajectory<2>::load(dir.write(
      "dos.csv", "t,q1,q2,dq1,dq2,ddq1,ddq2\r\n0,0,0,0,0,0,0\r\n\r\n 1 ,+1e-1,2,0,0,0,0\r\n"));
  EXPECT_EQ(sample(trajectory, 1.0).q, Vec2(0.1, 2.0));
}

// Every error names the file, the line and (for a cell) the column.
struct CsvErrorCase {
  const char* name;
  const char* content;
  const char* message;  // what follows the path
};

class CsvErrors : public ::testing::TestWithParam<CsvErrorCase> {};

TEST_P(CsvErrors, NameFileLineAndColumn) {
  const TempDir dir;
  const std::string path = dir.write("bad.csv", GetParam().content);
  try {
    CsvTrajectory<2>::load(path);
    FAIL() << "loaded a bad file";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), path + GetParam().message);
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllPaths, CsvErrors,
    ::testing::Values(
        CsvErrorCase{"Empty", "", ":1: empty file; header must be exactly 't,q1,q2,dq1,dq2,ddq1,ddq2'"},
        CsvErrorCase{"HeaderName", "t,q1,qq2,dq1,dq2,ddq1,ddq2\n0,0,0,0,0,0,0\n",
                     ":1:3: column is 'qq2', expected 'q2' (header must be exactly "
                     "'t,q1,q2,dq1,dq2,ddq1,ddq2')"},
        CsvErrorCase{"HeaderSpace", "t, q1,q2,dq1,dq2,ddq1,ddq2\n",
                     ":1:2: column is ' q1', expected 'q1' (header must be exactly "
                     "'t,q1,q2,dq1,dq2,ddq1,ddq2')"},
        CsvErrorCase{"HeaderTooShort", "t,q1,q2,dq1,dq2,ddq1\n",
                     ":1: header has 6 columns, expected 7 (header must be exactly "
                     "'t,q1,q2,dq1,dq2,ddq1,ddq2')"},
        CsvErrorCase{"HeaderForThreeJoints", "t,q1,q2,q3,dq1,dq2,dq3,ddq1,ddq2,ddq3\n",
                     ":1:4: column is 'q3', expected 'dq1' (header must be exactly "
                     "'t,q1,q2,dq1,dq2,ddq1,ddq2')"},
        CsvErrorCase{"TooFewCells", "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,0,0,0,0,0,0\n1,0,0,0,0,0\n",
                     ":3: 6 cells, expected 7"},
        CsvErrorCase{"TooManyCells", "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,0,0,0,0,0,0,\n",
                     ":2: 8 cells, expected 7"},
        CsvErrorCase{"NotANumber", "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,0,0,0,0,0,0\n1,0,0,abc,0,0,0\n",
                     ":3:4: 'abc' (dq1) is not a number"},
        CsvErrorCase{"TrailingGarbage", "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,0,0.5rad,0,0,0,0\n",
                     ":2:3: '0.5rad' (q2) is not a number"},
        CsvErrorCase{"EmptyCell", "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,,0,0,0,0,0\n",
                     ":2:2: '' (q1) is not a number"},
        CsvErrorCase{"Infinite", "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,0,0,0,inf,0,0\n",
                     ":2:5: 'inf' (dq2) is not finite"},
        CsvErrorCase{"NaN", "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,0,0,0,0,0,nan\n",
                     ":2:7: 'nan' (ddq2) is not finite"},
        CsvErrorCase{"Overflow", "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,1e999,0,0,0,0,0\n",
                     ":2:2: '1e999' (q1) is out of range for a double"},
        CsvErrorCase{"NoRows", "t,q1,q2,dq1,dq2,ddq1,ddq2\n",
                     ": a trajectory needs at least 2 data rows, found 0"},
        CsvErrorCase{"OneRow", "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,0,0,0,0,0,0\n",
                     ": a trajectory needs at least 2 data rows, found 1"},
        CsvErrorCase{"RepeatedTime",
                     "t,q1,q2,dq1,dq2,ddq1,ddq2\n0,0,0,0,0,0,0\n0.5,0,0,0,0,0,0\n\n0.5,0,0,0,0,0,0\n",
                     ":5:1: t = 0.5 is not greater than the previous row's t = 0.5 (t must be "
                     "strictly increasing)"},
        CsvErrorCase{"DecreasingTime", "t,q1,q2,dq1,dq2,ddq1,ddq2\n1,0,0,0,0,0,0\n0.25,0,0,0,0,0,0\n",
                     ":3:1: t = 0.25 is not greater than the previous row's t = 1 (t must be "
                     "strictly increasing)"}),
    [](const ::testing::TestParamInfo<CsvErrorCase>& param_info) { return std::string(param_info.param.name); });

TEST(CsvTrajectory, MissingFileIsNamed) {
  try {
    CsvTrajectory<2>::load("/nonexistent/armloop/path.csv");
    FAIL() << "loaded a missing file";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/armloop/path.csv: cannot open trajectory file");
  }
  EXPECT_THROW(make_trajectory<2>("/nonexistent/armloop/path.csv", Vec2::Zero()), std::runtime_error);
}

}  // namespace
}  // namespace armloop
