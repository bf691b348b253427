// A ROS 2 participant that is not tether: eProsima Fast DDS with the message types fastddsgen
// made from ros2_common/ros2_messages.idl, as a ROS 2 node on rmw_fastrtps would see the wire. It
// subscribes to tether's topics and writes one line per message it received:
//   odom <sec> <nanosec> <frame_id> <child_frame_id> x y z qx qy qz qw <36 covariance> vx vy vz
//   pose <sec> <nanosec> <frame_id> x y z qx qy qz qw <36 covariance>
//   tf   <sec> <nanosec> <frame_id> <child_frame_id> x y z qx qy qz qw      (one per transform)
//   diag <sec> <nanosec> <level> <message> <hardware_id> <key>=<value>... # <name>
//   node 0 0 <namespace> <name> <readers> <writers> <same>   from ros_discovery_info (Jazzy's layout);
//     same: 1 when every GID of the node shares the participant's GUID prefix
// It ends when the odometry topic had a publisher and none is left (tether's participant gone:
// it waits for its subscribers' acknowledgements before, so everything else has arrived too), or
// after --timeout seconds (exit status 3).
// With --odom-tf ODOM:BASE it is also the robot's odometry: every 20 ms it publishes on /tf, in
// one message, ODOM -> BASE at the stamps 0, 0.07, ... 9.8 s: x = 0.1 t m, yaw = 0.05 t rad
// (those are not printed).
//
//   ros2_peer --domain 57 --out received.txt [--odometry rt/odom] [--pose rt/pose]
//             [--transient-local] [--odom-tf odom:base_link] [--timeout 60]
// With --replay MANIFEST it is the robot's sensors instead: it publishes the manifest's lines at
// their stamps' pace (from when both sensor topics have a subscriber), then waits for them to be
// acknowledged and ends:
//   tf_static <parent> <child> x y z qx qy qz qw     once, first, on rt/tf_static (transient local)
//   imu <stamp> ax ay az gx gy gz <frame_id>          sensor_msgs/Imu on rt/imu
//   scan <stamp> <file> <frame_id>                    sensor_msgs/PointCloud2 on rt/points; the file:
//     "<width> <point_step> <fields> (<name> <offset> <datatype> <count>)...\n" then the points' bytes
//   initialpose <stamp> x y z qx qy qz qw            geometry_msgs/PoseWithCovarianceStamped on
//                                                    rt/initialpose (an operator's), at that point
//                                                    (with --wait-udp: once 3 of tether's frames came)
//   relocalize <stamp> <service>                     a std_srvs/srv/Trigger call of <service>
//                                                    (/tether_source/relocalize) as a ROS 2 client on
//                                                    rmw_cyclonedds makes it: the request on
//                                                    rq/<service>Request led by the client's id and
//                                                    sequence number, USER_DATA clientid=...; the
//                                                    reply awaited (10 s) on rr/<service>Reply and
//                                                    printed to stderr: "relocalize reply <success>
//                                                    <sequence> <message>" (with --wait-udp: once 3
//                                                    of tether's frames came); none: exit status 4
//   ros2_peer --domain 57 --replay manifest.txt [--from S] [--until S] [--hang] [--transient-local]
//             [--timeout 60]
// --transient-local: the sensor topics too (keep last 2000), for a subscriber to get everything
// even when it matches the writers a moment after they matched it.
// --from/--until: only the lines stamped in [from, until); --hang: afterwards, wait to be killed.
// Loopback only: UDPv4 on 127.0.0.1, discovery by unicast to the domain's well-known ports.
#include "ros2_messagesPubSubTypes.h"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <algorithm>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

struct Options {
  int domain = 0;
  std::string out;
  std::string odometry = "rt/odom";
  std::string pose = "rt/pose";
  bool transient_local = false;
  std::string odom_frame, base_frame;  ///< --odom-tf
  std::string replay;                  ///< --replay
  double from = -INFINITY, until = INFINITY;
  bool hang = false;
  int wait_udp = 0;  ///< --wait-udp
  double timeout = 60.0;
};

void print_pose(std::FILE* f, const geometry_msgs::msg::dds_::Pose_& p) {
  std::fprintf(f, " %.17g %.17g %.17g %.17g %.17g %.17g %.17g", p.position().x(), p.position().y(), p.position().z(),
               p.orientation().x(), p.orientation().y(), p.orientation().z(), p.orientation().w());
}

void print_covariance(std::FILE* f, const std::array<double, 36>& c) {
  for (const double v : c) std::fprintf(f, " %.17g", v);
}

void print_stamp(std::FILE* f, const char* kind, const builtin_interfaces::msg::dds_::Time_& t) {
  std::fprintf(f, "%s %d %u", kind, t.sec(), t.nanosec());
}

/// One subscription: a reader of `T` and what it prints.
struct Subscription {
  fdds::DataReader* reader = nullptr;
  std::function<void(std::FILE*)> drain;
};

template <class Type, class PubSubType, class Print>
Subscription subscribe(fdds::DomainParticipant* participant, fdds::Subscriber* subscriber, const std::string& name,
                       const fdds::DataReaderQos& qos, Print print) {
  fdds::TypeSupport type(new PubSubType());
  type.register_type(participant);
  fdds::Topic* topic = participant->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  Subscription s;
  if (topic == nullptr) return s;
  s.reader = subscriber->create_datareader(topic, qos);
  fdds::DataReader* reader = s.reader;
  s.drain = [reader, print](std::FILE* f) {
    Type m;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data) print(f, m);
  };
  return s;
}

fdds::DataWriter* make_writer(fdds::DomainParticipant* participant, fdds::Publisher* publisher, fdds::TypeSupport type,
                              const std::string& name, bool transient_local, int depth) {
  type.register_type(participant);
  fdds::Topic* topic = participant->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) return nullptr;
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = depth;
  return publisher->create_datawriter(topic, qos);
}

builtin_interfaces::msg::dds_::Time_ ros_time(double stamp) {
  builtin_interfaces::msg::dds_::Time_ t;
  double sec = std::floor(stamp);
  double ns = std::round((stamp - sec) * 1e9);
  if (ns >= 1e9) {
    sec += 1.0;
    ns -= 1e9;
  }
  t.sec(static_cast<std::int32_t>(sec));
  t.nanosec(static_cast<std::uint32_t>(ns));
  return t;
}

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) lines.push_back(line);
  return lines;
}

int replay(fdds::DomainParticipant* participant, const Options& o) {
  std::ifstream manifest(o.replay);
  if (!manifest) {
    std::fprintf(stderr, "ros2_peer: cannot read %s\n", o.replay.c_str());
    return 2;
  }
  // An operator answers what tether shows: with --wait-udp PORT the operator's pose waits for 3
  // of tether's frames as sink/jsonl sends them (one UDP datagram each to 127.0.0.1:PORT), so that
  // tether has started from its own initial pose by then.
  int udp = -1;
  if (o.wait_udp > 0) {
    udp = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(o.wait_udp));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (udp < 0 || ::bind(udp, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
      std::fprintf(stderr, "ros2_peer: cannot listen on udp 127.0.0.1:%d\n", o.wait_udp);
      return 2;
    }
  }
  std::size_t frames_seen = 0;
  const auto see_frames = [&] {
    char buffer[65536];
    while (udp >= 0 && ::recv(udp, buffer, sizeof(buffer), MSG_DONTWAIT) > 0) ++frames_seen;
  };
  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriter* points =
      make_writer(participant, publisher, fdds::TypeSupport(new sensor_msgs::msg::dds_::PointCloud2_PubSubType()), "rt/points",
                  o.transient_local, 2000);
  fdds::DataWriter* imu = make_writer(participant, publisher, fdds::TypeSupport(new sensor_msgs::msg::dds_::Imu_PubSubType()),
                                      "rt/imu", o.transient_local, 2000);
  fdds::DataWriter* tf_static = make_writer(
      participant, publisher, fdds::TypeSupport(new tf2_msgs::msg::dds_::TFMessage_PubSubType()), "rt/tf_static", true, 1);
  fdds::DataWriter* initial_pose =
      make_writer(participant, publisher, fdds::TypeSupport(new geometry_msgs::msg::dds_::PoseWithCovarianceStamped_PubSubType()),
                  "rt/initialpose", false, 10);
  if (points == nullptr || imu == nullptr || tf_static == nullptr || initial_pose == nullptr) {
    std::fprintf(stderr, "ros2_peer: a writer could not be made\n");
    return 2;
  }
  // A service client, for the manifest's relocalize lines (one service).
  std::string service;
  for (const std::string& line : lines_of(o.replay)) {
    std::istringstream in(line);
    std::string kind;
    double stamp = 0.0;
    if (in >> kind >> stamp >> service && kind == "relocalize") break;
    service.clear();
  }
  fdds::DataWriter* request_writer = nullptr;
  fdds::DataReader* reply_reader = nullptr;
  if (!service.empty()) {
    static const char kClient[] = "clientid= 1.2.3.4.5.6.7.8.9.a.b.c.d.e.f.10;";  // rmw_cyclonedds's form
    const std::vector<rtps::octet> client(kClient, kClient + std::strlen(kClient));
    fdds::TypeSupport request_type(new std_srvs::srv::dds_::Trigger_Request_PubSubType());
    fdds::TypeSupport reply_type(new std_srvs::srv::dds_::Trigger_Response_PubSubType());
    request_type.register_type(participant);
    reply_type.register_type(participant);
    fdds::Topic* rq =
        participant->create_topic("rq" + service + "Request", request_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::Topic* rr = participant->create_topic("rr" + service + "Reply", reply_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::DataWriterQos wqos = fdds::DATAWRITER_QOS_DEFAULT;  // rmw_cyclonedds's: reliable, keep all, volatile
    wqos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    wqos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    wqos.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
    wqos.user_data().data_vec(client);
    fdds::DataReaderQos rqos = fdds::DATAREADER_QOS_DEFAULT;
    rqos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    rqos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    rqos.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
    rqos.user_data().data_vec(client);
    fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (rq != nullptr) request_writer = publisher->create_datawriter(rq, wqos);
    if (rr != nullptr && subscriber != nullptr) reply_reader = subscriber->create_datareader(rr, rqos);
    if (request_writer == nullptr || reply_reader == nullptr) {
      std::fprintf(stderr, "ros2_peer: the service client could not be made\n");
      return 2;
    }
  }
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.timeout);
  const auto matched = [](fdds::DataWriter* w) {
    fdds::PublicationMatchedStatus status;
    w->get_publication_matched_status(status);
    return status.current_count > 0;
  };
  std::vector<std::string> lines;
  for (std::string line; std::getline(manifest, line);)
    if (!line.empty()) lines.push_back(line);
  // The static transforms first: transient local, they reach the subscriber whenever it comes.
  tf2_msgs::msg::dds_::TFMessage_ statics;
  for (const std::string& line : lines) {
    std::istringstream in(line);
    std::string kind, parent, child;
    double x, y, z, qx, qy, qz, qw;
    if (!(in >> kind) || kind != "tf_static") continue;
    in >> parent >> child >> x >> y >> z >> qx >> qy >> qz >> qw;
    geometry_msgs::msg::dds_::TransformStamped_ t;
    t.header().frame_id(parent);
    t.child_frame_id(child);
    t.transform().translation().x(x);
    t.transform().translation().y(y);
    t.transform().translation().z(z);
    t.transform().rotation().x(qx);
    t.transform().rotation().y(qy);
    t.transform().rotation().z(qz);
    t.transform().rotation().w(qw);
    statics.transforms().push_back(t);
  }
  tf_static->write(&statics);
  bool operator_pose = false;
  for (const std::string& line : lines) operator_pose = operator_pose || line.rfind("initialpose", 0) == 0;
  const auto served = [&] {
    if (request_writer == nullptr) return true;
    fdds::SubscriptionMatchedStatus reply_matched;
    reply_reader->get_subscription_matched_status(reply_matched);
    return matched(request_writer) && reply_matched.current_count > 0;
  };
  while (!(matched(points) && matched(imu) && (!operator_pose || matched(initial_pose)) && served())) {
    if (std::chrono::steady_clock::now() > deadline) {
      std::fprintf(stderr, "ros2_peer: no subscriber for the sensors\n");
      return 3;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  auto start = std::chrono::steady_clock::now();
  double first = NAN;
  std::size_t scans = 0, samples = 0;
  long long requests = 0;
  for (const std::string& line : lines) {
    std::istringstream in(line);
    std::string kind;
    double stamp = 0.0;
    in >> kind >> stamp;
    if (kind == "tf_static" || stamp < o.from || stamp >= o.until) continue;
    if (std::isnan(first)) first = stamp;
    std::this_thread::sleep_until(start + std::chrono::duration<double>(stamp - first));
    if (kind == "imu") {
      double ax, ay, az, gx, gy, gz;
      std::string frame;
      in >> ax >> ay >> az >> gx >> gy >> gz >> frame;
      sensor_msgs::msg::dds_::Imu_ m;
      m.header().stamp(ros_time(stamp));
      m.header().frame_id(frame);
      m.orientation_covariance()[0] = -1.0;  // no orientation
      m.linear_acceleration().x(ax);
      m.linear_acceleration().y(ay);
      m.linear_acceleration().z(az);
      m.angular_velocity().x(gx);
      m.angular_velocity().y(gy);
      m.angular_velocity().z(gz);
      imu->write(&m);
      ++samples;
    } else if (kind == "initialpose") {
      for (see_frames(); udp >= 0 && frames_seen < 3 && std::chrono::steady_clock::now() < deadline; see_frames())
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      start = std::chrono::steady_clock::now() -
              std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(stamp - first));
      geometry_msgs::msg::dds_::PoseWithCovarianceStamped_ m;
      double x, y, z, qx, qy, qz, qw;
      in >> x >> y >> z >> qx >> qy >> qz >> qw;
      m.header().frame_id("map");
      m.header().stamp(ros_time(stamp));
      auto& p = m.pose().pose();
      p.position().x(x);
      p.position().y(y);
      p.position().z(z);
      p.orientation().x(qx);
      p.orientation().y(qy);
      p.orientation().z(qz);
      p.orientation().w(qw);
      m.pose().covariance()[0] = m.pose().covariance()[7] = 0.25;  // RViz's 2D Pose Estimate
      m.pose().covariance()[35] = 0.07;
      initial_pose->write(&m);
      std::fprintf(stderr, "ros2_peer: an operator's pose at %.3f s\n", stamp);
    } else if (kind == "relocalize") {
      for (see_frames(); udp >= 0 && frames_seen < 3 && std::chrono::steady_clock::now() < deadline; see_frames())
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      std_srvs::srv::dds_::Trigger_Request_ request;
      request.rmw_client_id(0x1122334455667788ull);  // what rmw_cyclonedds puts: its request writer's id
      request.rmw_sequence_number(++requests);
      request_writer->write(&request);
      const auto wait_until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      bool answered = false;
      while (!answered && std::chrono::steady_clock::now() < wait_until) {
        std_srvs::srv::dds_::Trigger_Response_ reply;
        fdds::SampleInfo info;
        while (reply_reader->take_next_sample(&reply, &info) == ReturnCode_t::RETCODE_OK) {
          if (!info.valid_data || reply.rmw_client_id() != request.rmw_client_id() ||
              reply.rmw_sequence_number() != request.rmw_sequence_number())
            continue;
          std::fprintf(stderr, "ros2_peer: relocalize reply %d %lld %s\n", reply.success() ? 1 : 0,
                       static_cast<long long>(reply.rmw_sequence_number()), reply.message().c_str());
          answered = true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      if (!answered) {
        std::fprintf(stderr, "ros2_peer: no reply to relocalize request %lld\n", static_cast<long long>(requests));
        status = 4;
      }
      // The replay goes on from here at its pace.
      start = std::chrono::steady_clock::now() -
              std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(stamp - first));
    } else if (kind == "scan") {
      std::string file, frame;
      in >> file >> frame;
      std::ifstream bytes(file, std::ios::binary);
      std::string header;
      std::getline(bytes, header);
      std::istringstream h(header);
      std::uint32_t width = 0, step = 0, n = 0;
      h >> width >> step >> n;
      sensor_msgs::msg::dds_::PointCloud2_ m;
      m.header().stamp(ros_time(stamp));
      m.header().frame_id(frame);
      m.height(1);
      m.width(width);
      for (std::uint32_t i = 0; i < n; ++i) {
        sensor_msgs::msg::dds_::PointField_ f;
        std::string name;
        std::uint32_t offset = 0, datatype = 0, count = 0;
        h >> name >> offset >> datatype >> count;
        f.name(name);
        f.offset(offset);
        f.datatype(static_cast<std::uint8_t>(datatype));
        f.count(count);
        m.fields().push_back(f);
      }
      m.is_bigendian(false);
      m.point_step(step);
      m.row_step(step * width);
      m.data().resize(static_cast<std::size_t>(step) * width);
      bytes.read(reinterpret_cast<char*>(m.data().data()), static_cast<std::streamsize>(m.data().size()));
      if (!bytes) {
        std::fprintf(stderr, "ros2_peer: %s is short\n", file.c_str());
        return 2;
      }
      m.is_dense(true);
      points->write(&m);
      ++scans;
    }
  }
  for (fdds::DataWriter* w : {points, imu, initial_pose}) w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
  std::fprintf(stderr, "ros2_peer: published %zu scans and %zu IMU samples\n", scans, samples);
  if (udp >= 0) ::close(udp);
  while (o.hang) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "ros2_peer: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--domain")
      o.domain = std::atoi(next().c_str());
    else if (a == "--out")
      o.out = next();
    else if (a == "--odometry")
      o.odometry = next();
    else if (a == "--pose")
      o.pose = next();
    else if (a == "--transient-local")
      o.transient_local = true;
    else if (a == "--replay")
      o.replay = next();
    else if (a == "--from")
      o.from = std::atof(next().c_str());
    else if (a == "--until")
      o.until = std::atof(next().c_str());
    else if (a == "--hang")
      o.hang = true;
    else if (a == "--wait-udp")
      o.wait_udp = std::atoi(next().c_str());
    else if (a == "--odom-tf") {
      const std::string v = next();
      o.odom_frame = v.substr(0, v.find(':'));
      o.base_frame = v.find(':') == std::string::npos ? "" : v.substr(v.find(':') + 1);
    } else if (a == "--timeout")
      o.timeout = std::atof(next().c_str());
    else {
      std::fprintf(stderr, "ros2_peer: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  std::FILE* f = o.replay.empty() ? std::fopen(o.out.c_str(), "w") : nullptr;
  if (f == nullptr && o.replay.empty()) {
    std::fprintf(stderr, "ros2_peer: cannot write %s\n", o.out.c_str());
    return 2;
  }

  fdds::DomainParticipantQos pqos;
  pqos.name("tether_test_peer");
  static const char kUserData[] = "enclave=/;";  // what a ROS 2 context puts there
  pqos.user_data().data_vec(std::vector<rtps::octet>(kUserData, kUserData + std::strlen(kUserData)));
  pqos.transport().use_builtin_transports = false;
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.push_back("127.0.0.1");
  pqos.transport().user_transports.push_back(udp);
  // Unicast discovery: the well-known metatraffic ports of participant indices 0..9 (RTPS 9.6.1.1).
  for (int index = 0; index < 10; ++index) {
    rtps::Locator_t peer;
    rtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);
    peer.port = static_cast<std::uint32_t>(7400 + 250 * o.domain + 10 + 2 * index);
    pqos.wire_protocol().builtin.initialPeersList.push_back(peer);
  }
  pqos.wire_protocol().builtin.metatrafficMulticastLocatorList.clear();
  fdds::DomainParticipant* participant = fdds::DomainParticipantFactory::get_instance()->create_participant(o.domain, pqos);
  if (participant == nullptr) {
    std::fprintf(stderr, "ros2_peer: no participant on domain %d\n", o.domain);
    return 2;
  }
  if (!o.replay.empty()) {
    const int status = replay(participant, o);
    participant->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant);
    return status;
  }
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  qos.durability().kind = o.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  fdds::DataReaderQos tf_qos = qos;
  tf_qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;

  using namespace geometry_msgs::msg::dds_;
  std::vector<Subscription> subscriptions;
  subscriptions.push_back(subscribe<nav_msgs::msg::dds_::Odometry_, nav_msgs::msg::dds_::Odometry_PubSubType>(
      participant, subscriber, o.odometry, qos, [](std::FILE* out, const nav_msgs::msg::dds_::Odometry_& m) {
        print_stamp(out, "odom", m.header().stamp());
        std::fprintf(out, " %s %s", m.header().frame_id().c_str(), m.child_frame_id().c_str());
        print_pose(out, m.pose().pose());
        print_covariance(out, m.pose().covariance());
        const Vector3_& v = m.twist().twist().linear();
        std::fprintf(out, " %.17g %.17g %.17g\n", v.x(), v.y(), v.z());
      }));
  subscriptions.push_back(subscribe<PoseWithCovarianceStamped_, PoseWithCovarianceStamped_PubSubType>(
      participant, subscriber, o.pose, qos, [](std::FILE* out, const PoseWithCovarianceStamped_& m) {
        print_stamp(out, "pose", m.header().stamp());
        std::fprintf(out, " %s", m.header().frame_id().c_str());
        print_pose(out, m.pose().pose());
        print_covariance(out, m.pose().covariance());
        std::fprintf(out, "\n");
      }));
  subscriptions.push_back(subscribe<tf2_msgs::msg::dds_::TFMessage_, tf2_msgs::msg::dds_::TFMessage_PubSubType>(
      participant, subscriber, "rt/tf", tf_qos, [&o](std::FILE* out, const tf2_msgs::msg::dds_::TFMessage_& m) {
        for (const TransformStamped_& t : m.transforms()) {
          if (!o.odom_frame.empty() && t.header().frame_id() == o.odom_frame) continue;  // ours
          print_stamp(out, "tf", t.header().stamp());
          const Transform_& x = t.transform();
          std::fprintf(out, " %s %s %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", t.header().frame_id().c_str(),
                       t.child_frame_id().c_str(), x.translation().x(), x.translation().y(), x.translation().z(),
                       x.rotation().x(), x.rotation().y(), x.rotation().z(), x.rotation().w());
        }
      }));
  using diagnostic_msgs::msg::dds_::DiagnosticArray_;
  subscriptions.push_back(subscribe<DiagnosticArray_, diagnostic_msgs::msg::dds_::DiagnosticArray_PubSubType>(
      participant, subscriber, "rt/diagnostics", qos, [](std::FILE* out, const DiagnosticArray_& m) {
        for (const auto& s : m.status()) {
          print_stamp(out, "diag", m.header().stamp());
          std::fprintf(out, " %d %s %s", s.level(), s.message().c_str(), s.hardware_id().c_str());
          for (const auto& kv : s.values()) std::fprintf(out, " %s=%s", kv.key().c_str(), kv.value().c_str());
          std::fprintf(out, " # %s\n", s.name().c_str());
        }
      }));
  fdds::DataReaderQos graph_qos = qos;  // rmw_dds_common's: reliable, transient local, keep last 1
  graph_qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  using rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_;
  subscriptions.push_back(subscribe<ParticipantEntitiesInfo_, rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_PubSubType>(
      participant, subscriber, "ros_discovery_info", graph_qos, [](std::FILE* out, const ParticipantEntitiesInfo_& m) {
        const auto& prefix = m.gid().data();
        for (const auto& node : m.node_entities_info_seq()) {
          bool same = true;
          for (const auto* gids : {&node.reader_gid_seq(), &node.writer_gid_seq()})
            for (const auto& gid : *gids) same = same && std::equal(prefix.begin(), prefix.begin() + 12, gid.data().begin());
          std::fprintf(out, "node 0 0 %s %s %zu %zu %d\n", node.node_namespace().c_str(), node.node_name().c_str(),
                       node.reader_gid_seq().size(), node.writer_gid_seq().size(), same ? 1 : 0);
        }
      }));
  for (const Subscription& s : subscriptions)
    if (s.reader == nullptr) {
      std::fprintf(stderr, "ros2_peer: a reader could not be made\n");
      return 2;
    }

  fdds::DataWriter* odometry_writer = nullptr;
  tf2_msgs::msg::dds_::TFMessage_ odometry;
  if (!o.odom_frame.empty()) {
    auto* topic = dynamic_cast<fdds::Topic*>(participant->lookup_topicdescription("rt/tf"));
    fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    fdds::DataWriterQos wqos = fdds::DATAWRITER_QOS_DEFAULT;
    wqos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    wqos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    wqos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    wqos.history().depth = 100;
    if (topic != nullptr && publisher != nullptr) odometry_writer = publisher->create_datawriter(topic, wqos);
    if (odometry_writer == nullptr) {
      std::fprintf(stderr, "ros2_peer: no /tf writer\n");
      return 2;
    }
    for (int k = 0; k <= 140; ++k) {
      const double t = 0.07 * k;
      TransformStamped_ ts;
      ts.header().stamp().sec(static_cast<std::int32_t>(std::floor(t)));
      ts.header().stamp().nanosec(static_cast<std::uint32_t>(std::llround((t - std::floor(t)) * 1e9)));
      ts.header().frame_id(o.odom_frame);
      ts.child_frame_id(o.base_frame);
      ts.transform().translation().x(0.1 * t);
      ts.transform().rotation().z(std::sin(0.5 * 0.05 * t));
      ts.transform().rotation().w(std::cos(0.5 * 0.05 * t));
      odometry.transforms().push_back(ts);
    }
  }

  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.timeout);
  auto next_odometry = std::chrono::steady_clock::now();
  int status = 3;
  while (std::chrono::steady_clock::now() < until) {
    if (odometry_writer != nullptr && std::chrono::steady_clock::now() >= next_odometry) {
      odometry_writer->write(&odometry);
      next_odometry += std::chrono::milliseconds(20);
    }
    for (Subscription& s : subscriptions) s.drain(f);
    fdds::SubscriptionMatchedStatus matched;
    subscriptions.front().reader->get_subscription_matched_status(matched);
    if (matched.total_count > 0 && matched.current_count == 0) {
      for (Subscription& s : subscriptions) s.drain(f);
      status = 0;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::fclose(f);
  participant->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  if (status != 0) std::fprintf(stderr, "ros2_peer: timed out after %g s\n", o.timeout);
  return status;
}
