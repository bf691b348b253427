#include "world.hpp"

#include "rng.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace tether::sim {

namespace {

constexpr double kEps = 1e-9;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Smallest root of a t^2 + 2 b t + c = 0 that is > kEps.
bool smallest_root(double a, double b, double c, double& t) {
  const double disc = b * b - a * c;
  if (disc < 0.0 || a < kEps) return false;
  const double s = std::sqrt(disc);
  const double t0 = (-b - s) / a;
  if (t0 > kEps) {
    t = t0;
    return true;
  }
  const double t1 = (-b + s) / a;
  if (t1 > kEps) {
    t = t1;
    return true;
  }
  return false;
}

}  // namespace

bool intersect(const Primitive& prim, double cos_yaw, double sin_yaw, const Vector3& o, const Vector3& d, double& best,
               Hit& hit) {
  const Vector3 rel = o - prim.center;
  switch (prim.type) {
    case Primitive::Type::kBox: {
      // Slab test in the box frame (rotated by -yaw).
      const Vector3 lo(cos_yaw * rel.x() + sin_yaw * rel.y(), -sin_yaw * rel.x() + cos_yaw * rel.y(), rel.z());
      const Vector3 ld(cos_yaw * d.x() + sin_yaw * d.y(), -sin_yaw * d.x() + cos_yaw * d.y(), d.z());
      double t_near = -kInf, t_far = kInf;
      int axis = -1;
      for (int i = 0; i < 3; ++i) {
        if (std::abs(ld[i]) < 1e-15) {
          if (std::abs(lo[i]) > prim.half[i]) return false;
          continue;
        }
        const double inv = 1.0 / ld[i];
        double t1 = (-prim.half[i] - lo[i]) * inv;
        double t2 = (prim.half[i] - lo[i]) * inv;
        if (t1 > t2) std::swap(t1, t2);
        if (t1 > t_near) {
          t_near = t1;
          axis = i;
        }
        t_far = std::min(t_far, t2);
        if (t_near > t_far) return false;
      }
      // Rays that start inside a solid see nothing of it (a sensor never sits in a wall).
      if (axis < 0 || t_near <= kEps || t_near >= best) return false;
      best = t_near;
      Vector3 ln = Vector3::Zero();
      ln[axis] = ld[axis] > 0.0 ? -1.0 : 1.0;
      hit.range = t_near;
      hit.normal = Vector3(cos_yaw * ln.x() - sin_yaw * ln.y(), sin_yaw * ln.x() + cos_yaw * ln.y(), ln.z());
      hit.reflectivity = prim.reflectivity;
      return true;
    }
    case Primitive::Type::kCylinder: {
      const double r = prim.half.x(), h = prim.half.z();
      bool found = false;
      // Lateral surface.
      const double a = d.x() * d.x() + d.y() * d.y();
      const double b = rel.x() * d.x() + rel.y() * d.y();
      const double c = rel.x() * rel.x() + rel.y() * rel.y() - r * r;
      if (c > 0.0) {  // origin outside the infinite cylinder
        double t;
        if (smallest_root(a, b, c, t) && t < best) {
          const double z = rel.z() + t * d.z();
          if (std::abs(z) <= h) {
            best = t;
            hit.range = t;
            hit.normal = Vector3(rel.x() + t * d.x(), rel.y() + t * d.y(), 0.0).normalized();
            hit.reflectivity = prim.reflectivity;
            found = true;
          }
        }
      }
      // Caps (a pole seen from above, a trunk's top under a crown does not matter).
      if (std::abs(d.z()) > 1e-12) {
        for (double zc : {h, -h}) {
          if ((zc > 0.0 && rel.z() <= zc) || (zc < 0.0 && rel.z() >= zc)) continue;  // must approach from outside
          const double t = (zc - rel.z()) / d.z();
          if (t <= kEps || t >= best) continue;
          const double x = rel.x() + t * d.x(), y = rel.y() + t * d.y();
          if (x * x + y * y > r * r) continue;
          best = t;
          hit.range = t;
          hit.normal = Vector3(0.0, 0.0, zc > 0.0 ? 1.0 : -1.0);
          hit.reflectivity = prim.reflectivity;
          found = true;
        }
      }
      return found;
    }
    case Primitive::Type::kEllipsoid: {
      const Vector3 so = rel.cwiseQuotient(prim.half);
      const Vector3 sd = d.cwiseQuotient(prim.half);
      const double c = so.squaredNorm() - 1.0;
      if (c <= 0.0) return false;
      double t;
      if (!smallest_root(sd.squaredNorm(), so.dot(sd), c, t) || t >= best) return false;
      best = t;
      const Vector3 p = so + t * sd;
      hit.range = t;
      hit.normal = p.cwiseQuotient(prim.half).normalized();
      hit.reflectivity = prim.reflectivity;
      return true;
    }
  }
  return false;
}

AnalyticWorld::AnalyticWorld(Settings settings, std::vector<Primitive> primitives, std::vector<double> heights)
    : settings_(std::move(settings)), primitives_(std::move(primitives)), heights_(std::move(heights)) {
  const Rect& b = settings_.bounds;
  nx_ = std::max(1, static_cast<int>(std::ceil((b.max_x - b.min_x) / settings_.cell)));
  ny_ = std::max(1, static_cast<int>(std::ceil((b.max_y - b.min_y) / settings_.cell)));
  settings_.bounds.max_x = b.min_x + nx_ * settings_.cell;
  settings_.bounds.max_y = b.min_y + ny_ * settings_.cell;
  if (!heights_.empty() && heights_.size() != static_cast<std::size_t>(nx_ + 1) * (ny_ + 1)) heights_.clear();
  if (!heights_.empty() && std::all_of(heights_.begin(), heights_.end(), [](double h) { return h == 0.0; })) heights_.clear();

  cos_yaw_.resize(primitives_.size());
  sin_yaw_.resize(primitives_.size());
  std::vector<std::vector<std::uint32_t>> cells(static_cast<std::size_t>(nx_) * ny_);
  for (std::size_t i = 0; i < primitives_.size(); ++i) {
    const Primitive& p = primitives_[i];
    cos_yaw_[i] = std::cos(p.yaw);
    sin_yaw_[i] = std::sin(p.yaw);
    double ex = p.half.x(), ey = p.half.y();
    if (p.type == Primitive::Type::kBox) {
      ex = std::abs(cos_yaw_[i]) * p.half.x() + std::abs(sin_yaw_[i]) * p.half.y();
      ey = std::abs(sin_yaw_[i]) * p.half.x() + std::abs(cos_yaw_[i]) * p.half.y();
    }
    const int x0 = std::clamp(static_cast<int>(std::floor((p.center.x() - ex - b.min_x) / settings_.cell)), 0, nx_ - 1);
    const int x1 = std::clamp(static_cast<int>(std::floor((p.center.x() + ex - b.min_x) / settings_.cell)), 0, nx_ - 1);
    const int y0 = std::clamp(static_cast<int>(std::floor((p.center.y() - ey - b.min_y) / settings_.cell)), 0, ny_ - 1);
    const int y1 = std::clamp(static_cast<int>(std::floor((p.center.y() + ey - b.min_y) / settings_.cell)), 0, ny_ - 1);
    for (int iy = y0; iy <= y1; ++iy)
      for (int ix = x0; ix <= x1; ++ix) cells[static_cast<std::size_t>(iy) * nx_ + ix].push_back(static_cast<std::uint32_t>(i));
  }
  cell_top_.assign(cells.size(), -std::numeric_limits<double>::infinity());
  for (int iy = 0; iy < ny_; ++iy) {
    for (int ix = 0; ix < nx_; ++ix) {
      const std::size_t c = static_cast<std::size_t>(iy) * nx_ + ix;
      double top = std::max({node(ix, iy), node(ix + 1, iy), node(ix, iy + 1), node(ix + 1, iy + 1)});
      for (std::uint32_t i : cells[c]) top = std::max(top, primitives_[i].center.z() + primitives_[i].half.z());
      cell_top_[c] = top;
    }
  }
  cell_start_.resize(cells.size() + 1);
  cell_start_[0] = 0;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    cell_start_[c + 1] = cell_start_[c] + static_cast<std::uint32_t>(cells[c].size());
    cell_items_.insert(cell_items_.end(), cells[c].begin(), cells[c].end());
  }
}

bool AnalyticWorld::cast_ground_cell(int ix, int iy, const Vector3& o, const Vector3& d, double& best, Hit& hit) const {
  const double c = settings_.cell;
  const double x0 = settings_.bounds.min_x + ix * c, y0 = settings_.bounds.min_y + iy * c;
  const double h00 = node(ix, iy), h10 = node(ix + 1, iy), h01 = node(ix, iy + 1), h11 = node(ix + 1, iy + 1);
  const double u0 = (o.x() - x0) / c, v0 = (o.y() - y0) / c, du = d.x() / c, dv = d.y() / c;
  bool found = false;
  // Two triangles split along u = v; each is the plane z = a + bu u + bv v.
  for (int tri = 0; tri < 2; ++tri) {
    const double a = h00;
    const double bu = tri == 0 ? h10 - h00 : h11 - h01;
    const double bv = tri == 0 ? h11 - h10 : h01 - h00;
    const double denom = d.z() - bu * du - bv * dv;
    if (std::abs(denom) < 1e-15) continue;
    const double t = (a + bu * u0 + bv * v0 - o.z()) / denom;
    if (t <= kEps || t >= best) continue;
    const double u = u0 + t * du, v = v0 + t * dv;
    if (u < 0.0 || u > 1.0 || v < 0.0 || v > 1.0) continue;
    if ((tri == 0) != (u >= v)) continue;
    best = t;
    Vector3 n(-bu / c, -bv / c, 1.0);
    n.normalize();
    hit.range = t;
    hit.normal = n;
    hit.reflectivity = settings_.ground_reflectivity;
    found = true;
  }
  return found;
}

bool AnalyticWorld::cast(const Vector3& o, const Vector3& d, double max_range, Hit& hit) const {
  double best = max_range;
  bool found = false;
  const Rect& b = settings_.bounds;
  // Flat floor and ceiling are single planes over the bounds.
  auto plane = [&](double z, float refl, double nz) {
    if (std::abs(d.z()) < 1e-15) return;
    const double t = (z - o.z()) / d.z();
    if (t <= kEps || t >= best) return;
    if (!b.contains(o.x() + t * d.x(), o.y() + t * d.y())) return;
    best = t;
    hit.range = t;
    hit.normal = Vector3(0.0, 0.0, nz);
    hit.reflectivity = refl;
    found = true;
  };
  if (settings_.has_ground && heights_.empty() && o.z() > 0.0) plane(0.0, settings_.ground_reflectivity, 1.0);
  if (settings_.has_ceiling && o.z() < settings_.ceiling_z) plane(settings_.ceiling_z, settings_.ceiling_reflectivity, -1.0);

  // Clip the ray to the grid in xy.
  double t_enter = 0.0, t_leave = best;
  const double lo[2] = {b.min_x, b.min_y}, hi[2] = {b.max_x, b.max_y};
  for (int i = 0; i < 2; ++i) {
    if (std::abs(d[i]) < 1e-15) {
      if (o[i] < lo[i] || o[i] > hi[i]) return found;
      continue;
    }
    double t1 = (lo[i] - o[i]) / d[i], t2 = (hi[i] - o[i]) / d[i];
    if (t1 > t2) std::swap(t1, t2);
    t_enter = std::max(t_enter, t1);
    t_leave = std::min(t_leave, t2);
  }
  if (t_enter > t_leave) return found;

  const double cell = settings_.cell;
  const Vector3 start = o + t_enter * d;
  int ix = std::clamp(static_cast<int>(std::floor((start.x() - b.min_x) / cell)), 0, nx_ - 1);
  int iy = std::clamp(static_cast<int>(std::floor((start.y() - b.min_y) / cell)), 0, ny_ - 1);
  const int step_x = d.x() > 0.0 ? 1 : -1, step_y = d.y() > 0.0 ? 1 : -1;
  const double dt_x = std::abs(d.x()) < 1e-15 ? kInf : cell / std::abs(d.x());
  const double dt_y = std::abs(d.y()) < 1e-15 ? kInf : cell / std::abs(d.y());
  double next_x = std::abs(d.x()) < 1e-15 ? kInf : (b.min_x + (ix + (step_x > 0 ? 1 : 0)) * cell - o.x()) / d.x();
  double next_y = std::abs(d.y()) < 1e-15 ? kInf : (b.min_y + (iy + (step_y > 0 ? 1 : 0)) * cell - o.y()) / d.y();

  double t_cell = t_enter;
  while (true) {
    const double t_exit = std::min(next_x, next_y);
    const std::size_t c = static_cast<std::size_t>(iy) * nx_ + ix;
    // Most rays of an outdoor scan go to the sky: over a cell they pass above everything in it.
    const double z_low = o.z() + std::min(t_cell * d.z(), std::min(t_exit, t_leave) * d.z());
    if (z_low <= cell_top_[c]) {
      if (settings_.has_ground && !heights_.empty()) found |= cast_ground_cell(ix, iy, o, d, best, hit);
      for (std::uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
        const std::uint32_t i = cell_items_[k];
        found |= intersect(primitives_[i], cos_yaw_[i], sin_yaw_[i], o, d, best, hit);
      }
    }
    t_cell = t_exit;
    // A hit before this cell's exit cannot be beaten by anything in a later cell.
    if (best <= t_exit || t_exit >= t_leave) break;
    if (next_x < next_y) {
      ix += step_x;
      next_x += dt_x;
      if (ix < 0 || ix >= nx_) break;
    } else {
      iy += step_y;
      next_y += dt_y;
      if (iy < 0 || iy >= ny_) break;
    }
  }
  return found;
}

double AnalyticWorld::ground_height(double x, double y) const {
  if (heights_.empty()) return 0.0;
  const Rect& b = settings_.bounds;
  const double c = settings_.cell;
  const double fx = std::clamp((x - b.min_x) / c, 0.0, static_cast<double>(nx_) - 1e-9);
  const double fy = std::clamp((y - b.min_y) / c, 0.0, static_cast<double>(ny_) - 1e-9);
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
  const double u = fx - ix, v = fy - iy;
  const double h00 = node(ix, iy), h10 = node(ix + 1, iy), h01 = node(ix, iy + 1), h11 = node(ix + 1, iy + 1);
  if (u >= v) return h00 + (h10 - h00) * u + (h11 - h10) * v;
  return h00 + (h11 - h01) * u + (h01 - h00) * v;
}

bool AnalyticWorld::inside(const Vector3& p, const std::unordered_set<std::uint32_t>* excluded) const {
  const Rect& b = settings_.bounds;
  if (!b.contains(p.x(), p.y())) return false;
  const int ix = std::clamp(static_cast<int>((p.x() - b.min_x) / settings_.cell), 0, nx_ - 1);
  const int iy = std::clamp(static_cast<int>((p.y() - b.min_y) / settings_.cell), 0, ny_ - 1);
  const std::size_t c = static_cast<std::size_t>(iy) * nx_ + ix;
  for (std::uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
    const std::uint32_t i = cell_items_[k];
    const Primitive& prim = primitives_[i];
    if (excluded != nullptr && prim.object != 0 && excluded->count(prim.object) != 0) continue;
    const Vector3 rel = p - prim.center;
    switch (prim.type) {
      case Primitive::Type::kBox: {
        const double lx = cos_yaw_[i] * rel.x() + sin_yaw_[i] * rel.y();
        const double ly = -sin_yaw_[i] * rel.x() + cos_yaw_[i] * rel.y();
        if (std::abs(lx) < prim.half.x() && std::abs(ly) < prim.half.y() && std::abs(rel.z()) < prim.half.z()) return true;
        break;
      }
      case Primitive::Type::kCylinder:
        if (rel.head<2>().squaredNorm() < prim.half.x() * prim.half.x() && std::abs(rel.z()) < prim.half.z()) return true;
        break;
      case Primitive::Type::kEllipsoid:
        if (rel.cwiseQuotient(prim.half).squaredNorm() < 1.0) return true;
        break;
    }
  }
  return false;
}

void AnalyticWorld::sample_surfaces(double spacing, std::uint64_t seed, const std::unordered_set<std::uint32_t>& excluded,
                                    std::vector<SurfacePoint>& out) const {
  Rng rng(hash_key(seed, static_cast<std::uint64_t>(Stream::kMap)));
  // Stratified samples of a parallelogram origin + [0,1] e1 + [0,1] e2.
  auto patch = [&](const Vector3& origin, const Vector3& e1, const Vector3& e2, std::uint32_t object, bool check_inside) {
    const int n1 = std::max(1, static_cast<int>(std::lround(e1.norm() / spacing)));
    const int n2 = std::max(1, static_cast<int>(std::lround(e2.norm() / spacing)));
    for (int i = 0; i < n1; ++i) {
      for (int j = 0; j < n2; ++j) {
        const Vector3 p = origin + ((i + rng.uniform()) / n1) * e1 + ((j + rng.uniform()) / n2) * e2;
        if (check_inside && inside(p, &excluded)) continue;
        // Walls sunk into uneven ground have no visible surface below it.
        if (settings_.has_ground && p.z() < ground_height(p.x(), p.y()) - 1e-3) continue;
        out.push_back({p.cast<float>(), object});
      }
    }
  };
  const Rect& b = settings_.bounds;

  // Ground and ceiling.
  const int gx = std::max(1, static_cast<int>(std::lround((b.max_x - b.min_x) / spacing)));
  const int gy = std::max(1, static_cast<int>(std::lround((b.max_y - b.min_y) / spacing)));
  for (int i = 0; i < gx && (settings_.has_ground || settings_.has_ceiling); ++i) {
    for (int j = 0; j < gy; ++j) {
      const double x = b.min_x + (i + rng.uniform()) / gx * (b.max_x - b.min_x);
      const double y = b.min_y + (j + rng.uniform()) / gy * (b.max_y - b.min_y);
      const Vector3 p(x, y, ground_height(x, y));
      if (settings_.has_ground && !inside(p + Vector3(0, 0, 1e-3), &excluded)) out.push_back({p.cast<float>(), 0});
      if (settings_.has_ceiling) {
        const Vector3 q(x, y, settings_.ceiling_z);
        if (!inside(q - Vector3(0, 0, 1e-3), &excluded)) out.push_back({q.cast<float>(), 0});
      }
    }
  }

  for (std::size_t i = 0; i < primitives_.size(); ++i) {
    const Primitive& prim = primitives_[i];
    if (prim.object != 0 && excluded.count(prim.object) != 0) continue;
    const Vector3 c = prim.center, h = prim.half;
    switch (prim.type) {
      case Primitive::Type::kBox: {
        const Vector3 ex(cos_yaw_[i] * h.x(), sin_yaw_[i] * h.x(), 0.0);
        const Vector3 ey(-sin_yaw_[i] * h.y(), cos_yaw_[i] * h.y(), 0.0);
        const Vector3 ez(0.0, 0.0, h.z());
        // Faces nudged outward by 1 mm so that the inside test sees them from outside.
        const double nudge = 1e-3;
        const Vector3 ux = ex.normalized() * nudge, uy = ey.normalized() * nudge, uz(0, 0, nudge);
        patch(c + ex + ux - ey - ez, 2 * ey, 2 * ez, prim.object, true);
        patch(c - ex - ux - ey - ez, 2 * ey, 2 * ez, prim.object, true);
        patch(c + ey + uy - ex - ez, 2 * ex, 2 * ez, prim.object, true);
        patch(c - ey - uy - ex - ez, 2 * ex, 2 * ez, prim.object, true);
        patch(c + ez + uz - ex - ey, 2 * ex, 2 * ey, prim.object, true);
        if (c.z() - h.z() > ground_height(c.x(), c.y()) + 0.05) patch(c - ez - uz - ex - ey, 2 * ex, 2 * ey, prim.object, true);
        break;
      }
      case Primitive::Type::kCylinder: {
        const double r = h.x();
        const int na = std::max(6, static_cast<int>(std::lround(2.0 * M_PI * r / spacing)));
        const int nz = std::max(1, static_cast<int>(std::lround(2.0 * h.z() / spacing)));
        for (int a = 0; a < na; ++a) {
          for (int k = 0; k < nz; ++k) {
            const double phi = 2.0 * M_PI * (a + rng.uniform()) / na;
            const double z = c.z() - h.z() + 2.0 * h.z() * (k + rng.uniform()) / nz;
            const Vector3 p(c.x() + (r + 1e-3) * std::cos(phi), c.y() + (r + 1e-3) * std::sin(phi), z);
            if (z < ground_height(p.x(), p.y()) || inside(p, &excluded)) continue;
            out.push_back({p.cast<float>(), prim.object});
          }
        }
        const int nc = std::max(1, static_cast<int>(std::lround(M_PI * r * r / (spacing * spacing))));
        for (int k = 0; k < nc; ++k) {
          const double rr = r * std::sqrt(rng.uniform()), phi = 2.0 * M_PI * rng.uniform();
          const Vector3 p(c.x() + rr * std::cos(phi), c.y() + rr * std::sin(phi), c.z() + h.z() + 1e-3);
          if (!inside(p, &excluded)) out.push_back({p.cast<float>(), prim.object});
        }
        break;
      }
      case Primitive::Type::kEllipsoid: {
        // Knud Thomsen's approximation of the surface area.
        const double pp = 1.6075;
        const double ab = std::pow(h.x() * h.y(), pp), ac = std::pow(h.x() * h.z(), pp), bc = std::pow(h.y() * h.z(), pp);
        const double area = 4.0 * M_PI * std::pow((ab + ac + bc) / 3.0, 1.0 / pp);
        const int n = std::max(8, static_cast<int>(std::lround(area / (spacing * spacing))));
        const double golden = M_PI * (3.0 - std::sqrt(5.0));
        for (int k = 0; k < n; ++k) {
          const double z = 1.0 - 2.0 * (k + rng.uniform()) / n;
          const double rr = std::sqrt(std::max(0.0, 1.0 - z * z));
          const double phi = golden * k + 0.3 * rng.uniform();
          const Vector3 unit(rr * std::cos(phi), rr * std::sin(phi), z);
          const Vector3 p = c + unit.cwiseProduct(h) * (1.0 + 1e-3 / h.minCoeff());
          if (p.z() < ground_height(p.x(), p.y()) || inside(p, &excluded)) continue;
          out.push_back({p.cast<float>(), prim.object});
        }
        break;
      }
    }
  }
}

std::vector<std::uint32_t> AnalyticWorld::removable_objects() const {
  std::vector<std::uint32_t> out;
  for (const Primitive& p : primitives_) {
    if (!p.structural && p.object != 0 && (out.empty() || out.back() != p.object)) out.push_back(p.object);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::string AnalyticWorld::describe() const {
  std::ostringstream s;
  const Rect& b = settings_.bounds;
  s << settings_.name << " (" << (b.max_x - b.min_x) << " x " << (b.max_y - b.min_y) << " m, " << primitives_.size()
    << " primitives)";
  return s.str();
}

}  // namespace tether::sim
