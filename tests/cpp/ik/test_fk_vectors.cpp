// The firmware's FK and Jacobian against the trainer's (torch, float64) on
// the shared vectors tests/data/ik/tsai7_fk_vectors.csv (python -m
// armloop.ik.vectors writes it): the two implementations are independent,
// so agreement to rounding checks both.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "armloop/ik/arms.hpp"
#include "armloop/ik/kinematics.hpp"

namespace armloop::ik {
namespace {

std::vector<std::vector<double>> read_rows(const std::string& path, std::string& header) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot open " << path;
  std::getline(in, header);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> row;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

TEST(IkFkVectors, FirmwareMatchesTheTrainersFkAndJacobian) {
  std::string header;
  const auto rows = read_rows(ARMLOOP_IK_FK_VECTORS, header);
  ASSERT_EQ(header.rfind("q1,q2,q3,q4,q5,q6,q7,x,y,z,J11,", 0), 0u) << header;
  ASSERT_GE(rows.size(), 16u);
  const auto dh = tsai7_dh();
  const auto axis = to_axis_chain(dh);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    ASSERT_EQ(rows[r].size(), 31u) << "row " << r + 2;
    Vec<7> q;
    for (int j = 0; j < 7; ++j) q[j] = rows[r][j];
    const Vec3 x(rows[r][7], rows[r][8], rows[r][9]);
    Jacobian<7> jt;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 7; ++j) jt(i, j) = rows[r][10 + 7 * i + j];
    Vec3 p;
    Jacobian<7> jac;
    fk_jacobian(dh, q, p, jac);
    EXPECT_LT((p - x).cwiseAbs().maxCoeff(), 1e-12) << "row " << r + 2;
    EXPECT_LT((jac - jt).cwiseAbs().maxCoeff(), 1e-10) << "row " << r + 2;
    fk_jacobian(axis, q, p, jac);
    EXPECT_LT((p - x).cwiseAbs().maxCoeff(), 1e-12) << "axis form, row " << r + 2;
    EXPECT_LT((jac - jt).cwiseAbs().maxCoeff(), 1e-10) << "axis form, row " << r + 2;
  }
}

}  // namespace
}  // namespace armloop::ik
