"""uee.features (and `uee features`) against a reference written here from the published
definitions, on a simulated reaching task: fixations and blinks from pymovements 0.28 (the
field's tool) on the same samples, then each signal computed in plain numpy as docs/signals.md
states it: the pupil cleaned and corrected (Mathot et al. 2018), gaze transition entropy
(Krejtz et al. 2015), gaze-hand lead times and the look-ahead ratio (Land 2001), the outcome, the
setting and the data quality per step. Every value equal within 1e-12 (sums are taken in other
orders here), every missing signal missing in both."""
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import uee

pm_numpy = pytest.importorskip("pymovements.transforms.numpy")
pm_detection = pytest.importorskip("pymovements.events.detection")

DISPLAY = dict(width_px=1920, height_px=1080, width_cm=53.0, height_cm=30.0, distance_cm=65.0)
SPOTS = [(0.2, 0.3), (0.8, 0.3), (0.8, 0.7), (0.2, 0.7), (0.5, 0.5)]
AREAS = [dict(shape="rectangle", left=0.0, top=0.0, right=0.1, bottom=0.1),
         dict(shape="circle", x=0.5, y=0.9, radius=0.06)]
ROOT = Path(__file__).resolve().parents[2]


def task(rng, seconds, rate):
    """A reaching task: a target every 1.6-2.4 s (shown 0.6 s before the previous one is
    reached, so two are pending), the hand moving to each, the gaze on the current target, now and
    then on the next (look-ahead) or a static area, with saccades, tracker noise, blinks (pupil 0,
    gaze lost) and dropouts; the setting changes every 20 s."""
    n = int(seconds * rate)
    t = np.arange(n) / rate
    events, hand_reach = [], []
    shown, k, reach = 0.0, 0, 1.0
    while shown < seconds:
        x, y = SPOTS[(k * 3 + int(rng.integers(0, 2))) % len(SPOTS)]
        events.append((shown, dict(kind="target", id=k, x=x, y=y, radius=0.05)))
        reach = max(shown, reach) + float(rng.uniform(1.0, 2.0))
        hand_reach.append((reach, x, y))
        if rng.random() < 0.7:  # else the hand's samples say when it arrived
            events.append((reach + 0.004, dict(kind="reached", id=k)))
        events.append((reach + 0.01, dict(kind="success" if rng.random() < 0.8 else "error")))
        shown = reach - 0.6
        k += 1
    for s in range(0, int(seconds), 20):
        events.append((float(s), dict(kind="setting", setting=int(rng.integers(0, 9)))))
    events.sort(key=lambda e: e[0])
    gx, gy = np.empty(n), np.empty(n)
    i = 0
    while i < n:
        now = t[i]
        pending = [(e[1]["x"], e[1]["y"]) for j, e in enumerate(events) if e[1]["kind"] == "target" and e[0] <= now
                   and hand_reach[e[1]["id"]][0] > now]
        r = rng.random()
        if r < 0.15 and len(pending) > 1:
            here = pending[1]
        elif r < 0.25:
            here = (0.05, 0.05) if rng.random() < 0.5 else (0.5, 0.9)
        elif pending:
            here = pending[0]
        else:
            here = tuple(rng.random(2))
        d = int(rng.uniform(0.15, 0.45) * rate)
        gx[i:i + d], gy[i:i + d] = here
        i += d
        s = max(1, int(0.03 * rate))
        gx[i:i + s] = np.linspace(here[0], 0.5, s)[:max(0, min(s, n - i))]
        gy[i:i + s] = np.linspace(here[1], 0.5, s)[:max(0, min(s, n - i))]
        i += s
    noise = 0.0008 * min(1.0, 250.0 / rate)  # a faster tracker is a quieter one
    gx += rng.normal(0, noise, n)
    gy += rng.normal(0, noise, n)
    pupil = 3.5 + 0.3 * np.sin(t / 4.0) + rng.normal(0, 0.01, n)
    for _ in range(int(seconds / 4)):
        at, d = int(rng.integers(n)), int(rng.uniform(0.08, 0.3) * rate)
        pupil[at:at + d] = 0.0
        gx[at:at + d] = gy[at:at + d] = np.nan
    drop = rng.random(n) < 0.01 * min(1.0, 250.0 / rate)
    gx[drop] = gy[drop] = np.nan
    hand = []
    prev = (0.5, 0.5, 0.0)
    for when, x, y in hand_reach:
        for ht in np.arange(math.ceil(prev[2] * 100) / 100, when, 0.01):
            w = (ht - prev[2]) / max(when - prev[2], 1e-9)
            hand.append((ht, prev[0] + (x - prev[0]) * w ** 2, prev[1] + (y - prev[1]) * w ** 2))
        prev = (x, y, when)
    return t, gx, gy, pupil, [h for h in hand if h[0] < seconds], events


def write(path, t, gx, gy, pupil, hand, events):
    rows = [(tt, f"gaze,{tt!r},{'' if math.isnan(x) else repr(x)},{'' if math.isnan(y) else repr(y)},{p!r},,,,")
            for tt, x, y, p in zip(t.tolist(), gx.tolist(), gy.tolist(), pupil.tolist())]
    rows += [(float(h[0]), f"hand,{float(h[0])!r},{float(h[1])!r},{float(h[2])!r},,,,,") for h in hand]
    for when, e in events:
        when = float(when)
        cells = [e["kind"], str(e.get("id", "")), repr(float(e["x"])) if "x" in e else "",
                 repr(float(e["y"])) if "y" in e else "", repr(float(e["radius"])) if "radius" in e else "",
                 str(e.get("setting", ""))]
        rows.append((when, f"task,{when!r},{cells[2]},{cells[3]},,{cells[0]},{cells[1]},{cells[4]},{cells[5]}"))
    rows.sort(key=lambda r: r[0])
    path.write_text("stream,t,x,y,pupil,kind,id,radius,setting\n" + "\n".join(r[1] for r in rows) + "\n")


def config_text(rate):
    areas = ", ".join("{ " + ", ".join(f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"'
                                        for k, v in a.items()) + " }" for a in AREAS)
    display = ", ".join(f"{k} = {v!r}" for k, v in DISPLAY.items())
    return f"""
[signals]
display = {{ {display} }}
rate = {rate!r}
areas = [{areas}]
window = 4.0

[calibration]
pupil_diameter = {{ low = -0.3, high = 0.3 }}
gaze_entropy = {{ low = 1.0, high = 0.0 }}
gaze_hand_lead = {{ low = 0.0, high = 1.5 }}
look_ahead_ratio = {{ low = 0.0, high = 0.4 }}
"""


# The reference, from the definitions.

def fixations(t, gx, gy, rate):
    deg = pm_numpy.pix2deg(np.column_stack([gx * DISPLAY["width_px"], gy * DISPLAY["height_px"]]),
                           screen_px=(DISPLAY["width_px"], DISPLAY["height_px"]),
                           screen_cm=(DISPLAY["width_cm"], DISPLAY["height_cm"]),
                           distance_cm=DISPLAY["distance_cm"], origin="upper left")
    vel = pm_numpy.pos2vel(deg, sampling_rate=rate, method="smooth")
    frame = pm_detection.ivt(vel, timesteps=t, minimum_duration=0.1, velocity_threshold=20.0).frame
    out = []
    for on, off in zip(frame["onset"].to_numpy(), frame["offset"].to_numpy()):
        a, b = np.searchsorted(t, on), np.searchsorted(t, off)
        xs, ys = gx[a:b + 1], gy[a:b + 1]
        ok = ~(np.isnan(xs) | np.isnan(ys))
        out.append((on, off, xs[ok].mean(), ys[ok].mean()))
    return out


def clean_pupil(t, pupil):
    # The blinks' delta from the baseline period (the first 5 s): five times the 95th percentile
    # of its sample-to-sample changes, so that a live session need not wait for the end.
    base = t < t[0] + 5.0
    changes = np.abs(np.diff(pupil[base]))
    delta = 5.0 * np.percentile(changes[~np.isnan(changes)], 95)
    blinks = pm_detection.blink(pupil, timesteps=t * 1000.0, delta=delta, minimum_duration=50.0,
                                maximum_duration=500.0).frame
    blinks = list(zip(blinks["onset"].to_numpy() / 1000.0, blinks["offset"].to_numpy() / 1000.0))
    p = np.where(np.isfinite(pupil) & (pupil > 0), pupil, np.nan)
    for on, off in blinks:
        p[(t >= on / 1.0 - 0.1) & (t <= off + 0.1)] = np.nan
    i = 0
    while i < len(p):
        if not np.isnan(p[i]):
            i += 1
            continue
        j = i
        while j < len(p) and np.isnan(p[j]):
            j += 1
        if i > 0 and j < len(p) and 0 < t[j] - t[i - 1] <= 0.25:
            p[i:j] = p[i - 1] + (t[i:j] - t[i - 1]) / (t[j] - t[i - 1]) * (p[j] - p[i - 1])
        i = j
    return p, blinks


def inside(area, x, y):
    if area["shape"] == "circle":
        return (x - area["x"]) ** 2 + (y - area["y"]) ** 2 <= area["radius"] ** 2
    return area["left"] <= x <= area["right"] and area["top"] <= y <= area["bottom"]


def on_target(g, x, y):
    return (x - g["x"]) ** 2 + (y - g["y"]) ** 2 <= g["radius"] ** 2


def targets_of(events, hand):
    """Each target reached at its `reached` event or its first hand sample on it after its
    showing, whichever comes first (events before hand samples of the same time)."""
    merged = sorted([(when, 0, e) for when, e in events] + [(h[0], 1, h) for h in hand], key=lambda r: (r[0], r[1]))
    out = []
    for when, kind, e in merged:
        if kind == 1:
            for g in out:
                if g["reached"] is None and g["shown"] <= when and on_target(g, e[1], e[2]):
                    g["reached"] = when
        elif e["kind"] == "target":
            out.append(dict(e, shown=when, reached=None))
        elif e["kind"] == "reached":
            for g in reversed(out):
                if g["id"] == e["id"] and g["reached"] is None:
                    g["reached"] = max(when, g["shown"])
                    break
    return out


def pending_at(targets, when):
    return sorted([k for k, g in enumerate(targets) if g["shown"] <= when and (g["reached"] is None or when < g["reached"])],
                  key=lambda k: (targets[k]["shown"], k))


def entropy(seq, n):
    counts = np.zeros((n, n))
    for a, b in zip(seq, seq[1:]):
        counts[a, b] += 1
    if n < 2 or counts.sum() == 0:
        return None
    h = 0.0
    for row in counts:
        if row.sum() == 0:
            continue
        p = row[row > 0] / row.sum()
        h += row.sum() / counts.sum() * -(p * np.log2(p)).sum()
    return h / math.log2(n)


def look_ahead(targets, fixes):
    cuts = sorted({c for g in targets for c in (g["shown"], g["reached"]) if c is not None})
    ahead = travel = 0.0
    for on, off, x, y in fixes:
        for a, b in zip(cuts, cuts[1:] + [math.inf]):
            pending = pending_at(targets, a)
            overlap = min(off, b) - max(on, a)
            if not pending or overlap <= 0:
                continue
            travel += overlap
            if any(on_target(targets[g], x, y) for g in pending[1:]):
                ahead += overlap
    return ahead / travel if travel > 0 else None


def reference(t, gx, gy, pupil, hand, events, rate, window=4.0):
    fixes = fixations(t, gx, gy, rate)
    cleaned, blinks = clean_pupil(t, pupil)
    base = np.nanmedian(cleaned[(t >= t[0]) & (t < t[0] + 5.0)])
    corrected = cleaned - base
    targets = targets_of(events, hand)
    leads = []
    for g in targets:
        if g["reached"] is None:
            continue
        land = next((f for f in fixes if f[1] >= g["shown"] and f[0] <= g["reached"] + 0.5 and on_target(g, f[2], f[3])), None)
        if land is not None:
            leads.append((max(g["reached"], land[1]), g["reached"] - max(land[0], g["shown"])))
    labels = []
    for on, off, x, y in fixes:
        pend = pending_at(targets, on)
        label = None
        for k, g in enumerate(pend[:2]):
            if on_target(targets[g], x, y):
                label = k
                break
        if label is None:
            label = next((2 + a for a, area in enumerate(AREAS) if inside(area, x, y)), None)
        labels.append(label)
    last = max(t[-1], hand[-1][0], events[-1][0])
    rows = []
    valid = ~(np.isnan(gx) | np.isnan(gy))
    for k in range(int(math.floor((last - t[0]) / 1.0)) + 1):
        start, end = t[0] + k, t[0] + k + 1
        in_step = (t >= start) & (t < end)
        win = [i for i, f in enumerate(fixes) if end - window <= f[1] < end]
        seq = [labels[i] for i in win if labels[i] is not None]
        sizes = corrected[in_step]
        sized = sizes[~np.isnan(sizes)]
        step_leads = [v for when, v in leads if start <= when < end]
        outcome = None
        for when, e in events:
            if start <= when < end and e["kind"] in ("success", "error"):
                outcome = e["kind"] == "success"
        setting = None
        for when, e in events:
            if when < end and e["kind"] == "setting":
                setting = e["setting"]
        n = int(in_step.sum())
        vt = t[valid & (t < start)]
        since = max(vt[-1], start) if len(vt) else start
        longest = 0.0
        for tt in t[in_step & valid]:
            longest = max(longest, tt - since)
            since = tt
        rows.append(dict(
            t=end, setting=setting,
            # Missing in the baseline period, before the baseline is known.
            pupil_diameter=sized.mean() if start >= t[0] + 5.0 and n and len(sized) >= 0.5 * n and len(sized) else None,
            gaze_entropy=entropy(seq, len(AREAS) + 2),
            gaze_hand_lead=np.mean(step_leads) if step_leads else None,
            look_ahead_ratio=look_ahead(targets, [fixes[i] for i in win]),
            task_success=outcome, samples=n, valid_share=(valid & in_step).sum() / n if n else 0.0,
            blinks=sum(1 for on, _ in blinks if start <= on < end), longest_gap=max(longest, end - since)))
    return rows, len(fixes), len(leads)


@pytest.mark.parametrize("rate,seconds", [(250.0, 90.0), (1000.0, 45.0), (120.0, 120.0)])
def test_features_equal_the_definitions(tmp_path, rate, seconds):
    rng = np.random.default_rng(int(rate))
    t, gx, gy, pupil, hand, events = task(rng, seconds, rate)
    write(tmp_path / "rec.csv", t, gx, gy, pupil, hand, events)
    ours = uee.features(tmp_path / "rec.csv", config_text(rate))
    rows, n_fix, n_leads = reference(t, gx, gy, pupil, hand, events, rate)
    assert n_fix > seconds and n_leads > seconds / 4, (n_fix, n_leads)
    assert len(ours) == len(rows)
    seen = {k: 0 for k in ["pupil_diameter", "gaze_entropy", "gaze_hand_lead", "look_ahead_ratio", "task_success"]}
    for (_, o), r in zip(ours.iterrows(), rows):
        assert o["operator"] == "rec" and o["t"] == r["t"]
        assert (None if np.isnan(o["setting"]) else int(o["setting"])) == r["setting"]
        for key in ["samples", "blinks"]:
            assert o[key] == r[key], (key, r["t"], o[key], r[key])
        for key in ["valid_share", "longest_gap", "pupil_diameter", "gaze_entropy", "gaze_hand_lead", "look_ahead_ratio"]:
            mine, theirs = o[key], r[key]
            if theirs is None:
                assert np.isnan(mine), (key, r["t"], mine)
            else:
                seen[key] = seen.get(key, 0) + 1
                assert abs(mine - theirs) <= 1e-12 * max(1.0, abs(theirs)), (key, r["t"], mine, theirs)
        mine = o["task_success"]
        theirs = r["task_success"]
        assert (mine != mine and theirs is None) or (mine in (True, "true", "True")) == theirs, (r["t"], mine, theirs)
        if theirs is not None:
            seen["task_success"] += 1
    # Every signal both present and missing somewhere, so that both ways are checked.
    assert all(v > 3 for v in seen.values()), seen
    assert ours["gaze_entropy"].isna().any() or ours["gaze_hand_lead"].isna().any()
    assert (ours["look_ahead_ratio"].dropna() > 0).sum() > 3


def test_the_cli_writes_the_same_rows_and_fit_reads_them(tmp_path):
    rng = np.random.default_rng(5)
    t, gx, gy, pupil, hand, events = task(rng, 60.0, 250.0)
    write(tmp_path / "a.csv", t, gx, gy, pupil, hand, events)
    (tmp_path / "config.toml").write_text(config_text(250.0))
    uee_bin = Path(os.environ.get("UEE_BIN", ROOT / "target" / "debug" / "uee"))
    assert uee_bin.exists(), f"{uee_bin}: build the CLI first (cargo build -p uee), or set UEE_BIN"
    out = tmp_path / "features.csv"
    subprocess.run([uee_bin, "features", tmp_path / "a.csv", "--config", tmp_path / "config.toml", "--out", out,
                    "--figure", "0"], check=True, capture_output=True)
    svg, png = (tmp_path / "features_minute_0.svg").read_text(), (tmp_path / "features_minute_0.png").read_bytes()
    assert svg.startswith("<svg") and "Per-second signals" in svg and png[:8] == b"\x89PNG\r\n\x1a\n"
    late = subprocess.run([uee_bin, "features", tmp_path / "a.csv", "--config", tmp_path / "config.toml", "--out",
                           tmp_path / "other.csv", "--figure", "5"], capture_output=True, text=True)
    assert late.returncode == 2 and "--figure: 5: a has 2 minute(s)" in late.stderr, late.stderr
    assert not (tmp_path / "other.csv").exists()
    frame = uee.features(tmp_path / "a.csv", tmp_path / "config.toml")
    text = out.read_text().splitlines()
    assert len(text) == len(frame) + 1
    import pandas as pd
    import io
    again = pd.read_csv(io.StringIO("\n".join(text)), na_values=["null"], keep_default_na=False,
                        dtype={"operator": str})
    pd.testing.assert_frame_equal(again, frame)
    fitted = uee.fit(out, config=tmp_path / "config.toml", free=["noise"], starts=1)
    assert fitted is not None


def test_bad_recordings_and_configs_say_where(tmp_path):
    config = config_text(250.0)
    cases = [
        ("t,x,y\n1,0.5,0.5\n0.5,0.5,0.5\n", "rec.csv:3: t = 0.5 goes back from 1 on the hand stream"),
        ("stream,t\neeg,1\n", "rec.csv:2: unknown stream \"eeg\""),
        ("t,x,y,mood\n", "rec.csv:1: unknown column \"mood\""),
        ("stream,t,x,y\ngaze,1,left,0.5\n", "rec.csv:2: x must be a number"),
        ("t,x,y,pupil\n1,0.5,0.5,3\n5000000,0.5,0.5,3\n", "rec.csv: the samples run from t = 1 to t = 5000000: more than"),
    ]
    for text, message in cases:
        (tmp_path / "rec.csv").write_text(text)
        with pytest.raises(ValueError, match=message.replace("(", r"\(")):
            uee.features(tmp_path / "rec.csv", config)
    (tmp_path / "rec.csv").write_text("t,x,y\n1,0.5,0.5\n")
    with pytest.raises(ValueError, match="signals.window: must be a number of seconds above 0"):
        uee.features(tmp_path / "rec.csv", config.replace("window = 4.0", "window = -1.0"))
    with pytest.raises(ValueError, match=r"config:\d+: signals.display.distance_cm"):
        uee.features(tmp_path / "rec.csv", config.replace("distance_cm = 65.0", "distance_cm = 0.0"))
    with pytest.raises(ValueError, match=r"give a \[signals\] table"):
        uee.features(tmp_path / "rec.csv", "[controller]\n")
    with pytest.raises(FileNotFoundError):
        uee.features(tmp_path / "nothing.csv", config)
