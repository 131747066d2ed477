#!/usr/bin/env bash
# Real fast hand-held motion: TUM fr1/desk (595 Kinect frames), the default tracker. The default
# once lost track at frame 112 and never came back (281 frames lost, 43.8 cm ATE); this holds it
# to: every frame either tracked or re-anchored, at most 5 frames untracked, ATE under 6 cm (3.9
# measured, docs/results.md) and no frame above the recovery budget's cost (~1000 iterations).
# Skipped (exit 77) when the data set is absent.
# Usage: bash test_tum_desk.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
DATA="$2/../shared/data/tum-fr1-desk"
if [ ! -f "$DATA/depth.txt" ]; then
  echo "SKIP: $DATA absent"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$SL" track "$DATA" -o "$tmp/t.tum" --stats-json "$tmp/stats.json" 2>"$tmp/track.err" |
  tee "$tmp/track.out"
/usr/bin/python3 - "$tmp/stats.json" <<'PY' || fail "see above"
import json, sys
s = json.load(open(sys.argv[1]))
frames, untracked = s["frames"], s["frames"] - s["tracked"]
ate = s["ate_rmse_m"]
worst = max(f["iterations"] for f in s["per_frame"])
stamps = [f["t_s"] for f in s["per_frame"]]
print(f"check: 595 frames (got {frames}), <= 5 untracked (got {untracked}), ATE < 6 cm "
      f"(got {100 * ate:.2f}), <= 1000 iterations per frame (worst {worst}), capture times "
      f"distinct at full precision")
ok = (frames == 595 and untracked <= 5 and ate < 0.06 and worst <= 1000
      and len(set(stamps)) == frames and abs(stamps[0] - 1305031453.374112) < 1e-6)
sys.exit(0 if ok else 1)
PY
echo "PASS"
