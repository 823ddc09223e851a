#include "planning/dstar_lite.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <random>
#include <stdexcept>

namespace mavcore::planning {
namespace {

// Brute force: Dijkstra over the same 26-connected moves with the same corner rule.
double DijkstraCost(const DStarLite& grid, const Cell& start, const Cell& goal) {
  const int nx = grid.nx(), ny = grid.ny(), nz = grid.nz();
  auto idx = [&](const Cell& c) { return size_t(c[2]) + size_t(nz) * (c[1] + size_t(ny) * c[0]); };
  std::vector<double> dist(size_t(nx) * ny * nz, std::numeric_limits<double>::infinity());
  using E = std::pair<double, Cell>;
  std::priority_queue<E, std::vector<E>, std::greater<E>> q;
  if (grid.Blocked(start) || grid.Blocked(goal)) return dist[0];
  dist[idx(start)] = 0;
  q.push({0, start});
  while (!q.empty()) {
    auto [d, c] = q.top();
    q.pop();
    if (d > dist[idx(c)]) continue;
    if (c == goal) return d;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          Cell n{c[0] + dx, c[1] + dy, c[2] + dz};
          if ((dx | dy | dz) == 0 || !grid.Inside(n)) continue;
          bool ok = true;
          for (int ix = std::min(0, dx); ix <= std::max(0, dx); ++ix)
            for (int iy = std::min(0, dy); iy <= std::max(0, dy); ++iy)
              for (int iz = std::min(0, dz); iz <= std::max(0, dz); ++iz)
                ok = ok && !grid.Blocked({c[0] + ix, c[1] + iy, c[2] + iz});
          if (!ok) continue;
          const double nd = d + std::sqrt(double(dx * dx + dy * dy + dz * dz));
          if (nd < dist[idx(n)]) {
            dist[idx(n)] = nd;
            q.push({nd, n});
          }
        }
  }
  return std::numeric_limits<double>::infinity();
}

std::vector<uint8_t> RandomMask(int n, double density, std::mt19937& rng) {
  std::bernoulli_distribution b(density);
  std::vector<uint8_t> m(size_t(n) * n * n);
  for (auto& v : m) v = b(rng);
  return m;
}

TEST(PlanningDStarLite, StraightLineInEmptyGrid) {
  DStarLite grid(10, 5, 3, std::vector<uint8_t>(150, 0));
  grid.SetGoal({9, 2, 1});
  const auto path = grid.Plan({0, 2, 1});
  ASSERT_EQ(path.size(), 10u);
  EXPECT_DOUBLE_EQ(grid.last_cost(), 9.0);
  EXPECT_EQ(ShortcutPath(grid, path).size(), 2u);
}

// Length of a cell path, checking that it is connected by free, non-corner-cutting moves.
double CheckedPathCost(const DStarLite& grid, const std::vector<Cell>& path) {
  double cost = 0.0;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const Cell &a = path[i], &b = path[i + 1];
    const int dx = b[0] - a[0], dy = b[1] - a[1], dz = b[2] - a[2];
    EXPECT_TRUE(std::abs(dx) <= 1 && std::abs(dy) <= 1 && std::abs(dz) <= 1 && (dx | dy | dz));
    for (int ix = std::min(0, dx); ix <= std::max(0, dx); ++ix)
      for (int iy = std::min(0, dy); iy <= std::max(0, dy); ++iy)
        for (int iz = std::min(0, dz); iz <= std::max(0, dz); ++iz)
          EXPECT_FALSE(grid.Blocked({a[0] + ix, a[1] + iy, a[2] + iz}));
    cost += std::sqrt(double(dx * dx + dy * dy + dz * dz));
  }
  return cost;
}

// epsilon = 1: D* Lite, exactly the Dijkstra cost, first search and repaired search.
// epsilon > 1 (AD*-style inflated keys): every path within [1, epsilon] x the optimum.
class PlanningDStarLiteEpsilon : public ::testing::TestWithParam<double> {};

TEST_P(PlanningDStarLiteEpsilon, MatchesDijkstraOnRandomGridsAndAfterUpdates) {
  const double eps = GetParam();
  std::mt19937 rng(3);
  const int n = 8;
  int suboptimal = 0;
  for (int trial = 0; trial < 200; ++trial) {
    auto mask = RandomMask(n, 0.25, rng);
    const Cell start{0, 0, 0}, goal{n - 1, n - 1, n - 1};
    mask[0] = mask.back() = 0;
    DStarLite grid(n, n, n, mask, eps);
    grid.SetGoal(goal);
    const auto path = grid.Plan(start);
    const double first = DijkstraCost(grid, start, goal);
    if (std::isinf(first)) {
      EXPECT_TRUE(std::isinf(grid.last_cost())) << trial;
      EXPECT_TRUE(path.empty());
      continue;
    }
    ASSERT_FALSE(path.empty()) << trial;
    EXPECT_NEAR(CheckedPathCost(grid, path), grid.last_cost(), 1e-9) << trial;
    EXPECT_GE(grid.last_cost(), first - 1e-9) << trial;
    EXPECT_LE(grid.last_cost(), eps * first + 1e-9) << trial;
    suboptimal += grid.last_cost() > first + 1e-9;
    // New obstacles (and some removed), the start moved along the path, several times:
    // each repaired search is bounded by (at epsilon 1: equal to) a fresh brute force.
    Cell moved = start;
    auto current = path;
    for (int step = 0; step < 3 && current.size() > 2; ++step) {
      moved = current[2];
      auto changed = RandomMask(n, 0.05, rng);
      for (size_t i = 0; i < mask.size(); ++i) mask[i] ^= changed[i];
      mask[0] = mask.back() = 0;
      mask[size_t(moved[2]) + n * (moved[1] + size_t(n) * moved[0])] = 0;
      grid.UpdateGrid(mask);
      current = grid.Plan(moved);
      const double brute = DijkstraCost(grid, moved, goal);
      if (std::isinf(brute)) {
        EXPECT_TRUE(current.empty());
        break;
      }
      ASSERT_FALSE(current.empty()) << trial << " step " << step;
      EXPECT_GE(grid.last_cost(), brute - 1e-9) << trial;
      EXPECT_LE(grid.last_cost(), eps * brute + 1e-9) << trial << " step " << step;
      EXPECT_NEAR(CheckedPathCost(grid, current), grid.last_cost(), 1e-9) << trial;
      EXPECT_EQ(current.front(), moved);
      EXPECT_EQ(current.back(), goal);
      for (const auto& c : current) EXPECT_FALSE(grid.Blocked(c));
    }
  }
  if (eps > 1.0) EXPECT_GT(suboptimal, 0);  // the bound is exercised, not only optimum
}

INSTANTIATE_TEST_SUITE_P(Epsilons, PlanningDStarLiteEpsilon, ::testing::Values(1.0, 1.1, 1.5, 3.0));

TEST(PlanningDStarLite, NoPathThroughAWall) {
  std::vector<uint8_t> mask(5 * 5 * 5, 0);
  for (int y = 0; y < 5; ++y)
    for (int z = 0; z < 5; ++z) mask[size_t(z) + 5 * (y + 5 * 2)] = 1;  // x = 2 plane
  DStarLite grid(5, 5, 5, mask);
  grid.SetGoal({4, 2, 2});
  EXPECT_TRUE(grid.Plan({0, 2, 2}).empty());
  EXPECT_TRUE(std::isinf(grid.last_cost()));
}

TEST(PlanningDStarLite, LineOfSightDoesNotSlipBetweenDiagonalCells) {
  std::vector<uint8_t> mask(3 * 3 * 1, 0);
  mask[size_t(0) + 1 * (1 + 3 * 0)] = 1;  // (0, 1, 0)
  mask[size_t(0) + 1 * (0 + 3 * 1)] = 1;  // (1, 0, 0)
  DStarLite grid(3, 3, 1, mask);
  EXPECT_FALSE(LineOfSight(grid, {0, 0, 0}, {1, 1, 0}));
  EXPECT_TRUE(LineOfSight(grid, {2, 0, 0}, {2, 2, 0}));
}

TEST(PlanningDStarLite, BadInputThrows) {
  EXPECT_THROW(DStarLite(0, 1, 1, {}), std::invalid_argument);
  EXPECT_THROW(DStarLite(2, 2, 2, std::vector<uint8_t>(7)), std::invalid_argument);
  EXPECT_THROW(DStarLite(2, 2, 2, std::vector<uint8_t>(8), 0.9), std::invalid_argument);
  DStarLite grid(2, 2, 2, std::vector<uint8_t>(8, 0));
  EXPECT_THROW(grid.Plan({0, 0, 0}), std::invalid_argument);  // no goal yet
  EXPECT_THROW(grid.SetGoal({2, 0, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace mavcore::planning
