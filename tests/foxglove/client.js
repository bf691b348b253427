// A Foxglove WebSocket client for sink/foxglove's tests, built on the protocol's own client
// library (@foxglove/ws-protocol) over the `ws` package: connects, subscribes to every advertised
// channel, decodes every message (JSON; base64 point data decoded and counted) and writes what it
// got as one JSON file when the server closes the connection.
//
//   node client.js PORT_FILE OUT.json [TIMEOUT_S]
//
// Exit status: 0 after the server closed; 2 on a timeout or an error (OUT.json is written anyway).
"use strict";

const fs = require("fs");
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");

const [portFile, outPath, timeoutArg] = process.argv.slice(2);
if (!portFile || !outPath) {
  console.error("usage: node client.js PORT_FILE OUT.json [TIMEOUT_S]");
  process.exit(64);
}
const timeoutMs = 1000 * Number(timeoutArg ?? 60);
const started = Date.now();

const result = {
  serverInfo: null,
  subprotocol: null,
  channels: [], // as advertised
  counts: {}, // topic -> messages
  errors: [],
  map: [], // {points, stride, frame_id, bytes}
  scans: [], // {points, stride, frame_id, pose}
  poses: [], // {ns, frame_id, position, orientation}
  tf: [], // {parent, child, translation}
  trajectory: [], // number of poses in each message
  trajectoryLast: null, // the last message's last pose
  status: [], // {index, status, num_points, inlier_share, latency_ms, dropped_scans, position_sigma, covariance}
  covariance: [], // {position, size, frame_id}
  times: [], // time messages (ns, as strings)
  logTimeMatches: true, // messageData's log time equals the message's timestamp
  samplePoint: null,
  closed: false,
  timeout: false,
};

function finish(code) {
  fs.writeFileSync(outPath, JSON.stringify(result, null, 1));
  process.exit(code);
}
setTimeout(() => {
  result.timeout = true;
  finish(2);
}, timeoutMs);

function stampNs(t) {
  return BigInt(t.sec) * 1000000000n + BigInt(t.nsec);
}

function decodeCloud(msg) {
  const bytes = Buffer.from(msg.data, "base64");
  if (msg.point_stride <= 0 || bytes.length % msg.point_stride !== 0) {
    result.errors.push(`point data of ${bytes.length} bytes is not a whole number of ${msg.point_stride}-byte points`);
  }
  const n = Math.floor(bytes.length / msg.point_stride);
  const x = msg.fields.find((f) => f.name === "x");
  if (!x || x.type !== 7) result.errors.push("no float32 x field");
  let finite = true;
  for (let i = 0; i < n; ++i) {
    for (const f of msg.fields) {
      if (f.type === 7 && !Number.isFinite(bytes.readFloatLE(i * msg.point_stride + f.offset))) finite = false;
    }
  }
  if (!finite) result.errors.push("a point coordinate is not finite");
  const first =
    n > 0 ? [0, 4, 8].map((o) => bytes.readFloatLE(o)) : null;
  return { n, first };
}

function connect() {
  let port;
  try {
    port = Number(fs.readFileSync(portFile, "utf8").trim());
  } catch {
    port = 0;
  }
  if (!port) {
    if (Date.now() - started > timeoutMs) return;
    setTimeout(connect, 50);
    return;
  }
  const ws = new WebSocket(`ws://127.0.0.1:${port}`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  ws.on("upgrade", (res) => {
    result.subprotocol = res.headers["sec-websocket-protocol"] ?? null;
  });
  const client = new FoxgloveClient({ ws });
  const topicOf = new Map(); // subscription id -> topic
  client.on("serverInfo", (info) => {
    result.serverInfo = info;
  });
  client.on("time", ({ timestamp }) => result.times.push(timestamp.toString()));
  client.on("status", (s) => result.errors.push(`server status ${s.level}: ${s.message}`));
  client.on("error", (e) => result.errors.push(`client error: ${e?.message ?? e}`));
  client.on("advertise", (channels) => {
    for (const ch of channels) {
      result.channels.push({
        id: ch.id,
        topic: ch.topic,
        encoding: ch.encoding,
        schemaName: ch.schemaName,
        schemaEncoding: ch.schemaEncoding,
        schemaParses: (() => {
          try {
            JSON.parse(ch.schema);
            return true;
          } catch {
            return false;
          }
        })(),
      });
      topicOf.set(client.subscribe(ch.id), ch.topic);
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const topic = topicOf.get(subscriptionId);
    if (topic === undefined) {
      result.errors.push(`message for unknown subscription ${subscriptionId}`);
      return;
    }
    result.counts[topic] = (result.counts[topic] ?? 0) + 1;
    let msg;
    try {
      msg = JSON.parse(new TextDecoder().decode(data));
    } catch (e) {
      result.errors.push(`${topic}: not JSON: ${e.message}`);
      return;
    }
    if (msg.timestamp && stampNs(msg.timestamp) !== timestamp) result.logTimeMatches = false;
    switch (topic) {
      case "/map": {
        const { n, first } = decodeCloud(msg);
        result.map.push({ points: n, stride: msg.point_stride, frame_id: msg.frame_id, bytes: data.byteLength });
        if (first) result.samplePoint = first;
        break;
      }
      case "/scan": {
        const { n } = decodeCloud(msg);
        result.scans.push({ points: n, stride: msg.point_stride, frame_id: msg.frame_id, pose: msg.pose });
        break;
      }
      case "/pose":
        result.poses.push({
          ns: stampNs(msg.timestamp).toString(),
          frame_id: msg.frame_id,
          position: [msg.pose.position.x, msg.pose.position.y, msg.pose.position.z],
          orientation: [msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w],
        });
        break;
      case "/tf":
        result.tf.push({
          parent: msg.parent_frame_id,
          child: msg.child_frame_id,
          translation: [msg.translation.x, msg.translation.y, msg.translation.z],
        });
        break;
      case "/trajectory":
        result.trajectory.push(msg.poses.length);
        if (msg.poses.length > 0) result.trajectoryLast = msg.poses[msg.poses.length - 1];
        break;
      case "/status":
        result.status.push({
          index: msg.index,
          status: msg.status,
          num_points: msg.num_points,
          inlier_share: msg.inlier_share,
          latency_ms: msg.latency_ms,
          dropped_scans: msg.dropped_scans,
          position_sigma: msg.position_sigma,
          covariance: msg.covariance,
        });
        break;
      case "/covariance": {
        const e = msg.entities[0];
        const s = e.spheres[0];
        result.covariance.push({
          frame_id: e.frame_id,
          position: [s.pose.position.x, s.pose.position.y, s.pose.position.z],
          size: [s.size.x, s.size.y, s.size.z],
        });
        break;
      }
      default:
        result.errors.push(`unexpected topic ${topic}`);
    }
  });
  client.on("close", () => {
    result.closed = true;
    finish(result.errors.length === 0 ? 0 : 2);
  });
}

connect();
