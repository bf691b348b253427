// Voxel coordinates and a flat open-addressing hash index from voxel to slot: one multiply and
// usually one probe per lookup, which is what keeps the per-point cost of evaluate() low.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <vector>

namespace tether {

/// Voxel coordinates are packed into 21 bits each; keys outside +-2^20 voxels are rejected.
constexpr std::int64_t kVoxelCoordLimit = (std::int64_t(1) << 20) - 1;
constexpr std::uint64_t kEmptyKey = ~std::uint64_t(0);

/// Packs voxel coordinates into one key; false when they are out of range.
inline bool pack_voxel(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t& key) {
  if (x < -kVoxelCoordLimit || x > kVoxelCoordLimit || y < -kVoxelCoordLimit || y > kVoxelCoordLimit || z < -kVoxelCoordLimit ||
      z > kVoxelCoordLimit) {
    return false;
  }
  const std::uint64_t mask = (std::uint64_t(1) << 21) - 1;
  key = (static_cast<std::uint64_t>(x + kVoxelCoordLimit) & mask) |
        ((static_cast<std::uint64_t>(y + kVoxelCoordLimit) & mask) << 21) |
        ((static_cast<std::uint64_t>(z + kVoxelCoordLimit) & mask) << 42);
  return true;
}

/// Key of the voxel (edge 1 / inv_resolution) containing `p`; false when out of range or non-finite.
template <typename Derived>
bool voxel_key(const Eigen::MatrixBase<Derived>& p, double inv_resolution, std::uint64_t& key) {
  const double x = std::floor(static_cast<double>(p[0]) * inv_resolution);
  const double y = std::floor(static_cast<double>(p[1]) * inv_resolution);
  const double z = std::floor(static_cast<double>(p[2]) * inv_resolution);
  const double limit = static_cast<double>(kVoxelCoordLimit);
  // Written so that NaN fails the test too.
  if (!(std::abs(x) <= limit && std::abs(y) <= limit && std::abs(z) <= limit)) return false;
  return pack_voxel(static_cast<std::int64_t>(x), static_cast<std::int64_t>(y), static_cast<std::int64_t>(z), key);
}

/// Key of the voxel offset by (dx, dy, dz) from `key` (which must be a valid key).
inline bool offset_voxel(std::uint64_t key, int dx, int dy, int dz, std::uint64_t& out) {
  const std::uint64_t mask = (std::uint64_t(1) << 21) - 1;
  const std::int64_t x = static_cast<std::int64_t>(key & mask) - kVoxelCoordLimit;
  const std::int64_t y = static_cast<std::int64_t>((key >> 21) & mask) - kVoxelCoordLimit;
  const std::int64_t z = static_cast<std::int64_t>((key >> 42) & mask) - kVoxelCoordLimit;
  return pack_voxel(x + dx, y + dy, z + dz, out);
}

/// Maps voxel keys to slots [0, n). Insert-only; rebuilt from scratch after removals.
class VoxelIndex {
 public:
  VoxelIndex() { reset(16); }

  std::size_t size() const { return size_; }

  /// Slot of `key`, or -1.
  std::int32_t find(std::uint64_t key) const {
    std::size_t i = hash(key) & mask_;
    while (true) {
      const std::uint64_t k = keys_[i];
      if (k == key) return slots_[i];
      if (k == kEmptyKey) return -1;
      i = (i + 1) & mask_;
    }
  }

  /// Slot of `key`; inserts it with slot `new_slot` if absent. `inserted` tells which happened.
  std::int32_t insert(std::uint64_t key, std::int32_t new_slot, bool& inserted) {
    if (2 * (size_ + 1) > keys_.size()) grow();
    std::size_t i = hash(key) & mask_;
    while (true) {
      const std::uint64_t k = keys_[i];
      if (k == key) {
        inserted = false;
        return slots_[i];
      }
      if (k == kEmptyKey) {
        keys_[i] = key;
        slots_[i] = new_slot;
        ++size_;
        inserted = true;
        return new_slot;
      }
      i = (i + 1) & mask_;
    }
  }

  /// Replaces the content with keys[i] -> i.
  void rebuild(const std::vector<std::uint64_t>& keys) {
    std::size_t capacity = 16;
    while (capacity < 2 * keys.size() + 2) capacity *= 2;
    reset(capacity);
    bool inserted = false;
    for (std::size_t i = 0; i < keys.size(); ++i) insert(keys[i], static_cast<std::int32_t>(i), inserted);
  }

 private:
  static std::size_t hash(std::uint64_t key) {
    // splitmix64 finalizer: spreads neighbouring voxels over the table.
    key ^= key >> 31;
    key *= 0x7fb5d329728ea185ull;
    key ^= key >> 27;
    key *= 0x81dadef4bc2dd44dull;
    key ^= key >> 33;
    return static_cast<std::size_t>(key);
  }

  void reset(std::size_t capacity) {
    keys_.assign(capacity, kEmptyKey);
    slots_.assign(capacity, -1);
    mask_ = capacity - 1;
    size_ = 0;
  }

  void grow() {
    std::vector<std::uint64_t> old_keys;
    std::vector<std::int32_t> old_slots;
    old_keys.swap(keys_);
    old_slots.swap(slots_);
    reset(old_keys.size() * 2);
    bool inserted = false;
    for (std::size_t i = 0; i < old_keys.size(); ++i) {
      if (old_keys[i] != kEmptyKey) insert(old_keys[i], old_slots[i], inserted);
    }
  }

  std::vector<std::uint64_t> keys_;
  std::vector<std::int32_t> slots_;
  std::size_t mask_ = 0;
  std::size_t size_ = 0;
};

}  // namespace tether
