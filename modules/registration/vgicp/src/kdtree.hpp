// A small static kd-tree for exact k-nearest-neighbour queries on 3D points, used to estimate
// per-point covariances. Built once, queried concurrently (every query method is const).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

namespace tether::vgicp {

/// Exact k-NN over a fixed set of points. The tree keeps its own copy of the points in tree
/// order (so that leaves are contiguous in memory) and reports original indices.
template <typename Scalar>
class KdTree {
 public:
  using Point = Eigen::Matrix<Scalar, 3, 1>;

  /// `leaf_size`: maximum number of points in a leaf. `num_threads` > 1 builds the upper subtrees
  /// in parallel (OpenMP tasks); the tree is the same for any thread count.
  explicit KdTree(const std::vector<Point>& points, int leaf_size = 12, int num_threads = 1)
      : leaf_size_(std::max(1, leaf_size)) {
    const std::uint32_t n = static_cast<std::uint32_t>(points.size());
    if (n == 0) return;
    // The build permutes (point, index) pairs in place: each level's partitioning then reads
    // and writes contiguous memory instead of gathering points through an index array.
    std::vector<Entry> entries(n);
    for (std::uint32_t i = 0; i < n; ++i) entries[i] = {points[i], i};
    nodes_.resize(count_nodes(n));
#pragma omp parallel num_threads(num_threads) if (num_threads > 1 && n > kTaskMinPoints)
#pragma omp single
    build(entries.data(), 0, 0, n);
    points_.resize(n);
    order_.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      points_[i] = entries[i].point;
      order_[i] = entries[i].index;
    }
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
    const int found = knn_positions(query, k, indices, sq_dists);
    for (int j = 0; j < found; ++j) indices[j] = order_[indices[j]];
    return found;
  }

  /// As knn, but the neighbours are given as tree positions (see point_at): reading them from the
  /// tree's contiguous copy is cheaper than from the caller's points in their original order.
  int knn_positions(const Point& query, int k, std::uint32_t* positions, Scalar* sq_dists) const {
    if (points_.empty() || k <= 0) return 0;
    Search search{query, std::min<int>(k, static_cast<int>(points_.size())), positions, sq_dists};
    Scalar offsets[3] = {Scalar(0), Scalar(0), Scalar(0)};
    visit(0, Scalar(0), offsets, search);
    return search.found;
  }

 private:
  struct Node {
    int axis = -1;        ///< split axis, -1 for a leaf
    Scalar split = 0;     ///< split coordinate
    std::uint32_t begin;  ///< leaf: first point; inner: left child
    std::uint32_t end;    ///< leaf: one past the last point; inner: right child
  };

  /// One query's state: the best `k` so far, sorted, and the worst of them once there are k.
  struct Search {
    const Point& query;
    int k;
    std::uint32_t* positions;
    Scalar* sq_dists;
    int found = 0;
    Scalar worst = std::numeric_limits<Scalar>::max();
  };

  /// Visits the subtree `id`, whose cell is at least `min_sq_dist` from the query. The bound is
  /// incremental (Arya and Mount): `offsets` holds the query's distance to the cell along each
  /// axis, so crossing a split replaces one axis' term of the squared distance instead of taking
  /// the largest single term, which prunes far more of the tree.
  void visit(std::uint32_t id, Scalar min_sq_dist, Scalar* offsets, Search& search) const {
    const Node& node = nodes_[id];
    if (node.axis < 0) {
      for (std::uint32_t i = node.begin; i < node.end; ++i) {
        const Scalar d = (points_[i] - search.query).squaredNorm();
        if (search.found < search.k) {
          insert_sorted(search.positions, search.sq_dists, search.found, i, d);
          if (++search.found == search.k) search.worst = search.sq_dists[search.k - 1];
        } else if (d < search.worst) {
          insert_sorted(search.positions, search.sq_dists, search.k - 1, i, d);
          search.worst = search.sq_dists[search.k - 1];
        }
      }
      return;
    }
    const Scalar diff = search.query[node.axis] - node.split;
    const bool left_first = diff < 0;
    visit(left_first ? node.begin : node.end, min_sq_dist, offsets, search);
    const Scalar old_offset = offsets[node.axis];
    const Scalar far_sq_dist = min_sq_dist - old_offset * old_offset + diff * diff;
    if (far_sq_dist < search.worst) {
      offsets[node.axis] = diff;
      visit(left_first ? node.end : node.begin, far_sq_dist, offsets, search);
      offsets[node.axis] = old_offset;
    }
  }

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

  struct Entry {
    Point point;
    std::uint32_t index;
  };

  /// Subtrees with fewer points than this are built by the task that reaches them.
  static constexpr std::uint32_t kTaskMinPoints = 4096;

  /// Number of nodes of the tree over `n` points: fixed by n and the leaf size, so that node ids
  /// can be assigned before the build (the left subtree of node `id` starts at id + 1, the right
  /// one after it) and the subtrees built concurrently.
  std::uint32_t count_nodes(std::uint32_t n) const {
    if (n <= static_cast<std::uint32_t>(leaf_size_)) return 1;
    return 1 + count_nodes(n / 2) + count_nodes(n - n / 2);
  }

  /// Builds node `id` over entries [begin, end): median split along the axis of largest extent.
  void build(Entry* entries, std::uint32_t id, std::uint32_t begin, std::uint32_t end) {
    Node& node = nodes_[id];
    const std::uint32_t n = end - begin;
    if (n <= static_cast<std::uint32_t>(leaf_size_)) {
      node.axis = -1;
      node.begin = begin;
      node.end = end;
      return;
    }
    Point lo = entries[begin].point;
    Point hi = lo;
    for (std::uint32_t i = begin + 1; i < end; ++i) {
      lo = lo.cwiseMin(entries[i].point);
      hi = hi.cwiseMax(entries[i].point);
    }
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const std::uint32_t mid = begin + n / 2;
    std::nth_element(entries + begin, entries + mid, entries + end,
                     [axis](const Entry& a, const Entry& b) { return a.point[axis] < b.point[axis]; });
    const std::uint32_t left = id + 1;
    const std::uint32_t right = left + count_nodes(mid - begin);
    node.axis = axis;
    node.split = entries[mid].point[axis];
    node.begin = left;
    node.end = right;
    if (n > kTaskMinPoints) {
#pragma omp task default(shared) firstprivate(entries, left, begin, mid)
      build(entries, left, begin, mid);
      build(entries, right, mid, end);
#pragma omp taskwait
    } else {
      build(entries, left, begin, mid);
      build(entries, right, mid, end);
    }
  }

  int leaf_size_;
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> order_;  ///< tree position -> original index
  std::vector<Point> points_;         ///< points in tree order
};

}  // namespace tether::vgicp
