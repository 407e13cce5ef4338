#include "mocapnet/assignment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

namespace mocapnet {
namespace {

double Total(const Eigen::MatrixXd& cost, const std::vector<int>& assigned) {
  double total = 0;
  for (size_t r = 0; r < assigned.size(); ++r) {
    if (assigned[r] >= 0) total += cost(r, assigned[r]);
  }
  return total;
}

// The least total over every way of pairing min(R, C) rows and columns.
double BruteForceBest(const Eigen::MatrixXd& cost) {
  const bool wide = cost.rows() <= cost.cols();
  const Eigen::MatrixXd c = wide ? cost : Eigen::MatrixXd(cost.transpose());
  std::vector<int> columns(c.cols());
  std::iota(columns.begin(), columns.end(), 0);
  double best = 1e300;
  do {  // every permutation; the first c.rows() columns go to the rows
    double total = 0;
    for (int r = 0; r < c.rows(); ++r) total += c(r, columns[r]);
    best = std::min(best, total);
  } while (std::next_permutation(columns.begin(), columns.end()));
  return best;
}

void ExpectValid(const std::vector<int>& assigned, int rows, int cols) {
  ASSERT_EQ(static_cast<int>(assigned.size()), rows);
  std::vector<bool> used(cols, false);
  int paired = 0;
  for (int j : assigned) {
    if (j < 0) continue;
    ASSERT_LT(j, cols);
    EXPECT_FALSE(used[j]) << "column " << j << " used twice";
    used[j] = true;
    ++paired;
  }
  EXPECT_EQ(paired, std::min(rows, cols));
}

TEST(MinCostAssignment, TakesTheCheaperPairingWhereGreedyChoiceFails) {
  Eigen::MatrixXd cost(2, 2);
  cost << 1, 2,
          2, 100;  // greedy takes (0, 0) = 1 and is left with 100
  EXPECT_EQ(MinCostAssignment(cost), (std::vector<int>{1, 0}));
}

TEST(MinCostAssignment, MatchesBruteForceOnRandomSquareAndRectangularMatrices) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> value(-10, 10);
  for (int trial = 0; trial < 300; ++trial) {
    const int rows = 1 + trial % 6, cols = 1 + (trial / 6) % 6;
    Eigen::MatrixXd cost(rows, cols);
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) cost(i, j) = trial % 3 == 0 ? std::round(value(rng)) : value(rng);  // ties too
    }
    const std::vector<int> assigned = MinCostAssignment(cost);
    ExpectValid(assigned, rows, cols);
    EXPECT_NEAR(Total(cost, assigned), BruteForceBest(cost), 1e-9) << "trial " << trial << "\n" << cost;
  }
}

TEST(MinCostAssignment, EmptyMatricesAssignNothing) {
  EXPECT_EQ(MinCostAssignment(Eigen::MatrixXd(0, 3)), std::vector<int>{});
  EXPECT_EQ(MinCostAssignment(Eigen::MatrixXd(2, 0)), (std::vector<int>{-1, -1}));
}

TEST(GatedAssignment, LeavesARowUnassignedWhenEveryPairCostsTooMuch) {
  Eigen::MatrixXd cost(2, 2);
  cost << 0.5, 9,
          9, 9;
  EXPECT_EQ(GatedAssignment(cost, 1.0), (std::vector<int>{0, -1}));
}

TEST(GatedAssignment, DoesNotForceABadPairToSaveAGoodOne) {
  // Unrestricted, the optimum pairs (0, 1) and (1, 0) at 1.2 + 1.2 < 0.1 + 5;
  // with a gate of 1.0 both of those pairs are refused and (0, 0) is kept.
  Eigen::MatrixXd cost(2, 2);
  cost << 0.1, 1.2,
          1.2, 5;
  EXPECT_EQ(MinCostAssignment(cost), (std::vector<int>{1, 0}));
  EXPECT_EQ(GatedAssignment(cost, 1.0), (std::vector<int>{0, -1}));
}

TEST(GatedAssignment, EqualsTheUngatedOptimumWhenEveryPairIsBelowTheGate) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> value(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const int rows = 1 + trial % 4, cols = 1 + trial / 4 % 4;
    Eigen::MatrixXd cost(rows, cols);
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) cost(i, j) = value(rng);
    }
    const std::vector<int> gated = GatedAssignment(cost, 10.0);
    ExpectValid(gated, rows, cols);
    EXPECT_NEAR(Total(cost, gated), BruteForceBest(cost), 1e-9) << cost;
  }
}

}  // namespace
}  // namespace mocapnet
