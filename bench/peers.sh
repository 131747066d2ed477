#!/usr/bin/env bash
# Sightline against its peers on the same frames, alternating runs (issue 5, docs/benchmarks.md):
#   - Sightline's default tracker (frame-to-model), the same refined against the map of all
#     frames (`--refine 6`, "refined"), with each pair's sigma the range sigma as it is, not
#     projected across the surface (tuning incidence_sigma_from_noise false, "range-sigma": the
#     default until 2026-12-24, the same as the default on the DP200), the default without the map
#     (`--no-model`) and the paper's variant (`sightline track`);
#   - a projective point-to-plane ICP from PCL 1.13 parts (bench/peer_pcl.cpp; needs libpcl-dev);
#   - Open3D's point-to-plane ICP (bench/peer_open3d_sequence.py; needs python3-open3d). It reads
#     7-Scenes' millimetre z-depth itself; the simulated DP200 sequences (radial ranges) reach it
#     as the range-corrected points bench/sightline_bench_points writes, what the others track;
#   - Open3D's frame-to-model tracking ("o3d-tsdf": its dense SLAM's TSDF map and multi-scale
#     point-to-plane odometry, bench/peer_open3d_fusion.py; needs python3-open3d), on the
#     7-Scenes sequences only (it reads z-depth PNGs).
# Datasets: ../shared/data/7scenes-redkitchen-300 when present, and simulated 64x64 DP200
# sequences written by `sightline simulate`: the robot run, sideways steps, a flat wall seen
# while moving sideways and while standing still, a corridor walked forward.
#   bash bench/peers.sh BUILD_DIR [ROUNDS]      (ROUNDS alternating runs per tracker, default 3)
# Prints, per dataset, each tracker's ms/frame (median of the rounds' medians, min-max; loading
# excluded), ATE and RPE per 1 s from `sightline evaluate`, and the ratios to the default; then,
# on 7-Scenes, where its reference poses jump, each tracker's ATE with the jumps taken out of the
# reference and on either side, how the depth frames at each jump agree with each pose, and how
# frames 1 s and 2 s apart agree along the whole run (pair_fit --gap 30 / 60).
# Every run is pinned to CPU 0 and single-threaded.
set -euo pipefail
BUILD=${1:?usage: bash bench/peers.sh BUILD_DIR [ROUNDS]}
ROUNDS=${2:-3}
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
SL="$BUILD/clients/cli/sightline"
PCL="$BUILD/bench/sightline_peer_pcl"
POINTS="$BUILD/bench/sightline_bench_points"
PAIR_FIT="$BUILD/bench/sightline_bench_pair_fit"
[ -x "$SL" ] || { echo "peers.sh: $SL not built" >&2; exit 1; }
PIN=()
command -v taskset >/dev/null && PIN=(taskset -c 0)
export OMP_NUM_THREADS=1
HAVE_PCL=0; [ -x "$PCL" ] && HAVE_PCL=1
HAVE_O3D=0; /usr/bin/python3 -c "import open3d" 2>/dev/null && HAVE_O3D=1
HAVE_POINTS=0; [ -x "$POINTS" ] && HAVE_POINTS=1
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

echo "== machine: $(nproc --all) CPUs, $(lscpu | sed -n 's/Model name: *//p'), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== commit $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown), $ROUNDS rounds"
[ $HAVE_PCL = 1 ] || echo "note: PCL peer skipped ($PCL not built: apt-get install -y libpcl-dev, then rebuild)"
[ $HAVE_O3D = 1 ] || echo "note: Open3D peer skipped (apt-get install -y python3-open3d)"
[ $HAVE_O3D = 0 ] || [ $HAVE_POINTS = 1 ] ||
  echo "note: Open3D peer skipped on the simulated sequences ($POINTS not built)"

# name|folder|--sensor value or ''|how the Open3D peer gets the frames: depth (reads them itself)
# or points (from sightline_bench_points, with a normal radius of 20 cm: a 64x64 frame's points lie
# 3-5 cm apart, and Open3D's 30-neighbour cap then decides, as it does on 7-Scenes; of 5, 8, 10,
# 15 and 20 cm, 20 gave Open3D its lowest ATE on the sideways sequence)
# FILE [PREFIX]: a time-stamped list (depth.txt, a TUM trajectory) played backwards: the rows in
# reverse order, each keeping the time of its slot (PREFIX goes before each row's first field).
reverse_in_time() {
  awk -v prefix="${2:-}" '/^#/ { print; next } NF { n++; t[n] = $1; $1 = ""; row[n] = prefix substr($0, 2) }
    END { for (i = 1; i <= n; i++) printf "%s %s\n", t[i], row[n + 1 - i] }' "$1"
}
DATASETS=()
SEVEN="$ROOT/../shared/data/7scenes-redkitchen-300"
if [ -d "$SEVEN" ]; then
  DATASETS+=("7scenes-redkitchen-300|$SEVEN|7scenes|depth")
  # Faster motion on the same real frames: every n-th frame (at 30 Hz the steps are n times
  # longer: every 16th is ~12 cm and ~4 deg apart). Only index files are written; they name the
  # shared PNGs by absolute path and keep the reference poses of the frames kept.
  for n in 4 8 16; do
    mkdir -p "$WORK/7scenes-every-$n"
    awk -v n="$n" -v dir="$SEVEN" '/^#/ { print; next } { if (k++ % n == 0) print $1, dir "/" $2 }' \
      "$SEVEN/depth.txt" >"$WORK/7scenes-every-$n/depth.txt"
    cp "$SEVEN/groundtruth.txt" "$WORK/7scenes-every-$n/"
    DATASETS+=("7scenes-every-$n|$WORK/7scenes-every-$n|7scenes|depth")
  done
  # The same frames played backwards, a second sequence from the same data: the map grows from
  # the other end. Frame k gets the time of frame 299-k, and so does its reference pose.
  mkdir -p "$WORK/7scenes-reversed"
  reverse_in_time "$SEVEN/depth.txt" "$SEVEN/" >"$WORK/7scenes-reversed/depth.txt"
  reverse_in_time "$SEVEN/groundtruth.txt" >"$WORK/7scenes-reversed/groundtruth.txt"
  DATASETS+=("7scenes-reversed|$WORK/7scenes-reversed|7scenes|depth")
else
  echo "note: $SEVEN absent: 7-Scenes skipped"
fi
# name:scene:trajectory:exposure (the wall is 1 m away: at the room's exposure 3 it saturates).
# Along a flat wall the motion cannot be observed, so the moving wall's ATE mostly says whether a
# tracker's drift happens to point the way the robot went; the still wall shows the drift itself.
for spec in "robot-run:room:robot-run:3" "sideways:room:lateral:3" "flat-wall:wall:lateral:1" \
  "still-wall:wall:stationary:1" "corridor:corridor:forward:3"; do
  IFS=: read -r name scene trajectory exposure <<<"$spec"
  "$SL" simulate "$WORK/$name" --scene "$scene" --trajectory "$trajectory" --seed 3 \
    --exposure "$exposure" >/dev/null 2>&1
  DATASETS+=("sim-$name|$WORK/$name||points")
done

# Sightline's variants (see the case below) and the peers, in the order they run and print.
TRACKERS=(default refined range-sigma no-model paper pcl open3d o3d-tsdf)
RESULTS="$WORK/results.tsv"  # dataset tracker round ms ate rpe_m rpe_deg
: >"$RESULTS"
evaluate() {  # GROUND_TRUTH ESTIMATE -> "ate rpe_m rpe_deg"
  "$SL" evaluate "$1" "$2" | awk -F': ' '/^ate_rmse_m/{a=$2} /^rpe_trans_rmse_m_per_delta/{t=$2}
    /^rpe_rot_rmse_deg_per_delta/{r=$2} END {print a, t, r}'
}
for entry in "${DATASETS[@]}"; do
  IFS='|' read -r name folder sensor o3d <<<"$entry"
  sensor_flag=(); [ -n "$sensor" ] && sensor_flag=(--sensor "$sensor")
  echo "-- $name"
  o3d_flags=()
  if [ "$o3d" = points ] && [ $HAVE_O3D = 1 ] && [ $HAVE_POINTS = 1 ]; then
    mkdir -p "$WORK/$name.points"
    "$POINTS" "$folder" "$WORK/$name.points" "${sensor_flag[@]}" >/dev/null
    o3d_flags=(--points "$WORK/$name.points" --normal-radius 0.2)
  fi
  for round in $(seq "$ROUNDS"); do
    for tracker in "${TRACKERS[@]}"; do
      out="$WORK/$name.$tracker.$round.tum"
      case $tracker in
        default | refined | range-sigma | no-model | paper)
          # no-model: the default tracker aligning to raw keyframes, without the TSDF map;
          # refined: the default, then 6 passes against the map of all frames (--refine 6), its
          # ms/frame the tracking median plus the refinement's time divided by the frames;
          # range-sigma: the default with each pair's sigma not projected (a --config file)
          method_flags=(--method "$tracker")
          [ "$tracker" = no-model ] && method_flags=(--method default --no-model)
          [ "$tracker" = refined ] && method_flags=(--method default --refine 6)
          if [ "$tracker" = range-sigma ]; then
            echo '{"tuning": {"incidence_sigma_from_noise": false, "min_incidence_cos": 1}}' \
              >"$WORK/range-sigma.json"
            method_flags=(--config "$WORK/range-sigma.json")
          fi
          "${PIN[@]}" "$SL" track "$folder" "${sensor_flag[@]}" "${method_flags[@]}" -o "$out" \
            --stats-json "$out.json" >/dev/null 2>&1
          ms=$(/usr/bin/python3 -c 'import json,sys; s = json.load(open(sys.argv[1])); print(s["registration_ms"]["median"] + s.get("refine", {}).get("ms", 0) / s["frames"])' "$out.json") ;;
        pcl)
          [ $HAVE_PCL = 1 ] || continue
          ms=$("${PIN[@]}" "$PCL" "$folder" "$out" "${sensor_flag[@]}" | sed -n 's/.* \([0-9.]*\) ms\/frame median.*/\1/p') ;;
        open3d)
          [ $HAVE_O3D = 1 ] && { [ "$o3d" = depth ] || [ ${#o3d_flags[@]} -gt 0 ]; } || continue
          ms=$("${PIN[@]}" /usr/bin/python3 "$ROOT/bench/peer_open3d_sequence.py" "$folder" "$out" "${o3d_flags[@]}" | sed -n 's/.* \([0-9.]*\) ms\/frame median.*/\1/p') ;;
        o3d-tsdf)
          [ $HAVE_O3D = 1 ] && [ "$o3d" = depth ] || continue
          ms=$("${PIN[@]}" /usr/bin/python3 "$ROOT/bench/peer_open3d_fusion.py" "$folder" "$out" 2>/dev/null | sed -n 's/.* \([0-9.]*\) ms\/frame median.*/\1/p') ;;
      esac
      read -r ate rpe_m rpe_deg <<<"$(evaluate "$folder/groundtruth.txt" "$out")"
      printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$name" "$tracker" "$round" "$ms" "$ate" "$rpe_m" "$rpe_deg" >>"$RESULTS"
      printf '   round %s %-8s %8.2f ms/frame  ATE %.2f cm\n' "$round" "$tracker" "$ms" "$(awk -v a="$ate" 'BEGIN{print 100*a}')"
    done
  done
done

echo
echo "== summary (ms/frame: median of the rounds' medians [min-max]; ATE and RPE: median of the rounds)"
/usr/bin/python3 - "$RESULTS" <<'EOF'
import collections, statistics, sys
rows = collections.defaultdict(list)
order = []
for line in open(sys.argv[1]):
    d, t, _, ms, ate, rpe_m, rpe_deg = line.split("\t")
    if (d, t) not in rows:
        order.append((d, t))
    rows[(d, t)].append((float(ms), float(ate), float(rpe_m), float(rpe_deg)))
print(f"{'dataset':24} {'tracker':8} {'ms/frame':>20} {'ATE cm':>8} {'RPE cm, deg /1 s':>18}"
      f" {'ms vs default':>14} {'ATE vs default':>15}")
base = {}
for d, t in order:
    r = rows[(d, t)]
    ms = statistics.median(x[0] for x in r)
    ate = statistics.median(x[1] for x in r)
    rpe_m = statistics.median(x[2] for x in r)
    rpe_deg = statistics.median(x[3] for x in r)
    if t == "default":
        base[d] = (ms, ate)
    b_ms, b_ate = base.get(d, (ms, ate))
    spread = f"{ms:7.2f} [{min(x[0] for x in r):.2f}-{max(x[0] for x in r):.2f}]"
    print(f"{d:24} {t:8} {spread:>20} {100 * ate:8.2f} {100 * rpe_m:8.2f}, {rpe_deg:6.2f}"
          f" {ms / b_ms:13.1f}x {ate / b_ate:14.2f}x")
EOF

# 7-Scenes' reference poses come from dense tracking themselves: where they jump between two
# frames further than the camera moves, no smooth trajectory can match both sides. Each tracker's
# round-1 trajectory against the reference with the jumps taken out, and per stretch.
SEVEN_RUNS=()
for tracker in "${TRACKERS[@]}"; do
  f="$WORK/7scenes-redkitchen-300.$tracker.1.tum"
  [ -f "$f" ] && SEVEN_RUNS+=("$f")
done
if [ ${#SEVEN_RUNS[@]} -gt 0 ]; then
  echo
  echo "== 7-Scenes: the reference's jumps and the ATE per stretch between them (round 1; bench/reference_steps.py)"
  (cd "$WORK" && /usr/bin/python3 "$ROOT/bench/reference_steps.py" "$SEVEN/groundtruth.txt" \
    "${SEVEN_RUNS[@]##*/}") | tee "$WORK/reference_steps.txt"
  # Which side the depth agrees with: the two frames of each jump, and frames 8 either side of
  # it, under each relative pose (7-Scenes has one reference pose a frame, so pose k is frame k).
  PAIRS=()
  frames=$(grep -vc '^#' "$SEVEN/depth.txt")
  for k in $(sed -n 's/^  jump into pose \([0-9]*\) .*/\1/p' "$WORK/reference_steps.txt"); do
    PAIRS+=(--pair "$((k - 1)):$k")
    ((k >= 8 && k + 8 < frames)) && PAIRS+=(--pair "$((k - 8)):$((k + 8))")
  done
  if [ ${#PAIRS[@]} -gt 0 ]; then
    echo
    echo "== 7-Scenes: how the frames at each jump agree under each relative pose (bench/pair_fit.cpp)"
    "$PAIR_FIT" "$SEVEN" --sensor 7scenes "${PAIRS[@]}" "$SEVEN/groundtruth.txt" "${SEVEN_RUNS[@]}"
  fi
  # Drift of either the reference or an estimate: frames 30 and 60 apart (1 s, 2 s), every 5th.
  for gap in 30 60; do
    echo
    echo "== 7-Scenes: frames $gap apart, every 5th, under each relative pose (bench/pair_fit.cpp --gap $gap; summary only)"
    "$PAIR_FIT" "$SEVEN" --sensor 7scenes --gap "$gap" "$SEVEN/groundtruth.txt" "${SEVEN_RUNS[@]}" |
      sed -n '/^summary/,$p'
  done
  # How much of an estimate depends on the order the frames come in: the backwards run's poses put
  # back in forward time, against the forward run's (no reference involved).
  echo
  echo "== 7-Scenes: each tracker's backwards estimate against its forward one (round 1)"
  for tracker in "${TRACKERS[@]}"; do
    fwd="$WORK/7scenes-redkitchen-300.$tracker.1.tum" back="$WORK/7scenes-reversed.$tracker.1.tum"
    [ -f "$fwd" ] && [ -f "$back" ] || continue
    reverse_in_time "$back" >"$back.forward-time.tum"
    "$SL" evaluate "$fwd" "$back.forward-time.tum" |
      awk -v t="$tracker" '/^ate_rmse_m:/ { printf "  %-10s ATE %.2f cm\n", t, 100 * $2 }'
  done
fi
