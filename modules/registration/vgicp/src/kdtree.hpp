// A small static kd-tree for exact k-nearest-neighbour queries on 3D points, used to estimate
// per-point covariances. Built once, queried concurrently (every query method is const).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

namespace tether::vgicp {

/// Exact k-NN over a fixed set of points. The tree keeps its own copy of the points in tree
/// order (so that leaves are contiguous in memory) and reports original indices.
template <typename Scalar>
class KdTree {
 public:
  using Point = Eigen::Matrix<Scalar, 3, 1>;

  /// `leaf_size`: maximum number of points in a leaf.
  explicit KdTree(const std::vector<Point>& points, int leaf_size = 12) : leaf_size_(std::max(1, leaf_size)) {
    const std::uint32_t n = static_cast<std::uint32_t>(points.size());
    order_.resize(n);
    std::iota(order_.begin(), order_.end(), 0u);
    if (n == 0) return;
    nodes_.reserve(2 * (n / leaf_size_ + 1));
    build(points, 0, n);
    points_.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) points_[i] = points[order_[i]];
  }

  std::size_t size() const { return points_.size(); }

  /// The points in tree order, and the original index of each: a loop over tree positions
  /// visits neighbouring points one after another, so consecutive queries touch the same leaves
  /// (about twice as fast as querying in input order on a scan).
  const Point& point_at(std::size_t position) const { return points_[position]; }
  std::uint32_t original_index(std::size_t position) const { return order_[position]; }

  /// The k nearest neighbours of `query` (k <= 64), nearest first. Returns how many were found
  /// (min(k, size())); `indices` and `sq_dists` must hold k entries.
  int knn(const Point& query, int k, std::uint32_t* indices, Scalar* sq_dists) const {
    if (points_.empty() || k <= 0) return 0;
    int found = 0;
    Scalar worst = std::numeric_limits<Scalar>::max();
    // Explicit stack: (node, squared distance of the query to the node's half-space).
    struct Entry {
      std::uint32_t node;
      Scalar bound;
    };
    Entry stack[128];
    int top = 0;
    stack[top++] = {0, Scalar(0)};
    while (top > 0) {
      const Entry entry = stack[--top];
      if (entry.bound >= worst && found == k) continue;
      const Node& node = nodes_[entry.node];
      if (node.axis < 0) {
        for (std::uint32_t i = node.begin; i < node.end; ++i) {
          const Scalar d = (points_[i] - query).squaredNorm();
          if (found < k) {
            insert_sorted(indices, sq_dists, found, order_[i], d);
            ++found;
            if (found == k) worst = sq_dists[k - 1];
          } else if (d < worst) {
            insert_sorted(indices, sq_dists, k - 1, order_[i], d);
            worst = sq_dists[k - 1];
          }
        }
        continue;
      }
      const Scalar diff = query[node.axis] - node.split;
      const std::uint32_t near_child = diff < 0 ? node.begin : node.end;
      const std::uint32_t far_child = diff < 0 ? node.end : node.begin;
      // The far child goes first on the stack so that the near one is visited first.
      const Scalar far_bound = std::max(entry.bound, diff * diff);
      if (top + 2 <= 128) {
        stack[top++] = {far_child, far_bound};
        stack[top++] = {near_child, entry.bound};
      }
    }
    return found;
  }

 private:
  struct Node {
    int axis = -1;        ///< split axis, -1 for a leaf
    Scalar split = 0;     ///< split coordinate
    std::uint32_t begin;  ///< leaf: first point; inner: left child
    std::uint32_t end;    ///< leaf: one past the last point; inner: right child
  };

  static void insert_sorted(std::uint32_t* indices, Scalar* sq_dists, int count, std::uint32_t index, Scalar d) {
    int j = count;
    while (j > 0 && sq_dists[j - 1] > d) {
      sq_dists[j] = sq_dists[j - 1];
      indices[j] = indices[j - 1];
      --j;
    }
    sq_dists[j] = d;
    indices[j] = index;
  }

  std::uint32_t build(const std::vector<Point>& points, std::uint32_t begin, std::uint32_t end) {
    const std::uint32_t id = static_cast<std::uint32_t>(nodes_.size());
    nodes_.emplace_back();
    if (end - begin <= static_cast<std::uint32_t>(leaf_size_)) {
      nodes_[id].axis = -1;
      nodes_[id].begin = begin;
      nodes_[id].end = end;
      return id;
    }
    Point lo = points[order_[begin]];
    Point hi = lo;
    for (std::uint32_t i = begin + 1; i < end; ++i) {
      lo = lo.cwiseMin(points[order_[i]]);
      hi = hi.cwiseMax(points[order_[i]]);
    }
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                     [&](std::uint32_t a, std::uint32_t b) { return points[a][axis] < points[b][axis]; });
    const Scalar split = points[order_[mid]][axis];
    const std::uint32_t left = build(points, begin, mid);
    const std::uint32_t right = build(points, mid, end);
    Node& node = nodes_[id];
    node.axis = axis;
    node.split = split;
    node.begin = left;
    node.end = right;
    return id;
  }

  int leaf_size_;
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> order_;  ///< tree position -> original index
  std::vector<Point> points_;         ///< points in tree order
};

}  // namespace tether::vgicp
