//! Recordings of raw samples from files, for the signals pipeline (`uee features`, and `uee fit`
//! through it): CSV or JSON lines, each record one sample of one stream (gaze, hand, task; see
//! `uee_embodiment::signals::recording` for the fields). A file may hold every stream (each
//! record says its `stream`) or one: a CSV without a `stream` column holds the stream its header
//! names (a `kind` column: task; `pupil`, `pupil_left`, `pupil_right`, `valid` or `confidence`:
//! gaze; else hand). The files of one recording are read in order into one [`Recording`]: each
//! stream's times must not go back, within a file or across files.

use std::path::{Path, PathBuf};

use uee_embodiment::signals::features::{ExtractError, Extracted};
use uee_embodiment::signals::recording::{parse, sample_of, Builder, Input, Pixels};
use uee_embodiment::signals::xdf;
use uee_embodiment::signals::{extract, FeatureOptions, Recording};
use uee_embodiment::{Object, Scalar};

use crate::lines::{reader_lines, Bounded, DataError, SourceLine, MAX_LINE_BYTES};

/// A CSV reader's complaint; bytes that are not UTF-8 said so.
fn not_csv(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".into(),
        _ => format!("not CSV: {e}"),
    }
}

/// The files' samples as one recording, in the order given.
pub fn read_recording(paths: &[&Path], input: &Input, pixels: Pixels) -> Result<Recording, DataError> {
    let mut builder = Builder::default();
    for path in paths {
        let name = path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default();
        read_into(path, &input.for_file(&name), pixels, &mut builder)?;
    }
    Ok(builder.finish())
}

/// Each recording (its files, in order) read and put through the signals pipeline, in parallel
/// on the current pool; the results in the order given, the first failure (in that order) the
/// error.
pub fn extract_all(recordings: &[Vec<PathBuf>], options: &FeatureOptions) -> Result<Vec<Extracted>, DataError> {
    use rayon::prelude::*;
    let pixels = Some((options.display.width_px, options.display.height_px));
    recordings
        .par_iter()
        .map(|files| {
            let paths: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
            let recording = read_recording(&paths, &options.input, pixels)?;
            extract(&recording, options).map_err(|e| match e {
                ExtractError::Options(o) => DataError { origin: "config".into(), line: 0, why: o.to_string() },
                too_long => DataError { origin: origin_of(files), line: 0, why: too_long.to_string() },
            })
        })
        .collect::<Vec<_>>()
        .into_iter()
        .collect()
}

/// The kinds of file a recording is read from, and a features file written as, by the name's
/// extension: `.csv`, JSON lines as `.jsonl`, `.ndjson` or `.json`, and (recordings) `.xdf`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    Csv,
    JsonLines,
    /// A Lab Streaming Layer recording (LabRecorder's); a recording only, not a features file.
    Xdf,
}

impl FileKind {
    /// The kind of `path`, if it is one.
    pub fn of(path: &Path) -> Option<Self> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => Some(Self::Csv),
            Some("jsonl" | "ndjson" | "json") => Some(Self::JsonLines),
            Some("xdf") => Some(Self::Xdf),
            _ => None,
        }
    }
}

/// A recording's name in messages: its files.
fn origin_of(files: &[PathBuf]) -> String {
    files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(" + ")
}

fn read_into(path: &Path, input: &Input, pixels: Pixels, builder: &mut Builder) -> Result<(), DataError> {
    let origin = path.display().to_string();
    let err = |line: usize, why: String| DataError { origin: origin.clone(), line, why };
    let Some(kind) = FileKind::of(path) else {
        return Err(err(0, "unknown kind of file: give .csv, JSON lines as .jsonl / .ndjson / .json, or .xdf".into()));
    };
    if kind == FileKind::Xdf {
        let bytes = std::fs::read(path).map_err(|e| err(0, format!("cannot read: {e}")))?;
        return xdf_into(&bytes, input, pixels, builder).map_err(|why| err(0, why));
    }
    let file = std::fs::File::open(path).map_err(|e| err(0, format!("cannot read: {e}")))?;
    let size = file.metadata().ok().filter(|m| m.is_file()).map_or(0, |m| m.len());
    if kind == FileKind::Csv && (PARALLEL_FROM_BYTES..=PARALLEL_TO_BYTES).contains(&size) {
        use std::io::Read;
        let mut bytes = Vec::with_capacity(size as usize);
        file.take(PARALLEL_TO_BYTES).read_to_end(&mut bytes).map_err(|e| err(0, format!("cannot read: {e}")))?;
        if let Some(read) = csv_parallel(&bytes, &origin, input, pixels) {
            return builder.append(read).map_err(|why| err(0, why));
        }
        let mut alone = Builder::default();
        csv_into(bytes.as_slice(), &origin, input, pixels, &mut alone)?;
        return builder.append(alone).map_err(|why| err(0, why));
    }
    match kind {
        FileKind::Csv => csv_into(file, &origin, input, pixels, builder),
        FileKind::Xdf => unreachable!("read above"),
        FileKind::JsonLines => {
            json_into(reader_lines(std::io::BufReader::new(file), &origin, |_| {}), &origin, input, pixels, builder)
        }
    }
}

/// An XDF recording's gaze, hand and task streams (see `uee_embodiment::signals::xdf`).
fn xdf_into(bytes: &[u8], input: &Input, pixels: Pixels, builder: &mut Builder) -> Result<(), String> {
    let streams = xdf::read(bytes).map_err(|e| e.to_string())?;
    let mut seen: Vec<(&'static str, &str)> = Vec::new();
    for s in &streams {
        if let Some(stream) = input.streams.of(s) {
            if let Some((_, other)) = seen.iter().find(|(k, _)| *k == stream) {
                return Err(format!(
                    "two streams are the {stream} stream: {other:?} and {:?}; name one under [signals.input.streams]",
                    s.name
                ));
            }
            seen.push((stream, &s.name));
        }
    }
    if seen.is_empty() {
        let all: Vec<String> = streams.iter().map(|s| format!("{:?} (type {:?})", s.name, s.kind)).collect();
        return Err(format!(
            "no gaze, hand or task stream among {}; name them under [signals.input.streams]",
            if all.is_empty() { "none".to_string() } else { all.join(", ") }
        ));
    }
    xdf::records(&streams, &input.streams, |stream, k, fields| {
        let at = |why: String| format!("the {stream} stream's sample {}: {why}", k + 1);
        let mut named = Vec::new();
        for (key, value) in fields.map_err(at)? {
            if let Some(f) = input.field(&key).map_err(at)? {
                if named.iter().any(|(g, _)| *g == f) {
                    return Err(at(format!("{key:?} gives the field {f} twice")));
                }
                named.push((f, value));
            }
        }
        builder.push(parse(&named, Some(stream), input, pixels).map_err(at)?).map_err(at)
    })
}

fn json_into(
    lines: impl Iterator<Item = Result<SourceLine, DataError>>,
    origin: &str,
    input: &Input,
    pixels: Pixels,
    builder: &mut Builder,
) -> Result<(), DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    for line in lines {
        let line = line?;
        let text = line.text.strip_prefix('\u{feff}').unwrap_or(&line.text);
        if text.trim().is_empty() {
            continue;
        }
        let at = |why: String| err(line.number, why);
        let object = Object::parse(text).map_err(at)?;
        let sample = sample_of(object, input, pixels).map_err(at)?;
        builder.push(sample).map_err(at)?;
    }
    Ok(())
}

/// A CSV file's header: each column's field (`None`: skipped) and the stream of a file without
/// a `stream` column.
struct Header {
    columns: usize,
    fields: Vec<Option<&'static str>>,
    stream: Option<&'static str>,
}

fn csv_header(
    record: &csv::StringRecord,
    input: &Input,
    err: &dyn Fn(usize, String) -> DataError,
) -> Result<Header, DataError> {
    let mut fields: Vec<Option<&'static str>> = Vec::with_capacity(record.len());
    for (k, h) in record.iter().enumerate() {
        let h = if k == 0 { h.strip_prefix('\u{feff}').unwrap_or(h) } else { h }.trim();
        let f = input.field(h).map_err(|why| err(1, why))?;
        if f.is_some() && fields.contains(&f) {
            return Err(err(1, format!("column {h:?} gives the field {} twice", f.unwrap_or_default())));
        }
        fields.push(f);
    }
    let has = |name: &str| fields.contains(&Some(name));
    let stream = if has("stream") {
        None
    } else if has("kind") {
        Some("task")
    } else if ["pupil", "pupil_left", "pupil_right", "valid", "confidence"].iter().any(|f| has(f)) {
        Some("gaze")
    } else {
        Some("hand")
    };
    Ok(Header { columns: record.len(), fields, stream })
}

/// The CSV rows from `source` (a file after its header, or a part of one whose first line is
/// line `first_line`), each parsed and pushed.
fn csv_rows(
    source: impl std::io::Read,
    first_line: usize,
    header: &Header,
    origin: &str,
    input: &Input,
    pixels: Pixels,
    builder: &mut Builder,
) -> Result<(), DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    let failed = std::rc::Rc::new(std::cell::RefCell::new(None));
    let mut bounded = Bounded::new(source, origin, failed.clone());
    bounded.line = first_line;
    let lines_error = |e: DataError| -> DataError { failed.borrow_mut().take().unwrap_or(e) };
    // Flexible: a row's length is checked here, against the header (the reader would check it
    // against the part's first row).
    let mut reader =
        csv::ReaderBuilder::new().has_headers(false).flexible(true).buffer_capacity(1 << 16).from_reader(bounded);
    let mut record = csv::StringRecord::new();
    let mut values: Vec<(&'static str, Option<Scalar>)> = Vec::with_capacity(header.fields.len());
    let line_of = |p: Option<&csv::Position>| p.map_or(0, |p| p.line() as usize + first_line - 1);
    loop {
        let more = reader.read_record(&mut record).map_err(|e| lines_error(err(line_of(e.position()), not_csv(&e))))?;
        if !more {
            return Ok(());
        }
        let line = line_of(record.position());
        if record.len() != header.columns {
            let why = format!("a row of {} cells; the header has {} columns", record.len(), header.columns);
            return Err(err(line, why));
        }
        // An empty cell, or `null`, `nan` or `NaN` (as trackers write a lost sample), is no value.
        values.clear();
        for (f, c) in header.fields.iter().zip(record.iter()) {
            let c = c.trim();
            if let Some(f) = f {
                values.push((f, (!matches!(c, "" | "null" | "nan" | "NaN")).then(|| Scalar::from_cell(c))));
            }
        }
        let sample = parse(&values, header.stream, input, pixels).map_err(|why| err(line, why))?;
        builder.push(sample).map_err(|why| err(line, why))?;
    }
}

/// A CSV file read as it streams by.
fn csv_into(
    file: impl std::io::Read,
    origin: &str,
    input: &Input,
    pixels: Pixels,
    builder: &mut Builder,
) -> Result<(), DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    let mut file = std::io::BufReader::new(file);
    let mut first = Vec::new();
    {
        use std::io::{BufRead, Read};
        (&mut file)
            .take(MAX_LINE_BYTES as u64 + 1)
            .read_until(b'\n', &mut first)
            .map_err(|e| err(0, format!("cannot read: {e}")))?;
    }
    if first.len() > MAX_LINE_BYTES {
        return Err(err(1, format!("a line longer than {MAX_LINE_BYTES} bytes; not a recording")));
    }
    let header = header_of(&first, origin, input)?;
    csv_rows(file, 2, &header, origin, input, pixels, builder)
}

fn header_of(first: &[u8], origin: &str, input: &Input) -> Result<Header, DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    let mut reader = csv::ReaderBuilder::new().has_headers(false).from_reader(first);
    let mut record = csv::StringRecord::new();
    match reader.read_record(&mut record) {
        Ok(true) => csv_header(&record, input, &err),
        Ok(false) => Err(err(1, "no header: a CSV recording starts with a line naming its columns".into())),
        Err(e) => Err(err(1, not_csv(&e))),
    }
}

/// Files from this size on are read whole and parsed in parts, one per worker.
const PARALLEL_FROM_BYTES: u64 = 8 << 20;
/// ... up to this size (beyond it they stream).
const PARALLEL_TO_BYTES: u64 = 4 << 30;

/// A big CSV file without quotes (no cell can hold a newline) in memory, parsed in parts in
/// parallel and joined in order; `None` when a part fails, and the caller reads the file again as
/// it streams by for the first error, exactly as the one reading would say it.
fn csv_parallel(bytes: &[u8], origin: &str, input: &Input, pixels: Pixels) -> Option<Builder> {
    use rayon::prelude::*;
    let end_of_header = bytes.iter().position(|&b| b == b'\n')?;
    if end_of_header > MAX_LINE_BYTES || bytes.contains(&b'"') {
        return None;
    }
    let header = header_of(&bytes[..=end_of_header], origin, input).ok()?;
    let body = &bytes[end_of_header + 1..];
    let parts = (rayon::current_num_threads() * 2).max(1);
    let mut cuts = vec![0usize];
    for k in 1..parts {
        let at = (body.len() * k / parts).max(*cuts.last().unwrap_or(&0));
        match body[at..].iter().position(|&b| b == b'\n') {
            Some(nl) if at + nl + 1 < body.len() => cuts.push(at + nl + 1),
            _ => break,
        }
    }
    cuts.push(body.len());
    cuts.dedup();
    let chunks: Vec<&[u8]> = cuts.windows(2).map(|w| &body[w[0]..w[1]]).collect();
    let newlines: Vec<usize> = chunks.par_iter().map(|c| c.iter().filter(|&&b| b == b'\n').count()).collect();
    let mut first_lines = vec![2usize];
    for n in &newlines {
        first_lines.push(first_lines.last().copied().unwrap_or(2) + n);
    }
    let built: Vec<Option<Builder>> = chunks
        .par_iter()
        .zip(first_lines.par_iter())
        .map(|(chunk, &first)| {
            let mut b = Builder::default();
            csv_rows(*chunk, first, &header, origin, input, pixels, &mut b).ok().map(|()| b)
        })
        .collect();
    let mut out = Builder::default();
    for b in built {
        out.append(b?).ok()?;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn folder(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("uee-recordings-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn file(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let path = dir.join(name);
        std::fs::File::create(&path).unwrap().write_all(text.as_bytes()).unwrap();
        path
    }

    #[test]
    fn streams_from_csv_and_json_lines() {
        let dir = folder("streams");
        let gaze = file(&dir, "gaze.csv", "timestamp,x,y,pupil,confidence\n1000,0.5,0.5,3.1,0.9\n1004,nan,nan,0,0.1\n");
        let rest = file(
            &dir,
            "rest.jsonl",
            "{\"stream\":\"hand\",\"t\":1000,\"x\":0.1,\"y\":0.2}\n\n{\"stream\":\"task\",\"timestamp\":1100,\"kind\":\"success\"}\n",
        );
        let input = Input {
            columns: [("t".to_string(), "timestamp".to_string())].into(),
            time_scale: 0.001,
            ..Input::default()
        };
        let r = read_recording(&[&gaze, &rest], &input, None).unwrap();
        assert_eq!(r.gaze.len(), 2);
        assert_eq!((r.gaze[0].t, r.gaze[0].pupil), (1.0, 3.1));
        assert!(r.gaze[1].x.is_nan() && r.gaze[1].pupil.is_nan());
        assert_eq!(r.hand, vec![(1.0, 0.1, 0.2)]);
        assert_eq!(r.events.len(), 1);
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// A folder of files from two tools: the tracker's in milliseconds with its own names, the
    /// hand's in seconds with others; each file read through its own layout.
    #[test]
    fn each_file_may_have_its_own_layout() {
        let dir = folder("layouts");
        let gaze = file(&dir, "gaze.csv", "timestamp,norm_x,norm_y,diameter\n1000,0.5,0.5,3.1\n1004,0.5,0.5,3.2\n");
        let hand = file(&dir, "hand.csv", "time,px,py,button\n1.002,960,540,0\n");
        let text = r#"
            columns = { t = "timestamp", x = "norm_x", y = "norm_y", pupil = "diameter" }
            time_scale = 0.001
            [files."hand.csv"]
            columns = { t = "time", x = "px", y = "py" }
            time_scale = 1.0
            coordinates = "pixels"
            ignore_other_columns = true
        "#;
        let input: Input = toml::from_str(text).unwrap();
        input.check().unwrap();
        let r = read_recording(&[&gaze, &hand], &input, Some((1920.0, 1080.0))).unwrap();
        assert_eq!(r.gaze.iter().map(|g| (g.t, g.pupil)).collect::<Vec<_>>(), [(1.0, 3.1), (1.004, 3.2)]);
        assert_eq!(r.hand, vec![(1.002, 0.5, 0.5)]);
        // Without its own layout the hand file is refused, naming its column.
        let e = read_recording(&[&hand], &Input { files: Default::default(), ..input.clone() }, None).unwrap_err();
        assert!(e.to_string().contains("hand.csv:1: unknown column \"time\""), "{e}");
        // A file's bad key is named with the file.
        let bad: Input = toml::from_str("[files.\"hand.csv\"]\ntime_scale = -1.0\n").unwrap();
        let (key, why) = bad.check().unwrap_err();
        assert_eq!(key, "signals.input.files");
        assert!(why.contains("\"hand.csv\": time_scale"), "{why}");
        let unknown = toml::from_str::<Input>("[files.\"hand.csv\"]\nstreams = 1\n").unwrap_err();
        assert!(unknown.to_string().contains("streams"), "{unknown}");
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// A big file parsed in parts gives the recording and the first error of one reading.
    #[test]
    fn a_big_file_in_parts_is_the_file_read_once() {
        let dir = folder("big");
        let mut text = String::from("t,x,y,pupil\n");
        for i in 0..400_000 {
            text.push_str(&format!(
                "{},{},{},{}\n",
                i as f64 * 0.004,
                (i % 97) as f64 / 97.0,
                0.5,
                3.0 + (i % 13) as f64 / 100.0
            ));
        }
        assert!(text.len() as u64 > PARALLEL_FROM_BYTES);
        let path = file(&dir, "big.csv", &text);
        let input = Input::default();
        let parts = read_recording(&[&path], &input, None).unwrap();
        let mut once = Builder::default();
        csv_into(text.as_bytes(), "big.csv", &input, None, &mut once).unwrap();
        assert_eq!(parts, once.finish());
        assert_eq!(parts.gaze.len(), 400_000);
        // An error deep in the file, and time going back across where the parts join.
        for (line, replacement) in [(300_001, "1199.996,left,0.5,3.0"), (200_001, "0.5,0.5,0.5,3.0")] {
            let mut lines: Vec<&str> = text.lines().collect();
            lines[line - 1] = replacement;
            let path = file(&dir, "bad.csv", &(lines.join("\n") + "\n"));
            let e = read_recording(&[&path], &input, None).unwrap_err().to_string();
            assert!(e.contains(&format!("bad.csv:{line}: ")), "{e}");
        }
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn bad_files_name_the_line() {
        let dir = folder("bad");
        for (name, text, message) in [
            ("a.csv", "t,x,y,mood\n", "a.csv:1: unknown column \"mood\""),
            ("b.csv", "t,x,y\n1,0,0\n0.5,0,0\n", "b.csv:3: t = 0.5 goes back from 1 on the hand stream"),
            ("c.jsonl", "{\"stream\":\"gaze\",\"t\":1}\n{\"t\":2}\n", "c.jsonl:2: a record needs its stream"),
            ("d.jsonl", "[1,2]\n", "d.jsonl:1: expected a JSON object"),
            ("e.csv", "t,x,y\n1,0\n", "e.csv:2: a row of 2 cells"),
            ("f.txt", "", "f.txt: unknown kind of file"),
            ("g.csv", "t,x,x\n", "g.csv:1: column \"x\" gives the field x twice"),
            ("i.csv", "t,timestamp,x,y\n", "i.csv:1: column \"timestamp\" gives the field t twice"),
            (
                "j.jsonl",
                "{\"stream\":\"hand\",\"t\":1,\"timestamp\":1}\n",
                "j.jsonl:1: \"timestamp\" gives the field t twice",
            ),
            (
                "h.jsonl",
                "{\"stream\":\"task\",\"t\":1,\"kind\":\"target\",\"id\":1,\"x\":0,\"y\":0}\n",
                "h.jsonl:1: missing field \"radius\"",
            ),
        ] {
            let path = file(&dir, name, text);
            let input = Input { columns: [("t".to_string(), "timestamp".to_string())].into(), ..Input::default() };
            let e = read_recording(&[&path], &input, None).unwrap_err().to_string();
            assert!(e.contains(message), "{name}: {e}");
        }
        let long = format!("t,x,y\n1,0,0\n{}\n", "1".repeat(crate::lines::MAX_LINE_BYTES + 1));
        let path = file(&dir, "long.csv", &long);
        let e = read_recording(&[&path], &Input::default(), None).unwrap_err().to_string();
        assert!(e.contains("long.csv:3: a line longer than"), "{e}");
        let path = dir.join("bytes.csv");
        std::fs::write(&path, b"t,x,y\n1,0,\xff\n").unwrap();
        let e = read_recording(&[&path], &Input::default(), None).unwrap_err().to_string();
        assert!(e.contains("bytes.csv:2: not UTF-8 text"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
