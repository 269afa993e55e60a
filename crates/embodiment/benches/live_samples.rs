//! A live session of raw samples: an hour's worth of 1,000 Hz gaze, 500 Hz hand and a reaching
//! task's events, one line at a time through `LiveController::handle_line`, as `uee control`
//! takes them. It reports the time each line takes, the share of one core the session needs
//! (time spent over the time the samples span), and the latency of the lines that close a step
//! (the features and decision for that second): p50, p99, max.
//!
//! `cargo bench -p uee-embodiment --bench live_samples [-- SECONDS]` (default 600).

use std::time::Instant;

use uee_embodiment::{LiveConfig, LiveController};

const CONFIG: &str = r#"
[signals]
display = { width_px = 1920, height_px = 1080, width_cm = 53.0, height_cm = 30.0, distance_cm = 65.0 }
rate = 1000.0
areas = [{ shape = "rectangle", left = 0.0, top = 0.0, right = 0.1, bottom = 0.1 }]
window = 4.0

[calibration]
pupil_diameter = { low = -0.3, high = 0.3 }
gaze_entropy = { low = 1.0, high = 0.0 }
gaze_hand_lead = { low = 0.0, high = 1.5 }
look_ahead_ratio = { low = 0.0, high = 0.4 }
"#;

/// The session's lines: gaze dwelling on the current target or elsewhere, saccades, blinks,
/// tracker noise; the hand moving to each target; targets every 1.5 s, reached and scored.
fn lines(seconds: f64) -> Vec<String> {
    let mut s = 0x9e3779b97f4a7c15u64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let spots = [(0.2, 0.3), (0.8, 0.3), (0.8, 0.7), (0.2, 0.7)];
    let mut rows: Vec<(f64, u8, String)> = Vec::new();
    let mut k = 0usize;
    while (k as f64) * 1.5 < seconds {
        let shown = k as f64 * 1.5;
        let (x, y) = spots[k % 4];
        rows.push((
            shown,
            0,
            format!(r#"{{"stream":"task","t":{shown},"kind":"target","id":{k},"x":{x},"y":{y},"radius":0.05}}"#),
        ));
        let reach = shown + 1.2;
        rows.push((reach, 0, format!(r#"{{"stream":"task","t":{reach},"kind":"reached","id":{k}}}"#)));
        let outcome = if next() < 0.8 { "success" } else { "error" };
        rows.push((reach + 0.01, 0, format!(r#"{{"stream":"task","t":{},"kind":"{outcome}"}}"#, reach + 0.01)));
        k += 1;
    }
    let n_hand = (seconds * 500.0) as usize;
    for i in 0..n_hand {
        let t = i as f64 / 500.0;
        let (x, y) = spots[((t / 1.5) as usize) % 4];
        let w = ((t % 1.5) / 1.2).min(1.0);
        rows.push((
            t,
            1,
            format!(r#"{{"stream":"hand","t":{t},"x":{},"y":{}}}"#, 0.5 + (x - 0.5) * w, 0.5 + (y - 0.5) * w),
        ));
    }
    let n = (seconds * 1000.0) as usize;
    let mut i = 0;
    while i < n {
        let t0 = i as f64 / 1000.0;
        let here = if next() < 0.7 { spots[((t0 / 1.5) as usize) % 4] } else { (next(), next()) };
        let dwell = (150.0 + next() * 300.0) as usize;
        let blink = next() < 0.08;
        for j in 0..dwell.min(n - i) {
            let t = (i + j) as f64 / 1000.0;
            let lost = blink && j + 120 > dwell;
            let line = if lost {
                format!(r#"{{"stream":"gaze","t":{t},"x":null,"y":null,"pupil":0}}"#)
            } else {
                let pupil = 3.5 + 0.3 * (t / 4.0).sin() + 0.01 * next();
                format!(
                    r#"{{"stream":"gaze","t":{t},"x":{},"y":{},"pupil":{pupil}}}"#,
                    here.0 + 0.0005 * next(),
                    here.1 + 0.0005 * next()
                )
            };
            rows.push((t, 2, line));
        }
        i += dwell + 30;
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    rows.into_iter().map(|r| r.2).collect()
}

fn main() {
    let seconds: f64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(600.0);
    let lines = lines(seconds);
    let config: LiveConfig = toml::from_str(CONFIG).expect("the bench's config");
    let mut live = LiveController::new(config).expect("the bench's controller");
    let (mut closing, mut total, mut decisions) = (Vec::new(), 0.0f64, 0usize);
    for line in &lines {
        let start = Instant::now();
        let step = live.handle_line(line);
        let took = start.elapsed().as_secs_f64();
        total += took;
        assert!(step.rejected.is_none(), "{line}: {:?}", step.rejected);
        if !step.outputs.is_empty() {
            decisions += step.outputs.len();
            closing.push(took);
        }
    }
    closing.sort_by(f64::total_cmp);
    let q = |p: f64| closing[((closing.len() - 1) as f64 * p).round() as usize] * 1e6;
    println!(
        "live_samples: {seconds} s of 1000 Hz gaze + 500 Hz hand + task: {} lines, {decisions} decisions; \
         {:.2} us a line; {:.2} % of one core; a closing line's latency p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        lines.len(),
        total / lines.len() as f64 * 1e6,
        total / seconds * 100.0,
        q(0.5),
        q(0.99),
        q(1.0)
    );
}
