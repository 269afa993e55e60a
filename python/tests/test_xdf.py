"""`uee features` on XDF recordings (the Lab Streaming Layer's, as LabRecorder writes them): the
same reaching task written once as CSV and once as XDF (gaze and hand as double64 streams with
their channel labels, the task as a string marker stream of JSON events, clock offsets and a
boundary chunk between, samples split over several chunks, some without their own time stamp).
pyxdf 1.17 (the field's reader) reads the file as written, and uee gives the same rows from it as
from the CSV."""
import json
import math
import struct

import numpy as np
import pytest

import uee

from test_features import config_text, task, write

pyxdf = pytest.importorskip("pyxdf")


def varlen(n):
    if n < 256:
        return b"\x01" + struct.pack("<B", n)
    if n < 2 ** 32:
        return b"\x04" + struct.pack("<I", n)
    return b"\x08" + struct.pack("<Q", n)


def chunk(tag, content):
    body = struct.pack("<H", tag) + content
    return varlen(len(body)) + body


def header(sid, name, kind, labels, fmt, srate):
    channels = "".join(f"<channel><label>{label}</label></channel>" for label in labels)
    xml = (f"<?xml version=\"1.0\"?><info><name>{name}</name><type>{kind}</type><channel_count>{len(labels)}"
           f"</channel_count><nominal_srate>{srate}</nominal_srate><channel_format>{fmt}</channel_format>"
           f"<desc><channels>{channels}</channels></desc></info>")
    return chunk(2, struct.pack("<I", sid) + xml.encode())


def samples(sid, rows, fmt, stamped):
    out = struct.pack("<I", sid) + varlen(len(rows))
    for (t, values), own in zip(rows, stamped):
        out += (b"\x08" + struct.pack("<d", t)) if own else b"\x00"
        if fmt == "string":
            for v in values:
                b = v.encode()
                out += varlen(len(b)) + b
        else:
            out += struct.pack(f"<{len(values)}d", *values)
    return chunk(3, out)


def xdf_of(t, gx, gy, pupil, hand, events, rate):
    """The recording as an XDF file's bytes, and what each stream holds (times, values)."""
    gaze = [(float(tt), [x, y, p]) for tt, x, y, p in zip(t, gx, gy, pupil)]
    hand_rows = [(float(h[0]), [float(h[1]), float(h[2])]) for h in hand]
    task_rows = [(float(w), [json.dumps(e)]) for w, e in events]
    out = b"XDF:" + chunk(1, b"<?xml version=\"1.0\"?><info><version>1.0</version></info>")
    out += header(1, "Tracker", "Gaze", ["x", "y", "pupil"], "double64", rate)
    out += header(2, "Device", "Hand", ["x", "y"], "double64", 100)
    out += header(7, "Task", "Markers", ["event"], "string", 0)
    for sid in (1, 2, 7):
        out += chunk(4, struct.pack("<Idd", sid, 1.0, 0.0))
    # A gaze sample keeps its own time stamp unless it follows the last by exactly 1 / rate
    # (which is what a reader deduces).
    own = [k == 0 or gaze[k][0] != gaze[k - 1][0] + 1.0 / rate for k in range(len(gaze))]
    for a in range(0, len(gaze), 997):
        out += samples(1, gaze[a:a + 997], "double64", own[a:a + 997])
        if a == 997 * 3:
            out += chunk(5, bytes(range(16)))
    out += samples(2, hand_rows, "double64", [True] * len(hand_rows))
    out += samples(7, task_rows, "string", [True] * len(task_rows))
    for sid in (1, 2, 7):
        out += chunk(6, struct.pack("<I", sid) + b"<?xml version=\"1.0\"?><info><sample_count>0</sample_count></info>")
    return out, {1: gaze, 2: hand_rows, 7: task_rows}


def test_uee_reads_an_xdf_recording_as_its_csv(tmp_path):
    rate = 250.0
    rng = np.random.default_rng(3)
    t, gx, gy, pupil, hand, events = task(rng, 40.0, rate)
    write(tmp_path / "rec.csv", t, gx, gy, pupil, hand, events)
    data, held = xdf_of(t, gx, gy, pupil, hand, events, rate)
    (tmp_path / "rec.xdf").write_bytes(data)
    streams, _ = pyxdf.load_xdf(str(tmp_path / "rec.xdf"), synchronize_clocks=False, dejitter_timestamps=False)
    by_id = {int(s["info"]["stream_id"]): s for s in streams}
    for sid, rows in held.items():
        s = by_id[sid]
        np.testing.assert_array_equal(s["time_stamps"], [r[0] for r in rows])
        if sid == 7:
            assert [v[0] for v in s["time_series"]] == [r[1][0] for r in rows]
        else:
            np.testing.assert_array_equal(s["time_series"], np.array([r[1] for r in rows]))
    ours = uee.features(tmp_path / "rec.xdf", config_text(rate))
    theirs = uee.features(tmp_path / "rec.csv", config_text(rate))
    assert len(ours) > 35
    import pandas as pd
    pd.testing.assert_frame_equal(ours.drop(columns="operator"), theirs.drop(columns="operator"))


def test_bad_xdf_files_say_where(tmp_path):
    rate = 250.0
    rng = np.random.default_rng(4)
    data, _ = xdf_of(*task(rng, 8.0, rate), rate)
    cases = [
        (b"XDX:" + data[4:], "not an XDF file"),
        # (Replacements of the same length: the chunks' lengths stay right.)
        (data.replace(b"<type>Gaze</type>", b"<type>Eyes</type>").replace(b"<name>Tracker</name>",
                                                                           b"<name>Trackor</name>"), None),
        (data.replace(b"<label>pupil</label>", b"<label>width</label>"), "unknown column \"width\""),
    ]
    for k, (bytes_, says) in enumerate(cases):
        path = tmp_path / f"bad{k}.xdf"
        path.write_bytes(bytes_)
        if says is None:
            # No gaze stream: the steps need one; the other streams alone give none.
            assert len(uee.features(path, config_text(rate))) == 0
            continue
        with pytest.raises(ValueError, match=says):
            uee.features(path, config_text(rate))
    # A file cut short (a recorder killed) is read up to its last whole chunk.
    (tmp_path / "cut.xdf").write_bytes(data[: len(data) * 2 // 3])
    (tmp_path / "whole.xdf").write_bytes(data)
    cut = uee.features(tmp_path / "cut.xdf", config_text(rate))
    whole = uee.features(tmp_path / "whole.xdf", config_text(rate))
    assert 0 < len(cut) <= len(whole)
    (tmp_path / "twice.xdf").write_bytes(data.replace(b"<type>Hand</type>", b"<type>Gaze</type>"))
    with pytest.raises(ValueError, match="two streams are the gaze stream"):
        uee.features(tmp_path / "twice.xdf", config_text(rate))
    named = config_text(rate).replace("[signals]", "[signals]\ninput = { streams = { gaze = \"Trackor\" } }")
    path = tmp_path / "named.xdf"
    path.write_bytes(cases[1][0])
    assert len(uee.features(path, named)) > 5
