// The assignment problem: given an R x C cost matrix, pair rows with
// columns, each used at most once, so that the sum of the chosen costs is
// the least possible. Solved exactly by the Hungarian method (Kuhn 1955,
// Munkres 1957) in the shortest-augmenting-path form with row and column
// potentials: O(R^2 C) for R <= C (the matrix is transposed otherwise).
//
// Thread safety: pure function.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace mocapnet {

// Per row, the column assigned to it; every row gets one when R <= C,
// otherwise C rows get one and the others -1. Costs must be finite (a
// caller bug aborts otherwise); any sign. Among optimal assignments the
// result is deterministic.
std::vector<int> MinCostAssignment(const Eigen::MatrixXd& cost);

// As MinCostAssignment, but a pair costing more than `max_cost` is never
// made: a row may stay unassigned (-1) at a price of max_cost, so a row is
// paired only with a column that is worth it even when that leaves another
// row without one.
std::vector<int> GatedAssignment(const Eigen::MatrixXd& cost, double max_cost);

}  // namespace mocapnet
