#include "scenario.hpp"

#include <tether/io.hpp>
#include <tether/params.hpp>
#include <tether/pose_config.hpp>

#include <cmath>
#include <filesystem>
#include <sstream>

namespace tether::sim {

namespace {

constexpr double kDeg = M_PI / 180.0;

std::string format_number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Every map in a scenario lists its keys; anything else is a typo worth stopping for.
void allow_keys(const Config& node, const std::vector<std::string>& keys) {
  if (!node.is_map()) throw ConfigError(node.location(), "expected a map");
  for (const std::string& key : node.keys()) {
    bool known = false;
    for (const std::string& k : keys) known |= k == key;
    if (known) continue;
    std::string reason = "unknown key '" + key + "'";
    if (auto guess = did_you_mean(key, keys)) reason += " (did you mean '" + *guess + "'?)";
    throw ConfigError(node[key].location(), reason);
  }
}

double number(const Config& node, const std::string& key, double fallback, double lo, double hi) {
  if (!node.has(key)) return fallback;
  const double v = node.get<double>(key);
  if (!std::isfinite(v) || v < lo || v > hi) {
    throw ConfigError(node[key].location(),
                      "must be in [" + format_number(lo) + ", " + format_number(hi) + "], got " + node[key].scalar());
  }
  return v;
}

int integer(const Config& node, const std::string& key, int fallback, int lo, int hi) {
  if (!node.has(key)) return fallback;
  const int v = node.get<int>(key);
  if (v < lo || v > hi) {
    throw ConfigError(node[key].location(),
                      "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + node[key].scalar());
  }
  return v;
}

std::vector<double> numbers(const Config& node, std::size_t size_min, std::size_t size_max) {
  const std::vector<double> v = node.as<std::vector<double>>();
  if (v.size() < size_min || v.size() > size_max) {
    const std::string expected =
        size_min == size_max ? std::to_string(size_min) : std::to_string(size_min) + " to " + std::to_string(size_max);
    throw ConfigError(node.location(), "expected " + expected + " numbers, got " + std::to_string(v.size()));
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) throw ConfigError(node[i].location(), "must be a finite number");
  }
  return v;
}

Vector3 vector3(const Config& node) {
  const std::vector<double> v = numbers(node, 3, 3);
  return Vector3(v[0], v[1], v[2]);
}

Rect rect(const Config& node) {
  allow_keys(node, {"min", "max", "label"});
  const std::vector<double> lo = numbers(node["min"], 2, 2), hi = numbers(node["max"], 2, 2);
  if (hi[0] <= lo[0] || hi[1] <= lo[1]) throw ConfigError(node["max"].location(), "must be greater than min in x and y");
  return Rect{lo[0], lo[1], hi[0], hi[1]};
}

// A pose as every tether file writes it (pose_from_config), or { xyz: [...], rpy_deg: [...] } (m, degrees).
Isometry3 transform(const Config& node) {
  Isometry3 T = Isometry3::Identity();
  if (node.is_sequence()) return pose_from_config(node);
  allow_keys(node, {"xyz", "rpy_deg"});
  if (node.has("xyz")) T.translation() = vector3(node["xyz"]);
  if (node.has("rpy_deg")) {
    const Vector3 rpy = vector3(node["rpy_deg"]) * kDeg;
    T.linear() = (Eigen::AngleAxisd(rpy.z(), Vector3::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Vector3::UnitY()) *
                  Eigen::AngleAxisd(rpy.x(), Vector3::UnitX()))
                     .toRotationMatrix();
  }
  return T;
}

void parse_world(const Config& node, WorldSettings& w) {
  std::string type;
  if (node.is_scalar()) {
    type = node.as<std::string>();
  } else {
    allow_keys(node, {"type", "path", "resolution", "ground_z", "layout_seed", "extent", "ground_amplitude"});
    type = node.get<std::string>("type");
    if (node.has("path")) w.path = node.resolve_path(node.get<std::string>("path"));
    w.resolution = number(node, "resolution", w.resolution, 0.01, 5.0);
    w.ground_z = number(node, "ground_z", w.ground_z, -1e4, 1e4);
    if (node.has("layout_seed")) w.layout_seed = static_cast<std::uint64_t>(integer(node, "layout_seed", 7, 0, 1 << 30));
    if (node.has("extent")) w.extent = rect(node["extent"]);
    w.ground_amplitude = number(node, "ground_amplitude", w.ground_amplitude, 0.0, 10.0);
  }
  if (type.rfind("map:", 0) == 0) {
    w.path = node.resolve_path(type.substr(4));
    type = "map";
  }
  if (type != "indoor" && type != "campus" && type != "map") {
    const Config where = node.is_scalar() ? node : node["type"];
    std::string reason = "unknown world '" + type + "' (indoor, campus or map:PATH)";
    throw ConfigError(where.location(), reason);
  }
  if (type == "map" && w.path.empty())
    throw ConfigError(node.location(), "a map world needs a point cloud: path: FILE or type: map:FILE");
  w.type = type;
}

void parse_sensor(const Config& node, Scenario& s) {
  const std::string model = node.is_scalar() ? node.as<std::string>() : node.get<std::string>("type");
  if (!make_sensor_settings(model, s.sensor)) {
    const Config where = node.is_scalar() ? node : node["type"];
    std::string reason = "unknown sensor '" + model + "' (kinect, mid360, vlp16, os128)";
    if (auto guess = did_you_mean(model, {"kinect", "mid360", "vlp16", "os128"})) reason += "; did you mean '" + *guess + "'?";
    throw ConfigError(where.location(), reason);
  }
  if (node.is_scalar()) return;
  allow_keys(node, {"type", "rate", "min_range", "max_range", "range_noise", "range_noise_per_m", "dropout", "columns", "rows",
                    "points_per_frame", "h_fov_deg", "v_min_deg", "v_max_deg", "intensity", "rings", "T_imu_lidar"});
  SensorSettings& c = s.sensor;
  c.rate = number(node, "rate", c.rate, 0.5, 100.0);
  c.min_range = number(node, "min_range", c.min_range, 0.0, 100.0);
  c.max_range = number(node, "max_range", c.max_range, 0.1, 1000.0);
  if (c.max_range <= c.min_range) throw ConfigError(node["max_range"].location(), "must be greater than min_range");
  c.range_noise = number(node, "range_noise", c.range_noise, 0.0, 1.0);
  c.range_noise_per_m = number(node, "range_noise_per_m", c.range_noise_per_m, 0.0, 0.1);
  c.dropout = number(node, "dropout", c.dropout, 0.0, 1.0);
  c.columns = integer(node, "columns", c.columns, 1, 8192);
  c.rows = integer(node, "rows", c.rows, 1, 1024);
  c.points_per_frame = integer(node, "points_per_frame", c.points_per_frame, 1, 2000000);
  c.h_fov_deg = number(node, "h_fov_deg", c.h_fov_deg, 1.0, 170.0);
  c.v_min_deg = number(node, "v_min_deg", c.v_min_deg, -89.0, 89.0);
  c.v_max_deg = number(node, "v_max_deg", c.v_max_deg, -89.0, 89.0);
  if (c.v_max_deg <= c.v_min_deg) throw ConfigError(node.location(), "v_max_deg must be greater than v_min_deg");
  if (node.has("intensity")) c.intensity = node.get<bool>("intensity");
  if (node.has("rings")) c.rings = node.get<bool>("rings");
  if (node.has("T_imu_lidar")) s.T_imu_lidar = transform(node["T_imu_lidar"]);
}

// A recorded file named at `key`: relative to the scenario file; missing or unreadable is an error
// at that key, with the reader's file:line reason.
std::string existing_file(const Config& node, const std::string& key) {
  const std::string path = std::filesystem::path(node.resolve_path(node.get<std::string>(key))).lexically_normal().string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw ConfigError(node[key].location(), "no such file: " + path);
  return path;
}

void parse_imu(const Config& node, Scenario& s) {
  ImuSettings& m = s.imu;
  if (node.has("file")) {
    // The recording is the IMU: its noise, biases, rate and gravity are the real ones.
    allow_keys(node, {"file"});
    m.file = existing_file(node, "file");
    Result<std::vector<ImuSample>> samples = read_imu_csv(m.file);
    if (!samples) throw ConfigError(node["file"].location(), samples.status().message());
    if (samples.value().size() < 2) throw ConfigError(node["file"].location(), m.file + ": fewer than two samples");
    m.recorded = std::move(samples.value());
    const double span = m.recorded.back().stamp - m.recorded.front().stamp;
    m.rate = static_cast<double>(m.recorded.size() - 1) / span;
    return;
  }
  allow_keys(node, {"rate", "acc_noise", "gyro_noise", "acc_bias_rw", "gyro_bias_rw", "acc_bias", "gyro_bias", "acc_range",
                    "gyro_range", "gravity", "noise", "file"});
  m.rate = number(node, "rate", m.rate, 1.0, 10000.0);
  m.acc_noise = number(node, "acc_noise", m.acc_noise, 0.0, 10.0);
  m.gyro_noise = number(node, "gyro_noise", m.gyro_noise, 0.0, 10.0);
  m.acc_bias_rw = number(node, "acc_bias_rw", m.acc_bias_rw, 0.0, 10.0);
  m.gyro_bias_rw = number(node, "gyro_bias_rw", m.gyro_bias_rw, 0.0, 10.0);
  if (node.has("acc_bias")) m.acc_bias = vector3(node["acc_bias"]);
  if (node.has("gyro_bias")) m.gyro_bias = vector3(node["gyro_bias"]);
  m.acc_range = number(node, "acc_range", m.acc_range, 0.0, 1e4);
  m.gyro_range = number(node, "gyro_range", m.gyro_range, 0.0, 1e3);
  m.gravity = number(node, "gravity", m.gravity, 0.0, 100.0);
  if (node.has("noise")) s.imu_noise = node.get<bool>("noise");
}

void parse_map(const Config& node, MapSettings& m) {
  allow_keys(node, {"spacing", "noise", "keep", "remove", "missing_objects", "phantom_objects", "defect_radius"});
  m.spacing = number(node, "spacing", m.spacing, 0.01, 10.0);
  m.noise = number(node, "noise", m.noise, 0.0, 1.0);
  if (node.has("keep")) m.keep = rect(node["keep"]);
  if (node.has("remove")) {
    const Config list = node["remove"];
    if (!list.is_sequence()) throw ConfigError(list.location(), "expected a list of { min: [x, y], max: [x, y] }");
    for (std::size_t i = 0; i < list.size(); ++i) {
      RegionSpec r;
      r.rect = rect(list[i]);
      r.label = list[i].get_or<std::string>("label", "unmapped");
      m.remove.push_back(r);
    }
  }
  m.missing_objects = integer(node, "missing_objects", m.missing_objects, 0, 10000);
  m.phantom_objects = integer(node, "phantom_objects", m.phantom_objects, 0, 10000);
  m.defect_radius = number(node, "defect_radius", m.defect_radius, 0.0, 1000.0);
}

WaypointSpec waypoint(const Config& node) {
  WaypointSpec w;
  if (node.is_sequence()) {
    const std::vector<double> v = numbers(node, 2, 2);
    w.xy = Eigen::Vector2d(v[0], v[1]);
    return w;
  }
  allow_keys(node, {"xy", "height", "speed", "turn_rate", "yaw_deg", "accel", "wait"});
  const std::vector<double> xy = numbers(node["xy"], 2, 2);
  w.xy = Eigen::Vector2d(xy[0], xy[1]);
  if (node.has("height")) w.height = number(node, "height", 1.0, 0.0, 100.0);
  if (node.has("speed")) w.speed = number(node, "speed", 1.0, 0.01, 30.0);
  if (node.has("turn_rate")) w.turn_rate = number(node, "turn_rate", 1.0, 0.01, 20.0);
  if (node.has("yaw_deg")) w.yaw = number(node, "yaw_deg", 0.0, -720.0, 720.0) * kDeg;
  if (node.has("accel")) w.accel = number(node, "accel", 1.0, 0.01, 50.0);
  w.wait = number(node, "wait", 0.0, 0.0, 3600.0);
  return w;
}

// trajectory: { file: TUM, offset, yaw_deg, start, duration, level }: the TUM poses are read and
// checked here; the spline through them is fitted by the simulator.
void parse_recorded_trajectory(const Config& node, RecordedTrajectory& r) {
  allow_keys(node, {"file", "offset", "yaw_deg", "start", "duration", "level"});
  r.file = existing_file(node, "file");
  Result<std::vector<ReferencePose>> poses = read_tum(r.file);
  if (!poses) throw ConfigError(node["file"].location(), poses.status().message());
  r.poses = std::move(poses.value());
  if (r.poses.size() < 4) throw ConfigError(node["file"].location(), r.file + ": fewer than four poses");
  for (std::size_t i = 1; i < r.poses.size(); ++i) {
    if (!(r.poses[i].stamp > r.poses[i - 1].stamp)) {
      throw ConfigError(node["file"].location(), r.file + ": pose " + std::to_string(i + 1) + ": stamps must increase");
    }
  }
  if (node.has("offset")) r.offset = vector3(node["offset"]);
  r.yaw = number(node, "yaw_deg", 0.0, -720.0, 720.0) * kDeg;
  const double span = r.poses.back().stamp - r.poses.front().stamp;
  r.start = number(node, "start", 0.0, 0.0, 1e6);
  if (r.start >= span) throw ConfigError(node["start"].location(), "the file holds " + format_number(span) + " s only");
  r.duration = number(node, "duration", 0.0, 0.0, 1e6);
  if (r.start + r.duration > span + 1e-6) {
    throw ConfigError(node["duration"].location(), "start + duration is past the file's end (" + format_number(span) + " s)");
  }
  if (node.has("level")) r.level = node.get<bool>("level");
}

void parse_trajectory(const Config& node, TrajectorySettings& t) {
  if (node.has("file")) {
    parse_recorded_trajectory(node, t.recorded);
    return;
  }
  allow_keys(node, {"start", "height", "speed", "turn_rate", "accel", "yaw_accel", "idle_start", "idle_end", "knot_dt", "sway",
                    "waypoints", "file"});
  if (node.has("start")) {
    const std::vector<double> v = numbers(node["start"], 2, 3);
    t.start_xy = Eigen::Vector2d(v[0], v[1]);
    t.start_yaw = v.size() > 2 ? v[2] * kDeg : 0.0;
  }
  t.height = number(node, "height", t.height, 0.0, 100.0);
  t.speed = number(node, "speed", t.speed, 0.01, 30.0);
  t.turn_rate = number(node, "turn_rate", t.turn_rate, 0.01, 20.0);
  t.accel = number(node, "accel", t.accel, 0.01, 20.0);
  t.yaw_accel = number(node, "yaw_accel", t.yaw_accel, 0.01, 100.0);
  t.idle_start = number(node, "idle_start", t.idle_start, 0.0, 3600.0);
  t.idle_end = number(node, "idle_end", t.idle_end, 0.0, 3600.0);
  t.knot_dt = number(node, "knot_dt", t.knot_dt, 0.005, 0.5);
  t.sway = number(node, "sway", t.sway, 0.0, 10.0);
  if (node.has("waypoints")) {
    const Config list = node["waypoints"];
    if (!list.is_sequence()) throw ConfigError(list.location(), "expected a list of waypoints ([x, y] or { xy: [x, y], ... })");
    for (std::size_t i = 0; i < list.size(); ++i) t.waypoints.push_back(waypoint(list[i]));
  }
}

void parse_challenges(const Config& list, std::vector<ChallengeSpec>& out) {
  if (!list.is_sequence()) throw ConfigError(list.location(), "expected a list of { type: ..., start: s, end: s }");
  const std::vector<std::string> types = {"quick_motion", "shaking", "blackout", "degeneration"};
  for (std::size_t i = 0; i < list.size(); ++i) {
    const Config node = list[i];
    allow_keys(node, {"type", "start", "end", "label", "speed", "turn_rate", "rate", "max_range", "imu"});
    ChallengeSpec c;
    c.type = node.get<std::string>("type");
    bool known = false;
    for (const std::string& t : types) known |= t == c.type;
    if (!known) {
      std::string reason = "unknown challenge '" + c.type +
                           "' (quick_motion, shaking, blackout (imu: false also darkens the IMU: a kidnapping), degeneration)";
      if (auto guess = did_you_mean(c.type, types)) reason += "; did you mean '" + *guess + "'?";
      throw ConfigError(node["type"].location(), reason);
    }
    c.start = node.get<double>("start");
    c.end = node.get<double>("end");
    if (c.start < 0.0) throw ConfigError(node["start"].location(), "must be >= 0");
    if (c.end <= c.start) throw ConfigError(node["end"].location(), "must be greater than start");
    c.label = node.get_or<std::string>("label", c.type);
    c.speed = number(node, "speed", c.speed, 0.01, 30.0);
    c.turn_rate = number(node, "turn_rate", c.turn_rate, 0.0, 20.0);
    c.rate = number(node, "rate", c.rate, 0.0, 50.0);
    c.max_range = number(node, "max_range", c.max_range, 0.0, 1000.0);
    if (node.has("imu")) {
      if (c.type != "blackout") throw ConfigError(node["imu"].location(), "only a blackout can darken the IMU (imu: false)");
      c.imu = node.get<bool>("imu");
    }
    out.push_back(c);
  }
}

}  // namespace

Scenario parse_scenario(const Config& root) {
  allow_keys(root, {"name", "description", "seed", "start_stamp", "duration", "world", "sensor", "imu", "map", "trajectory",
                    "challenges"});
  Scenario s;
  s.name = root.get_or<std::string>("name", "scenario");
  s.description = root.get_or<std::string>("description", "");
  if (root.has("seed")) {
    const long long seed = root.get<long long>("seed");
    if (seed < 0) throw ConfigError(root["seed"].location(), "must be >= 0");
    s.seed = static_cast<std::uint64_t>(seed);
  }
  s.start_stamp = number(root, "start_stamp", 0.0, 0.0, 1e10);
  s.duration = number(root, "duration", 0.0, 0.0, 1e6);
  if (!root.has("world")) throw ConfigError(root["world"].location(), "missing required key (indoor, campus or map:PATH)");
  parse_world(root["world"], s.world);
  if (!root.has("sensor")) throw ConfigError(root["sensor"].location(), "missing required key (kinect, mid360, vlp16, os128)");
  parse_sensor(root["sensor"], s);
  if (root.has("imu")) parse_imu(root["imu"], s);
  if (s.world.type == "campus") s.map.spacing = 0.25;
  if (root.has("map")) parse_map(root["map"], s.map);
  if (root.has("trajectory")) parse_trajectory(root["trajectory"], s.trajectory);
  if (s.trajectory.waypoints.empty() && s.trajectory.recorded.file.empty() && s.duration <= 0.0) {
    throw ConfigError(root["duration"].location(), "a scenario without waypoints needs a duration");
  }
  if (root.has("challenges")) parse_challenges(root["challenges"], s.challenges);
  if (!s.imu.file.empty() && s.trajectory.recorded.file.empty()) {
    // A recording's motion is its own: simulated scans along another route would contradict it.
    throw ConfigError(root["imu"]["file"].location(), "a recorded IMU needs the trajectory it was recorded on (trajectory.file)");
  }
  if (s.trajectory.recorded.level && s.imu.recorded.empty()) {
    throw ConfigError(root["trajectory"]["level"].location(), "levelling takes gravity from a recorded IMU (imu.file)");
  }
  if (!s.trajectory.recorded.file.empty()) {
    for (std::size_t i = 0; i < s.challenges.size(); ++i) {
      const std::string& type = s.challenges[i].type;
      if (type == "quick_motion" || type == "shaking") {
        throw ConfigError(root["challenges"][i]["type"].location(),
                          type + " overlays the waypoint route; a recorded trajectory is played as it is");
      }
    }
  }
  return s;
}

}  // namespace tether::sim
