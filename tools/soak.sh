#!/usr/bin/env bash
# tether soak benchmark (not a CTest): a long simulated run through `tether run`, watched from
# /proc. Memory, open files and threads must stay flat once the run has warmed up.
#
#   tools/soak.sh [--duration S] [--interval S] [--warmup S] [--out DIR] [--tether BIN]
#
#   --duration S   seconds of simulated data (default 3600: one hour)
#   --interval S   seconds between two samples (default 10)
#   --warmup S     seconds of wall time after which the run counts as warm (default: a tenth of
#                  the run's wall time, read afterwards, at least two samples)
#   --out DIR      output folder (default build/soak): soak.csv, the run's log, its trajectory
#   --tether BIN   the tether binary (default build/bin/tether: a Release build)
#
# The data: the indoor_easy scenario (Azure Kinect, hall and two rooms) with its walk repeated as
# many times as the duration needs, so that the pipeline tracks a moving sensor for the whole run
# (a route shorter than the data would stand still at its end). Its pipeline is
# config/indoor_easy.yaml with the trajectory and jsonl sinks, one estimator thread.
#
# soak.csv has one line per sample: wall_s,rss_mb,fds,threads (VmRSS, entries of /proc/PID/fd,
# Threads of /proc/PID/status). At the end it prints RSS after warm-up and at the end, the
# least-squares slope of RSS after warm-up (MB per hour of wall time, and per hour of data: the
# run is not real time), and the maximum fds and threads.
# The run loads a core for its whole length: start it under `nice -n 10` on a shared machine.
set -euo pipefail

cd "$(dirname "$0")/.."
duration=3600
interval=10
warmup=""
out=build/soak
tether=build/bin/tether
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    --interval) interval="$2"; shift 2 ;;
    --warmup) warmup="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --tether) tether="$2"; shift 2 ;;
    -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
    *) echo "soak.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if [ ! -x "$tether" ]; then
  echo "soak.sh: $tether not found: build it first (cmake --build build --target tether_cli tether_source_sim ...)" >&2
  exit 1
fi
mkdir -p "$out"
out="$(cd "$out" && pwd)"

# The scenario: indoor_easy with its waypoints repeated (each lap ends near where it started),
# and the pipeline pointing at it.
/usr/bin/python3 - "$PWD/config" "$out" "$duration" <<'EOF'
import re, sys
config, out, duration = sys.argv[1], sys.argv[2], float(sys.argv[3])
text = open(f"{config}/scenarios/indoor_easy.yaml").read()
head, tail = text.split("  waypoints:\n", 1)
lines = tail.splitlines(keepends=True)
waypoints = [l for l in lines if l.startswith("    - ")]
rest = "".join(l for l in lines if not l.startswith("    - "))
laps = int(duration // 100) + 1  # a lap takes more than 100 s at 0.7 m/s
scenario = head + "  waypoints:\n" + "".join(waypoints * laps) + rest
scenario = re.sub(r"^name: .*$", "name: soak", scenario, count=1, flags=re.M)
scenario = re.sub(r"^description: .*$", f'description: "indoor_easy walked {laps} times, {duration:g} s"', scenario,
                  count=1, flags=re.M)
scenario += f"duration: {duration:g}\n"
open(f"{out}/soak_scenario.yaml", "w").write(scenario)
pipeline = open(f"{config}/indoor_easy.yaml").read()
pipeline = pipeline.replace("scenario: indoor_easy", f"scenario: {out}/soak_scenario.yaml\n  duration: {duration:g}")
pipeline = re.sub(r"^sinks:\n(  - .*\n)+", "sinks:\n  - { module: trajectory, path: trajectory.tum }\n"
                  "  - { module: jsonl, path: frames.jsonl }\n", pipeline, flags=re.M)
open(f"{out}/soak_pipeline.yaml", "w").write(pipeline)
EOF

csv="$out/soak.csv"
echo "wall_s,rss_mb,fds,threads" > "$csv"
start=$(date +%s.%N)
"$tether" run "$out/soak_pipeline.yaml" --out "$out/run" --no-progress > "$out/run.log" 2>&1 &
pid=$!
trap 'kill "$pid" 2> /dev/null || true' INT TERM
while kill -0 "$pid" 2> /dev/null; do
  if [ -r "/proc/$pid/status" ]; then
    rss=$(awk '/^VmRSS:/ { printf "%.1f", $2 / 1024 }' "/proc/$pid/status" 2> /dev/null || true)
    threads=$(awk '/^Threads:/ { print $2 }' "/proc/$pid/status" 2> /dev/null || true)
    fds=$(find "/proc/$pid/fd" -mindepth 1 -maxdepth 1 2> /dev/null | wc -l)
    now=$(date +%s.%N)
    [ -n "$rss" ] && echo "$(awk -v a="$start" -v b="$now" 'BEGIN { printf "%.1f", b - a }'),$rss,$fds,$threads" >> "$csv"
  fi
  sleep "$interval"
done
status=0
wait "$pid" || status=$?
if [ "$status" -ne 0 ]; then
  echo "soak.sh: tether run exited with $status; its log: $out/run.log" >&2
  tail -5 "$out/run.log" >&2
fi

awk -F, -v warmup="$warmup" -v duration="$duration" -v status="$status" '
  NR == 1 { next }
  { n++; t[n] = $1; r[n] = $2; if ($3 > maxfd) maxfd = $3; if ($4 > maxth) maxth = $4 }
  END {
    if (n < 3) { print "soak: fewer than three samples"; exit 1 }
    w = warmup == "" ? t[n] / 10 : warmup
    first = 0
    for (i = 1; i <= n; i++) if (t[i] >= w) { first = i; break }
    if (first == 0 || n - first < 1) first = n - 1
    sx = sy = sxx = sxy = 0; m = 0
    for (i = first; i <= n; i++) { m++; sx += t[i]; sy += r[i]; sxx += t[i] * t[i]; sxy += t[i] * r[i] }
    slope = (m * sxy - sx * sy) / (m * sxx - sx * sx)  # MB per second of wall time
    printf "soak: %g s of data in %.0f s wall (%d samples), tether run exit status %d\n", duration, t[n], n, status
    printf "RSS after warm-up (%.0f s): %.1f MB; at the end: %.1f MB; peak %.1f MB\n", t[first], r[first], r[n], peak(r, n)
    printf "RSS slope after warm-up: %.2f MB per hour of wall time, %.2f MB per hour of data\n", slope * 3600,
      slope * 3600 * t[n] / duration
    printf "max open fds: %d; max threads: %d\n", maxfd, maxth
  }
  function peak(a, k,   i, p) { p = a[1]; for (i = 2; i <= k; i++) if (a[i] > p) p = a[i]; return p }
' "$csv" | tee "$out/summary.txt"
exit "$status"
