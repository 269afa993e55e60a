"""Raw eye-tracker samples to the paper's signals, on uee's Rust code: the display's geometry,
gaze velocity, fixation and blink detection, and `features`, the whole pipeline (docs/signals.md). Each function follows its
published definition as pymovements implements it (python/tests/test_signals.py runs pymovements
on the same samples); the docs of `uee_embodiment::signals` say where a choice was pymovements'.

Gaze comes in normalized display coordinates (0 to 1 from the upper-left corner), NaN for an
invalid sample; times in seconds."""
import numpy as np

from . import _uee

__all__ = ["degrees", "velocities", "ivt", "idt", "blinks", "features"]


def _floats(name, x):
    try:
        return np.ascontiguousarray(x, dtype=float).ravel()
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of numbers, got {type(x).__name__}") from None


def _events(found):
    first, last, onset, offset = found
    return {"first": np.array(first, dtype=np.int64), "last": np.array(last, dtype=np.int64),
            "onset": np.array(onset, dtype=float), "offset": np.array(offset, dtype=float)}


def degrees(x, y, display):
    """Normalized gaze to degrees of visual angle from the display's centre (pymovements'
    `pix2deg`, origin "upper left"). `display`: a dict of width_px, height_px, width_cm,
    height_cm, distance_cm."""
    keys = ["width_px", "height_px", "width_cm", "height_cm", "distance_cm"]
    if not isinstance(display, dict) or set(display) != set(keys):
        raise ValueError(f"display must be a dict of exactly {', '.join(keys)}")
    return _uee.degrees(_floats("x", x), _floats("y", y), *[float(display[k]) for k in keys])


def velocities(x, y, rate, method="preceding"):
    """Velocity in degrees per second of positions in degrees sampled at `rate` Hz, by
    pymovements' `pos2vel` methods: "preceding", "neighbors" or "smooth"."""
    return _uee.velocities(_floats("x", x), _floats("y", y), float(rate), str(method))


def ivt(t, vx, vy, threshold=20.0, min_duration=0.1, include_nan=False):
    """Fixations by velocity threshold (Salvucci and Goldberg 2000): samples slower than
    `threshold` degrees per second, runs lasting at least `min_duration` seconds from first to
    last sample. A dict of arrays: first, last (sample indices), onset, offset (times)."""
    return _events(_uee.ivt(_floats("t", t), _floats("vx", vx), _floats("vy", vy), float(threshold),
                            float(min_duration), bool(include_nan)))


def idt(t, x, y, threshold=1.0, min_samples=100, include_nan=False):
    """Fixations by dispersion threshold (Salvucci and Goldberg 2000): windows of at least
    `min_samples` samples whose dispersion `(max x - min x) + (max y - min y)` stays within
    `threshold` degrees. A dict of arrays: first, last, onset, offset."""
    if isinstance(min_samples, bool) or not isinstance(min_samples, (int, np.integer)):
        raise TypeError(f"min_samples must be an integer, got {type(min_samples).__name__}")
    if not 2 <= min_samples <= 1 << 30:
        raise ValueError(f"min_samples must be from 2 to 2^30, got {min_samples}")
    return _events(_uee.idt(_floats("t", t), _floats("x", x), _floats("y", y), float(threshold),
                            int(min_samples), bool(include_nan)))


def blinks(t, pupil, delta=None, min_duration=0.05, max_duration=0.5, min_gap=5, around_gap=(2, 2)):
    """Blinks from the pupil signal (Hershman et al. 2018, as pymovements' `blink`): samples with
    pupil loss (NaN or 0) or a change from the sample before above `delta` (None: five times the
    95th percentile of the changes), short gaps between them absorbed (`min_gap` samples, with
    `around_gap` flagged samples on each side), runs lasting `min_duration` to `max_duration`
    seconds (None: no upper bound). A dict of arrays: first, last, onset, offset."""
    if isinstance(around_gap, (int, np.integer)):
        around_gap = (int(around_gap), int(around_gap))
    return _events(_uee.blinks(_floats("t", t), _floats("pupil", pupil), None if delta is None else float(delta),
                               float(min_duration), None if max_duration is None else float(max_duration),
                               int(min_gap), tuple(around_gap)))


def features(recordings, config, threads=None):
    """The per-step signals of raw recordings, as `uee features` writes them: a pandas DataFrame
    with a row per step and recording (operator, t, setting, pupil_diameter, gaze_entropy,
    gaze_hand_lead, look_ahead_ratio, task_success, start, end, the bins under the config's
    [calibration], samples, valid_share, effective_rate, blinks, longest_gap; NaN where a signal
    is missing). `recordings`: a path or a list of them (each a file holding its streams, or a
    folder of its stream files); `config`: a TOML file's path or text with a [signals] table."""
    import io
    import os

    import pandas as pd

    from .live import config_argument

    if isinstance(recordings, (str, os.PathLike)):
        recordings = [recordings]
    try:
        paths = [os.fspath(r) for r in recordings]
    except TypeError:
        raise TypeError("recordings must be a path or a list of paths") from None
    if config is None:
        raise ValueError("config: give a TOML file's path or text with a [signals] table (the display at least)")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= 256):
        raise ValueError(f"threads must be an integer from 1 to 256, or None for one per core; got {threads!r}")
    config, is_path = config_argument(config)
    text = _uee.features(paths, config, is_path, threads)
    frame = pd.read_csv(io.StringIO(text), na_values=["null"], keep_default_na=False,
                        dtype={"operator": str})
    return frame
