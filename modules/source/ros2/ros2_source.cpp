// source/ros2: live scans and IMU samples from ROS 2 topics, over Cyclone DDS as a ROS 2 node's
// rmw (rmw_cyclonedds, Humble/Jazzy) would subscribe: no ROS 2 installation needed
// (ros2_common/ros2_dds.hpp). The same semantics as source/ros1:
//  - points: sensor_msgs/msg/PointCloud2, decoded by the SDK's decode_packed_cloud (the drivers'
//    per-point time fields, `point_time`, `stamp_at`), as the bag sources do;
//  - IMU: sensor_msgs/msg/Imu, the accelerometer in m/s^2 or g (`acc_unit`; auto: the first
//    samples tell);
//  - a thread of its own takes the samples as they arrive and queues the events; next() hands
//    them to the pipeline in stamp order: an event is released once the other stream has caught
//    up with it (or `reorder_window` later, when that stream is silent);
//  - falling behind, late messages and streams that start over: as source/ros1;
//  - an operator's pose on `initial_pose_topic` goes out as the session's initial_pose event;
//  - the extrinsic from /tf_static (transient local, as tf2_ros's static broadcaster publishes);
//  - the end: the run's stop (Ctrl-C, SIGTERM) or `end_after_idle` seconds without a message.
// QoS: the sensor data profile (best effort, keep last `points_queue` / `imu_queue`), which a
// reliable publisher matches too; `sensor_qos: reliable` asks reliable publishers for every
// message.
// The relocalize service (`relocalize_service`, std_srvs/srv/Trigger; ~/relocalize: the node's
// own, /tether_source/relocalize) answers as rmw_cyclonedds serves a ROS 2 service: requests on
// rq/<service>Request, the reply on rr/<service>Reply with the request's identity (the client's
// writer id and sequence number) in front, reliable, keep all; its two endpoints carry the
// `serviceid=` USER_DATA by which a ROS 2 client on rmw_cyclonedds knows the service is there, and
// a reply waits (100 ms at most, as rmw_cyclonedds's) for the reader of a client that names
// itself (`clientid=`). As source/ros1's service, it only hands the request on to the session
// (the session's relocalize event, ahead of the data): success means asked, and whether the
// session can re-localize (it needs a `global:` localizer), it says in its log.
#include <tether/live_queue.hpp>
#include <tether/log.hpp>
#include <tether/point_fields.hpp>
#include <tether/pose_config.hpp>
#include <tether/recorded_topics.hpp>
#include <tether/settings_table.hpp>
#include <tether/source.hpp>

#include <ros2_dds.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

namespace tether {
namespace {

struct Ros2SourceSettings : ros2::NodeSettings, LiveTopicSettings {
  Ros2SourceSettings() { node_name = "tether_source"; }
  std::string sensor_qos = "best_effort";
  std::string sensor_durability = "volatile";
  std::string relocalize_service = "~/relocalize";  ///< "~/": in the node's name; "": none
};

class Ros2Source : public Source {
 public:
  static const SettingsTable<Ros2SourceSettings>& settings_table() {
    using S = Ros2SourceSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      ros2::add_node_keys(t);
      t.add_enum("sensor_qos", std::vector<std::string>{"best_effort", "reliable"},
                 "QoS reliability of the points and IMU readers (ROS 2's sensor data profile: best_effort)", &S::sensor_qos);
      t.add_enum("sensor_durability", std::vector<std::string>{"volatile", "transient_local"},
                 "QoS durability of the points and IMU readers (transient_local: a transient local publisher's history "
                 "too)",
                 &S::sensor_durability);
      add_live_topic_keys(t, RosVersion::kRos2);
      t.add("relocalize_service", "",
            "std_srvs/srv/Trigger service that asks the session for a re-localization (~/relocalize: "
            "/<node_name>/relocalize; \"\": none)",
            &S::relocalize_service);
      return t;
    }();
    return table;
  }

  ~Ros2Source() override {
    quit_ = true;
    if (thread_.joinable()) thread_.join();
    if (participant_ > 0) dds_delete(participant_);
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    LiveQueueOptions options;
    if (Status s = pose_parameter(params, "base_in_imu", s_.base_in_imu, options.T_imu_base); !s) return s;
    const auto invalid = [&](const std::string& key, const std::string& why) {
      return Status::error(Status::Code::kInvalidArgument, params[key].location().to_string() + ": " + why);
    };
    const auto topic_name = [&](const std::string& key, const std::string& value, std::string& name) {
      name = ros2::dds_topic_name(value);
      return name.empty() ? invalid(key, "'" + value + "' is not a ROS 2 topic name") : Status::ok();
    };
    std::string points, imu, tf_static, initial_pose;
    if (Status s = topic_name("points_topic", s_.points_topic, points); !s) return s;
    if (s_.imu_topic != "none")
      if (Status s = topic_name("imu_topic", s_.imu_topic, imu); !s) return s;
    if (!s_.tf_static_topic.empty())
      if (Status s = topic_name("tf_static_topic", s_.tf_static_topic, tf_static); !s) return s;
    if (!s_.initial_pose_topic.empty())
      if (Status s = topic_name("initial_pose_topic", s_.initial_pose_topic, initial_pose); !s) return s;
    std::string request_topic, reply_topic;
    if (!s_.relocalize_service.empty()) {
      service_ = ros2::resolve_name(s_.relocalize_service, s_.node_name);
      std::tie(request_topic, reply_topic) = ros2::dds_service_topics(service_);
      if (request_topic.empty())
        return invalid("relocalize_service", "'" + s_.relocalize_service + "' is not a ROS 2 service name");
    }
    int domain = 0;
    if (Status s = ros2::create_node_participant(s_, params, "source/ros2", participant_, domain); !s) return s;
    info_.description = "ros2 domain " + std::to_string(domain) + " (scans on " + s_.points_topic +
                        (s_.has_imu() ? ", IMU on " + s_.imu_topic : ", no IMU") + ")";
    options.description = info_.description;
    options.stop = context.stop;
    options.lost_messages = [this] {
      dds_sample_lost_status_t lost{};
      if (points_reader_ > 0) dds_get_sample_lost_status(points_reader_, &lost);
      return static_cast<std::size_t>(lost.total_count);
    };
    options.lost_how = "lost on the way (DDS sample lost)";
    queue_.emplace(s_, std::move(options));
    const ros2::Reliability sensor = s_.sensor_qos == "reliable" ? ros2::Reliability::kReliable : ros2::Reliability::kBestEffort;
    const ros2::Durability durability =
        s_.sensor_durability == "transient_local" ? ros2::Durability::kTransientLocal : ros2::Durability::kVolatile;
    points_reader_ = make_reader(&sensor_msgs_msg_dds__PointCloud2__desc, points, sensor, durability, s_.points_queue);
    if (!imu.empty()) imu_reader_ = make_reader(&sensor_msgs_msg_dds__Imu__desc, imu, sensor, durability, s_.imu_queue);
    if (!tf_static.empty())
      tf_reader_ = make_reader(&tf2_msgs_msg_dds__TFMessage__desc, tf_static, ros2::Reliability::kReliable,
                               ros2::Durability::kTransientLocal, 100);
    if (!initial_pose.empty())
      pose_reader_ = make_reader(&geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, initial_pose,
                                 ros2::Reliability::kReliable, ros2::Durability::kVolatile, 10);
    if (!request_topic.empty()) make_service(request_topic, reply_topic);
    for (const dds_entity_t e : {points_reader_, imu_reader_, tf_reader_, pose_reader_, request_reader_, reply_writer_})
      if (e < 0)
        return Status::error(Status::Code::kIoError,
                             std::string("source/ros2: a DDS reader or writer could not be made: ") + dds_strretcode(e));
    const dds_entity_t graph =
        ros2::announce_node(participant_, s_.node_name, {points_reader_, imu_reader_, tf_reader_, pose_reader_, request_reader_},
                            {reply_writer_}, s_.distro());
    if (graph < 0) spdlog::warn("source/ros2: the node is not on the ROS 2 graph: {}", dds_strretcode(graph));
    waitset_ = dds_create_waitset(participant_);
    for (const dds_entity_t r : {points_reader_, imu_reader_, tf_reader_, pose_reader_, request_reader_})
      if (r > 0) dds_waitset_attach(waitset_, dds_create_readcondition(r, DDS_ANY_STATE), r);
    thread_ = std::thread([this] { run(); });
    if (const std::optional<Isometry3> T = queue_->wait_for_extrinsic()) info_.T_imu_lidar = *T;
    return Status::ok();
  }

  SourceInfo info() const override { return info_; }

  Status next(Event& event) override { return queue_->next(event); }

 private:
  dds_entity_t make_reader(const dds_topic_descriptor_t* type, const std::string& name, ros2::Reliability reliability,
                           ros2::Durability durability, int depth) {
    const dds_entity_t topic = dds_create_topic(participant_, type, name.c_str(), nullptr, nullptr);
    if (topic < 0) return topic;
    dds_qos_t* qos = ros2::endpoint_qos(type, s_.distro(), reliability, durability, depth);
    const dds_entity_t reader = dds_create_reader(participant_, topic, qos, nullptr);
    dds_delete_qos(qos);
    return reader;
  }

  /// The service's request reader and reply writer, as rmw_cyclonedds makes them: reliable, keep
  /// all, volatile, with one `serviceid=` USER_DATA (the request reader's GUID is the id).
  void make_service(const std::string& request_topic, const std::string& reply_topic) {
    const dds_entity_t rq =
        dds_create_topic(participant_, &std_srvs_srv_dds__Trigger_Request__desc, request_topic.c_str(), nullptr, nullptr);
    const dds_entity_t rr =
        dds_create_topic(participant_, &std_srvs_srv_dds__Trigger_Response__desc, reply_topic.c_str(), nullptr, nullptr);
    if (rq < 0 || rr < 0) {
      request_reader_ = rq < 0 ? rq : rr;
      return;
    }
    dds_qos_t* qos = ros2::ros_qos(ros2::Reliability::kReliable, ros2::Durability::kVolatile, 1);
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, DDS_LENGTH_UNLIMITED);
    dds_guid_t guid{};
    dds_get_guid(participant_, &guid);
    guid.v[15] ^= 0x5a;  // not the participant's own GUID
    const std::string user_data = ros2::service_user_data("serviceid=", guid.v);
    dds_qset_userdata(qos, user_data.data(), user_data.size());
    request_reader_ = dds_create_reader(participant_, rq, qos, nullptr);
    reply_writer_ = dds_create_writer(participant_, rr, qos, nullptr);
    dds_delete_qos(qos);
  }

  /// The USER_DATA's `clientid=...;` of the request writer `writer` ("" when it has none).
  std::string client_id(dds_instance_handle_t writer) const {
    std::string id;
    dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(request_reader_, writer);
    if (ep == nullptr) return id;
    id = client_id_in(ep->qos);
    dds_builtintopic_free_endpoint(ep);
    return id;
  }

  static std::string client_id_in(const dds_qos_t* qos) {
    void* value = nullptr;
    std::size_t size = 0;
    std::string id;
    if (qos != nullptr && dds_qget_userdata(qos, &value, &size) && value != nullptr) {
      const std::string data(static_cast<const char*>(value), size);
      const std::size_t at = data.find("clientid=");
      if (at != std::string::npos) id = data.substr(at, data.find(';', at) - at);
    }
    dds_free(value);
    return id;
  }

  /// Whether the reply writer has matched a reader of client `id` (rmw_cyclonedds's clients name
  /// theirs); waits up to 100 ms, as rmw_cyclonedds's service does.
  bool reply_reader_matched(const std::string& id) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(100);
    for (;;) {
      dds_instance_handle_t readers[64];
      const dds_return_t n = dds_get_matched_subscriptions(reply_writer_, readers, 64);
      for (dds_return_t i = 0; i < std::min<dds_return_t>(n, 64); ++i) {
        dds_builtintopic_endpoint_t* ep = dds_get_matched_subscription_data(reply_writer_, readers[i]);
        const bool same = ep != nullptr && client_id_in(ep->qos) == id;
        if (ep != nullptr) dds_builtintopic_free_endpoint(ep);
        if (same) return true;
      }
      if (std::chrono::steady_clock::now() >= until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  void serve_requests() {
    if (request_reader_ <= 0) return;
    constexpr int kBatch = 8;
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    for (;;) {
      const dds_return_t n = dds_take(request_reader_, samples, infos, kBatch, kBatch);
      if (n <= 0) return;
      std::vector<std::pair<std_srvs_srv_dds__Trigger_Request_, dds_instance_handle_t>> requests;
      for (dds_return_t i = 0; i < n; ++i)
        if (infos[i].valid_data)
          requests.emplace_back(*static_cast<const std_srvs_srv_dds__Trigger_Request_*>(samples[i]), infos[i].publication_handle);
      dds_return_loan(request_reader_, samples, n);
      for (const auto& [request, writer] : requests) answer(request, writer);
      if (n < kBatch) return;
    }
  }

  void answer(const std_srvs_srv_dds__Trigger_Request_& request, dds_instance_handle_t writer) {
    queue_->add_relocalize_request(service_);
    const std::string client = client_id(writer);
    if (!client.empty() && !reply_reader_matched(client))
      spdlog::warn("source/ros2: {}: the client's reply reader is not matched yet; replying anyway", service_);
    std_srvs_srv_dds__Trigger_Response_ reply{};
    reply.rmw_client_id = request.rmw_client_id;  // the request's identity, which the client looks for
    reply.rmw_sequence_number = request.rmw_sequence_number;
    reply.success = true;
    static const std::string kMessage = "re-localization requested: searched at the next frame (needs a `global:` localizer)";
    reply.message = ros2::c_str(kMessage);
    const dds_return_t rc = dds_write(reply_writer_, &reply);
    if (rc < 0) spdlog::warn("source/ros2: {}: the reply could not be written: {}", service_, dds_strretcode(rc));
  }

  // The DDS thread: whatever arrived, taken (loaned) and queued, until the destructor.
  void run() {
    while (!quit_) {
      dds_waitset_wait(waitset_, nullptr, 0, DDS_MSECS(50));
      take(points_reader_, [this](const void* m) { on_cloud(*static_cast<const sensor_msgs_msg_dds__PointCloud2_*>(m)); });
      take(imu_reader_, [this](const void* m) { on_imu(*static_cast<const sensor_msgs_msg_dds__Imu_*>(m)); });
      take(tf_reader_, [this](const void* m) { on_tf(*static_cast<const tf2_msgs_msg_dds__TFMessage_*>(m)); });
      take(pose_reader_,
           [this](const void* m) { on_initial_pose(*static_cast<const geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(m)); });
      serve_requests();
    }
  }

  template <class F>
  static void take(dds_entity_t reader, F on_sample) {
    if (reader <= 0) return;
    constexpr int kBatch = 32;
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    for (;;) {
      const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
      if (n <= 0) return;
      for (dds_return_t i = 0; i < n; ++i)
        if (infos[i].valid_data) on_sample(samples[i]);
      dds_return_loan(reader, samples, n);
      if (n < kBatch) return;
    }
  }

  static std::string text(const char* s) { return s == nullptr ? std::string() : std::string(s); }

  void on_cloud(const sensor_msgs_msg_dds__PointCloud2_& m) {
    PackedCloud packed;
    packed.stamp = ros2::seconds(m.header.stamp);
    packed.height = m.height;
    packed.width = m.width;
    packed.point_step = m.point_step;
    packed.row_step = m.row_step;
    packed.is_bigendian = m.is_bigendian;
    for (std::uint32_t i = 0; i < m.fields._length; ++i) {
      const sensor_msgs_msg_dds__PointField_& f = m.fields._buffer[i];
      packed.fields.push_back({text(f.name), f.offset, f.datatype, f.count});
    }
    packed.data = m.data._buffer;
    packed.data_size = m.data._length;
    queue_->add_cloud(packed, text(m.header.frame_id));
  }

  void on_initial_pose(const geometry_msgs_msg_dds__PoseWithCovarianceStamped_& m) {
    const auto& p = m.pose.pose;
    queue_->add_operator_pose(
        ros_pose(p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w),
        Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(m.pose.covariance));
  }

  void on_tf(const tf2_msgs_msg_dds__TFMessage_& m) {
    for (std::uint32_t i = 0; i < m.transforms._length; ++i) {
      const geometry_msgs_msg_dds__TransformStamped_& t = m.transforms._buffer[i];
      const auto& p = t.transform.translation;
      const auto& r = t.transform.rotation;
      queue_->add_static_transform(text(t.header.frame_id), text(t.child_frame_id), ros_pose(p.x, p.y, p.z, r.x, r.y, r.z, r.w));
    }
  }

  void on_imu(const sensor_msgs_msg_dds__Imu_& m) {
    ImuSample sample;
    sample.stamp = ros2::seconds(m.header.stamp);
    sample.acc = Vector3(m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z);
    sample.gyro = Vector3(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z);
    queue_->add_imu(sample, text(m.header.frame_id));
  }

  Ros2SourceSettings s_;
  SourceInfo info_;
  std::optional<LiveEventQueue> queue_;
  dds_entity_t participant_ = 0, waitset_ = 0;
  dds_entity_t points_reader_ = 0, imu_reader_ = 0, tf_reader_ = 0, pose_reader_ = 0;
  dds_entity_t request_reader_ = 0, reply_writer_ = 0;  ///< relocalize_service
  std::string service_;                                 ///< its resolved name
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Source, tether::Ros2Source, "ros2", "0.1.0",
              "subscribes to live sensor_msgs/msg/PointCloud2 and Imu as ROS 2 topics over DDS (Cyclone DDS)")
