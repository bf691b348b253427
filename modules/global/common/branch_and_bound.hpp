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
// level instead of a full-resolution grid per level (Hess), for a bound twice as wide.
//
// Several distinct hypotheses: a leaf is kept when it beats the worst of the best
// `max_hypotheses` found so far that it does not suppress (non-maximum suppression in position
// and yaw); the pruning threshold is that worst score (or `min_score` while the set is not full),
// so the best hypothesis is exact and the others are the best distinct peaks above the threshold
// that the search met (greedy, like NMS after an exhaustive search up to ties).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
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
  /// Full-resolution levels (Hess et al.): level k holds the max over [i, i + 2^k) of every cell
  /// i, a bound exactly as wide as a node; used where memory allows (2D).
  bool sliding = false;

  int depth() const { return static_cast<int>(levels.size()) - 1; }

  /// The full-resolution (sliding window) pyramid of `base`.
  static Pyramid build_sliding(Grid<D> base, int depth) {
    Pyramid p;
    p.sliding = true;
    p.levels.reserve(static_cast<std::size_t>(depth) + 1);
    p.levels.push_back(std::move(base));
    for (int k = 1; k <= depth; ++k) {
      const Grid<D>& prev = p.levels.back();
      const int half = 1 << (k - 1);
      // Along each axis in turn: S[i] = max(prev[i], prev[i + half]), extending the grid by half
      // cells on the low side.
      Grid<D> current = prev;
      for (int axis = 0; axis < D; ++axis) {
        Grid<D> next;
        Index<D> first = current.min, cells = current.size;
        first[axis] -= half;
        cells[axis] += half;
        next.allocate(first, cells);
        Pyramid::for_each_cell(next, [&](const Index<D>& i, std::uint8_t) {
          Index<D> j = i;
          j[axis] += half;
          const std::uint8_t v = std::max(current.at(i), current.at(j));
          if (v != 0) next.values[next.linear(i)] = v;
        });
        current = std::move(next);
      }
      p.levels.push_back(std::move(current));
    }
    return p;
  }

  /// Builds `depth` bound levels over `base`.
  static Pyramid build(Grid<D> base, int depth) {
    Pyramid p;
    p.levels.reserve(static_cast<std::size_t>(depth) + 1);
    Grid<D> aligned = base;  // A_k: max over the aligned 2^k block
    p.levels.push_back(std::move(base));
    for (int k = 1; k <= depth; ++k) {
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
      aligned = std::move(next);
      // B_k[b] = max over A_k[b + {0, 1}^D]; b from min - 1 so that windows reaching into the
      // first block are covered.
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
      p.levels.push_back(std::move(bound));
    }
    return p;
  }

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
  Index<D> lo{}, hi{};               ///< translation window [cells], inclusive
  bool has_circle = false;           ///< also require |t_xy - center| <= radius
  double center_x = 0.0, center_y = 0.0, radius = 0.0;  ///< [cells]
  std::vector<double> yaws;          ///< [rad]
  /// Per yaw: the finest-level cell of each scan point for translation 0 (same length per yaw).
  std::vector<std::vector<Index<D>>> points;
};

struct SearchSettings {
  double min_score = 0.0;           ///< leaves at or below this score are never kept (fraction of the maximum)
  double relative_score = 0.0;      ///< ...nor those at or below this fraction of the best score found
  std::size_t max_hypotheses = 1;   ///< distinct hypotheses to keep
  double nms_distance = 0.0;        ///< [cells] hypotheses closer than this in translation...
  double nms_yaw = 0.0;             ///< [rad] ...and in yaw suppress each other
};

template <int D>
struct Leaf {
  std::size_t yaw = 0;   ///< index into SearchSpace::yaws
  Index<D> t{};          ///< translation [cells]
  double score = 0.0;    ///< mean score grid value over the scan points, in [0, 1]
};

struct SearchStats {
  std::size_t roots = 0;          ///< root nodes bounded
  std::size_t nodes = 0;          ///< inner nodes bounded
  std::size_t leaves = 0;         ///< poses scored exactly
};

/// The search of one scan against one pyramid. Not thread-safe; one object per search.
template <int D>
class BranchAndBound {
 public:
  BranchAndBound(const Pyramid<D>& pyramid, const SearchSpace<D>& space, const SearchSettings& settings)
      : pyramid_(pyramid), space_(space), settings_(settings), cache_(space.yaws.size()) {
    num_points_ = space.points.empty() ? 0 : space.points.front().size();
    scale_ = num_points_ > 0 ? 1.0 / (255.0 * static_cast<double>(num_points_)) : 0.0;
  }

  /// Runs the search; returns the hypotheses best first.
  std::vector<Leaf<D>> run(SearchStats* stats = nullptr) {
    kept_.clear();
    stats_ = SearchStats{};
    if (num_points_ == 0 || space_.yaws.empty()) return {};
    for (int a = 0; a < D; ++a) {
      if (space_.lo[a] > space_.hi[a]) return {};
    }
    const int top = pyramid_.depth();
    const int step = 1 << top;
    std::vector<Node> roots;
    Index<D> first{}, last{};
    for (int a = 0; a < D; ++a) {
      first[a] = floor_div(space_.lo[a], step) * step;
      last[a] = space_.hi[a];
    }
    for (std::size_t y = 0; y < space_.yaws.size(); ++y) {
      Index<D> t = first;
      while (true) {
        if (in_window(t, top)) {
          const double b = bound(y, t, top);
          ++stats_.roots;
          if (b > settings_.min_score) roots.push_back(Node{y, t, top, b});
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
    std::sort(roots.begin(), roots.end(), [](const Node& l, const Node& r) { return l.bound > r.bound; });
    for (const Node& root : roots) {
      if (root.bound <= threshold()) break;
      branch(root);
    }
    if (stats != nullptr) *stats = stats_;
    std::vector<Leaf<D>> out = kept_;
    std::sort(out.begin(), out.end(), [](const Leaf<D>& l, const Leaf<D>& r) { return l.score > r.score; });
    return out;
  }

  /// Exact score of one pose (mean score grid value over the points, in [0, 1]).
  double score(std::size_t yaw, const Index<D>& t) { return bound(yaw, t, 0); }

 private:
  struct Node {
    std::size_t yaw;
    Index<D> t;   ///< first translation of the block [cells], a multiple of 2^level
    int level;
    double bound;
  };

  /// The points of one yaw at one level: the distinct blocks they fall in, with their counts and
  /// linear offsets into the level's grid (for translation 0).
  struct LevelPoints {
    bool ready = false;
    std::vector<Index<D>> blocks;
    std::vector<std::ptrdiff_t> offsets;
    std::vector<std::uint32_t> counts;
    Index<D> lo{}, hi{};  ///< bounding box of the blocks
  };

  const LevelPoints& level_points(std::size_t yaw, int level) {
    std::vector<LevelPoints>& per_level = cache_[yaw];
    if (per_level.empty()) per_level.resize(static_cast<std::size_t>(pyramid_.depth()) + 1);
    LevelPoints& lp = per_level[static_cast<std::size_t>(level)];
    if (lp.ready) return lp;
    const Grid<D>& g = pyramid_.levels[static_cast<std::size_t>(level)];
    const int size = pyramid_.sliding ? 1 : 1 << level;
    std::vector<Index<D>> all;
    all.reserve(num_points_);
    for (const Index<D>& p : space_.points[yaw]) {
      Index<D> b{};
      for (int a = 0; a < D; ++a) b[a] = floor_div(p[a], size);
      all.push_back(b);
    }
    std::sort(all.begin(), all.end());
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
    lp.ready = true;
    return lp;
  }

  /// Sum of level `level` over the points of `yaw` shifted by `t` (a multiple of 2^level), scaled to [0, 1].
  double bound(std::size_t yaw, const Index<D>& t, int level) {
    const LevelPoints& lp = level_points(yaw, level);
    const Grid<D>& g = pyramid_.levels[static_cast<std::size_t>(level)];
    Index<D> shift{};
    bool inside = true;
    for (int a = 0; a < D; ++a) {
      shift[a] = pyramid_.sliding ? t[a] : floor_div(t[a], 1 << level);  // exact: t is a multiple of 2^level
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

  double threshold() const {
    double best = 0.0, worst = std::numeric_limits<double>::max();
    for (const Leaf<D>& l : kept_) {
      best = std::max(best, l.score);
      worst = std::min(worst, l.score);
    }
    double t = std::max(settings_.min_score, settings_.relative_score * best);
    if (kept_.size() >= settings_.max_hypotheses) t = std::max(t, worst);
    return t;
  }

  void branch(const Node& node) {
    if (node.level == 0) {
      ++stats_.leaves;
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
      const double b = bound(node.yaw, t, level);
      if (level > 0) ++stats_.nodes;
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
      if (children[static_cast<std::size_t>(i)].bound <= threshold()) break;
      branch(children[static_cast<std::size_t>(i)]);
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
    if (leaf.score <= threshold()) return;
    if (settings_.nms_distance > 0.0 || settings_.nms_yaw > 0.0) {
      for (const Leaf<D>& k : kept_) {
        if (suppresses(k, leaf) && k.score >= leaf.score) return;
      }
      kept_.erase(std::remove_if(kept_.begin(), kept_.end(), [&](const Leaf<D>& k) { return suppresses(k, leaf); }),
                  kept_.end());
    }
    kept_.push_back(leaf);
    if (kept_.size() > settings_.max_hypotheses) {
      auto worst = std::min_element(kept_.begin(), kept_.end(),
                                    [](const Leaf<D>& l, const Leaf<D>& r) { return l.score < r.score; });
      kept_.erase(worst);
    }
    // A new best raises the relative threshold: drop what fell below it.
    const double t = settings_.relative_score * leaf.score;
    kept_.erase(std::remove_if(kept_.begin(), kept_.end(), [&](const Leaf<D>& k) { return k.score <= t; }), kept_.end());
  }

  const Pyramid<D>& pyramid_;
  const SearchSpace<D>& space_;
  SearchSettings settings_;
  std::size_t num_points_ = 0;
  double scale_ = 0.0;
  std::vector<std::vector<LevelPoints>> cache_;
  std::vector<Leaf<D>> kept_;
  SearchStats stats_;
};

}  // namespace tether::bnb
