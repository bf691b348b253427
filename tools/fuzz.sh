#!/usr/bin/env bash
# tether fuzzing: builds the libFuzzer targets of tests/fuzz in build-fuzz/ (clang-14, with
# AddressSanitizer and UndefinedBehaviorSanitizer), seeds each with valid files written as the
# tests write them, and runs each for a bounded time.
#
#   tools/fuzz.sh [--time S] [--runs N] [TARGET ...]
#                                          S seconds a target (default 60), or N executions a target
#                                          (the long campaign: --runs 10000000); every target by default:
#                                          fuzz_mcap fuzz_db3 fuzz_cdr fuzz_ros1 fuzz_cloud fuzz_ouster
#                                          fuzz_cloud_file fuzz_text fuzz_pipeline fuzz_scenario
#                                          fuzz_vgicp_cache fuzz_ndt_cache fuzz_global_cache
#
# The corpus grows in build-fuzz/corpus/<target>/ from run to run (the seeds stay in
# build-fuzz/corpus/seeds/<target>/). Exits non-zero when a target crashed (or leaked, ran out of
# memory or time), printing the reproducer: `build-fuzz/fuzz/<target> <file>` replays it.
# Needs clang-14 and libclang-rt-14-dev (the libFuzzer and sanitizer runtimes).
set -euo pipefail

cd "$(dirname "$0")/.."
time=60
runs=""
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --time) time="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) targets+=("$1"); shift ;;
  esac
done
if [ ${#targets[@]} -eq 0 ]; then
  targets=(fuzz_mcap fuzz_db3 fuzz_cdr fuzz_ros1 fuzz_cloud fuzz_ouster fuzz_cloud_file fuzz_text fuzz_pipeline fuzz_scenario
    fuzz_vgicp_cache fuzz_ndt_cache fuzz_global_cache)
fi

export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
dir=build-fuzz
mkdir -p "$dir"
cmake -S . -B "$dir" -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DTETHER_FUZZ=ON -DTETHER_BUILD_BENCHMARKS=OFF > "$dir/configure.log" || { cat "$dir/configure.log"; exit 1; }
cmake --build "$dir" -j2 --target "${targets[@]}"

# The seeds: a short simulated dataset written by the tests' own writers, with few points a scan
# (small inputs are fast to mutate). The dataset comes from the Release tree's `tether sim`.
seeds="$dir/corpus/seeds"
make_seeds() {
  if [ ! -x build/bin/tether ]; then
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
    cmake --build build -j2 --target tether_cli tether_source_sim
  fi
  local work="$dir/corpus/data"
  rm -rf "$work" "$seeds"
  mkdir -p "$work" "$seeds"/{fuzz_mcap,fuzz_db3,fuzz_cdr,fuzz_ros1,fuzz_cloud,fuzz_ouster}
  build/bin/tether sim outdoor_01 --duration 0.2 --threads 1 --no-progress --out "$work/dataset" > /dev/null
  local points=(--max-points 16)
  for c in none bz2 lz4; do
    /usr/bin/python3 tests/rosbag/dataset_to_bag.py "$work/dataset" "$seeds/fuzz_ros1/$c.bag" --compression "$c" "${points[@]}"
  done
  local js=tests/rosbag2/write_rosbag2.js
  if [ -d tests/rosbag2/node_modules ]; then
    for c in none zstd lz4; do node "$js" "$work/dataset" "$seeds/fuzz_mcap/$c.mcap" --format mcap --compression "$c" "${points[@]}"; done
    node "$js" "$work/dataset" "$seeds/fuzz_mcap/flat.mcap" --format mcap --no-chunks "${points[@]}"
    node "$js" "$work/dataset" "$seeds/fuzz_mcap/nosummary.mcap" --format mcap --compression zstd --no-summary "${points[@]}"
    node "$js" "$work/dataset" "$work/dump.jsonl" --format dump "${points[@]}"
    python3 tests/rosbag2/make_db3.py "$work/dump.jsonl" "$work/db3"
    cp "$work/db3/db3_0.db3" "$seeds/fuzz_db3/"
  else
    # The JavaScript bag writers come from npm (tools/setup.sh --deps runs `npm ci`).
    echo "fuzz: no tests/rosbag2/node_modules: fuzz_mcap, fuzz_db3 and fuzz_cdr start without seeds" >&2
    : > "$work/dump.jsonl"
  fi
  python3 - "$work/dump.jsonl" "$seeds" <<'EOF'
import base64, json, struct, sys
dump, seeds = sys.argv[1], sys.argv[2]
# fuzz_cdr: a type byte (fuzz_cdr.cpp's order), then the message.
types = ['sensor_msgs/msg/PointCloud2', 'sensor_msgs/msg/Imu', 'nav_msgs/msg/Odometry']
seen = set()
for line in open(dump):
    m = json.loads(line)
    if m['type'] in types and m['type'] not in seen:
        seen.add(m['type'])
        with open('%s/fuzz_cdr/%s' % (seeds, m['type'].replace('/', '_')), 'wb') as f:
            f.write(bytes([types.index(m['type'])]) + base64.b64decode(m['data']))
# fuzz_cloud: a layout (fuzz_cloud.cpp's header) and 4 points of the drivers' layouts. Names:
# 0 x 1 y 2 z 3 intensity 4 reflectivity 5 ring 6 t 7 time 8 offset_time 9 timestamp.
layouts = {
    'ouster': ([(0, 0, 7), (1, 4, 7), (2, 8, 7), (3, 12, 7), (6, 16, 6), (5, 20, 4)], 24),
    'velodyne': ([(0, 0, 7), (1, 4, 7), (2, 8, 7), (3, 12, 7), (5, 16, 4), (7, 18, 7)], 22),
    'livox': ([(0, 0, 7), (1, 4, 7), (2, 8, 7), (4, 12, 2), (9, 16, 8)], 24),
    'float64': ([(0, 0, 8), (1, 8, 8), (2, 16, 8), (8, 24, 6)], 28),
}
for name, (fields, step) in layouts.items():
    head = struct.pack('<IIIIBBB', 2, 2, step, 2 * step, 0, 0, len(fields))
    head += b''.join(struct.pack('<BIBI', n, offset, datatype, 1) for n, offset, datatype in fields)
    data = bytes((i * 37) % 251 for i in range(4 * step))
    open('%s/fuzz_cloud/%s' % (seeds, name), 'wb').write(head + data)
EOF
  # fuzz_ouster: the first 12 records (lidar and IMU packets) of the OS1-128 capture.
  local capture="${TETHER_SHARED_DATA_DIR:-../shared/data}/sequences/ouster_os1_128/OS-1-128_v2.3.0_1024x10_lb_n3.pcap"
  if [ -f "$capture" ]; then
    python3 - "$capture" "$seeds/fuzz_ouster" <<'EOF'
import struct, sys
data = open(sys.argv[1], 'rb').read()
out, at = [data[:24]], 24
for _ in range(12):
    incl = struct.unpack_from('<I', data, at + 8)[0]
    out.append(data[at:at + 16 + incl])
    at += 16 + incl
open(sys.argv[2] + '/lb_12_records.pcap', 'wb').write(b''.join(out))
EOF
  fi
}
recorded=0
for t in "${targets[@]}"; do
  case "$t" in fuzz_mcap|fuzz_db3|fuzz_cdr|fuzz_ros1|fuzz_cloud|fuzz_ouster) recorded=1 ;; esac
done
if [ "$recorded" -eq 1 ] && { [ ! -d "$seeds/fuzz_ouster" ] || [ -z "$(ls -A "$seeds/fuzz_cloud")" ]; }; then make_seeds; fi
# The file readers' seeds: the real files of tests/data and the shared data, cut short and
# rewritten in every format (tests/fuzz/make_seeds.py); the caches' seeds: caches that each cache
# target writes itself (TETHER_FUZZ_WRITE_SEEDS), as the backends save them.
if [ ! -d "$seeds/fuzz_cloud_file" ]; then
  python3 tests/fuzz/make_seeds.py "$seeds" "${TETHER_SHARED_DATA_DIR:-../shared/data}"
fi
for t in fuzz_vgicp_cache fuzz_ndt_cache fuzz_global_cache; do
  if [ -x "$dir/fuzz/$t" ] && [ ! -d "$seeds/$t" ]; then
    mkdir -p "$seeds/$t.partial"
    TETHER_FUZZ_WRITE_SEEDS="$seeds/$t.partial" "$dir/fuzz/$t" > /dev/null 2>&1 && mv "$seeds/$t.partial" "$seeds/$t"
  fi
done

export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:${ASAN_OPTIONS:-}"
# The targets write each input to a file (tests/fuzz/fuzz_file.hpp): in memory, not on the disk
# (a tmpfs runs the file readers 4 times faster here).
if [ -z "${TMPDIR:-}" ] && [ -d /dev/shm ] && [ -w /dev/shm ]; then export TMPDIR=/dev/shm; fi
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
failed=0
summary=""
for t in "${targets[@]}"; do
  mkdir -p "$dir/corpus/$t" "$dir/crashes/$t"
  log="$dir/crashes/$t/last.log"
  if [ -n "$runs" ]; then
    bound=(-runs="$runs")
    echo "fuzz: $t for $runs executions"
  else
    bound=(-max_total_time="$time")
    echo "fuzz: $t for $time s"
  fi
  set +e
  started=$SECONDS
  dict=()
  if [ -f "tests/fuzz/$t.dict" ]; then dict=(-dict="tests/fuzz/$t.dict"); fi
  # What the target once found (tests/data/fuzz/<target>/) is read with the seeds.
  found=()
  if [ -d "tests/data/fuzz/$t" ]; then found=("tests/data/fuzz/$t"); fi
  "$dir/fuzz/$t" "${bound[@]}" -timeout=20 -rss_limit_mb=3072 -print_final_stats=1 "${dict[@]}" \
    -artifact_prefix="$dir/crashes/$t/" "$dir/corpus/$t" "$seeds/$t" "${found[@]}" > "$log" 2>&1
  rc=$?
  set -e
  executed=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  if [ "$rc" -ne 0 ]; then
    failed=1
    reproducer=$(grep -o "Test unit written to .*" "$log" | sed 's/Test unit written to //' | tail -1)
    summary+="  $t: FAILED after $executed runs: ${reproducer:-see $log} (log: $log)"$'\n'
    grep -m1 -E "^==[0-9]+==ERROR|runtime error|deadly signal|out-of-memory|timeout" "$log" | sed 's/^/    /' || true
  else
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || echo "?")
    ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || echo "?")
    summary+="  $t: $executed runs in $((SECONDS - started)) s ($rate/s), cov $cov, ft $ft, no crash"$'\n'
  fi
done
if [ -n "$runs" ]; then echo "fuzz: $runs executions a target"; else echo "fuzz: ${time} s a target"; fi
printf '%s' "$summary"
exit "$failed"
