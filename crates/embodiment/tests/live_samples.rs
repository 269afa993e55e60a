//! A live session of raw samples under hostile lines: whatever is inserted into a valid
//! session's lines (bytes flipped, fields dropped or renamed, times going back or jumping,
//! per-second signals, lines that are not JSON), nothing panics, a refused line gets one decision
//! that holds the setting and says why, and the session's decisions on its own lines are those
//! of the session without the refused ones: a refused sample changes nothing.

use proptest::prelude::*;
use uee_embodiment::{LiveConfig, LiveController, LiveOutput};

const CONFIG: &str = r#"
[signals]
display = { width_px = 1920, height_px = 1080, width_cm = 53.0, height_cm = 30.0, distance_cm = 65.0 }
rate = 100.0
areas = [{ shape = "rectangle", left = 0.0, top = 0.0, right = 0.1, bottom = 0.1 }]
baseline = [0.0, 2.0]
window = 3.0

[calibration]
pupil_diameter = { low = -0.3, high = 0.3 }
gaze_entropy = { low = 1.0, high = 0.0 }
gaze_hand_lead = { low = 0.0, high = 1.5 }
look_ahead_ratio = { low = 0.0, high = 0.4 }
"#;

/// Twelve seconds of a reaching task at 100 Hz, as sample lines in time order.
fn session() -> Vec<String> {
    let spots = [(0.2, 0.3), (0.8, 0.3), (0.8, 0.7), (0.2, 0.7)];
    let mut rows: Vec<(f64, u8, String)> = Vec::new();
    for k in 0..8usize {
        let shown = k as f64 * 1.5;
        let (x, y) = spots[k % 4];
        rows.push((
            shown,
            0,
            format!(r#"{{"stream":"task","t":{shown},"kind":"target","id":{k},"x":{x},"y":{y},"radius":0.06}}"#),
        ));
        rows.push((shown + 1.2, 0, format!(r#"{{"stream":"task","t":{},"kind":"success"}}"#, shown + 1.2)));
    }
    for i in 0..600usize {
        let t = i as f64 / 50.0;
        let (x, y) = spots[((t / 1.5) as usize) % 4];
        rows.push((t, 1, format!(r#"{{"stream":"hand","t":{t},"x":{x},"y":{y}}}"#)));
    }
    for i in 0..1200usize {
        let t = i as f64 / 100.0;
        let (x, y) = spots[(i / 35) % 4];
        let line = if i % 97 < 12 {
            format!(r#"{{"stream":"gaze","t":{t},"x":null,"y":null,"pupil":0}}"#)
        } else {
            let wobble = ((i * 7919) % 13) as f64 * 0.0003;
            format!(r#"{{"stream":"gaze","t":{t},"x":{},"y":{},"pupil":{}}}"#, x + wobble, y - wobble, 3.2 + wobble)
        };
        rows.push((t, 2, line));
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    rows.into_iter().map(|r| r.2).collect()
}

fn controller() -> LiveController {
    LiveController::new(toml::from_str::<LiveConfig>(CONFIG).unwrap()).unwrap()
}

/// A hostile line made from a valid one.
fn hostile(line: &str, how: u8, at: usize, byte: u8) -> String {
    let mut b = line.as_bytes().to_vec();
    let k = at % b.len().max(1);
    match how % 9 {
        0 => b[k] = byte,
        1 => b.truncate(k),
        2 => return line.replace("\"stream\":\"gaze\"", "\"stream\":\"eye\""),
        3 | 4 => {
            // The time going back a second, or jumping ahead by ten million steps.
            let mut v: serde_json::Value = serde_json::from_str(line).unwrap();
            let t = v["t"].as_f64().unwrap();
            v["t"] = serde_json::json!(if how % 9 == 3 { t - 1.0 } else { t + 1e7 });
            return v.to_string();
        }
        5 => return r#"{"pupil_diameter":3.1,"gaze_entropy":0.2}"#.to_string(),
        6 => return line.replace("\"x\":", "\"x\":\"left\",\"z\":"),
        7 => return format!("{line}{line}"),
        _ => b.insert(k, byte),
    }
    String::from_utf8_lossy(&b).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn refused_samples_change_nothing(insertions in prop::collection::vec((0usize..2640, 0u8..9, 0usize..200, any::<u8>()), 1..12)) {
        let lines = session();
        let mut clean = controller();
        let want: Vec<Vec<LiveOutput>> = lines.iter().map(|l| clean.handle_line(l).outputs).collect();
        prop_assert!(want.iter().map(Vec::len).sum::<usize>() >= 9);
        let mut live = controller();
        let mut all_refused = true;
        let mut got = Vec::new();
        for (i, line) in lines.iter().enumerate() {
            for &(at, how, pos, byte) in insertions.iter().filter(|x| x.0 % lines.len() == i) {
                let bad = hostile(&lines[(at / lines.len() + i) % lines.len()], how, pos, byte);
                let step = live.handle_line(&bad);
                match &step.rejected {
                    Some(why) => {
                        prop_assert_eq!(step.outputs.len(), 1);
                        prop_assert!(!step.outputs[0].changed && step.outputs[0].error.as_deref() == Some(why.0.as_str()));
                    }
                    None => all_refused = false,
                }
            }
            got.push(live.handle_line(line).outputs);
        }
        if all_refused {
            prop_assert_eq!(got, want);
        }
    }
}
