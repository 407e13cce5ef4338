#include "mocapnet/assignment.h"

#include <cmath>
#include <cstdlib>
#include <limits>

namespace mocapnet {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// The Hungarian method for rows <= cols. Potentials u (rows) and v (cols)
// keep every reduced cost c(i, j) - u(i) - v(j) >= 0, with equality on
// matched pairs; each row is added in turn by a Dijkstra-like search for the
// cheapest augmenting path in reduced costs, after which the potentials are
// updated so the invariant holds again. Column 0 is a sentinel that holds
// the row being added.
std::vector<int> SolveWide(const Eigen::MatrixXd& cost) {
  const int rows = static_cast<int>(cost.rows()), cols = static_cast<int>(cost.cols());
  std::vector<double> u(rows + 1, 0.0), v(cols + 1, 0.0);
  std::vector<int> row_of(cols + 1, 0);  // 1-based row matched to column j, 0: none
  std::vector<int> previous(cols + 1, 0);
  for (int i = 1; i <= rows; ++i) {
    row_of[0] = i;
    int column = 0;
    std::vector<double> slack(cols + 1, kInfinity);
    std::vector<bool> visited(cols + 1, false);
    do {  // grow the search tree until it reaches a free column
      visited[column] = true;
      const int row = row_of[column];
      double delta = kInfinity;
      int next = 0;
      for (int j = 1; j <= cols; ++j) {
        if (visited[j]) continue;
        const double reduced = cost(row - 1, j - 1) - u[row] - v[j];
        if (reduced < slack[j]) {
          slack[j] = reduced;
          previous[j] = column;
        }
        if (slack[j] < delta) {
          delta = slack[j];
          next = j;
        }
      }
      for (int j = 0; j <= cols; ++j) {
        if (visited[j]) {
          u[row_of[j]] += delta;
          v[j] -= delta;
        } else {
          slack[j] -= delta;
        }
      }
      column = next;
    } while (row_of[column] != 0);
    do {  // flip the matching along the path back to the sentinel
      const int back = previous[column];
      row_of[column] = row_of[back];
      column = back;
    } while (column != 0);
  }
  std::vector<int> assigned(rows, -1);
  for (int j = 1; j <= cols; ++j) {
    if (row_of[j] != 0) assigned[row_of[j] - 1] = j - 1;
  }
  return assigned;
}

}  // namespace

std::vector<int> MinCostAssignment(const Eigen::MatrixXd& cost) {
  if (!cost.allFinite()) std::abort();  // documented caller bug
  if (cost.rows() == 0 || cost.cols() == 0) return std::vector<int>(cost.rows(), -1);
  if (cost.rows() <= cost.cols()) return SolveWide(cost);
  const std::vector<int> by_column = SolveWide(cost.transpose());
  std::vector<int> assigned(cost.rows(), -1);
  for (size_t j = 0; j < by_column.size(); ++j) assigned[by_column[j]] = static_cast<int>(j);
  return assigned;
}

std::vector<int> GatedAssignment(const Eigen::MatrixXd& cost, double max_cost) {
  // One extra column per row, "stay unassigned", at max_cost for its own
  // row and out of reach for the others; a pair above max_cost is never
  // better than that column, so it is priced out of reach too.
  const int rows = static_cast<int>(cost.rows()), cols = static_cast<int>(cost.cols());
  const double unreachable = 2 * (std::abs(max_cost) + 1) * (rows + 1) +
                             (rows && cols ? cost.cwiseAbs().maxCoeff() * (rows + 1) : 0.0);
  Eigen::MatrixXd padded = Eigen::MatrixXd::Constant(rows, cols + rows, unreachable);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) padded(i, j) = cost(i, j) > max_cost ? unreachable : cost(i, j);
    padded(i, cols + i) = max_cost;
  }
  std::vector<int> assigned = MinCostAssignment(padded);
  for (int& j : assigned) {
    if (j >= cols) j = -1;
  }
  return assigned;
}

}  // namespace mocapnet
