#include <tether/recorded_topics.hpp>

#include <tether/log.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace tether {

void StaticTransforms::add(const std::string& parent, const std::string& child, const Isometry3& T_parent_child) {
  for (Edge& e : edges_) {
    if ((e.parent == parent && e.child == child) || (e.parent == child && e.child == parent)) {
      e = {parent, child, T_parent_child};
      return;
    }
  }
  edges_.push_back({parent, child, T_parent_child});
}

std::optional<Isometry3> StaticTransforms::lookup(const std::string& target, const std::string& source) const {
  // Breadth-first from the target: T_target_frame for every frame reached.
  std::map<std::string, Isometry3> reached = {{target, Isometry3::Identity()}};
  std::vector<std::string> frontier = {target};
  while (!frontier.empty() && reached.count(source) == 0) {
    std::vector<std::string> next;
    for (const std::string& frame : frontier) {
      const Isometry3 T_target_frame = reached.at(frame);
      for (const Edge& e : edges_) {
        if (e.parent == frame && reached.count(e.child) == 0) {
          reached.emplace(e.child, T_target_frame * e.T_parent_child);
          next.push_back(e.child);
        } else if (e.child == frame && reached.count(e.parent) == 0) {
          reached.emplace(e.parent, T_target_frame * e.T_parent_child.inverse());
          next.push_back(e.parent);
        }
      }
    }
    frontier = std::move(next);
  }
  const auto it = reached.find(source);
  if (it == reached.end()) return std::nullopt;
  return it->second;
}

std::vector<std::string> StaticTransforms::describe() const {
  std::vector<std::string> lines;
  for (const Edge& e : edges_) {
    const Vector3 t = e.T_parent_child.translation();
    char text[160];
    std::snprintf(text, sizeof(text), " (%.3f, %.3f, %.3f) m", t.x(), t.y(), t.z());
    lines.push_back(e.parent + " -> " + e.child + text);
  }
  return lines;
}

Isometry3 child_to_imu(const StaticTransforms& tf, const std::string& child, const std::string& imu_frame,
                       const std::string& where, const std::string& tf_topic, bool& warned) {
  if (child.empty() || imu_frame.empty() || child == imu_frame) return Isometry3::Identity();
  if (const auto T = tf.lookup(child, imu_frame)) return *T;
  if (!warned) {
    warned = true;
    spdlog::warn("{}: the reference's frame '{}' is not connected to the IMU's '{}' by {}: taken as the IMU's", where, child,
                 imu_frame, tf_topic);
  }
  return Isometry3::Identity();
}

bool file_starts_with(const std::string& path, const std::string& magic) {
  std::ifstream in(path, std::ios::binary);
  std::string head(magic.size(), '\0');
  return in && in.read(head.data(), static_cast<std::streamsize>(head.size())) && head == magic;
}

std::uint64_t file_size(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(path, ec)) {
    const std::uintmax_t size = fs::file_size(path, ec);
    return ec ? 0 : size;
  }
  std::uint64_t total = 0;
  for (const auto& entry : fs::directory_iterator(path, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const std::uintmax_t size = entry.file_size(ec);
    if (!ec) total += size;
  }
  return total;
}

std::vector<std::string> recording_notes(const std::vector<std::string>& clouds, const std::vector<std::string>& imus,
                                         const std::vector<std::string>& references) {
  std::vector<std::string> notes;
  auto list = [](const std::vector<std::string>& topics) {
    std::string out;
    for (const std::string& t : topics) out += (out.empty() ? "" : ", ") + t;
    return out;
  };
  if (clouds.empty()) {
    notes.push_back("no PointCloud2 topic: nothing to localize with (raw sensor packets must be decoded into clouds first)");
  } else if (clouds.size() > 1) {
    notes.push_back("several PointCloud2 topics (" + list(clouds) + "): points_topic chooses one");
  }
  if (imus.empty()) {
    notes.push_back("no Imu topic: set imu_topic: none to localize with the scans alone");
  } else if (imus.size() > 1) {
    notes.push_back("several Imu topics (" + list(imus) + "): imu_topic chooses one");
  }
  if (!references.empty())
    notes.push_back("reference poses on " + list(references) + ": reference_topic makes them the run's ground truth");
  return notes;
}

double accelerometer_scale(std::vector<double> norms) {
  norms.erase(std::remove_if(norms.begin(), norms.end(), [](double n) { return !std::isfinite(n); }), norms.end());
  if (norms.size() > kAccelerometerUnitSamples) norms.resize(kAccelerometerUnitSamples);
  if (norms.empty()) return 1.0;
  const auto middle = norms.begin() + static_cast<std::ptrdiff_t>(norms.size() / 2);
  std::nth_element(norms.begin(), middle, norms.end());
  return *middle > 0.5 && *middle < 2.0 ? kStandardGravity : 1.0;
}

Status choose_topic(const std::map<std::string, std::string>& topics, const std::vector<std::string>& types,
                    const std::string& key, const std::string& where, std::string& topic, bool required) {
  std::string listing, wanted;
  for (const std::string& type : types) wanted += (wanted.empty() ? "" : " or ") + type;
  std::vector<std::string> matching;
  for (const auto& [name, type] : topics) {
    listing += "\n  " + name + " (" + type + ")";
    if (std::find(types.begin(), types.end(), type) != types.end()) matching.push_back(name);
  }
  if (!topic.empty()) {
    const auto it = topics.find(topic);
    if (it == topics.end())
      return Status::error(Status::Code::kNotFound,
                           where + ": " + key + " '" + topic + "' is not in the bag; its topics:" + listing);
    if (std::find(types.begin(), types.end(), it->second) == types.end())
      return Status::error(Status::Code::kInvalidArgument,
                           where + ": " + key + " '" + topic + "' is " + it->second + ", not " + wanted);
    return Status::ok();
  }
  if (matching.size() == 1) {
    topic = matching.front();
    return Status::ok();
  }
  if (matching.empty()) {
    if (!required) return Status::ok();
    return Status::error(Status::Code::kNotFound, where + ": no " + wanted + " topic in the bag; its topics:" + listing);
  }
  std::string names;
  for (const std::string& m : matching) names += "\n  " + m;
  return Status::error(Status::Code::kInvalidArgument, where + ": " + std::to_string(matching.size()) + " " + wanted +
                                                           " topics; set `" + key + "` to one of them:" + names);
}

bool StampOrderedEvents::Pending::operator>(const Pending& o) const {
  if (stamp != o.stamp) return stamp > o.stamp;
  if (rank != o.rank) return rank > o.rank;
  return sequence > o.sequence;
}

bool StampOrderedEvents::push(Event event) {
  const double stamp = stamp_of(event);
  if (stamp < last_out_) {  // later than the window allowed
    ++late_;
    return false;
  }
  // At equal stamps: IMU samples first, then the scan, then its reference pose (as every source).
  const int rank = std::holds_alternative<ImuSample>(event) ? 0 : std::holds_alternative<Scan>(event) ? 1 : 2;
  newest_ = std::max(newest_, stamp);
  pending_.push(Pending{stamp, rank, sequence_++, std::move(event)});
  return true;
}

bool StampOrderedEvents::ready(bool at_end) const {
  return !pending_.empty() && (at_end || newest_ - pending_.top().stamp > window_);
}

bool StampOrderedEvents::pop(Event& event) {
  if (pending_.empty()) return false;
  Pending top = pending_.top();  // never late: push() let nothing in stamped before last_out_
  pending_.pop();
  last_out_ = top.stamp;
  if (auto* scan = std::get_if<Scan>(&top.event)) scan->index = scans_out_++;
  event = std::move(top.event);
  return true;
}

}  // namespace tether
