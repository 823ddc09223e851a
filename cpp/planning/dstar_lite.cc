#include "planning/dstar_lite.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/check.h"

namespace mavcore::planning {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// Keys are rounded to 1e-9 cells: g + h + km sums the same distances in different
// orders, so keys equal in exact arithmetic differ in their last bits, and a tie broken
// the wrong way (by the first component instead of the second, min(g, rhs)) stopped the
// search before a cell the path needed (found by the random-grid test).
// (Rounded by hand: std::round is a libm call, and keys are computed for every queued cell.)
double Quantize(double x) {
  if (!std::isfinite(x)) return x;
  const double y = x * 1e9;
  return static_cast<double>(static_cast<long long>(y + (y < 0 ? -0.5 : 0.5))) * 1e-9;
}
}  // namespace

DStarLite::DStarLite(int nx, int ny, int nz, std::vector<uint8_t> blocked, double epsilon)
    : nx_(nx), ny_(ny), nz_(nz), epsilon_(epsilon), blocked_(std::move(blocked)) {
  MAVCORE_CHECK(epsilon >= 1.0 && std::isfinite(epsilon),
                "epsilon must be >= 1 (the suboptimality bound), got " << epsilon);
  MAVCORE_CHECK(nx > 0 && ny > 0 && nz > 0,
                "grid dimensions must be positive, got " << nx << "x" << ny << "x" << nz);
  MAVCORE_CHECK(
      blocked_.size() == size_t(nx) * ny * nz,
      "blocked mask has " << blocked_.size() << " cells, the grid " << size_t(nx) * ny * nz);
  // The search arrays are allocated by SetGoal (without a goal only line-of-sight queries).
}

inline DStarLite::Key DStarLite::CalculateKey(int u, const Cell& c) const {
  const Node& n = node_[u];
  // AD*'s key: over-consistent cells (g > rhs, about to be lowered) sort by the
  // inflated heuristic, under-consistent ones (g < rhs, to be raised) by the plain one,
  // so a cell whose g is too low is always repaired before the cells that rely on it.
  const double h = Heuristic(start_, c);
  if (n.g > n.rhs) return {Quantize(n.rhs + epsilon_ * h + km_), Quantize(n.rhs)};
  return {Quantize(n.g + h + km_), Quantize(n.g)};
}

void DStarLite::Reset() {
  const size_t n = blocked_.size();
  node_.assign(n, Node{});
  if (mask_known_.size() != n) {
    move_mask_.assign(n, 0);
    mask_known_.assign(n, 0);
  }
  queue_ = {};
  km_ = 0.0;
}

void DStarLite::SetGoal(const Cell& goal) {
  MAVCORE_CHECK(Inside(goal), "goal cell (" << goal[0] << ", " << goal[1] << ", " << goal[2]
                                            << ") is outside the grid");
  Reset();
  goal_ = goal;
  has_goal_ = true;
  start_ = last_start_ = goal;  // replaced by the first Plan
  const int gi = static_cast<int>(Index(goal));
  node_[gi].rhs = 0.0;
  node_[gi].queued_key = CalculateKey(gi);
  node_[gi].open = 1;
  queue_.push({node_[gi].queued_key, gi});
}

double DStarLite::MoveCost(const Cell& u, const Cell& v) const {
  if (blocked_[Index(u)] || blocked_[Index(v)]) return kInf;
  const int dx = v[0] - u[0], dy = v[1] - u[1], dz = v[2] - u[2];
  const int steps = std::abs(dx) + std::abs(dy) + std::abs(dz);
  if (steps > 1) {
    // No corner cutting: every cell of the block spanned by the move must be free.
    for (int ix = 0; ix <= std::abs(dx); ++ix)
      for (int iy = 0; iy <= std::abs(dy); ++iy)
        for (int iz = 0; iz <= std::abs(dz); ++iz) {
          const Cell c{u[0] + (dx < 0 ? -ix : ix), u[1] + (dy < 0 ? -iy : iy),
                       u[2] + (dz < 0 ? -iz : iz)};
          if (blocked_[Index(c)]) return kInf;
        }
  }
  return steps == 1 ? 1.0 : (steps == 2 ? DStarLite::kSqrt2 : DStarLite::kSqrt3);
}

const std::array<DStarLite::Move, 26>& DStarLite::Moves() {
  static const std::array<Move, 26> moves = [] {
    std::array<Move, 26> m{};
    int k = 0;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          if (dx == 0 && dy == 0 && dz == 0) continue;
          const int steps = std::abs(dx) + std::abs(dy) + std::abs(dz);
          m[k++] = {{dx, dy, dz},
                    steps == 1 ? 1.0 : (steps == 2 ? DStarLite::kSqrt2 : DStarLite::kSqrt3)};
        }
    return m;
  }();
  return moves;
}

namespace {
// Bit of neighbour (dx, dy, dz) in a cell's 3x3x3 neighbourhood word.
constexpr int NeighbourBit(int dx, int dy, int dz) { return (dx + 1) * 9 + (dy + 1) * 3 + dz + 1; }

// Per move: the neighbourhood cells that must be free (the block the move spans,
// its two ends included), as a 27-bit word.
const std::array<uint32_t, 26>& RequiredFree() {
  static const std::array<uint32_t, 26> required = [] {
    std::array<uint32_t, 26> r{};
    int k = 0;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          if (dx == 0 && dy == 0 && dz == 0) continue;
          uint32_t bits = 0;
          for (int ix = std::min(0, dx); ix <= std::max(0, dx); ++ix)
            for (int iy = std::min(0, dy); iy <= std::max(0, dy); ++iy)
              for (int iz = std::min(0, dz); iz <= std::max(0, dz); ++iz)
                bits |= 1u << NeighbourBit(ix, iy, iz);
          r[k++] = bits;
        }
    return r;
  }();
  return required;
}
}  // namespace

uint32_t DStarLite::MoveMask(int u) const {
  if (mask_known_[u]) return move_mask_[u];
  // One look at the 27 cells around u (outside the grid counts as blocked), then every
  // move is a word test: the same rule as MoveCost, an order of magnitude cheaper.
  const Cell c = CellOf(u);
  uint32_t blocked = 0;
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const Cell n{c[0] + dx, c[1] + dy, c[2] + dz};
        if (!Inside(n) || blocked_[Index(n)]) blocked |= 1u << NeighbourBit(dx, dy, dz);
      }
  uint32_t bits = 0;
  const auto& required = RequiredFree();
  for (int k = 0; k < 26; ++k)
    if ((blocked & required[k]) == 0) bits |= 1u << k;
  move_mask_[u] = bits;
  mask_known_[u] = 1;
  return bits;
}

template <typename F>
void DStarLite::ForMoves(int u, F&& f) const {
  // Only the moves that are possible (target inside, no blocked cell in their block):
  // edges of infinite cost never change an rhs, and moves are symmetric, so successors
  // and predecessors are the same list.
  uint32_t bits = MoveMask(u);
  const auto& moves = Moves();
  const long long stride_y = nz_, stride_x = static_cast<long long>(nz_) * ny_;
  while (bits) {
    const int k = __builtin_ctz(bits);
    bits &= bits - 1;
    const Move& m = moves[k];
    f(static_cast<int>(u + m.d[0] * stride_x + m.d[1] * stride_y + m.d[2]), m.cost, m);
  }
}

inline void DStarLite::UpdateVertex(int u, const Cell& c) {
  if (node_[u].g != node_[u].rhs) {
    const Key k = CalculateKey(u, c);
    if (!node_[u].open || k != node_[u].queued_key) {  // lazy update: stale entries are skipped
      node_[u].queued_key = k;
      node_[u].open = 1;
      queue_.push({k, u});
    }
  } else {
    node_[u].open = 0;
  }
}

double DStarLite::BestSuccessor(int s) const {
  double best = kInf;
  ForMoves(s, [&](int t, double cost, const Move&) { best = std::min(best, cost + node_[t].g); });
  return best;
}

void DStarLite::ComputeShortestPath() {
  const int si = static_cast<int>(Index(start_));
  const int gi = static_cast<int>(Index(goal_));
  while (!queue_.empty()) {
    const Entry top = queue_.top();
    const int u = top.index;
    if (!node_[u].open || top.key != node_[u].queued_key) {  // removed or re-keyed
      queue_.pop();
      continue;
    }
    const Key start_key = CalculateKey(si);
    // Stop only once the start is consistent (the paper's Figure 3 test, rhs != g): with
    // the start left over-consistent, stale g values next to new obstacles could lead
    // the greedy extraction into a dead end.
    if (!(top.key < start_key) && node_[si].rhs == node_[si].g) break;
    ++last_expansions_;
    const Key k_new = CalculateKey(u);
    if (top.key < k_new) {
      queue_.pop();
      node_[u].queued_key = k_new;
      queue_.push({k_new, u});
    } else if (node_[u].g > node_[u].rhs) {
      queue_.pop();
      node_[u].open = 0;
      node_[u].g = node_[u].rhs;
      const Cell cu = CellOf(u);
      ForMoves(u, [&](int s, double cost, const Move& m) {
        // Only a lowered rhs changes anything: with g and rhs unchanged, the cell's
        // queue entry (or its absence, when consistent) is already right.
        if (s == gi || !(cost + node_[u].g < node_[s].rhs)) return;
        node_[s].rhs = cost + node_[u].g;
        UpdateVertex(s, {cu[0] + m.d[0], cu[1] + m.d[1], cu[2] + m.d[2]});
      });
    } else {
      const double g_old = node_[u].g;
      node_[u].g = kInf;
      auto repair = [&](int s) {
        if (s != gi) node_[s].rhs = BestSuccessor(s);  // rhs(s) may have come through u
        UpdateVertex(s);
      };
      ForMoves(u, [&](int s, double cost, const Move&) {
        if (node_[s].rhs == cost + g_old) repair(s);
      });
      repair(u);
    }
  }
}

size_t DStarLite::UpdateGrid(const std::vector<uint8_t>& blocked) {
  MAVCORE_CHECK(blocked.size() == blocked_.size(),
                "new mask has " << blocked.size() << " cells, the grid " << blocked_.size());
  std::vector<int> changed;
  for (size_t i = 0; i < blocked.size(); ++i)
    if ((blocked[i] != 0) != (blocked_[i] != 0)) changed.push_back(static_cast<int>(i));
  if (changed.empty() || !has_goal_) {
    blocked_ = blocked;
    return changed.size();
  }
  // The costs of every edge touching a changed cell (and of the diagonals crossing it)
  // change; recomputing rhs of the cells within one step of a changed cell covers both.
  km_ += epsilon_ * Heuristic(last_start_, start_);
  last_start_ = start_;
  blocked_ = blocked;
  // Every cell within one step of a changed one may have gained or lost moves.
  std::vector<int> touched;
  for (int c : changed) {
    const Cell cc = CellOf(c);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const Cell n{cc[0] + dx, cc[1] + dy, cc[2] + dz};
          if (!Inside(n)) continue;
          const int i = static_cast<int>(Index(n));
          if (mask_known_[i] == 2) continue;
          mask_known_[i] = 2;  // marks "touched" until the masks are recomputed below
          touched.push_back(i);
        }
  }
  for (int i : touched) mask_known_[i] = 0;
  const int gi = static_cast<int>(Index(goal_));
  for (int s : touched) {
    if (s != gi) node_[s].rhs = BestSuccessor(s);
    UpdateVertex(s);
  }
  return changed.size();
}

std::vector<Cell> DStarLite::Plan(const Cell& start) {
  MAVCORE_CHECK(has_goal_, "Plan called before SetGoal");
  MAVCORE_CHECK(Inside(start), "start cell (" << start[0] << ", " << start[1] << ", " << start[2]
                                              << ") is outside the grid");
  last_expansions_ = 0;
  // Moving the start: km grows by the heuristic distance moved (D* Lite line 29'), so
  // the keys already queued stay lower bounds without re-keying the queue (times
  // epsilon: an inflated key shrinks by up to epsilon x the distance moved; AD* re-keys
  // the whole queue instead).
  if (start != start_) {
    km_ += epsilon_ * Heuristic(last_start_, start);
    last_start_ = start;
  }
  start_ = start;
  std::vector<Cell> path;
  last_cost_ = kInf;
  if (Blocked(start) || Blocked(goal_)) return path;
  ComputeShortestPath();
  const int si = static_cast<int>(Index(start));
  if (!std::isfinite(node_[si].g)) return path;
  // Greedy descent on g + c from the start to the goal. Every cell on it has a key below
  // the start's (its g plus the heuristic to the start is at most g(start)), so none is
  // under-consistent: g falls by at least the move cost at each step, the path is
  // finite and costs at most g(start) (<= epsilon x optimal; = optimal at epsilon 1).
  Cell cur = start;
  path.push_back(cur);
  double cost = 0.0;
  const size_t limit = blocked_.size();
  while (cur != goal_ && path.size() <= limit) {
    double best = kInf, step = 0.0;
    Cell next = cur;
    ForMoves(static_cast<int>(Index(cur)), [&](int t, double c, const Move&) {
      const double v = c + node_[t].g;
      if (v < best) {
        best = v;
        step = c;
        next = CellOf(t);
      }
    });
    MAVCORE_CHECK(std::isfinite(best), "D* Lite: no finite successor on the extracted path");
    cost += step;
    cur = next;
    path.push_back(cur);
  }
  if (cur != goal_) {  // cannot happen with consistent g; never hand back half
    path.clear();
    return path;
  }
  last_cost_ = cost;
  return path;
}

bool LineOfSight(const DStarLite& grid, const Cell& a, const Cell& b) {
  // Amanatides-Woo voxel traversal from the centre of a to the centre of b: visits every
  // cell the segment passes through.
  std::array<double, 3> pos{a[0] + 0.5, a[1] + 0.5, a[2] + 0.5};
  std::array<double, 3> dir{double(b[0] - a[0]), double(b[1] - a[1]), double(b[2] - a[2])};
  Cell c = a;
  std::array<int, 3> step{};
  std::array<double, 3> t_max{}, t_delta{};
  for (int k = 0; k < 3; ++k) {
    step[k] = dir[k] > 0 ? 1 : (dir[k] < 0 ? -1 : 0);
    if (step[k] == 0) {
      t_max[k] = t_delta[k] = kInf;
    } else {
      t_delta[k] = 1.0 / std::abs(dir[k]);
      const double boundary = step[k] > 0 ? std::floor(pos[k]) + 1.0 : std::floor(pos[k]);
      t_max[k] = (boundary - pos[k]) / dir[k];
    }
  }
  if (grid.Blocked(c)) return false;
  while (c != b) {
    int k = 0;
    if (t_max[1] < t_max[k]) k = 1;
    if (t_max[2] < t_max[k]) k = 2;
    if (t_max[k] > 1.0) break;
    // Segments through an edge or corner touch every cell meeting there: check them all
    // (ties of t_max), so a diagonal never slips between two blocked cells.
    for (int j = 0; j < 3; ++j) {
      if (j == k || std::abs(t_max[j] - t_max[k]) > 1e-12) continue;
      Cell side = c;
      side[j] += step[j];
      if (grid.Inside(side) && grid.Blocked(side)) return false;
    }
    c[k] += step[k];
    t_max[k] += t_delta[k];
    if (!grid.Inside(c) || grid.Blocked(c)) return false;
  }
  return true;
}

std::vector<Cell> ShortcutPath(const DStarLite& grid, const std::vector<Cell>& path) {
  if (path.size() <= 2) return path;
  std::vector<Cell> out{path.front()};
  size_t anchor = 0;
  while (anchor + 1 < path.size()) {
    // The farthest path cell still visible from the anchor (binary search would miss
    // visibility that comes back after an obstacle; a linear scan back is exact).
    size_t next = anchor + 1;
    for (size_t j = path.size() - 1; j > anchor + 1; --j) {
      if (LineOfSight(grid, path[anchor], path[j])) {
        next = j;
        break;
      }
    }
    out.push_back(path[next]);
    anchor = next;
  }
  return out;
}

}  // namespace mavcore::planning
