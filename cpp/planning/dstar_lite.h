// Incremental shortest paths on a 3D occupancy grid: D* Lite (Koenig and Likhachev,
// "D* Lite", AAAI 2002, the optimized version of their Figure 4) with 26-connected moves.
//
// Why an incremental planner: the plan supervisor replans every time the path monitor
// finds a newly seen obstacle cube on the path (thesis 3.5.2, 3.6.4). D* Lite searches
// backwards from the goal, so when a few cells change and the start moves along the old
// path, only the part of the search those cells affect is repaired instead of searching
// the whole grid again (a pure-Python A* took about 1 s on the 100x100x50 m world of
// Table 3.6 at 1 m cubes; benchmarks/planning_bench.py measures this planner).
//
// Grid: nx x ny x nz cells, index i = z + nz (y + ny x) (a C-order numpy (nx, ny, nz)
// array); `blocked` is the inflated
// obstacle mask the Python layer builds from the cube map (obstacle cubes, and unknown
// cubes when asked, grown by the vehicle's half-size). Moves go to the 26 neighbours with
// length 1, sqrt(2) or sqrt(3) cells; a diagonal move is allowed only when every cell of
// the 2x2(x2) block it crosses is free, so a path never cuts the corner of a blocked
// cell. The heuristic is the exact 26-connected distance on an empty grid (consistent).
//
// Bounded suboptimality (optional, `epsilon` > 1): the keys of over-consistent cells use
// the heuristic inflated by epsilon, those of under-consistent cells the plain one: the
// key of Anytime Dynamic A* (AD*, Likhachev, Ferguson, Gordon, Stentz and Thrun, ICAPS
// 2005, Fig. 5) with a fixed epsilon and no CLOSED / INCONS lists (a cell made
// inconsistent again re-enters the queue, as in weighted A* with re-expansions). Every
// search, the first and each repair, then returns a path of cost <= epsilon x optimal
// (the test checks it against Dijkstra). Why: the plain heuristic ignores obstacles, so
// an optimal search expands every cell whose g + h is below the optimum, a fat region
// between start and goal (25k-52k cells in the 100 m world of Table 3.6). Measured
// there, epsilon 1.1 expands only 18 % fewer cells (paths +2.5 % at worst): the boxes
// standing across the start-goal diagonal make pockets that inflated keys fill too.
// Ties broken towards larger g did not help either (plateaus are not the cost), so the
// default is epsilon = 1, D* Lite exactly.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <queue>
#include <vector>

namespace mavcore::planning {

using Cell = std::array<int, 3>;

class DStarLite {
 public:
  // `epsilon` >= 1 bounds the cost of every path returned to epsilon x the optimum.
  DStarLite(int nx, int ny, int nz, std::vector<uint8_t> blocked, double epsilon = 1.0);

  // Sets the goal (a new goal restarts the search from scratch).
  void SetGoal(const Cell& goal);
  // Replaces the mask; the cells whose state changed are repaired incrementally.
  // Returns how many cells changed.
  size_t UpdateGrid(const std::vector<uint8_t>& blocked);
  // Shortest path from `start` to the goal (both included), empty when none exists.
  // The start may move between calls (the km term of D* Lite keeps the queue valid).
  std::vector<Cell> Plan(const Cell& start);
  // Length in cells of the path the last Plan returned (inf when no path); at most
  // epsilon x the shortest.
  double last_cost() const { return last_cost_; }
  double epsilon() const { return epsilon_; }
  // Vertices expanded by the last Plan (the work the incremental search saved shows here).
  size_t last_expansions() const { return last_expansions_; }

  bool Blocked(const Cell& c) const { return blocked_[Index(c)] != 0; }
  bool Inside(const Cell& c) const {
    return c[0] >= 0 && c[1] >= 0 && c[2] >= 0 && c[0] < nx_ && c[1] < ny_ && c[2] < nz_;
  }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int nz() const { return nz_; }

 private:
  using Key = std::pair<double, double>;
  struct Entry {
    Key key;
    int index;
    bool operator>(const Entry& o) const { return key > o.key; }
  };

  size_t Index(const Cell& c) const {
    return static_cast<size_t>(c[2]) + static_cast<size_t>(nz_) * (c[1] + size_t(ny_) * c[0]);
  }
  // Lengths of the diagonal moves (the correctly rounded square roots, as std::sqrt).
  static constexpr double kSqrt2 = 1.4142135623730951;
  static constexpr double kSqrt3 = 1.7320508075688772;
  // The search's hot helpers are defined here or `inline` in the .cc: out-of-line
  // members of a -fPIC library are called through the PLT and never inlined (semantic
  // interposition). perf in the 100 m world: Heuristic, CalculateKey and CellOf out of
  // line took a quarter of the search; with them inlined, neighbour cells passed along
  // instead of divided out, and no-op neighbour updates skipped, the same expansions
  // take half the time (p50 25.8 -> 12.0 ms).
  Cell CellOf(size_t i) const {
    const int z = static_cast<int>(i % nz_);
    const int y = static_cast<int>((i / nz_) % ny_);
    const int x = static_cast<int>(i / (size_t(nz_) * ny_));
    return {x, y, z};
  }
  // Exact 26-connected distance on an empty grid: sqrt3 diagonal steps while all three
  // axes differ, then sqrt2 steps, then straight ones.
  static double Heuristic(const Cell& a, const Cell& b) {
    const int x = std::abs(a[0] - b[0]), y = std::abs(a[1] - b[1]), z = std::abs(a[2] - b[2]);
    const int lo = std::min(x, std::min(y, z)), hi = std::max(x, std::max(y, z));
    const int mid = x + y + z - lo - hi;
    return kSqrt3 * lo + kSqrt2 * (mid - lo) + (hi - mid);
  }
  // Key of cell u, whose coordinates are c (the callers know them: no division).
  Key CalculateKey(int u, const Cell& c) const;
  Key CalculateKey(int u) const { return CalculateKey(u, CellOf(u)); }
  void UpdateVertex(int u, const Cell& c);
  void UpdateVertex(int u) { UpdateVertex(u, CellOf(u)); }
  void ComputeShortestPath();
  // Cost of the move u -> v between neighbours (inf when blocked or corner-cutting).
  double MoveCost(const Cell& u, const Cell& v) const;
  struct Move {
    std::array<int, 3> d;
    double cost;
  };
  static const std::array<Move, 26>& Moves();
  // Bit k: move k is possible from u (computed on first use, reset around changes).
  uint32_t MoveMask(int u) const;
  // f(neighbour index, move cost, move) for every possible move from u.
  template <typename F>
  void ForMoves(int u, F&& f) const;
  double BestSuccessor(int s) const;
  void Reset();

  int nx_, ny_, nz_;
  double epsilon_;
  std::vector<uint8_t> blocked_;
  // Per cell, together: a search reads or writes all four for every cell it reaches
  // (one cache line instead of four separate arrays).
  struct Node {
    double g = std::numeric_limits<double>::infinity();
    double rhs = std::numeric_limits<double>::infinity();
    Key queued_key{std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::infinity()};  // key of the live queue entry
    uint8_t open = 0;                                         // in the queue
  };
  std::vector<Node> node_;
  mutable std::vector<uint32_t> move_mask_;
  mutable std::vector<uint8_t> mask_known_;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue_;
  Cell goal_{-1, -1, -1};
  Cell start_{-1, -1, -1};
  Cell last_start_{-1, -1, -1};
  double km_ = 0.0;
  bool has_goal_ = false;
  double last_cost_ = 0.0;
  size_t last_expansions_ = 0;
};

// Drops the waypoints a straight segment can skip: keeps a cell only when the next cells
// are not all visible from the last kept one through free cells (line of sight sampled
// at a quarter cell against `blocked` dilated by nothing: the mask is already inflated).
std::vector<Cell> ShortcutPath(const DStarLite& grid, const std::vector<Cell>& path);
// True when the straight segment between two cell centres crosses only free cells.
bool LineOfSight(const DStarLite& grid, const Cell& a, const Cell& b);

}  // namespace mavcore::planning
