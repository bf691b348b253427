#!/usr/bin/env bash
# tether end-to-end latency benchmark (not a CTest): the ROS 1 daemon on a real rosmaster, fed a
# simulated MID-360-density bag (about 20k returns a frame at 10 Hz) by ROS's own rospy at its
# record times, with rospy subscribing to the daemon's odometry.
#
#   tools/bench_latency.sh [--duration S] [--points N] [--loops K] [--out DIR] [--tether BIN]
#
#   --duration S  seconds of data (default 60)
#   --points N    firings a frame (default 62000: ~20k returns, as config/mid360_replay.yaml)
#   --loops K     replay the bag K times (default 1): the stamps jump back at each loop, the daemon
#                 resets and re-tracks; K loops of a short bag make a long live run for the RSS
#   --out DIR     work folder (default build/bench_latency): the bag, the logs, latency.csv
#   --tether BIN  the tether binary (default build/bin/tether: a Release build)
#
# Each cloud is published 0.1 s after its record time, when its sweep is complete, as a driver
# publishes it (the simulator's record time is the sweep's start).
# Latency, end to end: from the moment the replayer's publish() of a scan returned (replay_bag.py
# --log) to the moment the subscriber got the odometry of that scan's stamp (record_topics.py's
# `received`), both time.time() on this machine. It covers ROS's transport both ways, the
# daemon's queue and decoding, the deskew wait for the IMU, and the frame's work. The daemon's own
# figure (FrameOutput::latency_ms, receipt to output, from sink/jsonl) is printed beside it.
# The daemon's RSS is sampled every 10 s (rss.csv): flat after warm-up is the goal.
# Needs ros-core, python3-rosbag and python3-rospy (tools/setup.sh installs them).
set -euo pipefail

cd "$(dirname "$0")/.."
duration=60
points=62000
loops=1
out=build/bench_latency
tether=build/bin/tether
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    --points) points="$2"; shift 2 ;;
    --loops) loops="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --tether) tether="$2"; shift 2 ;;
    -h|--help) sed -n '2,21p' "$0"; exit 0 ;;
    *) echo "bench_latency.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ -x "$tether" ] || { echo "bench_latency.sh: $tether not found: build tether first" >&2; exit 2; }
command -v rosmaster > /dev/null || { echo "bench_latency.sh: no rosmaster (apt-get install ros-core)" >&2; exit 2; }
mkdir -p "$out"
out=$(cd "$out" && pwd)
scripts=$PWD/tests/ros1

# The data, recorded once per (duration, points).
data="$out/sim_${duration}s_${points}"
bag="$data/outdoor_02.bag"
if [ ! -f "$bag" ]; then
  echo "bench_latency: recording $duration s of outdoor_02 at $points firings a frame"
  "$tether" sim outdoor_02 --duration "$duration" --set sensor.points_per_frame="$points" --format bag \
    --record-set compression=none --no-progress --out "$data" > "$out/sim.log"
fi
pose=$(/usr/bin/python3 -c "
import rosbag
m = next(rosbag.Bag('$bag').read_messages(topics=['/reference']))[1].pose.pose
p, q = m.position, m.orientation
print('[%r, %r, %r, %r, %r, %r, %r]' % (p.x, p.y, p.z, q.x, q.y, q.z, q.w))")

# The daemon's pipeline: config/mid360_replay.yaml's stages, live.
cat > "$out/live.yaml" << EOF
source: { module: ros1, end_after_idle: 3.0 }
preprocess:
  - { module: deskew }
  - { module: crop, min_range: 0.5, max_range: 60.0 }
  - { module: voxel_grid, leaf: 0.25 }
registration: { module: vgicp, resolution: 1.0, k_neighbors: 10 }
estimator: { mode: tight, window: 5.0, scan_to_scan: 3 }
map: { path: $data/map.pcd }
init: { pose: $pose }
sinks:
  - { module: ros1 }
  - { module: jsonl, path: frames.jsonl }
run: { threads: 2 }
EOF

port=$(/usr/bin/python3 -c "import socket; s = socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_HOSTNAME=127.0.0.1
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done; }
trap cleanup EXIT
rosmaster --core -p "$port" > "$out/master.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do (echo > "/dev/tcp/127.0.0.1/$port") 2> /dev/null && break; sleep 0.1; done

run="$out/run"
rm -rf "$run"
mkdir -p "$run"
seconds=$(( (duration + 30) * loops + 60 ))
/usr/bin/python3 "$scripts/record_topics.py" "$run/topics.jsonl" --seconds "$seconds" > "$run/recorder.log" 2>&1 &
recorder=$!
pids+=($recorder)
"$tether" run "$out/live.yaml" --no-progress --out "$run" > "$run/daemon.log" 2>&1 &
daemon=$!
pids+=($daemon)
for _ in $(seq 300); do
  grep -q ready "$run/recorder.log" 2> /dev/null && grep -q "subscribed; waiting" "$run/daemon.log" 2> /dev/null && break
  sleep 0.1
done
echo "wall_s,rss_mb" > "$run/rss.csv"
(
  start=$SECONDS
  while kill -0 "$daemon" 2> /dev/null; do
    rss=$(awk '/^VmRSS/ { print $2 / 1024 }' "/proc/$daemon/status" 2> /dev/null || true)
    [ -n "$rss" ] && echo "$((SECONDS - start)),$rss" >> "$run/rss.csv"
    sleep 10
  done
) &
pids+=($!)
sleep 0.5
echo "bench_latency: replaying $loops x $duration s (log: $run)"
/usr/bin/python3 "$scripts/replay_bag.py" "$bag" --topics /points /imu /tf_static --loops "$loops" --points-delay 0.1 \
  --log "$run/published.txt" > "$run/replay.log" 2>&1
wait "$daemon" || { echo "bench_latency: the daemon failed (see $run/daemon.log)" >&2; exit 1; }
kill "$recorder" 2> /dev/null || true
wait "$recorder" 2> /dev/null || true

/usr/bin/python3 - "$run" << 'EOF'
import json, statistics, sys
run = sys.argv[1]
import bisect
published = {}
for line in open(run + '/published.txt'):
    topic, stamp, wall = line.split()
    if topic == '/points':
        published.setdefault(float(stamp), []).append(float(wall))
stamps = sorted(published)
e2e = []
for line in open(run + '/topics.jsonl'):
    m = json.loads(line)
    if m['topic'] != 'odometry':
        continue
    # The scan of this stamp (a source may move the stamp within the sweep: the nearest within 50 ms).
    i = bisect.bisect_left(stamps, m['stamp'])
    near = [stamps[k] for k in (i - 1, i) if 0 <= k < len(stamps) and abs(stamps[k] - m['stamp']) < 0.05]
    if not near:
        continue
    sent = published[min(near, key=lambda s: abs(s - m['stamp']))]
    before = [w for w in sent if w <= m['received']]  # a looped bag publishes a stamp once per loop
    if before:
        e2e.append((m['stamp'], 1e3 * (m['received'] - max(before))))
frames = [json.loads(l) for l in open(run + '/frames.jsonl') if l.strip() and json.loads(l)['points'] > 0]
# The start (the map loads while the first scans wait) is reported apart: the first 5 s of data.
start = min(f['stamp'] for f in frames) + 5.0 if frames else 0.0
def steady(pairs):
    return [v for t, v in pairs if t >= start]
inner_all = [(f['stamp'], f['latency_ms']) for f in frames]
inner = steady(inner_all)
work = steady([(f['stamp'], f['frame_ms']) for f in frames])
points = [f['points'] for f in frames]
def q(v, p):
    v = sorted(v)
    return v[min(len(v) - 1, int(p * len(v)))] if v else float('nan')
rss = [float(l.split(',')[1]) for l in open(run + '/rss.csv').readlines()[1:]]
summary = json.load(open(run + '/summary.json'))
print('bench_latency: %d scans published, %d odometry messages matched, %d frames, %d scans dropped' %
      (len(published), len(e2e), len(frames), summary['live']['dropped_scans']))
print('  points a frame after preprocessing: median %d' % (statistics.median(points) if points else 0))
print('  after the first 5 s of data:')
for name, v in (('end to end (publish -> odometry received)', steady(e2e)), ('daemon (receipt -> output)', inner),
                ('frame work (frame_ms)', work), ('end to end, the first 5 s too', [v for _, v in e2e])):
    print('  %-44s median %6.1f  p95 %6.1f  p99 %6.1f  max %6.1f ms' % (name, q(v, 0.5), q(v, 0.95), q(v, 0.99), max(v) if v else float('nan')))
if rss:
    warm = rss[len(rss) // 10:] if len(rss) >= 10 else rss
    n = len(warm)
    slope = 0.0
    if n >= 2:
        xs = [10.0 * i / 3600.0 for i in range(n)]
        mx, my = sum(xs) / n, sum(warm) / n
        den = sum((x - mx) ** 2 for x in xs)
        slope = sum((x - mx) * (y - my) for x, y in zip(xs, warm)) / den if den else 0.0
    if len(rss) >= 30:
        print('  RSS: %.0f MB after warm-up, %.0f MB at the end, max %.0f MB, slope %+.1f MB/h (%d samples)' %
              (warm[0], rss[-1], max(rss), slope, len(rss)))
    else:
        print('  RSS: %.0f MB at the end, max %.0f MB (%d samples: too few for a slope; --loops for a long run)' %
              (rss[-1], max(rss), len(rss)))
with open(run + '/latency.csv', 'w') as f:
    f.write('stamp,e2e_ms\n' + ''.join('%.6f,%.3f\n' % p for p in e2e))
EOF
