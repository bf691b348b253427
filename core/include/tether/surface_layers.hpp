// Parallel surfaces inside one voxel: both faces of a thin wall, a floor slab's top and
// underside, a kerb and the road. A voxel that averages them describes neither, and a scan that
// sees one face is drawn toward the middle of the wall. Registration backends use this to keep
// such surfaces apart as separate Gaussians of the same voxel.
#pragma once

#include <tether/voxel_hash.hpp>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace tether {

struct SurfaceLayerSettings {
  /// [m] two parallel surfaces further apart than this along their normal are separate layers.
  double min_gap = 0.05;
  /// [rad] samples whose normals (sign ignored) differ by less than this lie on parallel surfaces.
  double max_normal_angle = 0.5236;
  /// a layer with fewer samples is merged into its neighbour of the same orientation.
  std::size_t min_samples = 5;
};

/// Labels the samples of one voxel by the surface they lie on.
///
/// Samples are grouped by normal orientation (sign ignored; a zero normal means unknown), each
/// group's offsets along its mean normal are sorted, and a gap larger than `min_gap` starts a new
/// layer. When no group holds two layers there is nothing to keep apart: the result is 1 and every
/// label 0, so voxels without parallel surfaces keep their single Gaussian. Otherwise every
/// (orientation, layer) is a label in [0, result), and samples without a normal take the label of
/// the nearest labelled sample.
std::size_t label_surface_layers(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                                 const SurfaceLayerSettings& settings, std::vector<std::uint32_t>& labels);

/// Whether samples this spread across their thinnest direction could hold two layers at all
/// (a cheap test before label_surface_layers): `scatter` is the samples' covariance [m^2].
bool may_hold_layers(const Eigen::Matrix3d& scatter, const SurfaceLayerSettings& settings);

/// The points of each voxel of an index, by counting sort: slot v's are
/// members[start[v]] ... members[start[v + 1] - 1]; points in no indexed voxel are left out.
struct VoxelMembers {
  std::vector<std::uint32_t> start;    ///< per slot + 1
  std::vector<std::uint32_t> members;  ///< point indices
};
VoxelMembers voxel_members(const std::vector<Eigen::Vector3d>& points, const VoxelIndex& index, std::size_t num_slots,
                           double inv_resolution);

}  // namespace tether
