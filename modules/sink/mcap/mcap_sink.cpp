// sink/mcap: a recording of a run for the Foxglove app, opened after the run (File -> Open local
// file). Writes what sink/foxglove would show live, the messages of
// modules/common/foxglove/messages.hpp (the map once and first, then each frame's scan, pose, TF,
// covariance ellipsoid, path and status), to one MCAP file: profile "" (no ROS), schemas in
// encoding `jsonschema` under Foxglove's well-known names, messages in encoding `json`, each
// logged (and published) at its frame's stamp in nanoseconds. Chunks are zstd (or lz4, or
// uncompressed), each followed by its message indexes, and the summary section (schemas, channels,
// statistics, chunk indexes) lets a reader seek (modules/common/mcap).
//
// Durability: each chunk goes to the kernel when it is closed (chunk_size), and the summary is
// written by finish(). A run stopped by SIGINT or SIGTERM finishes its sinks: the file is whole. A
// killed run leaves the chunks closed so far without a summary (`mcap recover` reads them).
//
// Errors name the file: one that cannot be created fails configure(); a write that fails (a full
// disk) fails the frame's write() or finish(), and the sink is not called again.
#include "mcap_writer.hpp"  // modules/common/mcap
#include "messages.hpp"     // modules/common/foxglove

#include <tether/log.hpp>
#include <tether/settings_table.hpp>
#include <tether/sink.hpp>

#include <array>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

namespace tether {
namespace {

using foxglove::Channel;
using foxglove::channels;
using foxglove::Json;
using foxglove::kNumChannels;

/// Parameters of sink/mcap.
struct McapSettings {
  std::string path = "run.mcap";  ///< relative paths go into the run's output folder (--out)
  std::string compression = "zstd";
  int chunk_size = 1 << 20;  ///< [bytes] a chunk is closed (and written) when its messages reach this
  foxglove::MessageSettings messages;
};

class McapSink : public Sink {
 public:
  static const SettingsTable<McapSettings>& settings_table() {
    using S = McapSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      // Relative to the run's output folder, as sink/trajectory places its file.
      t.add_output_path_as_written("path", "the MCAP file; relative paths go into the run's output folder (--out)", &S::path);
      t.add_enum("compression", {"zstd", "lz4", "none"}, "chunk compression", &S::compression);
      t.add("chunk_size", "bytes",
            "uncompressed size at which a chunk is closed and written (at most this much is lost when the process is killed)",
            &S::chunk_size)
          .range(1024, 1 << 30);
      foxglove::add_message_keys(t, &S::messages);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    std::filesystem::path path(s_.path);
    if (path.is_relative() && !context.output_dir.empty()) path = std::filesystem::path(context.output_dir) / path;
    path_ = path.string();
    std::error_code ec;
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);  // open() says if it failed
    const mcap::Compression compression = s_.compression == "zstd"  ? mcap::Compression::kZstd
                                          : s_.compression == "lz4" ? mcap::Compression::kLz4
                                                                    : mcap::Compression::kNone;
    if (Status s = writer_.open(path_, "", compression, static_cast<std::size_t>(s_.chunk_size)); !s)
      return Status::error(s.code(), "path: " + s.message());
    std::map<std::string, std::uint16_t> schema_ids;  // /map and /scan share foxglove.PointCloud
    for (int ch = 0; ch < kNumChannels; ++ch) {
      const foxglove::ChannelInfo& info = channels()[ch];
      auto [it, fresh] = schema_ids.emplace(info.schema_name, 0);
      if (fresh) it->second = writer_.add_schema(info.schema_name, "jsonschema", info.schema);
      channel_ids_[ch] = writer_.add_channel(it->second, info.topic, "json");
    }
    if (!writer_.status()) return Status::error(writer_.status().code(), "path: " + writer_.status().message());
    publisher_ = std::make_unique<foxglove::Publisher>(
        s_.messages, [this](Channel channel, std::uint64_t ns, const Json& message) { record(channel, ns, message); });
    open_ = true;
    return Status::ok();
  }

  bool ok() const override { return open_ && status_; }
  bool wants_map() const override { return true; }

  Status set_map(const PointCloudConstPtr& map) override {
    if (!map || !publisher_) return Status::ok();
    const std::size_t n = publisher_->set_map(map);
    spdlog::info("mcap: /map has {} points ({} in the map, {} m voxels)", n, map->size(), s_.messages.map_leaf);
    return Status::ok();
  }

  Status write(const FrameOutput& frame) override {
    if (!open_) return Status::error(Status::Code::kIoError, path_ + ": not open");
    if (status_) publisher_->write(frame);
    return status_;
  }

  Status finish() override {
    if (!open_) return status_;
    open_ = false;
    if (status_) publisher_->finish();
    const Status closed = writer_.close();  // the last chunk, the summary and the footer
    if (status_ && !closed) status_ = closed;
    std::error_code ec;
    if (status_)
      spdlog::info("mcap: {} messages in {} ({:.1f} MB, {})", messages_, path_,
                   static_cast<double>(std::filesystem::file_size(path_, ec)) / 1e6, s_.compression);
    return status_;
  }

 private:
  void record(Channel channel, std::uint64_t ns, const Json& message) {
    if (!status_) return;
    const std::string body = message.dump();
    status_ = writer_.write(channel_ids_[channel], ns, body.data(), body.size());
    ++messages_;
  }

  McapSettings s_;
  std::string path_;
  mcap::Writer writer_;
  std::array<std::uint16_t, kNumChannels> channel_ids_{};
  std::unique_ptr<foxglove::Publisher> publisher_;
  bool open_ = false;
  Status status_;  ///< the first write error; the sink stops there
  std::size_t messages_ = 0;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Sink, tether::McapSink, "mcap", "0.1.0",
              "records what sink/foxglove shows (map, scan, pose, path, TF, status) to an MCAP file for the Foxglove app")
