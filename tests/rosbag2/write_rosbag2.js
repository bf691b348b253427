#!/usr/bin/env node
// Writes a tether dataset folder (as `tether sim --out` writes it) as ROS 2 messages serialized by
// Foxglove's ROS 2 CDR writer (@foxglove/rosmsg2-serialization): an independent implementation
// for source/rosbag2's tests.
//
//   write_rosbag2.js DATASET OUT --format mcap [--compression none|zstd|lz4] [--no-chunks] [--no-summary]
//   write_rosbag2.js DATASET OUT --format dump     (JSON lines for make_db3.py)
//   ... [--max-points N] [--break point_step|row_step|no_xyz|foreign|imu_nan|backwards|cut_cdr]
//
// --time livox|livox_offset|hesai|robosense|velodyne|none writes the clouds in that driver's layout (as
// tests/rosbag/dataset_to_bag.py); --stamp-offset S shifts every stamp by S (default 1000).
// --robot-frames adds a robot's frames: /tf_static (base_link -> imu, base_link -> lidar), and the
// reference as /tf (map -> base_link) and as Odometry poses of base_link.
// Topics: /points (sensor_msgs/msg/PointCloud2: x y z float32 and `t` uint32 ns, the Ouster
// driver's layout), /imu (sensor_msgs/msg/Imu), /reference (nav_msgs/msg/Odometry). Stamps are
// shifted by 1000 s; scans are recorded 0.05 s after their header stamp. --max-points keeps every
// k-th point of a scan (small fuzz seeds). --break writes one broken message, for the tests of bad
// input (as tests/rosbag/dataset_to_bag.py): the second scan with a point_step 4 bytes too long for
// its row_step, with a row_step 16 bytes too long for its data, or without a `z` field; a
// std_msgs/msg/String on /imu after the tenth sample; the tenth IMU sample with a NaN, or its CDR
// cut in half; or the 200th stamped 1 s earlier.
"use strict";
const fs = require("fs");
const path = require("path");
const { parse } = require("@foxglove/rosmsg");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");
const { McapWriter } = require("@mcap/core");

let OFFSET = 1000.0;  // --stamp-offset
const SEP = "\n================================================================================\n";
const HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id" + SEP +
  "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec";
const TRANSFORM_DEFS = "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\n" +
  "Transform transform" + SEP + HEADER + SEP + "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation" + SEP +
  "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z" + SEP +
  "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1";
const DEFINITIONS = {
  "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms" + SEP + TRANSFORM_DEFS,
  "sensor_msgs/msg/PointCloud2": "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\n" +
    "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense" + SEP + HEADER + SEP +
    "MSG: sensor_msgs/PointField\nuint8 INT8 = 1\nuint8 UINT8 = 2\nuint8 INT16 = 3\nuint8 UINT16 = 4\n" +
    "uint8 INT32 = 5\nuint8 UINT32 = 6\nuint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\n" +
    "string name\nuint32 offset\nuint8 datatype\nuint32 count",
  "sensor_msgs/msg/Imu": "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n" +
    "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n" +
    "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n" +
    "float64[9] linear_acceleration_covariance" + SEP + HEADER + SEP +
    "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1" + SEP +
    "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z",
  "nav_msgs/msg/Odometry": "std_msgs/Header header\nstring child_frame_id\n" +
    "geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist" + SEP + HEADER + SEP +
    "MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance" + SEP +
    "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation" + SEP +
    "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z" + SEP +
    "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1" + SEP +
    "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance" + SEP +
    "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular" + SEP +
    "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z",
  "std_msgs/msg/String": "string data",
};

function stamp(t) {
  // In two parts: an epoch-sized offset in nanoseconds is beyond a double's integers.
  const ns = BigInt(Math.round(t * 1e9)) + BigInt(Math.round(OFFSET * 1e9));
  return { sec: Number(ns / 1000000000n), nanosec: Number(ns % 1000000000n), ns };
}

const PCD_TYPES = {
  F4: [4, (b, o) => b.readFloatLE(o)], F8: [8, (b, o) => b.readDoubleLE(o)], U1: [1, (b, o) => b.readUInt8(o)],
  U2: [2, (b, o) => b.readUInt16LE(o)], U4: [4, (b, o) => b.readUInt32LE(o)], I4: [4, (b, o) => b.readInt32LE(o)],
};

function readPcd(file) {
  const buf = fs.readFileSync(file);
  const end = buf.indexOf("DATA binary\n");
  if (end < 0) throw new Error(file + ": not a binary PCD");
  const header = buf.subarray(0, end).toString("ascii").split("\n");
  const row = (key) => header.find((l) => l.startsWith(key + " ")).split(" ").slice(1);
  const fields = row("FIELDS"), types = row("TYPE"), sizes = row("SIZE");
  const readers = fields.map((_, k) => PCD_TYPES[types[k] + sizes[k]]);
  const step = readers.reduce((sum, [size]) => sum + size, 0);
  const n = parseInt(row("POINTS")[0], 10);
  const data = buf.subarray(end + "DATA binary\n".length);
  const points = [];
  for (let i = 0; i < n; i++) {
    const p = {};
    let offset = i * step;
    fields.forEach((f, k) => { p[f] = readers[k][1](data, offset); offset += readers[k][0]; });
    points.push(p);
  }
  return points;
}

// The drivers' layouts after x y z float32 (as tests/rosbag/dataset_to_bag.py): [name, datatype, size];
// intensity and ring only when the scans have them. Datatypes: 2 uint8, 4 uint16, 6 uint32, 7 float32, 8 float64.
const LAYOUTS = {
  none: [["intensity", 7, 4]],  // a depth camera's: no per-point time
  velodyne: [["time", 7, 4]],
  livox: [["intensity", 7, 4], ["tag", 2, 1], ["line", 2, 1], ["timestamp", 8, 8]],
  livox_offset: [["intensity", 7, 4], ["offset_time", 6, 4]],
  hesai: [["intensity", 7, 4], ["timestamp", 8, 8], ["ring", 4, 2]],
  robosense: [["intensity", 7, 4], ["ring", 4, 2], ["timestamp", 8, 8]],
};

function layoutCloud(t, points, convention) {
  const layout = [["x", 7, 4], ["y", 7, 4], ["z", 7, 4],
    ...LAYOUTS[convention].filter(([name]) => !["intensity", "ring"].includes(name) || (points.length && name in points[0]))];
  const offsets = [];
  let step = 0;
  for (const [, , size] of layout) { offsets.push(step); step += size; }
  const data = Buffer.alloc(step * points.length);
  const value = (name, p) => {
    const rel = p.t || 0;
    if (name === "time") return rel;
    if (name === "offset_time") return Math.round(rel * 1e9);
    if (name === "timestamp") return convention === "livox" ? (t + OFFSET) * 1e9 + rel * 1e9 : t + OFFSET + rel;
    if (name === "tag" || name === "line") return 0;
    return p[name];
  };
  const write = { 2: "writeUInt8", 4: "writeUInt16LE", 6: "writeUInt32LE", 7: "writeFloatLE", 8: "writeDoubleLE" };
  points.forEach((p, i) => {
    layout.forEach(([name, datatype], k) => data[write[datatype]](value(name, p), i * step + offsets[k]));
  });
  const s = stamp(t);
  return {
    header: { stamp: { sec: s.sec, nanosec: s.nanosec }, frame_id: "lidar" },
    height: 1, width: points.length,
    fields: layout.map(([name, datatype], k) => ({ name, offset: offsets[k], datatype, count: 1 })),
    is_bigendian: false, point_step: step, row_step: step * points.length, data: new Uint8Array(data), is_dense: true,
  };
}

function cloud(t, points, broken, convention) {
  if (convention && convention !== "ouster") return layoutCloud(t, points, convention);
  const step = 16;
  const data = Buffer.alloc(step * points.length);
  points.forEach((p, i) => {
    data.writeFloatLE(p.x, i * step);
    data.writeFloatLE(p.y, i * step + 4);
    data.writeFloatLE(p.z, i * step + 8);
    data.writeUInt32LE(Math.round((p.t || 0) * 1e9), i * step + 12);
  });
  const s = stamp(t);
  const names = broken === "no_xyz" ? ["x", "y", "w", "t"] : ["x", "y", "z", "t"];
  return {
    header: { stamp: { sec: s.sec, nanosec: s.nanosec }, frame_id: "lidar" },
    height: 1, width: points.length,
    fields: [[names[0], 0, 7], [names[1], 4, 7], [names[2], 8, 7], [names[3], 12, 6]].map(([name, offset, datatype]) => ({ name, offset, datatype, count: 1 })),
    is_bigendian: false, point_step: step + (broken === "point_step" ? 4 : 0),
    row_step: step * points.length + (broken === "row_step" ? 16 : 0), data: new Uint8Array(data), is_dense: true,
  };
}

function lines(file, split) {
  return fs.readFileSync(file, "utf8").split("\n").filter((l) => l.trim() && !l.startsWith("#")).map((l) => l.split(split).map(Number));
}

// Poses as 4x4 row arrays, for --robot-frames.
function poseMatrix(t, q) {
  const n = Math.hypot(q[0], q[1], q[2], q[3]);
  const [x, y, z, w] = q.map((v) => v / n);
  return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w), t[0]],
    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w), t[1]],
    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y), t[2]], [0, 0, 0, 1]];
}
function compose(A, B) {
  return A.map((row) => [0, 1, 2, 3].map((j) => row.reduce((sum, a, k) => sum + a * B[k][j], 0)));
}
function invert(T) {
  const R = [0, 1, 2].map((i) => [0, 1, 2].map((j) => T[j][i]));
  const t = R.map((row) => -(row[0] * T[0][3] + row[1] * T[1][3] + row[2] * T[2][3]));
  return [[...R[0], t[0]], [...R[1], t[1]], [...R[2], t[2]], [0, 0, 0, 1]];
}
function transform(T) {
  const w = Math.sqrt(Math.max(0, 1 + T[0][0] + T[1][1] + T[2][2])) / 2;
  const sign = (v, s) => (s < 0 ? -Math.abs(v) : Math.abs(v));
  const x = sign(Math.sqrt(Math.max(0, 1 + T[0][0] - T[1][1] - T[2][2])) / 2, T[2][1] - T[1][2]);
  const y = sign(Math.sqrt(Math.max(0, 1 - T[0][0] + T[1][1] - T[2][2])) / 2, T[0][2] - T[2][0]);
  const z = sign(Math.sqrt(Math.max(0, 1 - T[0][0] - T[1][1] + T[2][2])) / 2, T[1][0] - T[0][1]);
  return { translation: { x: T[0][3], y: T[1][3], z: T[2][3] }, rotation: { x, y, z, w } };
}
function datasetExtrinsic(dataset) {
  const file = path.join(dataset, "dataset.yaml");
  const line = fs.existsSync(file) ? fs.readFileSync(file, "utf8").split("\n").find((l) => l.startsWith("T_imu_lidar:")) : null;
  if (!line) return poseMatrix([0, 0, 0], [0, 0, 0, 1]);
  const v = line.split("[")[1].split("]")[0].split(",").map(Number);
  return poseMatrix(v.slice(0, 3), v.slice(3));
}

let timeConvention = "ouster";  // --time

function messages(dataset, broken, maxPoints, robotFrames) {
  const out = [];
  // A robot's base frame off the IMU (as tests/rosbag/dataset_to_bag.py --robot-frames).
  const T_base_imu = poseMatrix([0.3, -0.1, 0.25], [0, 0, Math.sin(0.35), Math.cos(0.35)]);
  if (robotFrames) {
    const s = stamp(0.0);
    const header = { stamp: { sec: s.sec, nanosec: s.nanosec }, frame_id: "base_link" };
    out.push({ topic: "/tf_static", type: "tf2_msgs/msg/TFMessage", time: s.ns, message: { transforms: [
      { header, child_frame_id: "imu", transform: transform(T_base_imu) },
      { header, child_frame_id: "lidar", transform: transform(compose(T_base_imu, datasetExtrinsic(dataset))) }] } });
  }
  let imu = 0;
  for (const v of lines(path.join(dataset, "imu.csv"), ",")) {
    const received = stamp(v[0]);
    imu++;
    const s = broken === "backwards" && imu === 200 ? stamp(v[0] - 1.0) : received;
    out.push({ topic: "/imu", type: "sensor_msgs/msg/Imu", time: received.ns, cut: broken === "cut_cdr" && imu === 10, message: {
      header: { stamp: { sec: s.sec, nanosec: s.nanosec }, frame_id: "imu" },
      orientation: { x: 0, y: 0, z: 0, w: 1 }, orientation_covariance: new Array(9).fill(0),
      angular_velocity: { x: v[4], y: v[5], z: v[6] }, angular_velocity_covariance: new Array(9).fill(0),
      linear_acceleration: { x: broken === "imu_nan" && imu === 10 ? NaN : v[1], y: v[2], z: v[3] },
      linear_acceleration_covariance: new Array(9).fill(0),
    } });
    if (broken === "foreign" && imu === 10)
      out.push({ topic: "/imu", type: "std_msgs/msg/String", time: received.ns, message: { data: "not an IMU sample" } });
  }
  const scans = path.join(dataset, "scans");
  const stamps = lines(path.join(scans, "stamps.txt"), " ").map((v) => v[0]);
  const files = fs.readdirSync(scans).filter((f) => f.endsWith(".pcd")).sort();
  files.forEach((f, i) => {
    let points = readPcd(path.join(scans, f));
    if (maxPoints > 0) {
      const k = Math.max(1, Math.ceil(points.length / maxPoints));
      points = points.filter((_, j) => j % k === 0);
    }
    out.push({ topic: "/points", type: "sensor_msgs/msg/PointCloud2", time: stamp(stamps[i] + 0.05).ns,
      message: cloud(stamps[i], points, i === 1 ? broken : "", timeConvention) });
  });
  for (const v of lines(path.join(dataset, "groundtruth.tum"), " ")) {
    const s = stamp(v[0]);
    const header = { stamp: { sec: s.sec, nanosec: s.nanosec }, frame_id: "map" };
    let pose = { position: { x: v[1], y: v[2], z: v[3] }, orientation: { x: v[4], y: v[5], z: v[6], w: v[7] } };
    if (robotFrames) {  // the base's pose: T_world_base = T_world_imu * T_base_imu^-1, also on /tf
      const T = transform(compose(poseMatrix(v.slice(1, 4), v.slice(4, 8)), invert(T_base_imu)));
      pose = { position: T.translation, orientation: T.rotation };
      out.push({ topic: "/tf", type: "tf2_msgs/msg/TFMessage", time: s.ns, message: { transforms: [
        { header, child_frame_id: "base_link", transform: T }] } });
    }
    out.push({ topic: "/reference", type: "nav_msgs/msg/Odometry", time: s.ns, message: {
      header, child_frame_id: robotFrames ? "base_link" : "imu",
      pose: { pose, covariance: new Array(36).fill(0) },
      twist: { twist: { linear: { x: 0, y: 0, z: 0 }, angular: { x: 0, y: 0, z: 0 } }, covariance: new Array(36).fill(0) },
    } });
  }
  out.sort((a, b) => (a.time < b.time ? -1 : a.time > b.time ? 1 : 0));  // stable: the foreign message stays after its sample
  return out;
}

async function main() {
  const args = process.argv.slice(2);
  const [dataset, outPath] = args;
  const option = (name, fallback) => { const i = args.indexOf(name); return i >= 0 ? args[i + 1] : fallback; };
  const format = option("--format", "mcap");
  const compression = option("--compression", "none");
  const writers = {};
  for (const [type, text] of Object.entries(DEFINITIONS)) writers[type] = new MessageWriter(parse(text, { ros2: true }));
  timeConvention = option("--time", "ouster");
  if (timeConvention !== "ouster" && !(timeConvention in LAYOUTS)) throw new Error("--time: one of ouster, " + Object.keys(LAYOUTS));
  OFFSET = parseFloat(option("--stamp-offset", String(OFFSET)));
  const all = messages(dataset, option("--break", ""), parseInt(option("--max-points", "0"), 10), args.includes("--robot-frames"));
  const serialize = (m) => {
    const data = writers[m.type].writeMessage(m.message);
    return m.cut ? data.subarray(0, data.length >> 1) : data;
  };

  if (format === "dump") {
    const out = fs.createWriteStream(outPath);
    for (const m of all) {
      out.write(JSON.stringify({ topic: m.topic, type: m.type, time: m.time.toString(),
        data: Buffer.from(serialize(m)).toString("base64") }) + "\n");
    }
    out.end();
    return;
  }

  let compress;
  if (compression === "zstd") {
    const zstd = require("@foxglove/wasm-zstd");
    await zstd.isLoaded;
    compress = (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) });
  } else if (compression === "lz4") {
    const lz4 = require("lz4js");
    compress = (data) => ({ compression: "lz4", compressedData: new Uint8Array(lz4.compress(data)) });
  }
  const chunks = !args.includes("--no-chunks");
  const summary = !args.includes("--no-summary");
  const fd = fs.openSync(outPath, "w");
  let position = 0n;
  const writable = {
    position: () => position,
    write: async (buffer) => { fs.writeSync(fd, buffer); position += BigInt(buffer.byteLength); },
  };
  const writer = new McapWriter({
    writable, useChunks: chunks, compressChunk: compress, chunkSize: 1 << 20,
    useStatistics: summary, useSummaryOffsets: summary, useChunkIndex: summary && chunks,
    useMessageIndex: summary && chunks, repeatSchemas: summary, repeatChannels: summary,
  });
  await writer.start({ profile: "ros2", library: "tether test writer" });
  const channels = {};  // a channel per topic and type
  for (const m of all) {
    const key = m.topic + " " + m.type;
    if (!(key in channels)) {
      const schemaId = await writer.registerSchema({ name: m.type, encoding: "ros2msg",
        data: new TextEncoder().encode(DEFINITIONS[m.type]) });
      channels[key] = await writer.registerChannel({ topic: m.topic, schemaId, messageEncoding: "cdr", metadata: new Map() });
    }
  }
  let sequence = 0;
  for (const m of all) {
    await writer.addMessage({ channelId: channels[m.topic + " " + m.type], sequence: sequence++, logTime: m.time,
      publishTime: m.time, data: serialize(m) });
  }
  await writer.end();
  fs.closeSync(fd);
}

main().catch((e) => { console.error(e); process.exit(1); });
