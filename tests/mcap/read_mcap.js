#!/usr/bin/env node
// Reads an MCAP file that sink/mcap wrote with Foxglove's own MCAP library (@mcap/core, from
// tests/rosbag2/node_modules: NODE_PATH) and prints what a reader finds, as one JSON object, for
// mcap_sink_test:
//
//   NODE_PATH=tests/rosbag2/node_modules read_mcap.js FILE > summary.json
//
// McapIndexedReader opens the file by its summary section (footer, summary CRC, statistics,
// chunk indexes) and reads every message back, each chunk's CRC checked; McapStreamReader reads
// the whole file from its start with every CRC checked (data section, chunks) and must find the
// same messages in the same order. Every message is JSON-parsed; per topic: count, first and
// last log time; the map's and scans' point counts, every pose, TF, status and ellipsoid.
"use strict";
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");

async function decompressHandlers() {
  const zstd = require("@foxglove/wasm-zstd");
  await zstd.isLoaded;
  const lz4 = require("lz4js");
  return {
    zstd: (data, size) => zstd.decompress(data, Number(size)),
    lz4: (data) => new Uint8Array(lz4.decompress(data)),
  };
}

const ns = (t) => BigInt(t.sec) * 1000000000n + BigInt(t.nsec);
const xyz = (v) => [v.x, v.y, v.z];
const xyzw = (q) => [q.x, q.y, q.z, q.w];

function pointCount(cloud) {
  return Buffer.from(cloud.data, "base64").length / cloud.point_stride;
}

async function main() {
  const file = process.argv[2];
  const bytes = fs.readFileSync(file);
  const handlers = await decompressHandlers();
  const out = { errors: [], topics: {}, channels: [], map: [], scans: [], poses: [], tf: [], status: [], covariance: [],
                trajectory: [] };
  const fail = (what) => { if (out.errors.length < 20) out.errors.push(what); };

  // By the summary: what Foxglove's app does when it opens a file.
  const readable = {
    size: async () => BigInt(bytes.byteLength),
    read: async (offset, length) => new Uint8Array(bytes.buffer, bytes.byteOffset + Number(offset), Number(length)),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers: handlers });
  out.header = { profile: reader.header.profile, library: reader.header.library };
  for (const [id, ch] of reader.channelsById) {
    const schema = reader.schemasById.get(ch.schemaId);
    let schemaParses = false;
    try {
      schemaParses = typeof JSON.parse(new TextDecoder().decode(schema.data)) === "object";
    } catch (e) {
      fail(ch.topic + ": schema is not JSON: " + e);
    }
    out.channels.push({ id, topic: ch.topic, messageEncoding: ch.messageEncoding, schemaName: schema.name,
                        schemaEncoding: schema.encoding, schemaParses });
  }
  const counts = {};
  for (const [id, n] of reader.statistics.channelMessageCounts) counts[reader.channelsById.get(id).topic] = Number(n);
  out.statistics = { messages: Number(reader.statistics.messageCount), channelCounts: counts,
                     chunks: reader.chunkIndexes.length, compression: [...new Set(reader.chunkIndexes.map((c) => c.compression))],
                     summaryCrc: reader.footer.summaryCrc };

  const order = [];
  let previous = -1n;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const topic = reader.channelsById.get(m.channelId).topic;
    order.push(m.channelId + ":" + m.logTime);
    if (m.logTime < previous) fail(topic + ": log time " + m.logTime + " before " + previous);
    previous = m.logTime;
    if (m.publishTime !== m.logTime) fail(topic + ": publish time differs from log time");
    const t = (out.topics[topic] ??= { count: 0, first: String(m.logTime), last: "" });
    ++t.count;
    t.last = String(m.logTime);
    let msg;
    try {
      msg = JSON.parse(new TextDecoder().decode(m.data));
    } catch (e) {
      fail(topic + ": message " + t.count + " is not JSON: " + e);
      continue;
    }
    const stamp = topic === "/covariance" ? msg.entities[0].timestamp : msg.timestamp;
    if (ns(stamp) !== m.logTime) fail(topic + ": timestamp " + ns(stamp) + " is not the log time " + m.logTime);
    const log = String(m.logTime);
    if (topic === "/map") {
      out.map.push({ log, points: pointCount(msg), frame_id: msg.frame_id, stride: msg.point_stride });
    } else if (topic === "/scan") {
      out.scans.push({ log, points: pointCount(msg), frame_id: msg.frame_id, position: xyz(msg.pose.position) });
    } else if (topic === "/pose") {
      out.poses.push({ log, frame_id: msg.frame_id, position: xyz(msg.pose.position), orientation: xyzw(msg.pose.orientation) });
    } else if (topic === "/tf") {
      out.tf.push({ log, parent: msg.parent_frame_id, child: msg.child_frame_id, translation: xyz(msg.translation) });
    } else if (topic === "/status") {
      out.status.push({ log, status: msg.status, num_points: msg.num_points, has_covariance: msg.covariance !== null });
    } else if (topic === "/covariance") {
      const s = msg.entities[0].spheres[0];
      out.covariance.push({ log, position: xyz(s.pose.position), size: xyz(s.size) });
    } else if (topic === "/trajectory") {
      const last = msg.poses[msg.poses.length - 1];
      out.trajectory.push({ log, poses: msg.poses.length, last: last ? xyz(last.position) : null });
    }
  }

  // From the start, every CRC checked: the same messages in the same order.
  const stream = new McapStreamReader({ validateCrcs: true, decompressHandlers: handlers });
  stream.append(new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength));
  let k = 0;
  for (let record; (record = stream.nextRecord()) !== undefined;) {
    if (record.type !== "Message") continue;
    if (order[k] !== record.channelId + ":" + record.logTime) fail("stream reader: message " + k + " differs");
    ++k;
  }
  out.stream = { messages: k, done: stream.done() };
  process.stdout.write(JSON.stringify(out) + "\n");
}

main().catch((e) => {
  console.error(String(e && e.stack ? e.stack : e));
  process.exit(1);
});
