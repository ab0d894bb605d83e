#!/usr/bin/env bash
# ctest pacs_orthanc_hook: Orthanc (Debian's 1.10.1, HTTP on loopback, DICOM port off) with the
# medmesh Python plugin, and a real medmeshd. A DICOM SEG of a sphere and a box (written by pydicom,
# make_seg_fixture.py) is uploaded after a malformed one; the test waits for the hook and checks what Orthanc stored: one
# Encapsulated STL per segment in the same study and Frame of Reference, in mm, each a closed mesh
# with the shape's LPS centre and volume; a retry stores nothing new; no patient data in the logs.
# usage: orthanc_hook_test.sh BUILD_DIR        Skips (77) when Orthanc, its Python plugin, DCMTK or
# pydicom are absent (scripts/install-deps.sh installs them).
set -euo pipefail
skip() { echo "SKIP: $*; scripts/install-deps.sh installs it"; exit 77; }
command -v Orthanc >/dev/null || skip "Orthanc is not installed"
plugin=/usr/share/orthanc/plugins/libOrthancPython.so
[[ -e $plugin ]] || skip "orthanc-python is not installed"
command -v stl2dcm >/dev/null || skip "DCMTK's stl2dcm is not installed"
/usr/bin/python3 -c 'import pydicom, numpy' 2>/dev/null || skip "python3-pydicom or python3-numpy is missing"

build=$(cd "$1" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  echo "--- orthanc log (tail)"; tail -n 40 "$work/orthanc.log" || true
  echo "--- medmeshd log (tail)"; tail -n 20 "$work/medmeshd.log" || true
  exit 1
}
free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

token=hook-test-token
"$build/server/medmeshd" --models "$root/models" --host 127.0.0.1 --port 0 --port-file "$work/medmeshd.port" \
  --workers 1 --threads-per-job 1 --token "$token" >"$work/medmeshd.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [[ -s $work/medmeshd.port ]] && break; sleep 0.1; done
[[ -s $work/medmeshd.port ]] || fail "medmeshd did not start"
medmesh_url="http://127.0.0.1:$(cat "$work/medmeshd.port")"

orthanc_port=$(free_port)
orthanc="http://127.0.0.1:$orthanc_port"
cat >"$work/orthanc.json" <<JSON
{
  "Name": "medmesh-hook-test",
  "HttpPort": $orthanc_port,
  "RemoteAccessAllowed": false,
  "AuthenticationEnabled": false,
  "DicomServerEnabled": false,
  "StorageDirectory": "$work/storage",
  "IndexDirectory": "$work/index",
  "StableAge": 2,
  "Plugins": ["$plugin"],
  "PythonScript": "$root/pacs/orthanc/medmesh_hook.py",
  "Medmesh": {"Url": "$medmesh_url", "Token": "$token", "PollSeconds": 0.5, "JobTimeoutSeconds": 240}
}
JSON
Orthanc "$work/orthanc.json" >"$work/orthanc.log" 2>&1 &
pids+=($!)
for _ in $(seq 150); do curl -fsS "$orthanc/system" >/dev/null 2>&1 && break; sleep 0.2; done
curl -fsS "$orthanc/system" >/dev/null || fail "Orthanc did not start"
grep -q "medmesh: hook loaded" "$work/orthanc.log" || fail "the medmesh plugin did not load"

# A malformed SEG first: the hook logs why medmeshd's job failed, stores nothing, and goes on.
/usr/bin/python3 "$here/make_seg_fixture.py" "$work/bad.dcm" --without-per-frame-groups >/dev/null
bad_series=$(curl -fsS -X POST "$orthanc/instances" --data-binary "@$work/bad.dcm" | jq -r .ParentSeries)
for _ in $(seq 120); do grep -q "series $bad_series failed" "$work/orthanc.log" && break; sleep 0.5; done
grep "series $bad_series failed" "$work/orthanc.log" | grep -q "Per-frame Functional Groups" ||
  fail "the malformed SEG's failure does not say what is wrong with it"
echo "malformed SEG: $(grep -o "series $bad_series failed.*" "$work/orthanc.log")"

/usr/bin/python3 "$here/make_seg_fixture.py" "$work/seg.dcm" >"$work/truth.json"
upload=$(curl -fsS -X POST "$orthanc/instances" --data-binary "@$work/seg.dcm")
study=$(jq -r .ParentStudy <<<"$upload")
seg_series=$(jq -r .ParentSeries <<<"$upload")

# Wait for the hook: both segments' surfaces stored (stable after 2 s, then two cascade jobs).
surfaces=""
for _ in $(seq 360); do
  surfaces=$(curl -fsS "$orthanc/studies/$study/series?expand" |
    jq -r '[.[] | select(.MainDicomTags.Modality == "M3D")] | if length == 1 then .[0].Instances[] else empty end')
  [[ $(wc -w <<<"$surfaces") -eq 2 ]] && break
  if grep -q "medmesh: series $seg_series failed" "$work/orthanc.log"; then fail "the hook reported a failure"; fi
  sleep 0.5
done
[[ $(wc -w <<<"$surfaces") -eq 2 ]] || fail "no series of 2 Encapsulated STL instances appeared in the study"

for instance in $surfaces; do
  tags=$(curl -fsS "$orthanc/instances/$instance/simplified-tags")
  segment=$(jq -r .InstanceNumber <<<"$tags")
  [[ $(jq -r .SOPClassUID <<<"$tags") == 1.2.840.10008.5.1.4.1.1.104.3 ]] || fail "segment $segment: not an Encapsulated STL"
  [[ $(jq -r .StudyInstanceUID <<<"$tags") == $(jq -r .study_uid "$work/truth.json") ]] || fail "segment $segment: another study"
  [[ $(jq -r .FrameOfReferenceUID <<<"$tags") == $(jq -r .frame_of_reference_uid "$work/truth.json") ]] ||
    fail "segment $segment: Frame of Reference UID differs from the SEG's"
  [[ $(jq -r '.MeasurementUnitsCodeSequence[0].CodeValue' <<<"$tags") == mm ]] || fail "segment $segment: units are not mm"
  curl -fsS "$orthanc/instances/$instance/content/0042-0011" -o "$work/surface.stl"
  "$build/cli/medmesh" inspect "$work/surface.stl" --json >"$work/inspect.json" || fail "segment $segment: STL does not decode"
  jq -e .cleaning.closed "$work/inspect.json" >/dev/null || fail "segment $segment: the mesh is not closed"
  /usr/bin/python3 - "$work/inspect.json" "$work/truth.json" "$segment" <<'PY' || fail "segment $segment: wrong place or size"
import json, sys
mesh, truth = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))["segments"][sys.argv[3]]
centre = [(lo + hi) / 2 for lo, hi in zip(mesh["bbox_min_mm"], mesh["bbox_max_mm"])]
offset = max(abs(c - t) for c, t in zip(centre, truth["centre_lps"]))
ratio = mesh["volume_mm3"] / truth["voxel_volume"]
print("segment %s: bbox centre %s (truth %s, off by %.2f mm), volume ratio to the voxels %.4f"
      % (sys.argv[3], [round(c, 2) for c in centre], truth["centre_lps"], offset, ratio))
sys.exit(0 if offset < 0.5 and 0.97 < ratio < 1.03 else 1)
PY
done

# A retry (the plugin's REST endpoint) finds both surfaces stored and runs no job.
retry=$(curl -fsS -X POST "$orthanc/medmesh/series/$seg_series")
[[ $(jq '.stored | length' <<<"$retry") -eq 0 ]] || fail "the retry stored again: $retry"
count=$(curl -fsS "$orthanc/studies/$study/series?expand" | jq '[.[] | select(.MainDicomTags.Modality == "M3D") | .Instances[]] | length')
[[ $count -eq 2 ]] || fail "after the retry the study holds $count surfaces, not 2"

# Neither log names the patient or the study.
for secret in Phantom MEDMESH-PHANTOM "$(jq -r .study_uid "$work/truth.json")"; do
  ! grep -q -- "$secret" "$work/orthanc.log" "$work/medmeshd.log" || fail "a log contains patient data ($secret)"
done
echo "PASS: 2 segments stored as Encapsulated STL in the SEG's study and frame of reference; retry idempotent"
