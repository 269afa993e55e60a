"""`uee control --lsl` with pylsl 1.18 (its wheel's liblsl) as the other end, in a network
namespace the test makes with only loopback up (`unshare --net`, as root) and liblsl told to
resolve on this machine only: the decisions pylsl receives are the session log's, and they are
what the same samples, fed one by one to `uee.LiveController`, decide; pyxdf reads the session's
XDF recording with every sample as pushed, and `uee features` on it finds the decisions' features."""
import json
import os
import subprocess
import sys
import urllib.request
from pathlib import Path

import pylsl
import pyxdf

import uee

from test_live_samples import uee_bin

HERE = Path(__file__).parent


def private(script, *args):
    """Runs a script in a network namespace of its own, only loopback up, liblsl resolving on this
    machine only."""
    liblsl = Path(pylsl.__file__).parent / "lib" / "liblsl.so"
    assert liblsl.exists(), liblsl
    cfg = Path(args[1]) / "lsl_api.cfg"
    cfg.write_text("[multicast]\nResolveScope = machine\n")
    env = dict(os.environ, UEE_LIBLSL=str(liblsl), LSLAPICFG=str(cfg))
    line = " ".join([sys.executable, str(HERE / script), *map(str, args)])
    run = subprocess.run(["unshare", "--net", "sh", "-c", f"ip link set lo up && exec {line}"], env=env,
                         capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, run.stderr


def session(tmp_path, *mode, clock_sync=False):
    """Runs lsl_session.py privately; its result."""
    # No clock correction by default: the streams are on this machine's clock, and the time
    # stamps pass through exactly, so the offline run below sees the same times.
    sync = "true" if clock_sync else "false"
    (tmp_path / "lsl.toml").write_text(f"clock_sync = {sync}\nresolve_timeout = 20.0\nstale_after = 1.0\n")
    private("lsl_session.py", uee_bin(), tmp_path, *mode)
    return json.loads((tmp_path / "result.json").read_text())


def test_a_session_on_lsl_decides_as_the_samples_fed_one_by_one(tmp_path):
    result = session(tmp_path)
    assert result["returncode"] == 0, result["stderr"]
    labels = result["labels"]
    assert labels[:4] == ["t", "setting", "gain", "mapping"], labels
    received = [dict(zip(labels, d)) for d in result["decisions"]]
    # The log: every input line, each decision; replay re-runs it exactly.
    replay = subprocess.run([uee_bin(), "replay", tmp_path / "log.jsonl"], capture_output=True, text=True)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    records = [json.loads(l) for l in (tmp_path / "log.jsonl").read_text().splitlines()]
    logged = [o for r in records for o in r.get("outputs", [])]
    summary = records[-1]
    assert summary["ended"] == "interrupted", summary
    assert summary["rejected"] == 0, summary
    # 5 s of rest and 12 session seconds: every step but the last one or two is decided, and
    # pylsl received every decision, in order.
    assert 15 <= len(logged) <= 17, len(logged)
    assert [d["setting"] for d in received] == [o["setting"] for o in logged]
    assert [d["t"] for d in received] == [o["t"] for o in logged]
    assert result["markers"][0] == "start" and result["markers"][-1] == "end", result["markers"]
    assert result["markers"].count("choice") == sum(o["choice_step"] for o in logged)
    # The same samples, one by one, offline.
    lines = [r["input"] for r in records if "input" in r]
    offline = uee.LiveController(str(tmp_path / "rec" / "config.toml"))
    decided = [d for line in lines for d in offline.push_line(line)]
    assert [d["setting"] for d in decided] == [o["setting"] for o in logged]
    assert [d["features"] for d in decided] == [o["features"] for o in logged]
    # Every sample went in: the recording's gaze, hand and task samples.
    gaze = (tmp_path / "rec" / "gaze.csv").read_text().count("\n") - 1
    assert sum('"stream":"gaze"' in l for l in lines) == gaze

    # The XDF recording, as pyxdf reads it: every input sample with its time stamp as pushed,
    # the decisions and markers as pylsl received them.
    streams, header = pyxdf.load_xdf(str(tmp_path / "session.xdf"), synchronize_clocks=False,
                                     dejitter_timestamps=False)
    by_name = {s["info"]["name"][0]: s for s in streams}
    assert set(by_name) == {"tracker", "hand", "task", "uee-decisions", "uee-markers", "uee-log"}, set(by_name)
    assert "uee" in header["info"] and "signals" in header["info"]["uee"][0]["config"][0]
    tracker = by_name["tracker"]
    pushed = result["gaze"]
    assert list(tracker["time_stamps"]) == [g[0] for g in pushed]
    for row, g in zip(tracker["time_series"].tolist(), pushed):
        assert [None if v != v else v for v in row] == g[1:]
    assert [list(x) for x in zip(by_name["task"]["time_stamps"], (e[0] for e in by_name["task"]["time_series"]))] \
        == result["task"]
    recorded = by_name["uee-decisions"]["time_series"].tolist()
    assert [r[:2] for r in recorded] == [[d["t"], d["setting"]] for d in received]
    assert [m[0] for m in by_name["uee-markers"]["time_series"]] == result["markers"]
    # The log, record for record, in the recording: it replays from there, the recording's samples
    # and decisions checked against it; and it is fitted as the log is.
    assert [r[0] for r in by_name["uee-log"]["time_series"]] == (tmp_path / "log.jsonl").read_text().splitlines()
    replay = subprocess.run([uee_bin(), "replay", tmp_path / "session.xdf"], capture_output=True, text=True)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    fits = []
    for source in ("log.jsonl", "session.xdf"):
        fit = subprocess.run([uee_bin(), "fit", tmp_path / source, "--config", tmp_path / "rec" / "config.toml",
                              "--out", tmp_path / f"fit-{source}", "--starts", "1"], capture_output=True, text=True)
        assert fit.returncode == 0, fit.stderr
        fitted = json.loads((tmp_path / f"fit-{source}" / "fit.json").read_text())["fit"]
        for o in fitted["operators"]:
            o.pop("operator")  # named by the file
        fits.append(fitted)
    assert fits[0] == fits[1]
    # The dashboard saw each stream's health, at its rate.
    health = result["health"][-3]["streams"]
    rates = {h["stream"]: h["rate"] for h in health}
    assert set(rates) == {"gaze", "hand", "task"} and 200 < rates["gaze"] < 300 and 80 < rates["hand"] < 120, health
    assert not any(h["stale"] for h in health) and all(h["dropped"] == 0 for h in health), health
    # The recording in the dashboard's page for a finished session: its log's records, from the header.
    view = subprocess.Popen([uee_bin(), "dashboard", tmp_path / "session.xdf"], stderr=subprocess.PIPE, text=True)
    try:
        url = view.stderr.readline().split(" at ")[1].split()[0].replace("/?token=", "/events?token=")
        with urllib.request.urlopen(url, timeout=10) as events:
            first = json.loads(next(l for l in events if l.startswith(b"data:"))[5:])
        assert first["r"]["kind"] == "header" and "signals" in first["r"]["config"], first
    finally:
        view.terminate()
        assert view.wait(timeout=10) == 0
    # uee features on the XDF recording: the rows of the decided steps hold their features.
    out = tmp_path / "features.jsonl"
    f = subprocess.run([uee_bin(), "features", tmp_path / "session.xdf", "--config", tmp_path / "rec" / "config.toml",
                        "--out", out], capture_output=True, text=True)
    assert f.returncode == 0, f.stderr
    rows = {round(r["t"], 6): r for r in map(json.loads, out.read_text().splitlines())}
    for o in logged:
        row = rows[round(o["t"], 6)]
        assert [row[k] for k in ("pupil_bin", "gte_bin", "ghlt_bin", "lat_bin", "task_bin")] == o["bins"], o["t"]


def test_an_unplugged_tracker_holds_is_flagged_and_the_session_resumes_when_it_returns(tmp_path):
    result = session(tmp_path, "unplug")
    assert result["returncode"] == 0, result["stderr"]
    assert len(result["lost"]) > 1200, len(result["lost"])
    # The dashboard counted as dropped (against the tracker's nominal rate) every sample sent
    # that did not come: those lost while unplugged, and those sent before liblsl reconnected.
    gaze = [h for f in result["health"] for h in f["streams"] if h["stream"] == "gaze"][-1]
    assert gaze["dropped"] == len(result["gaze"]) - gaze["samples"] >= len(result["lost"]), gaze
    marks = result["markers"]
    assert "stale gaze" in marks and "resumed gaze" in marks, marks
    assert marks.index("stale gaze") < marks.index("resumed gaze")
    assert "clock_jump gaze" not in marks, marks
    records = [json.loads(l) for l in (tmp_path / "log.jsonl").read_text().splitlines()]
    # The streams' events while they sent (after the recording's end every stream is quiet).
    t0, last = result["t0"], result["gaze"][-1][0]
    events = [r for r in records if r["kind"] == "event" and r["at"] < last + 0.5]
    assert [(e["event"], e["about"]) for e in events] == [("stale", "gaze"), ("resumed", "gaze")], events
    replay = subprocess.run([uee_bin(), "replay", tmp_path / "log.jsonl"], capture_output=True, text=True)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    logged = [o for r in records for o in r.get("outputs", [])]
    # While the tracker was away the setting held: the steps that closed then (on the other
    # streams' samples, the gaze's signals missing) were decided without a choice.
    stale, resumed = records.index(events[0]), records.index(events[1])
    held = [o for r in records[stale:resumed] for o in r.get("outputs", [])]
    assert held and not any(o["choice_step"] or o["changed"] for o in held), held
    # A choice was due among them (every 5th decision), and was not made.
    due = [k for k, o in enumerate(logged) if k % 5 == 4]
    assert any(logged[k] in held for k in due), [logged.index(o) for o in held]
    assert any(o["choice_step"] for r in records[resumed:] for o in r.get("outputs", []))
    assert max(o["t"] for o in logged) - t0 > 19.0
    assert summary_of(records)["rejected"] == 0


def summary_of(records):
    return records[-1]


def test_streams_that_cannot_be_read_are_refused_at_the_start_by_name(tmp_path):
    subprocess.run([uee_bin(), "simulate", "--raw", tmp_path / "rec", "--steps", "1"], check=True, capture_output=True)
    private("lsl_bad_streams.py", uee_bin(), tmp_path, tmp_path / "rec" / "config.toml")
    bad = json.loads((tmp_path / "bad.json").read_text())
    expect = {
        "strings": "the gaze stream \"tracker\" has String samples; it needs numbers",
        "no y": "the gaze stream \"tracker\" has no channel for y",
        "unknown channel": "channel \"mood\" is no field",
        "two trackers": "two gaze streams have type \"Gaze\"",
        "none": "no gaze stream with type \"Gaze\" on the network within 3 s",
    }
    for case, words in expect.items():
        code, err = bad[case]
        assert code == 1 and words in err, (case, code, err)


def test_a_clock_that_jumps_is_flagged(tmp_path):
    result = session(tmp_path, "jump")
    assert result["returncode"] == 0, result["stderr"]
    assert "clock_jump gaze" in result["markers"], result["markers"]
    records = [json.loads(l) for l in (tmp_path / "log.jsonl").read_text().splitlines()]
    jumps = [r for r in records if r["kind"] == "event" and r["event"] == "clock_jump"]
    assert [j["about"] for j in jumps] == ["gaze"], jumps
    assert "+5.0" in jumps[0]["detail"] or "+4.9" in jumps[0]["detail"], jumps[0]
    replay = subprocess.run([uee_bin(), "replay", tmp_path / "log.jsonl"], capture_output=True, text=True)
    assert replay.returncode == 0, replay.stdout + replay.stderr


def test_a_killed_session_leaves_a_recording_that_reads_and_replays_as_far_as_it_goes(tmp_path):
    # With the clock offsets measured and recorded, as LabRecorder records them.
    result = session(tmp_path, "kill", clock_sync=True)
    assert result["returncode"] == -9, result["stderr"]
    streams, _ = pyxdf.load_xdf(str(tmp_path / "session.xdf"))
    by_name = {s["info"]["name"][0]: s for s in streams}
    tracker = by_name["tracker"]
    assert len(tracker["clock_times"]) >= 2 and max(map(abs, tracker["clock_values"])) < 0.01, tracker["clock_values"]
    # The samples up to the kill, each as pushed (the offsets on one machine are microseconds).
    pushed = result["gaze"][:len(tracker["time_stamps"])]
    assert len(pushed) > 250 * 9, len(pushed)
    assert max(abs(a - g[0]) for a, g in zip(tracker["time_stamps"], pushed)) < 0.01
    # Its log has no summary: the recording replays as incomplete (exit 3), every decision it
    # holds reproduced and its samples and decisions those of the log.
    replay = subprocess.run([uee_bin(), "replay", tmp_path / "session.xdf"], capture_output=True, text=True)
    assert replay.returncode == 3 and "incomplete" in replay.stderr, replay.stdout + replay.stderr
    assert "every decision reproduced" in replay.stderr, replay.stderr
    decided = by_name["uee-decisions"]["time_series"]
    assert len(decided) >= 8, len(decided)
