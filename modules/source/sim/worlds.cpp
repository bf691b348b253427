// The built-in worlds: a procedural-by-hand indoor floor and a procedural outdoor campus.
#include "rng.hpp"
#include "world.hpp"

#include <algorithm>
#include <cmath>

namespace tether::sim {

namespace {

class Builder {
 public:
  std::vector<Primitive> prims;
  std::uint32_t next_object = 1;

  std::uint32_t new_object() { return next_object++; }

  void box(double cx, double cy, double z0, double z1, double sx, double sy, double yaw, float refl, std::uint32_t object,
           bool structural) {
    Primitive p;
    p.type = Primitive::Type::kBox;
    p.center = Vector3(cx, cy, 0.5 * (z0 + z1));
    p.half = Vector3(0.5 * sx, 0.5 * sy, 0.5 * (z1 - z0));
    p.yaw = yaw;
    p.reflectivity = refl;
    p.object = object;
    p.structural = structural;
    prims.push_back(p);
  }

  void cylinder(double cx, double cy, double z0, double z1, double r, float refl, std::uint32_t object) {
    Primitive p;
    p.type = Primitive::Type::kCylinder;
    p.center = Vector3(cx, cy, 0.5 * (z0 + z1));
    p.half = Vector3(r, r, 0.5 * (z1 - z0));
    p.reflectivity = refl;
    p.object = object;
    prims.push_back(p);
  }

  void ellipsoid(const Vector3& c, const Vector3& radii, float refl, std::uint32_t object) {
    Primitive p;
    p.type = Primitive::Type::kEllipsoid;
    p.center = c;
    p.half = radii;
    p.reflectivity = refl;
    p.object = object;
    prims.push_back(p);
  }

  /// An axis-aligned wall from (x0, y0) to (x1, y1) (horizontal or vertical), with door openings
  /// given as [from, to] along the wall; a lintel closes each opening above `door_top`.
  void wall(double x0, double y0, double x1, double y1, double thickness, double height,
            std::vector<std::pair<double, double>> doors = {}, double door_top = 2.1, float refl = 0.6f) {
    const bool along_x = std::abs(y1 - y0) < 1e-9;
    const double a0 = along_x ? std::min(x0, x1) : std::min(y0, y1);
    const double a1 = along_x ? std::max(x0, x1) : std::max(y0, y1);
    const double other = along_x ? y0 : x0;
    std::sort(doors.begin(), doors.end());
    auto piece = [&](double s0, double s1, double z0, double z1) {
      if (s1 - s0 < 1e-6) return;
      const double mid = 0.5 * (s0 + s1);
      if (along_x)
        box(mid, other, z0, z1, s1 - s0, thickness, 0.0, refl, 0, true);
      else
        box(other, mid, z0, z1, thickness, s1 - s0, 0.0, refl, 0, true);
    };
    double s = a0;
    for (const auto& [d0, d1] : doors) {
      piece(s, d0, 0.0, height);
      piece(d0, d1, door_top, height);
      s = d1;
    }
    piece(s, a1, 0.0, height);
  }
};

}  // namespace

std::unique_ptr<AnalyticWorld> make_indoor_world() {
  Builder b;
  const double H = 3.0, T = 0.2;
  // Outer shell.
  b.wall(0, 0, 40, 0, T, H);
  b.wall(0, 25, 40, 25, T, H);
  b.wall(0, 0, 0, 25, T, H);
  b.wall(40, 0, 40, 25, T, H);
  // South block (y 0..10): the hall (x 0..22) and two rooms; its north wall has doors to the
  // west and east lobbies only, so that the corridor above it stays featureless.
  b.wall(0, 10, 40, 10, T, H, {{2.0, 3.6}, {37.0, 38.6}});
  b.wall(22, 0, 22, 10, T, H, {{4.0, 5.2}});
  b.wall(31, 0, 31, 10, T, H, {{6.0, 7.2}});
  // The 30 m corridor (x 5..35, y 10..12): plain walls on both sides.
  b.wall(5, 12, 35, 12, T, H);
  // North block: west lobby (x 0..5), rooms N1..N3 (x 5..35), east lobby (x 35..40).
  b.wall(5, 12, 5, 25, T, H, {{17.0, 18.2}});
  b.wall(15, 12, 15, 25, T, H, {{20.0, 21.2}});
  b.wall(25, 12, 25, 25, T, H, {{15.0, 16.2}});
  b.wall(35, 12, 35, 25, T, H, {{18.0, 19.2}});

  // Hall furniture: tables, shelves, crates and two pillars (fixed layout).
  struct Item {
    double x, y, sx, sy, h, yaw;
  };
  const Item hall[] = {
      {4.0, 3.0, 1.6, 0.8, 0.75, 0.0},  {7.5, 2.0, 0.6, 2.4, 1.9, 0.0},  {11.0, 4.5, 1.2, 1.2, 1.0, 0.3},
      {14.5, 2.5, 2.0, 1.0, 0.75, 0.0}, {18.5, 6.5, 0.5, 3.0, 2.2, 0.0}, {6.0, 7.5, 1.0, 1.0, 1.2, 0.6},
      {10.0, 8.3, 2.4, 0.6, 1.6, 0.0},  {15.0, 7.0, 0.8, 0.8, 0.5, 0.0}, {2.0, 6.0, 0.8, 1.6, 1.4, 0.0},
      {20.5, 1.5, 1.0, 1.0, 0.9, 0.2},
  };
  for (const Item& it : hall) b.box(it.x, it.y, 0.0, it.h, it.sx, it.sy, it.yaw, 0.5f, b.new_object(), false);
  b.cylinder(9.0, 5.5, 0.0, H, 0.25, 0.6f, b.new_object());
  b.cylinder(16.0, 5.0, 0.0, H, 0.25, 0.6f, b.new_object());
  // Rooms: desks and cabinets.
  const Item rooms[] = {
      {25.0, 2.0, 1.6, 0.8, 0.75, 0.0},  {28.5, 8.5, 0.5, 2.0, 1.8, 0.0},  {34.0, 2.5, 1.2, 0.6, 1.1, 0.0},
      {37.5, 6.0, 1.8, 0.9, 0.75, 0.0},  {8.0, 22.0, 2.0, 1.0, 0.75, 0.0}, {12.5, 15.0, 0.6, 1.8, 1.9, 0.0},
      {19.0, 23.5, 1.6, 0.8, 0.75, 0.0}, {22.5, 14.0, 1.0, 1.0, 1.2, 0.4}, {29.0, 22.5, 2.4, 0.6, 1.7, 0.0},
      {32.5, 15.5, 1.2, 1.2, 0.8, 0.0},  {2.5, 20.0, 1.0, 2.0, 1.0, 0.0},  {38.0, 22.0, 1.0, 1.0, 1.5, 0.0},
  };
  for (const Item& it : rooms) b.box(it.x, it.y, 0.0, it.h, it.sx, it.sy, it.yaw, 0.5f, b.new_object(), false);

  AnalyticWorld::Settings s;
  s.bounds = Rect{-0.1, -0.1, 40.1, 25.1};
  s.cell = 1.0;
  s.has_ceiling = true;
  s.ceiling_z = H;
  s.name = "indoor";
  return std::make_unique<AnalyticWorld>(s, std::move(b.prims), std::vector<double>{});
}

std::unique_ptr<AnalyticWorld> make_campus_world(const Rect& extent, std::uint64_t layout_seed, double amplitude) {
  Rng rng(hash_key(layout_seed, static_cast<std::uint64_t>(Stream::kWorld)));
  AnalyticWorld::Settings s;
  s.bounds = extent;
  s.cell = 2.0;
  s.name = "campus";
  const int nx = std::max(1, static_cast<int>(std::ceil((extent.max_x - extent.min_x) / s.cell)));
  const int ny = std::max(1, static_cast<int>(std::ceil((extent.max_y - extent.min_y) / s.cell)));

  // Gently uneven ground: a few long waves, slopes of a few degrees at most.
  const double p1 = rng.uniform(0, 2 * M_PI), p2 = rng.uniform(0, 2 * M_PI), p3 = rng.uniform(0, 2 * M_PI);
  auto height = [&](double x, double y) {
    return amplitude * (0.6 * std::sin(2 * M_PI * x / 140.0 + p1) * std::cos(2 * M_PI * y / 110.0 + p2) +
                        0.4 * std::sin(2 * M_PI * (x + 0.7 * y) / 65.0 + p3));
  };
  std::vector<double> heights(static_cast<std::size_t>(nx + 1) * (ny + 1));
  for (int iy = 0; iy <= ny; ++iy)
    for (int ix = 0; ix <= nx; ++ix)
      heights[static_cast<std::size_t>(iy) * (nx + 1) + ix] = height(extent.min_x + ix * s.cell, extent.min_y + iy * s.cell);
  auto ground = [&](double x, double y) { return height(x, y); };

  Builder b;
  // Roads every 80 m in x and 90 m in y, 8 m wide; the route follows their centre lines.
  std::vector<double> road_x, road_y;
  for (double x = 10.0; x < extent.max_x; x += 80.0) road_x.push_back(x);
  for (double y = 10.0; y < extent.max_y; y += 90.0) road_y.push_back(y);
  const double half_road = 4.0;

  auto clear_of_roads = [&](double x, double y, double margin) {
    for (double rx : road_x)
      if (std::abs(x - rx) < half_road + margin) return false;
    for (double ry : road_y)
      if (std::abs(y - ry) < half_road + margin) return false;
    return true;
  };

  auto tree = [&](double x, double y, double scale) {
    const std::uint32_t obj = b.new_object();
    const double g = ground(x, y);
    const double trunk_h = rng.uniform(2.0, 3.5) * scale;
    const double r = rng.uniform(0.12, 0.3) * scale;
    b.cylinder(x, y, g - 0.5, g + trunk_h + 0.5, r, 0.45f, obj);
    const double rx = rng.uniform(1.5, 3.0) * scale, rz = rng.uniform(1.2, 2.5) * scale;
    b.ellipsoid(Vector3(x, y, g + trunk_h + 0.7 * rz), Vector3(rx, rx * rng.uniform(0.8, 1.2), rz), 0.3f, obj);
  };
  auto pole = [&](double x, double y) {
    const double g = ground(x, y);
    b.cylinder(x, y, g - 0.5, g + rng.uniform(5.0, 8.0), rng.uniform(0.07, 0.14), 0.7f, b.new_object());
  };
  // A box standing on the ground, sunk deep enough to leave no gap on a slope.
  auto ground_box = [&](double x, double y, double sx, double sy, double h, double yaw, float refl, std::uint32_t obj,
                        bool structural) {
    const double g = ground(x, y);
    const double sink = 0.3 + 0.08 * std::hypot(sx, sy);
    b.box(x, y, g - sink, g + h, sx, sy, yaw, refl, obj, structural);
  };

  // Street furniture along every road: poles on one side, trees on the other.
  // Hedges (1 m boxes) line some stretches, with gaps, so that the road edges have structure.
  auto hedge = [&](double x, double y, bool along_x) {
    if (rng.uniform() < 0.5) return;
    ground_box(x, y, along_x ? 9.0 : 0.8, along_x ? 0.8 : 9.0, rng.uniform(0.8, 1.4), 0.0, 0.3f, b.new_object(), false);
  };
  for (double rx : road_x) {
    for (double y = extent.min_y + 5.0; y < extent.max_y - 5.0; y += 12.5) {
      const long slot = std::lround((y - extent.min_y) / 12.5);
      if (slot % 2 == 0 && clear_of_roads(rx + 5.5, y, 1.0)) pole(rx + 5.5, y + rng.uniform(-1, 1));
      if (clear_of_roads(rx - 5.8, y + 6.0, 1.5)) tree(rx - 5.8, y + 6.0 + rng.uniform(-2, 2), 1.0);
      if (clear_of_roads(rx + 6.8, y + 6.0, 5.0)) hedge(rx + 6.8, y + 6.0, false);
    }
  }
  for (double ry : road_y) {
    for (double x = extent.min_x + 5.0; x < extent.max_x - 5.0; x += 12.5) {
      const long slot = std::lround((x - extent.min_x) / 12.5);
      if (slot % 2 == 0 && clear_of_roads(x, ry - 5.5, 1.0)) pole(x + rng.uniform(-1, 1), ry - 5.5);
      if (clear_of_roads(x + 6.0, ry + 5.8, 1.5)) tree(x + 6.0 + rng.uniform(-2, 2), ry + 5.8, 1.0);
      if (clear_of_roads(x + 6.0, ry - 6.8, 5.0)) hedge(x + 6.0, ry - 6.8, true);
    }
  }

  // Blocks between roads.
  std::vector<double> xs = {extent.min_x}, ys = {extent.min_y};
  for (double rx : road_x) {
    xs.push_back(rx - half_road);
    xs.push_back(rx + half_road);
  }
  xs.push_back(extent.max_x);
  for (double ry : road_y) {
    ys.push_back(ry - half_road);
    ys.push_back(ry + half_road);
  }
  ys.push_back(extent.max_y);
  int block_index = 0;
  for (std::size_t i = 0; i + 1 < xs.size(); i += 2) {
    for (std::size_t j = 0; j + 1 < ys.size(); j += 2) {
      const double x0 = xs[i] + 8.0, x1 = xs[i + 1] - 8.0, y0 = ys[j] + 8.0, y1 = ys[j + 1] - 8.0;
      ++block_index;
      if (x1 - x0 < 6.0 || y1 - y0 < 6.0) continue;
      const double kind = rng.uniform();
      // One block is kept as an open field (degenerate for a lidar: ground only).
      const bool field = block_index == 11;
      if (field) continue;
      if (kind < 0.6) {
        // Buildings: split the block into two or three lots.
        const int lots = 2 + static_cast<int>(rng.uniform() * 2.0);
        const bool split_x = (x1 - x0) > (y1 - y0);
        for (int l = 0; l < lots; ++l) {
          const double a0 = (split_x ? x0 : y0) + (split_x ? (x1 - x0) : (y1 - y0)) * l / lots;
          const double a1 = (split_x ? x0 : y0) + (split_x ? (x1 - x0) : (y1 - y0)) * (l + 1) / lots;
          const double lot_x0 = split_x ? a0 + 2.0 : x0, lot_x1 = split_x ? a1 - 2.0 : x1;
          const double lot_y0 = split_x ? y0 : a0 + 2.0, lot_y1 = split_x ? y1 : a1 - 2.0;
          const double w = (lot_x1 - lot_x0) * rng.uniform(0.6, 0.95), d = (lot_y1 - lot_y0) * rng.uniform(0.6, 0.95);
          const double bx = 0.5 * (lot_x0 + lot_x1) + rng.uniform(-0.5, 0.5) * (lot_x1 - lot_x0 - w);
          const double by = 0.5 * (lot_y0 + lot_y1) + rng.uniform(-0.5, 0.5) * (lot_y1 - lot_y0 - d);
          const double yaw = rng.uniform() < 0.25 ? rng.uniform(-0.12, 0.12) : 0.0;
          const double h = rng.uniform(6.0, 22.0);
          const std::uint32_t obj = b.new_object();
          ground_box(bx, by, w, d, h, yaw, 0.55f, obj, true);
          // An annex makes some buildings L-shaped.
          if (rng.uniform() < 0.4) {
            ground_box(bx + 0.3 * w, by + 0.3 * d, 0.5 * w, 0.5 * d, h * rng.uniform(0.3, 0.6), yaw, 0.5f, obj, true);
          }
        }
      } else if (kind < 0.85) {
        // Park: trees, benches and a low wall along one side.
        const int n = static_cast<int>((x1 - x0) * (y1 - y0) / 120.0);
        for (int k = 0; k < n; ++k) tree(rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(0.8, 1.3));
        for (int k = 0; k < 4; ++k)
          ground_box(rng.uniform(x0, x1), rng.uniform(y0, y1), 1.8, 0.6, 0.45, rng.uniform(0, M_PI), 0.5f, b.new_object(), false);
        const std::uint32_t wall = b.new_object();
        for (double x = x0; x < x1 - 4.0; x += 4.0) ground_box(x + 2.0, y0 - 2.5, 4.0, 0.3, 1.2, 0.0, 0.6f, wall, true);
      } else {
        // Parking lot: rows of cars behind a fence.
        for (double y = y0 + 3.0; y < y1 - 3.0; y += 7.0) {
          for (double x = x0 + 2.0; x < x1 - 2.0; x += 2.8) {
            if (rng.uniform() < 0.35) continue;
            ground_box(x, y, 1.8, 4.5, 1.5, rng.uniform(-0.05, 0.05), 0.8f, b.new_object(), false);
          }
        }
        const std::uint32_t fence = b.new_object();
        for (double y = y0; y < y1 - 5.0; y += 5.0) ground_box(x0 - 2.0, y + 2.5, 0.2, 5.0, 1.8, 0.0, 0.4f, fence, true);
      }
    }
  }
  return std::make_unique<AnalyticWorld>(s, std::move(b.prims), std::move(heights));
}

}  // namespace tether::sim
