# medmesh PACS hook: an Orthanc Python plugin (orthanc-python 4.0, Orthanc 1.10.1, Debian 12).
#
# When a series of modality SEG becomes stable, each segment of each SEG instance goes to medmeshd
# as a job (POST /v1/jobs, application/dicom, label=N, format=stl, frame=lps); every result comes
# back into the same study as a DICOM Encapsulated STL instance (DCMTK's stl2dcm, millimetre units)
# in one new series that carries the SEG's Frame of Reference UID, so the surface registers with the
# images it was segmented from.
#
# Why a Python plugin and not Lua: Lua callbacks run serially on one context and HttpPost blocks it,
# so one slow mesh job would stall every other Lua event. Here the change callback only enqueues;
# one worker thread talks to medmeshd.
#
# Idempotent: the result's Series and SOP Instance UIDs are derived (2.25 UUID form) from the source
# SOP Instance UID, the segment number and the model's checksum. A retry, a re-sent series or an
# Orthanc restart finds the instance already stored (/tools/lookup) and does not run the job again.
#
# Patient data: logs name only Orthanc resource ids, job ids and segment numbers — never tags,
# names or UIDs; nothing is written to disk except the transient files stl2dcm needs, in a private
# temporary directory removed after each segment.
#
# Configuration: the "Medmesh" section of Orthanc's configuration (see orthanc.json.example).
import hashlib
import json
import os
import queue
import subprocess
import tempfile
import threading
import time
import urllib.error
import urllib.parse
import urllib.request

import orthanc

DEFAULTS = {
    "Url": "http://127.0.0.1:8080",   # medmeshd base URL
    "Token": "",                      # medmeshd --token, sent as a Bearer token when set
    "Model": "",                      # model name; empty: the service's default model
    "Stages": "",                     # cascade stages; empty: all
    "PollSeconds": 1.0,               # job status polling interval
    "JobTimeoutSeconds": 900,         # give up on one segment after this long
    "Retries": 5,                     # attempts when medmeshd is unreachable or busy (503)
    "QueueSize": 1000,                # pending series beyond this are dropped with a warning
    "Stl2Dcm": "stl2dcm",             # DCMTK's stl2dcm executable
    "SeriesDescription": "medmesh surface",
    "SeriesNumber": 9700,
}
SEG_SOP_CLASS = "1.2.840.10008.5.1.4.1.1.66.4"


def load_settings():
    section = json.loads(orthanc.GetConfiguration()).get("Medmesh", {})
    unknown = sorted(set(section) - set(DEFAULTS))
    if unknown:
        orthanc.LogWarning("medmesh: ignoring unknown Medmesh settings: " + ", ".join(unknown))
    return {**DEFAULTS, **{k: v for k, v in section.items() if k in DEFAULTS}}


SETTINGS = load_settings()


class RetryLater(Exception):
    """medmeshd could not take the work now (unreachable, 503); the same request may succeed later."""


class JobFailed(Exception):
    """medmeshd refused or failed the job; retrying the same input would fail the same way."""


def derived_uid(*parts):
    # DICOM PS3.5 §B.2: "2.25." + the decimal form of a 128-bit number (here from SHA-256).
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    return "2.25." + str(int.from_bytes(digest[:16], "big"))


def medmesh_request(method, path, body=None, content_type=None, idempotency_key=None):
    headers = {"Accept": "*/*"}
    if idempotency_key:
        headers["Idempotency-Key"] = idempotency_key
    if SETTINGS["Token"]:
        headers["Authorization"] = "Bearer " + SETTINGS["Token"]
    if content_type:
        headers["Content-Type"] = content_type
    request = urllib.request.Request(SETTINGS["Url"].rstrip("/") + path, data=body, method=method, headers=headers)
    try:
        with urllib.request.urlopen(request, timeout=60) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as e:
        detail = e.read()
        if e.code == 503:
            raise RetryLater("medmeshd busy (503)")
        try:
            detail = json.loads(detail).get("detail", "")
        except ValueError:
            detail = ""
        raise JobFailed("medmeshd answered %d: %s" % (e.code, detail))
    except (urllib.error.URLError, OSError) as e:
        raise RetryLater("medmeshd unreachable: %s" % getattr(e, "reason", e))


def model_checksum():
    _, body = medmesh_request("GET", "/v1/models")
    catalogue = json.loads(body)
    name = SETTINGS["Model"] or catalogue["default"]
    for model in catalogue["models"]:
        if model["name"] == name:
            return name, model["checksum"]
    raise JobFailed("medmeshd has no model named " + name)


def run_job(seg_bytes, segment_number, surface_uid):
    # The surface's own derived UID keys the submission: a POST retried after a lost answer (a
    # timeout, a restart of this worker) gets the job the first one queued instead of a second.
    query = {"label": segment_number, "format": "stl", "frame": "lps"}
    if SETTINGS["Model"]:
        query["model"] = SETTINGS["Model"]
    if SETTINGS["Stages"] != "":
        query["stages"] = SETTINGS["Stages"]
    _, body = medmesh_request("POST", "/v1/jobs?" + urllib.parse.urlencode(query), seg_bytes, "application/dicom",
                              idempotency_key=surface_uid)
    job = json.loads(body)
    deadline = time.monotonic() + float(SETTINGS["JobTimeoutSeconds"])
    while job["state"] in ("queued", "running"):
        if time.monotonic() > deadline:
            medmesh_request("DELETE", "/v1/jobs/" + job["id"])
            raise JobFailed("job %s timed out" % job["id"])
        time.sleep(float(SETTINGS["PollSeconds"]))
        job = json.loads(medmesh_request("GET", "/v1/jobs/" + job["id"])[1])
    if job["state"] != "succeeded":
        error = job.get("error") or {}
        raise JobFailed("job %s %s: %s" % (job["id"], job["state"], error.get("detail", "")))
    _, stl = medmesh_request("GET", "/v1/jobs/%s/result" % job["id"])
    return job["id"], stl


def already_stored(sop_uid):
    return bool(json.loads(orthanc.RestApiPost("/tools/lookup", sop_uid)))


def encapsulate(stl, seg_path, frame_of_reference, series_uid, sop_uid, segment_number, workdir):
    stl_path, dcm_path = os.path.join(workdir, "surface.stl"), os.path.join(workdir, "surface.dcm")
    with open(stl_path, "wb") as f:
        f.write(stl)
    command = [
        SETTINGS["Stl2Dcm"], "-q",
        "+st", seg_path,                     # patient and study of the SEG, a new series
        "+mu", "UCUM", "mm", "mm",           # stl2dcm's default unit is micrometres
        "+t", "medmesh surface, segment %d" % segment_number,
        "+mn", "medmesh", "+mm", "medmeshd", "+ds", "1", "+sv", "medmesh",
        "-an",                               # the surface holds no burned-in identifiers
        "+is", str(segment_number),
        "-k", "0020,0052=" + frame_of_reference,
        "-k", "0020,000E=" + series_uid,
        "-k", "0008,0018=" + sop_uid,
        "-k", "0008,103E=" + SETTINGS["SeriesDescription"],
        "-k", "0020,0011=%d" % int(SETTINGS["SeriesNumber"]),
        stl_path, dcm_path,
    ]
    completed = subprocess.run(command, capture_output=True, timeout=300)
    if completed.returncode != 0:
        raise JobFailed("stl2dcm failed with exit code %d" % completed.returncode)
    with open(dcm_path, "rb") as f:
        return f.read()


def process_instance(instance_id, model, checksum):
    tags = json.loads(orthanc.RestApiGet("/instances/%s/simplified-tags" % instance_id))
    if tags.get("SOPClassUID") != SEG_SOP_CLASS:
        return []
    source_uid, frame_of_reference = tags["SOPInstanceUID"], tags.get("FrameOfReferenceUID", "")
    if not frame_of_reference:
        raise JobFailed("instance %s has no Frame of Reference UID" % instance_id)
    segments = sorted(int(s["SegmentNumber"]) for s in tags.get("SegmentSequence", []))
    series_uid = derived_uid("medmesh-series", source_uid, model, checksum)
    stored = []
    seg_bytes = None
    with tempfile.TemporaryDirectory(prefix="medmesh-hook-") as workdir:
        seg_path = os.path.join(workdir, "source.dcm")
        for number in segments:
            sop_uid = derived_uid("medmesh-instance", source_uid, number, model, checksum)
            if already_stored(sop_uid):
                orthanc.LogInfo("medmesh: instance %s segment %d already has its surface" % (instance_id, number))
                continue
            if seg_bytes is None:
                seg_bytes = orthanc.RestApiGet("/instances/%s/file" % instance_id)
                with open(seg_path, "wb") as f:
                    f.write(seg_bytes)
            job_id, stl = run_job(seg_bytes, number, sop_uid)
            dicom = encapsulate(stl, seg_path, frame_of_reference, series_uid, sop_uid, number, workdir)
            answer = json.loads(orthanc.RestApiPost("/instances", dicom))
            stored.append({"segment": number, "job": job_id, "instance": answer["ID"], "status": answer["Status"]})
            orthanc.LogWarning("medmesh: instance %s segment %d: job %s stored as instance %s"
                               % (instance_id, number, job_id, answer["ID"]))
    return stored


def process_series(series_id):
    series = json.loads(orthanc.RestApiGet("/series/" + series_id))
    if series.get("MainDicomTags", {}).get("Modality") != "SEG":
        return {"series": series_id, "skipped": "not a SEG series"}
    model, checksum = model_checksum()
    stored = []
    for instance_id in series["Instances"]:
        stored += process_instance(instance_id, model, checksum)
    return {"series": series_id, "model": model, "stored": stored}


class Worker:
    """One thread, one series at a time: the service's queue, not Orthanc's, absorbs bursts."""

    def __init__(self):
        self.pending = queue.Queue(maxsize=int(SETTINGS["QueueSize"]))
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self.loop, name="medmesh-hook", daemon=True)
        self.thread.start()

    def submit(self, series_id):
        try:
            self.pending.put_nowait(series_id)
        except queue.Full:
            orthanc.LogWarning("medmesh: queue full, series %s not processed (POST /medmesh/series/%s to retry)"
                               % (series_id, series_id))

    def run(self, series_id):
        with self.lock:  # the REST retry endpoint and the worker never process one series twice at once
            return process_series(series_id)

    def loop(self):
        while True:
            series_id = self.pending.get()
            for attempt in range(int(SETTINGS["Retries"]) + 1):
                try:
                    self.run(series_id)
                    break
                except RetryLater as e:
                    orthanc.LogWarning("medmesh: series %s attempt %d: %s" % (series_id, attempt + 1, e))
                    time.sleep(min(60, 2 ** attempt))
                except JobFailed as e:
                    orthanc.LogError("medmesh: series %s failed: %s" % (series_id, e))
                    break
                except Exception as e:  # never let one bad series stop the worker
                    orthanc.LogError("medmesh: series %s failed: %s" % (series_id, type(e).__name__))
                    break


WORKER = Worker()


def on_change(change_type, level, resource_id):
    if change_type == orthanc.ChangeType.STABLE_SERIES:
        WORKER.submit(resource_id)


def on_retry(output, uri, **request):
    # POST /medmesh/series/{id}: process a series now (a manual retry); answers what was stored.
    if request["method"] != "POST":
        output.SendMethodNotAllowed("POST")
        return
    try:
        result = WORKER.run(request["groups"][0])
        output.AnswerBuffer(json.dumps(result), "application/json")
    except (RetryLater, JobFailed) as e:
        output.SendHttpStatus(503 if isinstance(e, RetryLater) else 422, json.dumps({"error": str(e)}))


orthanc.RegisterOnChangeCallback(on_change)
orthanc.RegisterRestCallback("/medmesh/series/(.*)", on_retry)
orthanc.LogWarning("medmesh: hook loaded, service " + SETTINGS["Url"])
