//! XDF, the Extensible Data Format of the Lab Streaming Layer's recorder (LabRecorder), as its
//! specification (github.com/sccn/xdf, "Specifications", version 1.0) defines it and pyxdf reads
//! it: the magic `XDF:`, then chunks, each `[NumLengthBytes: 1, 4 or 8][Length][Tag: u16][Content]`,
//! little-endian. Tags: 1 the file header (XML), 2 a stream header (stream id, XML), 3 samples
//! (stream id, a variable-length count, then per sample a time stamp flag (0, or 8 and an f64)
//! and the values in the stream's channel format; strings each a variable-length length and
//! their bytes), 4 a clock offset (stream id, collection time, offset), 5 a boundary, 6 a stream
//! footer (stream id, XML).
//!
//! [`read`] gives each stream's header fields, its samples with their time stamps as recorded
//! (pyxdf's `load_xdf(..., synchronize_clocks=False, dejitter_timestamps=False)`) and its clock
//! offsets; a sample without its own time stamp follows the last by one over the nominal rate,
//! as pyxdf deduces it. A file that ends inside its last chunk (a recorder killed) is read up to
//! that chunk.

/// One stream of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct XdfStream {
    pub id: u32,
    pub name: String,
    pub source_id: String,
    /// The stream's `type` (`Gaze`, `Markers`, ...).
    pub kind: String,
    pub channel_format: String,
    pub channel_count: usize,
    pub nominal_srate: f64,
    /// The channels' labels (`desc/channels/channel/label`), where the header gives them.
    pub labels: Vec<String>,
    pub times: Vec<f64>,
    pub values: XdfValues,
    /// (collection time, offset) pairs, and for each the number of the stream's samples read
    /// before it.
    pub clock_offsets: Vec<(f64, f64)>,
    pub offsets_after: Vec<usize>,
}

impl XdfStream {
    /// Each sample's time on the recording machine's clock: its time stamp plus the clock offset
    /// in effect when it was recorded, the last one written before its chunk (the first one
    /// for samples before any), as a live session on LSL adds them (see `uee control --lsl`);
    /// without offsets, the time stamps. pyxdf's `synchronize_clocks` fits a line through the
    /// offsets instead; on one machine the two differ by microseconds.
    pub fn local_times(&self) -> Vec<f64> {
        let mut next = 0;
        let mut offset = self.clock_offsets.first().map_or(0.0, |o| o.1);
        let mut out = Vec::with_capacity(self.times.len());
        for (k, t) in self.times.iter().enumerate() {
            while next < self.offsets_after.len() && self.offsets_after[next] <= k {
                offset = self.clock_offsets[next].1;
                next += 1;
            }
            out.push(t + offset);
        }
        out
    }
}

/// A stream's values, sample after sample, `channel_count` a sample.
#[derive(Debug, Clone, PartialEq)]
pub enum XdfValues {
    Numbers(Vec<f64>),
    Strings(Vec<String>),
}

/// Why a file is not a readable XDF recording: where (the byte offset) and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("byte {at}: {why}")]
pub struct XdfError {
    pub at: usize,
    pub why: String,
}

/// The bytes of one chunk, read with its position for messages.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn fail<T>(&self, why: impl Into<String>) -> Result<T, XdfError> {
        Err(XdfError { at: self.at, why: why.into() })
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], XdfError> {
        if self.bytes.len() - self.at < n {
            return self.fail(format!("the file ends inside a chunk ({n} more bytes needed)"));
        }
        let out = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(out)
    }

    fn u16(&mut self) -> Result<u16, XdfError> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().expect("two bytes")))
    }

    fn u32(&mut self) -> Result<u32, XdfError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("four bytes")))
    }

    fn f64(&mut self) -> Result<f64, XdfError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("eight bytes")))
    }

    /// A variable-length integer: its width (1, 4 or 8 bytes) then the value.
    fn varlen(&mut self) -> Result<u64, XdfError> {
        match self.take(1)?[0] {
            1 => Ok(u64::from(self.take(1)?[0])),
            4 => Ok(u64::from(self.u32()?)),
            8 => Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("eight bytes"))),
            n => self.fail(format!("a length of {n} bytes: XDF lengths take 1, 4 or 8")),
        }
    }
}

/// The width of one value of a channel format, `None` for strings.
fn width(format: &str) -> Result<Option<usize>, String> {
    Ok(Some(match format {
        "float32" | "int32" => 4,
        "double64" | "int64" => 8,
        "int16" => 2,
        "int8" => 1,
        "string" => return Ok(None),
        other => {
            return Err(format!(
                "channel_format {other:?}: XDF has float32, double64, string, int8, int16, int32, int64"
            ))
        }
    }))
}

/// One value of a numeric channel format as a number.
fn number(format: &str, b: &[u8]) -> f64 {
    match format {
        "float32" => f64::from(f32::from_le_bytes(b.try_into().expect("4 bytes"))),
        "double64" => f64::from_le_bytes(b.try_into().expect("8 bytes")),
        "int8" => f64::from(b[0] as i8),
        "int16" => f64::from(i16::from_le_bytes(b.try_into().expect("2 bytes"))),
        "int32" => f64::from(i32::from_le_bytes(b.try_into().expect("4 bytes"))),
        _ => i64::from_le_bytes(b.try_into().expect("8 bytes")) as f64,
    }
}

/// A stream from its header's XML.
fn header(id: u32, xml: &str) -> Result<XdfStream, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("stream {id}'s header is not XML: {e}"))?;
    let info = doc.root_element();
    let text = |name: &str| {
        info.children().find(|n| n.has_tag_name(name)).and_then(|n| n.text()).map(str::trim).unwrap_or("").to_string()
    };
    let channel_count: usize = text("channel_count")
        .parse()
        .ok()
        .filter(|&n| (1..=100_000).contains(&n))
        .ok_or_else(|| format!("stream {id}: channel_count must be a count from 1 to 100000"))?;
    let channel_format = text("channel_format");
    width(&channel_format).map_err(|e| format!("stream {id}: {e}"))?;
    let nominal_srate = text("nominal_srate").parse::<f64>().ok().filter(|r| r.is_finite() && *r >= 0.0).unwrap_or(0.0);
    let labels = info
        .descendants()
        .filter(|n| n.has_tag_name("channel"))
        .map(|c| c.children().find(|n| n.has_tag_name("label")).and_then(|n| n.text()).unwrap_or("").trim().to_string())
        .collect();
    let values =
        if channel_format == "string" { XdfValues::Strings(Vec::new()) } else { XdfValues::Numbers(Vec::new()) };
    Ok(XdfStream {
        id,
        name: text("name"),
        source_id: text("source_id"),
        kind: text("type"),
        channel_format,
        channel_count,
        nominal_srate,
        labels,
        times: Vec::new(),
        values,
        clock_offsets: Vec::new(),
        offsets_after: Vec::new(),
    })
}

/// A samples chunk's content into its stream.
fn samples(c: &mut Cursor<'_>, s: &mut XdfStream) -> Result<(), XdfError> {
    let n = c.varlen()?;
    let w = width(&s.channel_format).expect("checked with the header");
    let least = 1 + w.unwrap_or(1) * s.channel_count;
    if n as usize > (c.bytes.len() - c.at) / least {
        return c.fail(format!("stream {}: {n} samples cannot fit in the rest of the file", s.id));
    }
    for _ in 0..n {
        let t = match c.take(1)?[0] {
            // pyxdf's deduction: the last time stamp (0 before any) plus one over the rate.
            0 => {
                s.times.last().copied().unwrap_or(0.0) + if s.nominal_srate > 0.0 { 1.0 / s.nominal_srate } else { 0.0 }
            }
            8 => c.f64()?,
            k => return c.fail(format!("stream {}: a time stamp of {k} bytes (0 or 8)", s.id)),
        };
        s.times.push(t);
        match (&mut s.values, w) {
            (XdfValues::Numbers(v), Some(w)) => {
                for _ in 0..s.channel_count {
                    v.push(number(&s.channel_format, c.take(w)?));
                }
            }
            (XdfValues::Strings(v), None) => {
                for _ in 0..s.channel_count {
                    let len = c.varlen()?;
                    if len as usize > c.bytes.len() - c.at {
                        return c.fail(format!("stream {}: a string of {len} bytes past the file's end", s.id));
                    }
                    v.push(String::from_utf8_lossy(c.take(len as usize)?).into_owned());
                }
            }
            _ => unreachable!("the values' kind follows the channel format"),
        }
    }
    Ok(())
}

/// The streams of an XDF file, in the order of their headers.
pub fn read(bytes: &[u8]) -> Result<Vec<XdfStream>, XdfError> {
    let mut c = Cursor { bytes, at: 0 };
    if c.take(4).ok() != Some(b"XDF:".as_slice()) {
        return Err(XdfError { at: 0, why: "not an XDF file (it does not begin with XDF:)".into() });
    }
    let mut streams: Vec<XdfStream> = Vec::new();
    while c.at < bytes.len() {
        let start = c.at;
        // A length cut off is a file cut short; a length of another width is no XDF.
        let width = usize::from(bytes[c.at]);
        if matches!(width, 1 | 4 | 8) && bytes.len() - c.at <= width {
            break;
        }
        let length = c.varlen()? as usize;
        if length > bytes.len() - c.at {
            // The file ends inside its last chunk (a recorder killed): read up to it, as pyxdf does.
            break;
        }
        if length < 2 {
            return c.fail(format!("a chunk of {length} bytes: a chunk holds its tag at least"));
        }
        let mut chunk = Cursor { bytes: &bytes[..c.at + length], at: c.at };
        c.at += length;
        let tag = chunk.u16()?;
        let xml = |chunk: &mut Cursor<'_>| -> Result<String, XdfError> {
            let rest = chunk.bytes.len() - chunk.at;
            Ok(String::from_utf8_lossy(chunk.take(rest)?).into_owned())
        };
        match tag {
            1 | 5 => {}
            2 | 3 | 4 | 6 => {
                let id = chunk.u32()?;
                let known = streams.iter().position(|s| s.id == id);
                match (tag, known) {
                    (2, None) => {
                        streams.push(header(id, &xml(&mut chunk)?).map_err(|why| XdfError { at: start, why })?)
                    }
                    (2, Some(_)) => {
                        return Err(XdfError { at: start, why: format!("a second header for stream {id}") })
                    }
                    (6, _) => {}
                    (_, None) => {
                        return Err(XdfError { at: start, why: format!("stream {id}'s data before its header") })
                    }
                    (3, Some(k)) => samples(&mut chunk, &mut streams[k])?,
                    (_, Some(k)) => {
                        let pair = (chunk.f64()?, chunk.f64()?);
                        streams[k].clock_offsets.push(pair);
                        let read = streams[k].times.len();
                        streams[k].offsets_after.push(read);
                    }
                }
            }
            other => return Err(XdfError { at: start, why: format!("chunk tag {other}: XDF 1.0 has tags 1 to 6") }),
        }
    }
    Ok(streams)
}

/// Which stream of a recording is which (the config's `[signals.input.streams]`): each a
/// stream's name or type; left out, the stream whose type or name is `gaze`, `hand` or `task`
/// (in any case). Streams named by none are not read.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StreamNames {
    pub gaze: Option<String>,
    pub hand: Option<String>,
    pub task: Option<String>,
}

impl StreamNames {
    /// The uee stream `s` is, if any.
    pub fn of(&self, s: &XdfStream) -> Option<&'static str> {
        let named = |given: &Option<String>, default: &str| match given {
            Some(n) => s.name == *n || s.kind == *n,
            None => s.name.eq_ignore_ascii_case(default) || s.kind.eq_ignore_ascii_case(default),
        };
        [("gaze", &self.gaze), ("hand", &self.hand), ("task", &self.task)]
            .into_iter()
            .find(|(k, given)| named(given, k))
            .map(|(k, _)| k)
    }
}

/// The samples of an XDF recording's gaze, hand and task streams, each a record of named fields
/// for [`super::recording::parse`]: a numeric stream's channels by their labels (a non-finite
/// value is no value), a task stream's string samples each a JSON object of the event's fields;
/// `t` the sample's time on the recording machine's clock ([`XdfStream::local_times`]). `each` gets the stream, the sample's index and its fields, or the
/// sample's error.
pub fn records(
    streams: &[XdfStream],
    names: &StreamNames,
    mut each: impl FnMut(
        &'static str,
        usize,
        Result<Vec<(String, Option<crate::observation::Scalar>)>, String>,
    ) -> Result<(), String>,
) -> Result<(), String> {
    use crate::observation::{Object, Scalar};
    let number = |x: f64| serde_json::Number::from_f64(x).map(Scalar::Number);
    for s in streams {
        let Some(stream) = names.of(s) else { continue };
        let times = s.local_times();
        match &s.values {
            XdfValues::Numbers(v) => {
                if s.labels.len() != s.channel_count {
                    return Err(format!(
                        "stream {:?} ({stream}): its header labels {} of its {} channels (desc/channels/channel/label)",
                        s.name,
                        s.labels.len(),
                        s.channel_count
                    ));
                }
                for (k, t) in times.iter().enumerate() {
                    let row = &v[k * s.channel_count..(k + 1) * s.channel_count];
                    let mut fields: Vec<(String, Option<Scalar>)> = vec![("t".into(), number(*t))];
                    fields.extend(s.labels.iter().zip(row).map(|(l, x)| (l.clone(), number(*x))));
                    each(stream, k, Ok(fields))?;
                }
            }
            XdfValues::Strings(v) => {
                for (k, t) in times.iter().enumerate() {
                    let fields = Object::parse(&v[k * s.channel_count]).map(|o| {
                        let mut f: Vec<(String, Option<Scalar>)> = vec![("t".into(), number(*t))];
                        f.extend(o.0.into_iter().filter(|(key, _)| key != "t"));
                        f
                    });
                    each(stream, k, fields)?;
                }
            }
        }
    }
    Ok(())
}

/// A stream as an XDF header describes it: its name, type, channels (labelled), rate (0:
/// irregular), whether its samples are strings, and its source id.
#[derive(Debug, Clone, Copy)]
pub struct StreamHeader<'a> {
    pub name: &'a str,
    pub kind: &'a str,
    pub labels: &'a [&'a str],
    pub rate: f64,
    pub strings: bool,
    pub source_id: &'a str,
}

/// Writes an XDF file as [`read`] and pyxdf read it: the magic and the file header when made,
/// then a chunk at a time, each written whole with one write (so a process killed mid-file
/// leaves its chunks up to the last whole one). Numeric streams are written as `double64`.
pub struct XdfWriter<W: std::io::Write> {
    out: W,
}

/// `text` with XML's five special characters escaped.
pub fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// A variable-length integer as XDF writes it: 1, 4 or 8 bytes after their count.
fn varlen(n: u64, out: &mut Vec<u8>) {
    if n <= u64::from(u8::MAX) {
        out.extend([1, n as u8]);
    } else if n <= u64::from(u32::MAX) {
        out.push(4);
        out.extend((n as u32).to_le_bytes());
    } else {
        out.push(8);
        out.extend(n.to_le_bytes());
    }
}

impl<W: std::io::Write> XdfWriter<W> {
    /// The magic and the file header, `extra` (XML elements) inside its `<info>`.
    pub fn new(mut out: W, extra: &str) -> std::io::Result<Self> {
        out.write_all(b"XDF:")?;
        let mut me = Self { out };
        me.chunk(1, format!("<?xml version=\"1.0\"?><info><version>1.0</version>{extra}</info>").as_bytes())?;
        Ok(me)
    }

    fn chunk(&mut self, tag: u16, content: &[u8]) -> std::io::Result<()> {
        let mut bytes = Vec::with_capacity(content.len() + 11);
        varlen(content.len() as u64 + 2, &mut bytes);
        bytes.extend(tag.to_le_bytes());
        bytes.extend_from_slice(content);
        self.out.write_all(&bytes)?;
        self.out.flush()
    }

    /// A stream's header.
    pub fn stream(&mut self, id: u32, h: &StreamHeader<'_>) -> std::io::Result<()> {
        let channels: String =
            h.labels.iter().map(|l| format!("<channel><label>{}</label></channel>", xml_escape(l))).collect();
        let xml = format!(
            "<?xml version=\"1.0\"?><info><name>{}</name><type>{}</type><channel_count>{}</channel_count>\
             <nominal_srate>{}</nominal_srate><channel_format>{}</channel_format><source_id>{}</source_id>\
             <desc><channels>{channels}</channels></desc></info>",
            xml_escape(h.name),
            xml_escape(h.kind),
            h.labels.len().max(1),
            h.rate,
            if h.strings { "string" } else { "double64" },
            xml_escape(h.source_id),
        );
        let mut c = id.to_le_bytes().to_vec();
        c.extend_from_slice(xml.as_bytes());
        self.chunk(2, &c)
    }

    /// Numeric samples, each with its time stamp.
    pub fn numbers(&mut self, id: u32, samples: &[(f64, Vec<f64>)]) -> std::io::Result<()> {
        if samples.is_empty() {
            return Ok(());
        }
        let mut c = id.to_le_bytes().to_vec();
        varlen(samples.len() as u64, &mut c);
        for (t, values) in samples {
            c.push(8);
            c.extend(t.to_le_bytes());
            values.iter().for_each(|v| c.extend(v.to_le_bytes()));
        }
        self.chunk(3, &c)
    }

    /// String samples (one channel), each with its time stamp.
    pub fn strings(&mut self, id: u32, samples: &[(f64, String)]) -> std::io::Result<()> {
        if samples.is_empty() {
            return Ok(());
        }
        let mut c = id.to_le_bytes().to_vec();
        varlen(samples.len() as u64, &mut c);
        for (t, text) in samples {
            c.push(8);
            c.extend(t.to_le_bytes());
            varlen(text.len() as u64, &mut c);
            c.extend_from_slice(text.as_bytes());
        }
        self.chunk(3, &c)
    }

    /// A clock offset of a stream's sender, measured at `collected` (this machine's clock).
    pub fn clock_offset(&mut self, id: u32, collected: f64, offset: f64) -> std::io::Result<()> {
        let mut c = id.to_le_bytes().to_vec();
        c.extend(collected.to_le_bytes());
        c.extend(offset.to_le_bytes());
        self.chunk(4, &c)
    }

    /// A stream's footer: its first and last time stamps and sample count.
    pub fn footer(&mut self, id: u32, first: f64, last: f64, count: u64) -> std::io::Result<()> {
        let xml = format!(
            "<?xml version=\"1.0\"?><info><first_timestamp>{first}</first_timestamp><last_timestamp>{last}</last_timestamp>\
             <sample_count>{count}</sample_count></info>"
        );
        let mut c = id.to_le_bytes().to_vec();
        c.extend_from_slice(xml.as_bytes());
        self.chunk(6, &c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chunk(tag: u16, content: &[u8]) -> Vec<u8> {
        let mut body = tag.to_le_bytes().to_vec();
        body.extend_from_slice(content);
        let mut out = vec![4u8];
        out.extend_from_slice(&(body.len() as u32).to_le_bytes());
        out.extend(body);
        out
    }

    fn header(id: u32, format: &str) -> Vec<u8> {
        let xml = format!(
            "<info><name>G</name><type>Gaze</type><channel_count>2</channel_count><nominal_srate>100</nominal_srate>\
             <channel_format>{format}</channel_format><desc><channels><channel><label>x</label></channel>\
             <channel><label>y</label></channel></channels></desc></info>"
        );
        let mut c = id.to_le_bytes().to_vec();
        c.extend_from_slice(xml.as_bytes());
        chunk(2, &c)
    }

    /// Two float32 samples, the second without its own time stamp (deduced at 1 / 100 s on).
    fn samples(id: u32) -> Vec<u8> {
        let mut c = id.to_le_bytes().to_vec();
        c.extend_from_slice(&[1, 2, 8]);
        c.extend_from_slice(&5.0f64.to_le_bytes());
        c.extend_from_slice(&0.25f32.to_le_bytes());
        c.extend_from_slice(&0.5f32.to_le_bytes());
        c.push(0);
        c.extend_from_slice(&1.0f32.to_le_bytes());
        c.extend_from_slice(&(-2.0f32).to_le_bytes());
        chunk(3, &c)
    }

    fn file(parts: &[Vec<u8>]) -> Vec<u8> {
        let mut out = b"XDF:".to_vec();
        out.extend(chunk(1, b"<info><version>1.0</version></info>"));
        parts.iter().for_each(|p| out.extend_from_slice(p));
        out
    }

    #[test]
    fn streams_samples_and_clock_offsets() {
        let mut offset = 3u32.to_le_bytes().to_vec();
        offset.extend_from_slice(&1.5f64.to_le_bytes());
        offset.extend_from_slice(&(-0.01f64).to_le_bytes());
        let f = file(&[header(3, "float32"), chunk(5, &[0; 16]), samples(3), chunk(4, &offset)]);
        let s = &read(&f).unwrap()[0];
        assert_eq!(
            (s.name.as_str(), s.kind.as_str(), s.channel_count, s.labels.clone()),
            ("G", "Gaze", 2, vec!["x".into(), "y".into()])
        );
        assert_eq!(s.times, [5.0, 5.01]);
        assert_eq!(s.values, XdfValues::Numbers(vec![0.25, 0.5, 1.0, -2.0]));
        assert_eq!(s.clock_offsets, [(1.5, -0.01)]);
        // Cut inside its last chunk: read up to it.
        assert_eq!(read(&f[..f.len() - 5]).unwrap()[0].times, [5.0, 5.01]);
    }

    #[test]
    fn each_sample_takes_the_offset_written_before_it() {
        let mut bytes = Vec::new();
        let mut w = XdfWriter::new(&mut bytes, "").unwrap();
        let h = StreamHeader { name: "g", kind: "Gaze", labels: &["x"], rate: 10.0, strings: false, source_id: "g" };
        w.stream(1, &h).unwrap();
        w.numbers(1, &[(0.0, vec![1.0])]).unwrap();
        w.clock_offset(1, 0.0, 2.0).unwrap();
        w.numbers(1, &[(0.1, vec![1.0]), (0.2, vec![1.0])]).unwrap();
        w.clock_offset(1, 0.3, 3.0).unwrap();
        w.numbers(1, &[(0.3, vec![1.0])]).unwrap();
        let g = &read(&bytes).unwrap()[0];
        assert_eq!(g.offsets_after, [1, 3]);
        // Before any offset, the first one.
        assert_eq!(g.local_times(), [2.0, 2.1, 2.2, 3.3]);
    }

    #[test]
    fn bad_files_say_where() {
        let cases: [(Vec<u8>, &str); 5] = [
            (b"XDX:".to_vec(), "not an XDF file"),
            (file(&[samples(3)]), "stream 3's data before its header"),
            (file(&[header(3, "float16")]), "channel_format \"float16\""),
            (file(&[header(3, "float32"), header(3, "float32")]), "a second header for stream 3"),
            (file(&[chunk(9, b"")]), "chunk tag 9"),
        ];
        for (bytes, says) in cases {
            let e = read(&bytes).unwrap_err().to_string();
            assert!(e.contains(says), "{e}");
        }
        let mut wide = file(&[header(3, "float32")]);
        wide.extend_from_slice(&[3, 0, 0, 0]);
        assert!(read(&wide).unwrap_err().to_string().contains("a length of 3 bytes"));
    }

    #[test]
    fn what_the_writer_writes_the_reader_reads() {
        let mut bytes = Vec::new();
        let mut w = XdfWriter::new(&mut bytes, "<uee>a &amp; b</uee>").unwrap();
        let h = |name, kind, labels, rate, strings, source_id| StreamHeader {
            name,
            kind,
            labels,
            rate,
            strings,
            source_id,
        };
        w.stream(1, &h("tracker <1>", "Gaze", &["x", "y"], 250.0, false, "id-1")).unwrap();
        w.stream(2, &h("task", "Markers", &["event"], 0.0, true, "id-2")).unwrap();
        let numbers: Vec<(f64, Vec<f64>)> = (0..300).map(|k| (k as f64 / 250.0, vec![k as f64, f64::NAN])).collect();
        w.numbers(1, &numbers).unwrap();
        w.strings(2, &[(0.5, "{\"kind\": \"success\"}".into()), (0.9, "x".repeat(300))]).unwrap();
        w.clock_offset(1, 1.0, -0.25).unwrap();
        w.footer(1, 0.0, 299.0 / 250.0, 300).unwrap();
        let streams = read(&bytes).unwrap();
        assert_eq!(streams.len(), 2);
        let (g, t) = (&streams[0], &streams[1]);
        assert_eq!(
            (g.name.as_str(), g.kind.as_str(), g.channel_count, g.nominal_srate),
            ("tracker <1>", "Gaze", 2, 250.0)
        );
        assert_eq!(g.labels, ["x", "y"]);
        assert_eq!(g.times, numbers.iter().map(|n| n.0).collect::<Vec<_>>());
        let XdfValues::Numbers(v) = &g.values else { panic!("numbers") };
        assert_eq!(v.len(), 600);
        assert!(v.chunks(2).enumerate().all(|(k, s)| s[0] == k as f64 && s[1].is_nan()));
        assert_eq!(g.clock_offsets, [(1.0, -0.25)]);
        assert_eq!(t.times, [0.5, 0.9]);
        assert_eq!(t.values, XdfValues::Strings(vec!["{\"kind\": \"success\"}".into(), "x".repeat(300)]));
        // Cut anywhere, the file reads up to its last whole chunk.
        let cut = read(&bytes[..bytes.len() - 30]).unwrap();
        assert_eq!(cut[0].times.len(), 300);
    }
}
