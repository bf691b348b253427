// Branch-and-bound over a translation window (2D: x, y; 3D: x, y, z) and a set of yaw angles,
// after Hess et al. 2016 ("Real-time loop closure in 2D LIDAR SLAM", Sec. V): the score of a
// pose is the sum over scan points of a score grid; a node of the search tree stands for a
// 2^k-cell block of translations at one yaw, and its bound is the sum of a max-pyramid level,
// which is never below the score of any pose in the block. Roots are searched best bound first,
// children depth first in order of their bounds, so the best pose of the discretized space is
// found exactly while most of it is never scored.
//
// The pyramid is built like an octree's inner nodes (OctoMap keeps the max of its children): level
// k holds, for every aligned block b of 2^k cells, the max of the finest cells in
// [b 2^k, (b + 2) 2^k) along each axis, i.e. the block and its upper neighbour. Any window of 2^k
// cells that starts in block b lies inside that range, so one read per point bounds a node whose
// translations start on a 2^k boundary. That costs 1/(2^D - 1) of the finest grid in memory per
// level instead of a full-resolution grid per level (Hess), for a bound twice as wide; and the
// scan's points merge into one read per block, so a node at level k costs about 4^-k of a leaf in
// 2D. The lowest levels can be kept at full resolution instead (Pyramid::sliding_levels).
//
// Several distinct hypotheses: a leaf is kept when it beats the worst of the best
// `max_hypotheses` found so far that it does not suppress (non-maximum suppression in position
// and yaw); the pruning threshold is that worst score (or `min_score` while the set is not full),
// so the best hypothesis is exact and the others are the best distinct peaks above the threshold
// that the search met (greedy, like NMS after an exhaustive search up to ties).
//
// The threshold only rises as good leaves are found, so a search that starts from min_score
// explores, before it meets one, nodes that the final threshold prunes. The search therefore runs
// in passes under a floor that starts high and falls (see BranchAndBound::floor_), and each pass
// goes on from the nodes that the previous one set aside.
//
// With several threads, the threads claim chunks of a pass's nodes from a shared counter and
// share the kept set and its threshold, so a leaf found by one prunes the others' subtrees: the
// work stays that of one search. The best hypothesis is the same for any thread count (up to
// exact ties); which lower peaks are kept can depend on the order in which the threads met them.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace tether::bnb {

template <int D>
using Index = std::array<int, D>;

inline int floor_div(int a, int b) {  // b > 0
  const int q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

/// A dense D-dimensional grid of 8-bit values over a box of cells; axis 0 varies fastest.
template <int D>
struct Grid {
  Index<D> min{};   ///< index of the first cell on each axis
  Index<D> size{};  ///< cells per axis
  std::vector<std::uint8_t> values;

  std::size_t count() const {
    std::size_t n = 1;
    for (int a = 0; a < D; ++a) n *= static_cast<std::size_t>(size[a]);
    return n;
  }
  void allocate(const Index<D>& first, const Index<D>& cells) {
    min = first;
    size = cells;
    values.assign(count(), 0);
  }
  bool contains(const Index<D>& i) const {
    for (int a = 0; a < D; ++a) {
      if (i[a] < min[a] || i[a] >= min[a] + size[a]) return false;
    }
    return true;
  }
  /// Linear index of a cell inside the grid.
  std::size_t linear(const Index<D>& i) const {
    std::size_t l = 0;
    for (int a = D - 1; a >= 0; --a) l = l * static_cast<std::size_t>(size[a]) + static_cast<std::size_t>(i[a] - min[a]);
    return l;
  }
  std::ptrdiff_t stride(int axis) const {
    std::ptrdiff_t s = 1;
    for (int a = 0; a < axis; ++a) s *= size[a];
    return s;
  }
  std::uint8_t at(const Index<D>& i) const { return contains(i) ? values[linear(i)] : 0; }
  /// Raises cell `i` to at least `value` (ignored outside).
  void raise(const Index<D>& i, std::uint8_t value) {
    if (!contains(i)) return;
    std::uint8_t& v = values[linear(i)];
    v = std::max(v, value);
  }
};

/// levels[0] is the score grid; levels[k] (k >= 1) the bounds described at the top.
template <int D>
struct Pyramid {
  std::vector<Grid<D>> levels;
  /// Levels 1..sliding_levels are full-resolution (Hess et al.): level k holds the max over
  /// [i, i + 2^k) of every cell i, a bound exactly as wide as a node, but read once per scan point.
  /// The levels above are block levels (the octree-like bounds described at the top): twice as
  /// wide, but the scan's points merge into one read per 2^k block. Tight bounds where nodes are
  /// many and points do not merge, cheap ones where they do.
  int sliding_levels = 0;

  int depth() const { return static_cast<int>(levels.size()) - 1; }
  /// True when `level` is read at full resolution (the score grid, and the sliding levels).
  bool full_resolution(int level) const { return level <= sliding_levels; }

  /// The pyramid of `base` with `depth` bound levels, the first `sliding_levels` of them at full
  /// resolution.
  static Pyramid build(Grid<D> base, int depth, int sliding_levels = 0) {
    Pyramid p;
    p.sliding_levels = std::clamp(sliding_levels, 0, depth);
    p.levels.reserve(static_cast<std::size_t>(depth) + 1);
    Grid<D> aligned = base;  // A_k: max over the aligned 2^k block
    p.levels.push_back(std::move(base));
    for (int k = 1; k <= depth; ++k) {
      aligned = halve(aligned);
      p.levels.push_back(k <= p.sliding_levels ? slide(p.levels.back(), k) : block_bound(aligned));
    }
    return p;
  }

 private:
  /// Full-resolution level k from level k - 1: along each axis in turn, S[i] = max(prev[i],
  /// prev[i + 2^(k-1)]), extending the grid by 2^(k-1) cells on the low side.
  static Grid<D> slide(const Grid<D>& prev, int k) {
    const int half = 1 << (k - 1);
    Grid<D> current = prev;
    for (int axis = 0; axis < D; ++axis) {
      Grid<D> next;
      Index<D> first = current.min, cells = current.size;
      first[axis] -= half;
      cells[axis] += half;
      next.allocate(first, cells);
      for_each_cell(next, [&](const Index<D>& i, std::uint8_t) {
        Index<D> j = i;
        j[axis] += half;
        const std::uint8_t v = std::max(current.at(i), current.at(j));
        if (v != 0) next.values[next.linear(i)] = v;
      });
      current = std::move(next);
    }
    return current;
  }

  /// A_k from A_(k-1): the max over each aligned block of 2^D cells.
  static Grid<D> halve(const Grid<D>& aligned) {
    Grid<D> next;
    Index<D> first{}, cells{};
    for (int a = 0; a < D; ++a) {
      first[a] = floor_div(aligned.min[a], 2);
      cells[a] = floor_div(aligned.min[a] + aligned.size[a] - 1, 2) - first[a] + 1;
    }
    next.allocate(first, cells);
    for_each_cell(aligned, [&](const Index<D>& i, std::uint8_t v) {
      if (v == 0) return;
      Index<D> parent{};
      for (int a = 0; a < D; ++a) parent[a] = floor_div(i[a], 2);
      next.raise(parent, v);
    });
    return next;
  }

  /// B_k[b] = max over A_k[b + {0, 1}^D]; b from min - 1 so that windows reaching into the first
  /// block are covered.
  static Grid<D> block_bound(const Grid<D>& aligned) {
    Grid<D> bound;
    Index<D> bfirst{}, bcells{};
    for (int a = 0; a < D; ++a) {
      bfirst[a] = aligned.min[a] - 1;
      bcells[a] = aligned.size[a] + 1;
    }
    bound.allocate(bfirst, bcells);
    for_each_cell(aligned, [&](const Index<D>& i, std::uint8_t v) {
      if (v == 0) return;
      for (int corner = 0; corner < (1 << D); ++corner) {
        Index<D> b = i;
        for (int a = 0; a < D; ++a) b[a] -= (corner >> a) & 1;
        bound.raise(b, v);
      }
    });
    return bound;
  }

 public:
  template <typename F>
  static void for_each_cell(const Grid<D>& g, F&& f) {
    Index<D> i = g.min;
    for (std::size_t l = 0; l < g.values.size(); ++l) {
      f(i, g.values[l]);
      for (int a = 0; a < D; ++a) {
        if (++i[a] < g.min[a] + g.size[a]) break;
        i[a] = g.min[a];
      }
    }
  }
};

/// What to search.
template <int D>
struct SearchSpace {
  Index<D> lo{}, hi{};                                  ///< translation window [cells], inclusive
  bool has_circle = false;                              ///< also require |t_xy - center| <= radius
  double center_x = 0.0, center_y = 0.0, radius = 0.0;  ///< [cells]
  std::vector<double> yaws;                             ///< [rad]
  /// Per yaw: the finest-level cell of each scan point for translation 0 (same length per yaw).
  std::vector<std::vector<Index<D>>> points;
};

struct SearchSettings {
  double min_score = 0.0;          ///< leaves at or below this score are never kept (fraction of the maximum)
  double relative_score = 0.0;     ///< ...nor those at or below this fraction of the best score found
  std::size_t max_hypotheses = 1;  ///< distinct hypotheses to keep
  double nms_distance = 0.0;       ///< [cells] hypotheses closer than this in translation...
  double nms_yaw = 0.0;            ///< [rad] ...and in yaw suppress each other
};

template <int D>
struct Leaf {
  std::size_t yaw = 0;  ///< index into SearchSpace::yaws
  Index<D> t{};         ///< translation [cells]
  double score = 0.0;   ///< mean score grid value over the scan points, in [0, 1]
};

struct SearchStats {
  std::size_t roots = 0;   ///< root nodes bounded
  std::size_t nodes = 0;   ///< inner nodes bounded
  std::size_t leaves = 0;  ///< poses scored exactly
  std::size_t reads = 0;   ///< grid values read by all the bounds (the search's cost)
};

/// The search of one scan against one pyramid. Not thread-safe; one object per search.
template <int D>
class BranchAndBound {
 public:
  BranchAndBound(const Pyramid<D>& pyramid, const SearchSpace<D>& space, const SearchSettings& settings, int num_threads = 1)
      : pyramid_(pyramid),
        space_(space),
        settings_(settings),
        num_threads_(std::max(1, num_threads)),
        levels_(static_cast<std::size_t>(pyramid.depth()) + 1),
        cache_(space.yaws.size() * levels_),
        cache_once_(new std::once_flag[space.yaws.size() * levels_]) {
    num_points_ = space.points.empty() ? 0 : space.points.front().size();
    scale_ = num_points_ > 0 ? 1.0 / (255.0 * static_cast<double>(num_points_)) : 0.0;
  }

  /// Runs the search; returns the hypotheses best first.
  std::vector<Leaf<D>> run(SearchStats* stats = nullptr) {
    kept_.clear();
    floor_ = settings_.min_score;
    SearchStats total;
    if (stats != nullptr) *stats = total;
    if (num_points_ == 0 || space_.yaws.empty()) return {};
    for (int a = 0; a < D; ++a) {
      if (space_.lo[a] > space_.hi[a]) return {};
    }
    const int top = pyramid_.depth();
    const int step = 1 << top;
    Index<D> first{}, last{};
    for (int a = 0; a < D; ++a) {
      first[a] = floor_div(space_.lo[a], step) * step;
      last[a] = space_.hi[a];
    }
    // The roots: every block of the window at every yaw, bounded; yaws shared out among the
    // threads, each of which keeps its roots as the nodes for the first pass.
    std::vector<Worker> workers(static_cast<std::size_t>(num_threads_));
    std::atomic<std::size_t> next_yaw{0};
    in_parallel([&](int thread) {
      Worker& w = workers[static_cast<std::size_t>(thread)];
      for (std::size_t y = next_yaw++; y < space_.yaws.size(); y = next_yaw++) {
        Index<D> t = first;
        while (true) {
          if (in_window(t, top)) {
            const double b = bound(y, t, top, w.stats.reads);
            ++w.stats.roots;
            if (b > settings_.min_score) w.aside.push_back(Node{y, t, top, b});
          }
          int a = 0;
          for (; a < D; ++a) {
            t[a] += step;
            if (t[a] <= last[a]) break;
            t[a] = first[a];
          }
          if (a == D) break;
        }
      }
    });
    std::vector<Node> frontier = gather(workers, settings_.min_score);
    // Best bound first; ties by yaw and translation, so the order does not depend on the threads.
    std::sort(frontier.begin(), frontier.end(), [](const Node& l, const Node& r) {
      if (l.bound != r.bound) return l.bound > r.bound;
      if (l.yaw != r.yaw) return l.yaw < r.yaw;
      return l.t < r.t;
    });
    // Passes under a falling floor (see floor_). A pass explores every node whose bound is above
    // max(floor, threshold) and sets aside the nodes that only the floor pruned; it is complete
    // once the floor is at or below the threshold that the kept set implies. The next pass goes
    // on from the nodes set aside, with the floor at that threshold (then it is complete) or,
    // when nothing was kept, lower. No node is bounded twice.
    const double rel = settings_.relative_score;
    floor_ = rel > 0.0 && !frontier.empty() ? std::max(settings_.min_score, rel * frontier.front().bound) : settings_.min_score;
    while (true) {
      implied_.store(compute_threshold(), std::memory_order_relaxed);
      threshold_.store(std::max(floor_, implied_.load(std::memory_order_relaxed)), std::memory_order_relaxed);
      // Claimed in chunks: a frontier has millions of nodes, most of them pruned at a glance, and
      // one shared counter per node would bounce its cache line between the cores.
      const std::size_t chunk = std::clamp<std::size_t>(frontier.size() / (64 * workers.size()), 1, 256);
      std::atomic<std::size_t> next{0};
      in_parallel([&](int thread) {
        Worker& w = workers[static_cast<std::size_t>(thread)];
        for (std::size_t begin = next.fetch_add(chunk); begin < frontier.size(); begin = next.fetch_add(chunk)) {
          const std::size_t end = std::min(frontier.size(), begin + chunk);
          for (std::size_t i = begin; i < end; ++i) {
            if (frontier[i].bound <= threshold_.load(std::memory_order_relaxed)) {
              set_aside(&frontier[i], 1, w);
            } else {
              branch(frontier[i], w);
            }
          }
        }
      });
      const double implied = compute_threshold();
      if (floor_ <= implied || floor_ <= settings_.min_score) break;
      floor_ = kept_.empty() ? std::max(settings_.min_score, rel * floor_) : implied;
      // The next frontier in the order the workers met it (depth first within each root): the
      // order hardly matters under a floor, and sorting millions of nodes costs more than it saves.
      frontier = gather(workers, implied);
    }
    for (const Worker& w : workers) {
      total.roots += w.stats.roots;
      total.nodes += w.stats.nodes;
      total.leaves += w.stats.leaves;
      total.reads += w.stats.reads;
    }
    if (stats != nullptr) *stats = total;
    std::vector<Leaf<D>> out = kept_;
    std::sort(out.begin(), out.end(), [](const Leaf<D>& l, const Leaf<D>& r) { return l.score > r.score; });
    return out;
  }

  /// Exact score of one pose (mean score grid value over the points, in [0, 1]).
  double score(std::size_t yaw, const Index<D>& t) {
    std::size_t reads = 0;
    return bound(yaw, t, 0, reads);
  }

 private:
  struct Node {
    std::size_t yaw;
    Index<D> t;  ///< first translation of the block [cells], a multiple of 2^level
    int level;
    double bound;
  };

  /// One thread's counters and the nodes it keeps for the next pass (its roots, then the nodes
  /// that only the floor pruned); aligned so that no two threads write the same cache line.
  struct alignas(64) Worker {
    SearchStats stats;
    std::vector<Node> aside;
  };

  /// The workers' kept nodes whose bound is above `threshold`, in the workers' order; empties them.
  static std::vector<Node> gather(std::vector<Worker>& workers, double threshold) {
    std::vector<Node> nodes;
    for (Worker& w : workers) {
      for (const Node& node : w.aside) {
        if (node.bound > threshold) nodes.push_back(node);
      }
      w.aside.clear();
    }
    return nodes;
  }

  /// Keeps the nodes of `nodes[0, n)` that only the floor pruned (bound above the threshold the
  /// kept set implies) for the next pass.
  void set_aside(const Node* nodes, int n, Worker& w) const {
    const double implied = implied_.load(std::memory_order_relaxed);
    for (int i = 0; i < n; ++i) {
      if (nodes[i].bound > implied) w.aside.push_back(nodes[i]);
    }
  }

  /// The points of one yaw at one level: the distinct blocks they fall in, with their counts and
  /// linear offsets into the level's grid (for translation 0).
  struct LevelPoints {
    std::vector<Index<D>> blocks;
    std::vector<std::ptrdiff_t> offsets;
    std::vector<std::uint32_t> counts;
    Index<D> lo{}, hi{};  ///< bounding box of the blocks
  };

  /// The points of `yaw` at `level`, made by the first thread that needs them.
  const LevelPoints& level_points(std::size_t yaw, int level) {
    const std::size_t slot = yaw * levels_ + static_cast<std::size_t>(level);
    std::call_once(cache_once_[slot], [&] { make_level_points(yaw, level, cache_[slot]); });
    return cache_[slot];
  }

  void make_level_points(std::size_t yaw, int level, LevelPoints& lp) const {
    const Grid<D>& g = pyramid_.levels[static_cast<std::size_t>(level)];
    const int size = pyramid_.full_resolution(level) ? 1 : 1 << level;
    std::vector<Index<D>> all;
    all.reserve(num_points_);
    for (const Index<D>& p : space_.points[yaw]) {
      Index<D> b{};
      for (int a = 0; a < D; ++a) b[a] = floor_div(p[a], size);
      all.push_back(b);
    }
    // Last axis first: the order of the grid's memory (axis 0 varies fastest), so that a bound
    // reads the level front to back.
    std::sort(all.begin(), all.end(), [](const Index<D>& l, const Index<D>& r) {
      return std::lexicographical_compare(l.rbegin(), l.rend(), r.rbegin(), r.rend());
    });
    for (int a = 0; a < D; ++a) {
      lp.lo[a] = std::numeric_limits<int>::max();
      lp.hi[a] = std::numeric_limits<int>::min();
    }
    for (std::size_t i = 0; i < all.size();) {
      std::size_t j = i;
      while (j < all.size() && all[j] == all[i]) ++j;
      std::ptrdiff_t offset = 0;
      for (int a = 0; a < D; ++a) {
        lp.lo[a] = std::min(lp.lo[a], all[i][a]);
        lp.hi[a] = std::max(lp.hi[a], all[i][a]);
        offset += static_cast<std::ptrdiff_t>(all[i][a]) * g.stride(a);
      }
      lp.blocks.push_back(all[i]);
      lp.offsets.push_back(offset);
      lp.counts.push_back(static_cast<std::uint32_t>(j - i));
      i = j;
    }
  }

  /// Sum of level `level` over the points of `yaw` shifted by `t` (a multiple of 2^level), scaled
  /// to [0, 1]; adds the grid values it read to `reads`.
  double bound(std::size_t yaw, const Index<D>& t, int level, std::size_t& reads) {
    const LevelPoints& lp = level_points(yaw, level);
    reads += lp.offsets.size();
    const Grid<D>& g = pyramid_.levels[static_cast<std::size_t>(level)];
    Index<D> shift{};
    bool inside = true;
    for (int a = 0; a < D; ++a) {
      shift[a] = pyramid_.full_resolution(level) ? t[a] : floor_div(t[a], 1 << level);  // exact: t is a multiple of 2^level
      if (lp.lo[a] + shift[a] < g.min[a] || lp.hi[a] + shift[a] >= g.min[a] + g.size[a]) inside = false;
    }
    std::uint64_t sum = 0;
    const std::size_t n = lp.offsets.size();
    if (inside) {
      std::ptrdiff_t base = 0;
      for (int a = 0; a < D; ++a) base += static_cast<std::ptrdiff_t>(shift[a] - g.min[a]) * g.stride(a);
      const std::uint8_t* v = g.values.data();
      for (std::size_t i = 0; i < n; ++i) sum += static_cast<std::uint64_t>(v[base + lp.offsets[i]]) * lp.counts[i];
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        Index<D> b = lp.blocks[i];
        for (int a = 0; a < D; ++a) b[a] += shift[a];
        sum += static_cast<std::uint64_t>(g.at(b)) * lp.counts[i];
      }
    }
    return static_cast<double>(sum) * scale_;
  }

  bool in_window(const Index<D>& t, int level) const {
    const int size = 1 << level;
    for (int a = 0; a < D; ++a) {
      if (t[a] + size - 1 < space_.lo[a] || t[a] > space_.hi[a]) return false;
    }
    if (!space_.has_circle) return true;
    // Distance from the circle's centre to the block's xy box.
    const double dx = std::max({static_cast<double>(t[0]) - space_.center_x, 0.0, space_.center_x - (t[0] + size - 1)});
    const double dy = std::max({static_cast<double>(t[1]) - space_.center_y, 0.0, space_.center_y - (t[1] + size - 1)});
    return dx * dx + dy * dy <= space_.radius * space_.radius;
  }

  /// Runs `work(thread)` on num_threads_ threads (this one included) and waits for them.
  template <typename Work>
  void in_parallel(Work&& work) {
    std::vector<std::thread> helpers;
    for (int thread = 1; thread < num_threads_; ++thread) helpers.emplace_back([&work, thread] { work(thread); });
    work(0);
    for (std::thread& h : helpers) h.join();
  }

  /// The score a leaf must beat to be kept, from the kept set (the floor aside); called with
  /// mutex_ held or while no search runs.
  double compute_threshold() const {
    double best = 0.0, worst = std::numeric_limits<double>::max();
    for (const Leaf<D>& l : kept_) {
      best = std::max(best, l.score);
      worst = std::min(worst, l.score);
    }
    double t = std::max(settings_.min_score, settings_.relative_score * best);
    if (kept_.size() >= settings_.max_hypotheses) t = std::max(t, worst);
    return t;
  }

  void branch(const Node& node, Worker& w) {
    SearchStats& stats = w.stats;
    if (node.level == 0) {
      ++stats.leaves;
      offer(Leaf<D>{node.yaw, node.t, node.bound});
      return;
    }
    const int level = node.level - 1;
    const int half = 1 << level;
    std::array<Node, (1 << D)> children;
    int n = 0;
    for (int corner = 0; corner < (1 << D); ++corner) {
      Index<D> t = node.t;
      for (int a = 0; a < D; ++a) t[a] += ((corner >> a) & 1) * half;
      if (!in_window(t, level)) continue;
      const double b = bound(node.yaw, t, level, stats.reads);
      if (level > 0) ++stats.nodes;
      children[static_cast<std::size_t>(n++)] = Node{node.yaw, t, level, b};
    }
    // Insertion sort, best bound first (at most 2^D children; std::sort here trips GCC 12's -Warray-bounds).
    for (int i = 1; i < n; ++i) {
      const Node key = children[static_cast<std::size_t>(i)];
      int j = i - 1;
      while (j >= 0 && children[static_cast<std::size_t>(j)].bound < key.bound) {
        children[static_cast<std::size_t>(j + 1)] = children[static_cast<std::size_t>(j)];
        --j;
      }
      children[static_cast<std::size_t>(j + 1)] = key;
    }
    for (int i = 0; i < n; ++i) {
      if (children[static_cast<std::size_t>(i)].bound <= threshold_.load(std::memory_order_relaxed)) {
        set_aside(&children[static_cast<std::size_t>(i)], n - i, w);
        break;
      }
      branch(children[static_cast<std::size_t>(i)], w);
    }
  }

  bool suppresses(const Leaf<D>& a, const Leaf<D>& b) const {
    double d2 = 0.0;
    for (int k = 0; k < D; ++k) {
      const double d = static_cast<double>(a.t[k] - b.t[k]);
      d2 += d * d;
    }
    if (d2 > settings_.nms_distance * settings_.nms_distance) return false;
    double dyaw = std::remainder(space_.yaws[a.yaw] - space_.yaws[b.yaw], 2.0 * M_PI);
    return std::abs(dyaw) <= settings_.nms_yaw;
  }

  void offer(const Leaf<D>& leaf) {
    if (leaf.score <= threshold_.load(std::memory_order_relaxed)) return;
    const std::lock_guard<std::mutex> lock(mutex_);
    if (leaf.score <= std::max(floor_, compute_threshold())) return;
    if (settings_.nms_distance > 0.0 || settings_.nms_yaw > 0.0) {
      for (const Leaf<D>& k : kept_) {
        if (suppresses(k, leaf) && k.score >= leaf.score) return;
      }
      kept_.erase(std::remove_if(kept_.begin(), kept_.end(), [&](const Leaf<D>& k) { return suppresses(k, leaf); }), kept_.end());
    }
    kept_.push_back(leaf);
    if (kept_.size() > settings_.max_hypotheses) {
      auto worst =
          std::min_element(kept_.begin(), kept_.end(), [](const Leaf<D>& l, const Leaf<D>& r) { return l.score < r.score; });
      kept_.erase(worst);
    }
    // A new best raises the relative threshold: drop what fell below it.
    const double t = settings_.relative_score * leaf.score;
    kept_.erase(std::remove_if(kept_.begin(), kept_.end(), [&](const Leaf<D>& k) { return k.score <= t; }), kept_.end());
    const double implied = compute_threshold();
    implied_.store(implied, std::memory_order_relaxed);
    threshold_.store(std::max(floor_, implied), std::memory_order_relaxed);
  }

  const Pyramid<D>& pyramid_;
  const SearchSpace<D>& space_;
  SearchSettings settings_;
  int num_threads_;
  std::size_t levels_;
  std::size_t num_points_ = 0;
  double scale_ = 0.0;
  std::vector<LevelPoints> cache_;                ///< by yaw * levels_ + level
  std::unique_ptr<std::once_flag[]> cache_once_;  ///< one per cache_ entry
  std::mutex mutex_;                              ///< guards kept_
  std::vector<Leaf<D>> kept_;
  /// A pass's guess of the final threshold: nodes and leaves at or below it wait for the next
  /// pass. The threshold rises only as good leaves are found, and a search from min_score
  /// explores, before it meets one, many nodes that the final threshold prunes (10x the work on
  /// outdoor_02); starting high and lowering the guess avoids that.
  double floor_ = 0.0;
  std::atomic<double> implied_{0.0};    ///< compute_threshold() as of the last change of kept_
  std::atomic<double> threshold_{0.0};  ///< max(floor_, implied_)
};

}  // namespace tether::bnb
