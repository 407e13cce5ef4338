#!/usr/bin/env bash
# Writes the fuzzers' seed corpora into build-fuzz/seeds/<target>/: small
# valid inputs made by the project's own tools (build/bin/mocapnet, the fuzz
# binaries in build-fuzz/bin) and files of Debian packages, never data from
# elsewhere. Called by scripts/fuzz.sh after both builds.
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=build-fuzz/seeds
rm -rf "$seeds"
mkdir -p "$seeds"/{bvh,openpose,mmpose,csv,model,service,json}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Four frames of the procedural walk as OpenPose BODY25 files, clean and noisy.
build/bin/mocapnet synth --procedural 8 --count 4 --sequence -o "$tmp/clean" > /dev/null
build/bin/mocapnet synth --procedural 8 --count 4 --sequence --noisy -o "$tmp/noisy" > /dev/null
clean=("$tmp"/clean/sample_*_keypoints.json)
cp "${clean[0]}" "$seeds/openpose/clean.json"
noisy=("$tmp"/noisy/sample_*_keypoints.json)
cp "${noisy[0]}" "$seeds/openpose/noisy.json"
printf '{"version":1.3,"people":[]}\n' > "$seeds/openpose/no-person.json"

# BVH: the project's own writer (a conversion of those frames) and a CMU file
# from assimp's test models cut to its first three frames.
build/bin/mocapnet convert --from "$tmp/clean" --size 1920 1080 --lambda 2.0 -o "$seeds/bvh/converted.bvh" > /dev/null
awk '/^Frames:/ {print "Frames: 3"; next} /^Frame Time:/ {print; rows = 3; next}
     rows == "" {print; next} rows > 0 {print; rows--}' /usr/share/assimp/models/BVH/01_01.bvh > "$seeds/bvh/cmu-01_01.bvh"

# MocapNET CSV: the same frames' BODY25 points under MocapNET's column names
# (keypoint_csv.cpp, BODY25 order), in pixels.
names=(head neck rshoulder relbow rhand lshoulder lelbow lhand hip rhip rknee rfoot lhip lknee lfoot
       endsite_eye.r endsite_eye.l rear lear endsite_toe1-2.l endsite_toe5-3.l lheel endsite_toe1-2.r
       endsite_toe5-3.r rheel)
{
  header="frameNumber,skeletonID,totalSkeletons"
  for n in "${names[@]}"; do header+=",2DX_$n,2DY_$n,visible_$n"; done
  echo "$header"
  frame=0
  for f in "${clean[@]}"; do
    echo "$frame,0,1,$(tr -d '\n' < "$f" | sed -n 's/.*"pose_keypoints_2d":\[\([^]]*\)\].*/\1/p')"
    frame=$((frame + 1))
  done
} > "$seeds/csv/walk.csv"

# MocapNET 2 CSV and MMPose predictions: the example files of proto/examples
# (written in the shape those tools write, README "Inputs").
cp proto/examples/mocapnet2.csv "$seeds/csv/mocapnet2.csv"
cp proto/examples/rtmpose-wholebody.json "$seeds/mmpose/video.json"
cp "${clean[0]}" "$seeds/mmpose/openpose.json"
printf '[]\n' > "$seeds/mmpose/no-person.json"
# The CSV fuzzer's first byte picks the coordinates (fuzz/csv_fuzz.cpp).
for f in "$seeds"/csv/*.csv; do { printf '\x00'; cat "$f"; } > "$f.tmp" && mv "$f.tmp" "$f"; done

# JSON (the parse's fast path against nlohmann's): the JSON seeds above.
for f in "$seeds"/openpose/*.json "$seeds"/mmpose/*.json; do
  cp "$f" "$seeds/json/$(basename "$(dirname "$f")")-$(basename "$f")"  # both have a no-person.json
done

# Model files: the model fuzzer writes its own tiny model's files, one seed per mode.
MOCAPNET_FUZZ_WRITE_SEEDS="$seeds/model" build-fuzz/bin/model_fuzz > /dev/null 2>&1

# Service: the first byte is the route (fuzz/service_fuzz.cpp), the rest the
# body; frames are the bundled example request's first three.
frames=$(sed -n '2,4p' proto/examples/walk-request.json | tr -d '\n' | sed 's/,$//')
body() { printf "\\x$1" > "$seeds/service/$2"; cat >> "$seeds/service/$2"; }
echo "{\"width\": 1920, \"height\": 1080, \"frames\": [$frames]}" | body 00 estimate.json
echo "{\"width\": 640, \"height\": 480, \"format\": \"body25\", \"frame\": {\"body\": [$(seq -s, 1 75)]}}" |
  body 00 estimate-person.json
echo "{\"width\": 1920, \"height\": 1080, \"fps\": 30, \"frames\": [$frames]}" | body 01 convert.json
echo '{"width": 1920, "height": 1080, "fps": 25, "temporal": {"filter": "causal", "hysteresis.frames": 3}}' |
  body 02 open.json
echo '{"width": 1280, "height": 720, "camera": {"fov": 75}}' | body 02 open-fov.json
echo "{\"width\": 1920, \"height\": 1080, \"coordinates\": \"pixels\", \"camera\": {\"fx\": 1000, \"fy\": 1000, \"cx\": 960, \"cy\": 540}, \"frames\": [$frames]}" |
  body 00 estimate-camera.json
echo "{\"first_frame\": 0, \"frames\": [$frames]}" | body 03 append.json
echo "{\"op\": \"estimate\", \"id\": 7, \"width\": 1920, \"height\": 1080, \"frames\": [$frames]}" | body 04 zmq-estimate.json
echo '{"op": "session.open", "id": "a", "width": 1920, "height": 1080}' | body 04 zmq-open.json
echo '{"op": "session.append", "session": "00000000000000000000000000000000", "frames": []}' | body 04 zmq-append.json
echo '{"op": "models"}' | body 04 zmq-models.json

for t in "$seeds"/*; do echo "fuzz-seeds: $(ls "$t" | wc -l) seeds in $t"; done
