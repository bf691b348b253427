#include <tether/point_fields.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>

namespace tether {
namespace {

std::size_t size_of(std::uint8_t type) {
  switch (type) {
    case PointFieldSpec::kInt8:
    case PointFieldSpec::kUint8: return 1;
    case PointFieldSpec::kInt16:
    case PointFieldSpec::kUint16: return 2;
    case PointFieldSpec::kInt32:
    case PointFieldSpec::kUint32:
    case PointFieldSpec::kFloat32: return 4;
    case PointFieldSpec::kFloat64: return 8;
    default: return 0;
  }
}

bool is_float(std::uint8_t type) { return type == PointFieldSpec::kFloat32 || type == PointFieldSpec::kFloat64; }

template <typename T>
T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

/// A field read as double whatever its type; absent when the layout has no usable such field.
struct Reader {
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;
  bool present = false;

  double operator()(const std::uint8_t* point) const {
    const std::uint8_t* p = point + offset;
    switch (datatype) {
      case PointFieldSpec::kInt8: return load<std::int8_t>(p);
      case PointFieldSpec::kUint8: return load<std::uint8_t>(p);
      case PointFieldSpec::kInt16: return load<std::int16_t>(p);
      case PointFieldSpec::kUint16: return load<std::uint16_t>(p);
      case PointFieldSpec::kInt32: return load<std::int32_t>(p);
      case PointFieldSpec::kUint32: return load<std::uint32_t>(p);
      case PointFieldSpec::kFloat32: return load<float>(p);
      case PointFieldSpec::kFloat64: return load<double>(p);
      default: return std::numeric_limits<double>::quiet_NaN();
    }
  }
};

const char* type_name(std::uint8_t type) {
  static const char* const names[] = {"int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  return type >= PointFieldSpec::kInt8 && type <= PointFieldSpec::kFloat64 ? names[type - 1] : "an unknown datatype";
}

/// The field `name` (the last one of that name, as the drivers' readers take it); an error when it
/// is there but cannot be read.
Status find(const PackedCloud& packed, const std::string& name, const std::string& where, Reader& r) {
  r = Reader{};
  for (const PointFieldSpec& f : packed.fields) {
    if (f.name != name) continue;
    const std::size_t size = size_of(f.datatype);
    if (size == 0)
      return Status::error(Status::Code::kParseError,
                           where + ": field '" + name + "' has datatype " + std::to_string(f.datatype) + ", not 1 to 8");
    if (static_cast<std::size_t>(f.offset) + size > packed.point_step)
      return Status::error(Status::Code::kParseError, where + ": field '" + name + "' (" + type_name(f.datatype) + " at byte " +
                                                          std::to_string(f.offset) + ") does not fit in point_step " +
                                                          std::to_string(packed.point_step));
    r.offset = f.offset;
    r.datatype = f.datatype;
    r.present = true;
  }
  return Status::ok();
}

std::string field_names(const PackedCloud& packed) {
  std::string names;
  for (const PointFieldSpec& f : packed.fields) names += (names.empty() ? "" : " ") + f.name;
  return names.empty() ? "none" : names;
}

// Converting a double outside float's range (or a NaN to an integer) is undefined behaviour, so a
// value is checked before it is narrowed.
// The per-point time fields of the common drivers, in the order they are looked for.
constexpr const char* kTimeFields[] = {"t", "time", "offset_time", "timestamp", "time_offset"};

bool fits_float(double v) { return std::abs(v) <= static_cast<double>(std::numeric_limits<float>::max()); }

/// The per-point time field `options` asks for (not present when there is none), and its name.
Status find_time(const PackedCloud& packed, const PointTimeOptions& options, const std::string& where, Reader& time,
                 std::string& name) {
  time = Reader{};
  name.clear();
  if (options.field == "auto") {
    for (const char* candidate : kTimeFields) {
      if (Status s = find(packed, candidate, where, time); !s) return s;
      if (time.present) {
        name = candidate;
        break;
      }
    }
  } else if (options.field != "none") {
    if (Status s = find(packed, options.field, where, time); !s) return s;
    if (!time.present)
      return Status::error(Status::Code::kInvalidArgument,
                           where + ": no point time field '" + options.field + "' (the fields: " + field_names(packed) + ")");
    name = options.field;
  }
  if (options.stamp_at != "auto" && options.stamp_at != "start" && options.stamp_at != "end")
    return Status::error(Status::Code::kInvalidArgument,
                         where + ": stamp_at must be auto, start or end, not '" + options.stamp_at + "'");
  return Status::ok();
}

/// How a time field's values become seconds: integers are nanoseconds, floats seconds, except
/// floats above 1e12 (31,000 years of seconds): Livox's float64 absolute nanoseconds. Absolute
/// (epoch) times are told by the first point's value.
struct TimeScale {
  double to_seconds = 1.0;
  bool absolute = false;
};

TimeScale time_scale(const PackedCloud& packed, const Reader& time) {
  TimeScale scale;
  if (!time.present || packed.data == nullptr || packed.data_size < packed.point_step) return scale;
  const double first = time(packed.data);
  scale.to_seconds = !is_float(time.datatype) || std::abs(first) > 1e12 ? 1e-9 : 1.0;
  scale.absolute = std::abs(first * scale.to_seconds) > 1e6;
  return scale;
}

bool layout_fits(const PackedCloud& packed) {
  if (packed.point_step == 0 || packed.row_step < static_cast<std::uint64_t>(packed.width) * packed.point_step) return false;
  const std::uint64_t needed = static_cast<std::uint64_t>(packed.row_step) * packed.height;
  return packed.data != nullptr && needed <= packed.data_size;
}


template <typename T>
struct TypeTag {
  using type = T;
};

/// fn(TypeTag<T>{}) with T the C++ type of a PointField datatype: code that runs over every point
/// looks at the datatype once, not once per value.
template <typename Fn>
void with_type(std::uint8_t datatype, Fn&& fn) {
  switch (datatype) {
    case PointFieldSpec::kInt8: return fn(TypeTag<std::int8_t>{});
    case PointFieldSpec::kUint8: return fn(TypeTag<std::uint8_t>{});
    case PointFieldSpec::kInt16: return fn(TypeTag<std::int16_t>{});
    case PointFieldSpec::kUint16: return fn(TypeTag<std::uint16_t>{});
    case PointFieldSpec::kInt32: return fn(TypeTag<std::int32_t>{});
    case PointFieldSpec::kUint32: return fn(TypeTag<std::uint32_t>{});
    case PointFieldSpec::kFloat32: return fn(TypeTag<float>{});
    case PointFieldSpec::kFloat64: return fn(TypeTag<double>{});
    default: return;  // find() refuses other datatypes
  }
}

/// fn(i, p) for every point i, in row-major order, at its bytes p.
template <typename Fn>
void for_each_point(const PackedCloud& packed, Fn&& fn) {
  std::size_t i = 0;
  for (std::uint32_t row = 0; row < packed.height; ++row) {
    const std::uint8_t* p = packed.data + static_cast<std::size_t>(row) * packed.row_step;
    for (std::uint32_t col = 0; col < packed.width; ++col, p += packed.point_step) fn(i++, p);
  }
}

/// fn(i, value) for the field `r` of every point i, the value of the field's own type.
template <typename Fn>
void for_each_value(const PackedCloud& packed, const Reader& r, Fn&& fn) {
  with_type(r.datatype, [&](auto tag) {
    using T = typename decltype(tag)::type;
    const std::uint32_t offset = r.offset;
    for_each_point(packed, [&](std::size_t i, const std::uint8_t* p) { fn(i, load<T>(p + offset)); });
  });
}

/// A value as float; a double beyond float's range becomes NaN (narrowing it is undefined), as
/// does any NaN: the point is then dropped.
template <typename T>
float to_float(T v) {
  if constexpr (std::is_same_v<T, double>) {
    return fits_float(v) ? static_cast<float>(v) : std::numeric_limits<float>::quiet_NaN();
  } else {
    return static_cast<float>(v);
  }
}

}  // namespace

Status decode_packed_cloud(const PackedCloud& packed, const PointTimeOptions& options, const std::string& where,
                           PointCloud& cloud, std::size_t& dropped) {
  cloud.clear();
  cloud.stamp = packed.stamp;
  const std::size_t n = static_cast<std::size_t>(packed.width) * packed.height;
  if (n == 0) return Status::ok();  // an empty scan (a blackout) is still a scan
  if (packed.is_bigendian) return Status::error(Status::Code::kUnsupported, where + ": big-endian point data");
  const std::string layout = std::to_string(packed.width) + " x " + std::to_string(packed.height) + " points";
  if (packed.point_step == 0) return Status::error(Status::Code::kParseError, where + ": " + layout + " of point_step 0");
  if (packed.row_step < static_cast<std::uint64_t>(packed.width) * packed.point_step)
    return Status::error(Status::Code::kParseError, where + ": row_step " + std::to_string(packed.row_step) +
                                                        " is less than width " + std::to_string(packed.width) + " x point_step " +
                                                        std::to_string(packed.point_step));
  if (packed.data == nullptr || static_cast<std::uint64_t>(packed.row_step) * packed.height > packed.data_size)
    return Status::error(Status::Code::kParseError, where + ": " + layout + " of row_step " + std::to_string(packed.row_step) +
                                                        " need " +
                                                        std::to_string(std::uint64_t{packed.row_step} * packed.height) +
                                                        " bytes; the data has " + std::to_string(packed.data_size));
  Reader x, y, z, intensity, ring, time;
  for (auto [reader, name] : {std::pair{&x, "x"}, {&y, "y"}, {&z, "z"}}) {
    if (Status s = find(packed, name, where, *reader); !s) return s;
    if (!reader->present)
      return Status::error(Status::Code::kParseError,
                           where + ": no '" + name + "' field (the fields: " + field_names(packed) + ")");
  }
  if (Status s = find(packed, "intensity", where, intensity); !s) return s;
  if (!intensity.present) {
    if (Status s = find(packed, "reflectivity", where, intensity); !s) return s;
  }
  if (Status s = find(packed, "ring", where, ring); !s) return s;
  std::string time_name;
  if (Status s = find_time(packed, options, where, time, time_name); !s) return s;
  const TimeScale scale = time_scale(packed, time);
  const double to_seconds = scale.to_seconds;
  // Absolute times (epoch) are made relative to the stamp.
  double origin = scale.absolute ? packed.stamp : 0.0;
  if (time.present && !scale.absolute && options.stamp_at == "end") {
    // The stamp is the sweep's end: the latest point is at 0, the others before it.
    double latest = -std::numeric_limits<double>::infinity();
    for_each_value(packed, time, [&](std::size_t, auto v) { latest = std::max(latest, static_cast<double>(v) * to_seconds); });
    if (std::isfinite(latest)) origin = latest;
  }

  // Column by column, each in a loop of its own source type: the type is looked at once per
  // column, not once per value. A point found invalid gets a NaN x, and the points so marked are
  // taken out at the end.
  cloud.points.resize(n);
  if (intensity.present) cloud.intensities.resize(n);
  if (ring.present) cloud.rings.resize(n);
  if (time.present) cloud.times.resize(n);
  Eigen::Vector3f* const points = cloud.points.data();
  float* const intensities = cloud.intensities.data();
  std::uint16_t* const rings = cloud.rings.data();
  float* const times = cloud.times.data();
  bool any_invalid = false;
  const auto invalidate = [&](std::size_t i) {
    points[i].x() = std::numeric_limits<float>::quiet_NaN();
    any_invalid = true;
  };
  if (x.datatype == y.datatype && y.datatype == z.datatype) {  // every driver's layout: one pass
    with_type(x.datatype, [&](auto tag) {
      using T = typename decltype(tag)::type;
      const std::uint32_t ox = x.offset, oy = y.offset, oz = z.offset;
      for_each_point(packed, [&](std::size_t i, const std::uint8_t* p) {
        const float fx = to_float(load<T>(p + ox)), fy = to_float(load<T>(p + oy)), fz = to_float(load<T>(p + oz));
        points[i] = Eigen::Vector3f(fx, fy, fz);
        if (!(std::isfinite(fx) && std::isfinite(fy) && std::isfinite(fz))) invalidate(i);
      });
    });
  } else {
    for (int axis = 0; axis < 3; ++axis) {
      for_each_value(packed, axis == 0 ? x : axis == 1 ? y : z, [&](std::size_t i, auto v) { points[i][axis] = to_float(v); });
    }
    for (std::size_t i = 0; i < n; ++i)
      if (!points[i].allFinite()) invalidate(i);
  }
  if (intensity.present) {
    for_each_value(packed, intensity, [&](std::size_t i, auto v) {
      intensities[i] = to_float(v);
      if (!std::isfinite(intensities[i])) invalidate(i);
    });
  }
  if (ring.present) {
    for_each_value(packed, ring, [&](std::size_t i, auto v) {
      const double r = static_cast<double>(v);
      const bool fits = r >= 0.0 && r <= 65535.0;
      rings[i] = fits ? static_cast<std::uint16_t>(r) : 0;
      if (!fits) invalidate(i);
    });
  }
  if (time.present) {
    for_each_value(packed, time, [&](std::size_t i, auto v) {
      const double t = static_cast<double>(v) * to_seconds - origin;
      const bool fits = fits_float(t);
      times[i] = fits ? static_cast<float>(t) : 0.0f;
      if (!fits) invalidate(i);
    });
  }
  if (any_invalid) {  // take out the points marked invalid, keeping the others' order
    std::size_t kept = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (std::isnan(points[i].x())) continue;
      points[kept] = points[i];
      if (intensity.present) intensities[kept] = intensities[i];
      if (ring.present) rings[kept] = rings[i];
      if (time.present) times[kept] = times[i];
      ++kept;
    }
    dropped += n - kept;
    cloud.points.resize(kept);
    if (intensity.present) cloud.intensities.resize(kept);
    if (ring.present) cloud.rings.resize(kept);
    if (time.present) cloud.times.resize(kept);
  }
  return Status::ok();
}

std::vector<std::string> describe_packed_cloud(const PackedCloud& packed, const PointTimeOptions& options) {
  std::vector<std::string> lines;
  std::string fields = "fields";
  for (const PointFieldSpec& f : packed.fields) {
    fields += " " + f.name + "(" + type_name(f.datatype) + (f.count > 1 ? " x" + std::to_string(f.count) : "") + ")";
  }
  lines.push_back(fields + ", " + std::to_string(packed.width) + " x " + std::to_string(packed.height) + " points of " +
                  std::to_string(packed.point_step) + " bytes");
  if (!layout_fits(packed)) {
    lines.push_back("the layout does not fit the message's " + std::to_string(packed.data_size) + " bytes");
    return lines;
  }
  Reader time;
  std::string name;
  if (!find_time(packed, options, "", time, name) || !time.present) {
    lines.push_back("no per-point time (point_time: none): the scan is taken as one instant");
    return lines;
  }
  const TimeScale scale = time_scale(packed, time);
  const bool integer = scale.to_seconds != 1.0;
  const double to_seconds = scale.to_seconds;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for_each_value(packed, time, [&](std::size_t, auto v) {
    const double t = static_cast<double>(v) * to_seconds;
    if (!std::isfinite(t)) return;
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  });
  const bool absolute = scale.absolute;
  char text[256];
  if (absolute) {
    std::snprintf(text, sizeof(text),
                  "per-point time: %s, %s absolute %s; %.1f .. %.1f ms from the header stamp (the stamp marks the sweep's %s)",
                  name.c_str(), type_name(time.datatype), integer ? "nanoseconds" : "seconds", 1e3 * (lo - packed.stamp),
                  1e3 * (hi - packed.stamp), hi - packed.stamp < 0.5 * (hi - lo) ? "end" : "start");
  } else {
    std::snprintf(text, sizeof(text),
                  "per-point time: %s, %s %s relative to the header stamp; %.1f .. %.1f ms in the first message", name.c_str(),
                  type_name(time.datatype), integer ? "nanoseconds" : "seconds", 1e3 * lo, 1e3 * hi);
  }
  lines.push_back(text);
  if (!absolute && hi <= 0.0 && lo < 0.0) lines.push_back("times are before the stamp: it marks the sweep's end");
  return lines;
}

std::optional<PointLayout> point_layout_named(const std::string& name) {
  if (name == "compact") return PointLayout::kCompact;
  if (name == "ouster") return PointLayout::kOuster;
  if (name == "velodyne") return PointLayout::kVelodyne;
  return std::nullopt;
}

PackedCloud packed_layout(const PointCloud& cloud, PointLayout layout) {
  using F = PointFieldSpec;
  PackedCloud packed;
  packed.stamp = cloud.stamp;
  packed.height = 1;
  packed.width = static_cast<std::uint32_t>(cloud.size());
  packed.fields = {{"x", 0, F::kFloat32, 1}, {"y", 4, F::kFloat32, 1}, {"z", 8, F::kFloat32, 1}};
  if (layout == PointLayout::kOuster) {
    packed.fields.insert(packed.fields.end(), {{"intensity", 16, F::kFloat32, 1},
                                               {"t", 20, F::kUint32, 1},
                                               {"reflectivity", 24, F::kUint16, 1},
                                               {"ring", 26, F::kUint16, 1},
                                               {"ambient", 28, F::kUint16, 1},
                                               {"range", 32, F::kUint32, 1}});
    packed.point_step = 48;
  } else if (layout == PointLayout::kVelodyne) {
    packed.fields.insert(packed.fields.end(),
                         {{"intensity", 16, F::kFloat32, 1}, {"ring", 20, F::kUint16, 1}, {"time", 24, F::kFloat32, 1}});
    packed.point_step = 32;
  } else {
    std::uint32_t step = 12;
    if (cloud.has_times()) packed.fields.push_back({"time", (step += 4) - 4, F::kFloat32, 1});
    if (cloud.has_intensities()) packed.fields.push_back({"intensity", (step += 4) - 4, F::kFloat32, 1});
    if (cloud.has_rings()) packed.fields.push_back({"ring", (step += 2) - 2, F::kUint16, 1});
    packed.point_step = (step + 3u) & ~3u;
  }
  packed.row_step = packed.point_step * packed.width;
  return packed;
}

Status pack_points(const PointCloud& cloud, PointLayout layout, const PackedCloud& packed, std::uint8_t* out,
                   const std::string& where) {
  std::memset(out, 0, packed.row_step);  // padding and the channels the cloud lacks
  const auto offset_of = [&](const char* name) {
    for (const PointFieldSpec& f : packed.fields)
      if (f.name == name) return static_cast<std::int64_t>(f.offset);
    return std::int64_t{-1};
  };
  const std::int64_t time_at = offset_of(layout == PointLayout::kOuster ? "t" : "time");
  const std::int64_t intensity_at = offset_of("intensity"), ring_at = offset_of("ring"), range_at = offset_of("range");
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    std::uint8_t* p = out + i * packed.point_step;
    std::memcpy(p, cloud.points[i].data(), 12);
    if (cloud.has_intensities() && intensity_at >= 0) std::memcpy(p + intensity_at, &cloud.intensities[i], 4);
    if (cloud.has_rings() && ring_at >= 0) std::memcpy(p + ring_at, &cloud.rings[i], 2);
    if (cloud.has_times() && time_at >= 0) {
      if (layout != PointLayout::kOuster) {
        std::memcpy(p + time_at, &cloud.times[i], 4);
      } else {
        const double ns = std::round(1e9 * static_cast<double>(cloud.times[i]));
        if (!(ns >= 0.0 && ns <= 4294967295.0))
          return Status::error(Status::Code::kInvalidArgument,
                               where + ": point " + std::to_string(i) + " is " + std::to_string(cloud.times[i]) +
                                   " s from the stamp: the Ouster layout's t (uint32 ns) holds 0 to 4.29 s after it");
        const auto t = static_cast<std::uint32_t>(ns);
        std::memcpy(p + time_at, &t, 4);
      }
    }
    if (range_at >= 0) {
      const double r = std::round(1e3 * cloud.points[i].cast<double>().norm());
      const std::uint32_t mm = r >= 0.0 && r <= 4294967295.0 ? static_cast<std::uint32_t>(r) : 0;  // 0: no return
      std::memcpy(p + range_at, &mm, 4);
    }
  }
  return Status::ok();
}

}  // namespace tether
