//! liblsl, the Lab Streaming Layer's own library, bound at run time: the streams on the network
//! resolved by a property, inlets that pull chunks on LSL's clock, outlets that push samples.
//!
//! The library is loaded when a session asks for LSL (`uee control --lsl`), not linked: uee
//! runs without it, and it is the very library the lab's other programs use (pylsl's wheel
//! carries liblsl 1.18; LabRecorder and the vendors' apps ship their own). It is found at
//! `UEE_LIBLSL` (a path), else as `liblsl.so` / `liblsl.so.2` on the loader's path. (The `lsl`
//! crate vendors and builds liblsl 1.13 from 2019; loading the lab's own 1.18 is why this is
//! written here.) Only the C API of `lsl_c.h` is used, as liblsl documents it.

use std::ffi::{c_char, c_double, c_int, c_ulong, c_void, CStr, CString};
use std::sync::Arc;

/// A stream's channel format (`lsl_channel_format_t`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Float32,
    Double64,
    String,
    Int32,
    Int16,
    Int8,
    Int64,
    Undefined,
}

impl Format {
    fn from_c(v: c_int) -> Self {
        match v {
            1 => Self::Float32,
            2 => Self::Double64,
            3 => Self::String,
            4 => Self::Int32,
            5 => Self::Int16,
            6 => Self::Int8,
            7 => Self::Int64,
            _ => Self::Undefined,
        }
    }

    fn to_c(self) -> c_int {
        match self {
            Self::Float32 => 1,
            Self::Double64 => 2,
            Self::String => 3,
            Self::Int32 => 4,
            Self::Int16 => 5,
            Self::Int8 => 6,
            Self::Int64 => 7,
            Self::Undefined => 0,
        }
    }

    /// Whether samples of this format are numbers (pulled as doubles).
    pub fn is_numeric(self) -> bool {
        !matches!(self, Self::String | Self::Undefined)
    }
}

/// What can go wrong with liblsl.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LslError {
    #[error("liblsl could not be loaded ({0}); install it (pip install pylsl carries it) and set UEE_LIBLSL to its path, e.g. .../site-packages/pylsl/lib/liblsl.so")]
    NotLoaded(String),
    #[error("liblsl: {call}: {why}")]
    Call { call: &'static str, why: String },
    /// The stream's source is gone (an unplugged tracker): liblsl's `lsl_lost_error`.
    #[error("the stream was lost")]
    Lost,
}

type Info = *mut c_void;

/// The C functions used, bound once.
#[allow(clippy::type_complexity)]
struct Api {
    _lib: libloading::Library,
    local_clock: unsafe extern "C" fn() -> c_double,
    resolve_byprop: unsafe extern "C" fn(*mut Info, u32, *const c_char, *const c_char, i32, c_double) -> i32,
    destroy_string: unsafe extern "C" fn(*mut c_char),
    create_streaminfo: unsafe extern "C" fn(*const c_char, *const c_char, i32, c_double, c_int, *const c_char) -> Info,
    destroy_streaminfo: unsafe extern "C" fn(Info),
    get_name: unsafe extern "C" fn(Info) -> *const c_char,
    get_type: unsafe extern "C" fn(Info) -> *const c_char,
    get_source_id: unsafe extern "C" fn(Info) -> *const c_char,
    get_channel_count: unsafe extern "C" fn(Info) -> i32,
    get_nominal_srate: unsafe extern "C" fn(Info) -> c_double,
    get_channel_format: unsafe extern "C" fn(Info) -> c_int,
    get_xml: unsafe extern "C" fn(Info) -> *mut c_char,
    get_desc: unsafe extern "C" fn(Info) -> *mut c_void,
    append_child: unsafe extern "C" fn(*mut c_void, *const c_char) -> *mut c_void,
    append_child_value: unsafe extern "C" fn(*mut c_void, *const c_char, *const c_char) -> *mut c_void,
    create_outlet: unsafe extern "C" fn(Info, i32, i32) -> *mut c_void,
    destroy_outlet: unsafe extern "C" fn(*mut c_void),
    push_sample_dtp: unsafe extern "C" fn(*mut c_void, *const c_double, c_double, i32) -> i32,
    push_sample_strtp: unsafe extern "C" fn(*mut c_void, *const *const c_char, c_double, i32) -> i32,
    have_consumers: unsafe extern "C" fn(*mut c_void) -> i32,
    create_inlet: unsafe extern "C" fn(Info, i32, i32, i32) -> *mut c_void,
    destroy_inlet: unsafe extern "C" fn(*mut c_void),
    get_fullinfo: unsafe extern "C" fn(*mut c_void, c_double, *mut i32) -> Info,
    open_stream: unsafe extern "C" fn(*mut c_void, c_double, *mut i32),
    set_postprocessing: unsafe extern "C" fn(*mut c_void, u32) -> i32,
    time_correction: unsafe extern "C" fn(*mut c_void, c_double, *mut i32) -> c_double,
    pull_chunk_d: unsafe extern "C" fn(
        *mut c_void,
        *mut c_double,
        *mut c_double,
        c_ulong,
        c_ulong,
        c_double,
        *mut i32,
    ) -> c_ulong,
    pull_chunk_str: unsafe extern "C" fn(
        *mut c_void,
        *mut *mut c_char,
        *mut c_double,
        c_ulong,
        c_ulong,
        c_double,
        *mut i32,
    ) -> c_ulong,
}

/// liblsl, loaded.
#[derive(Clone)]
pub struct Lsl(Arc<Api>);

/// liblsl's error codes as an error (`lsl_error_code_t`).
fn check(call: &'static str, ec: i32) -> Result<(), LslError> {
    match ec {
        0 => Ok(()),
        -1 => Ok(()), // a timeout: nothing came
        -2 => Err(LslError::Lost),
        -3 => Err(LslError::Call { call, why: "an argument was wrong".into() }),
        _ => Err(LslError::Call { call, why: format!("internal error {ec}") }),
    }
}

fn c_string(call: &'static str, s: &str) -> Result<CString, LslError> {
    CString::new(s).map_err(|_| LslError::Call { call, why: format!("{s:?} holds a NUL byte") })
}

/// A C string liblsl owns (valid while its owner lives) as a String.
unsafe fn owned(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

impl Lsl {
    /// Loads liblsl from `UEE_LIBLSL`, else from the loader's path.
    pub fn load() -> Result<Self, LslError> {
        let candidates: Vec<String> = match std::env::var("UEE_LIBLSL") {
            Ok(path) if !path.is_empty() => vec![path],
            _ => vec!["liblsl.so".into(), "liblsl.so.2".into(), "liblsl.so.1.18.0".into()],
        };
        let mut why = Vec::new();
        for name in &candidates {
            // SAFETY: loading liblsl runs its static initializers, which only set up its own state.
            match unsafe { libloading::Library::new(name) } {
                Ok(lib) => return Self::bind(lib),
                Err(e) => why.push(format!("{name}: {e}")),
            }
        }
        Err(LslError::NotLoaded(why.join("; ")))
    }

    fn bind(lib: libloading::Library) -> Result<Self, LslError> {
        macro_rules! sym {
            ($name:literal) => {
                // SAFETY: the symbol has the signature of lsl_c.h (liblsl 1.13 and later).
                *unsafe { lib.get(concat!($name, "\0").as_bytes()) }
                    .map_err(|e| LslError::NotLoaded(format!("{}: {e}", $name)))?
            };
        }
        let api = Api {
            local_clock: sym!("lsl_local_clock"),
            resolve_byprop: sym!("lsl_resolve_byprop"),
            destroy_string: sym!("lsl_destroy_string"),
            create_streaminfo: sym!("lsl_create_streaminfo"),
            destroy_streaminfo: sym!("lsl_destroy_streaminfo"),
            get_name: sym!("lsl_get_name"),
            get_type: sym!("lsl_get_type"),
            get_source_id: sym!("lsl_get_source_id"),
            get_channel_count: sym!("lsl_get_channel_count"),
            get_nominal_srate: sym!("lsl_get_nominal_srate"),
            get_channel_format: sym!("lsl_get_channel_format"),
            get_xml: sym!("lsl_get_xml"),
            get_desc: sym!("lsl_get_desc"),
            append_child: sym!("lsl_append_child"),
            append_child_value: sym!("lsl_append_child_value"),
            create_outlet: sym!("lsl_create_outlet"),
            destroy_outlet: sym!("lsl_destroy_outlet"),
            push_sample_dtp: sym!("lsl_push_sample_dtp"),
            push_sample_strtp: sym!("lsl_push_sample_strtp"),
            have_consumers: sym!("lsl_have_consumers"),
            create_inlet: sym!("lsl_create_inlet"),
            destroy_inlet: sym!("lsl_destroy_inlet"),
            get_fullinfo: sym!("lsl_get_fullinfo"),
            open_stream: sym!("lsl_open_stream"),
            set_postprocessing: sym!("lsl_set_postprocessing"),
            time_correction: sym!("lsl_time_correction"),
            pull_chunk_d: sym!("lsl_pull_chunk_d"),
            pull_chunk_str: sym!("lsl_pull_chunk_str"),
            _lib: lib,
        };
        Ok(Self(Arc::new(api)))
    }

    /// LSL's clock (seconds), the clock every stream's time stamps are on after correction.
    pub fn local_clock(&self) -> f64 {
        // SAFETY: no arguments.
        unsafe { (self.0.local_clock)() }
    }

    /// The streams whose `prop` (`name`, `type`, `source_id`) is `value`, waiting up to
    /// `timeout` seconds for at least `minimum` of them.
    pub fn resolve(&self, prop: &str, value: &str, minimum: i32, timeout: f64) -> Result<Vec<StreamInfo>, LslError> {
        let (p, v) = (c_string("resolve", prop)?, c_string("resolve", value)?);
        let mut buffer: Vec<Info> = vec![std::ptr::null_mut(); 64];
        // SAFETY: the buffer holds 64 slots; liblsl fills at most that many.
        let n = unsafe { (self.0.resolve_byprop)(buffer.as_mut_ptr(), 64, p.as_ptr(), v.as_ptr(), minimum, timeout) };
        if n < 0 {
            check("lsl_resolve_byprop", n)?;
        }
        Ok(buffer.into_iter().take(n.max(0) as usize).map(|ptr| StreamInfo { lsl: self.clone(), ptr }).collect())
    }

    /// A new stream's description: `channels` labels its channels (`desc/channels/channel/label`).
    pub fn stream_info(
        &self,
        name: &str,
        kind: &str,
        channels: &[&str],
        rate: f64,
        format: Format,
        source_id: &str,
    ) -> Result<StreamInfo, LslError> {
        let call = "lsl_create_streaminfo";
        let (n, k, id) = (c_string(call, name)?, c_string(call, kind)?, c_string(call, source_id)?);
        let count = channels.len().max(1) as i32;
        // SAFETY: valid C strings; liblsl copies them.
        let ptr =
            unsafe { (self.0.create_streaminfo)(n.as_ptr(), k.as_ptr(), count, rate, format.to_c(), id.as_ptr()) };
        if ptr.is_null() {
            return Err(LslError::Call { call, why: "no stream info".into() });
        }
        let info = StreamInfo { lsl: self.clone(), ptr };
        // SAFETY: the description of a live info; appended children are owned by it.
        unsafe {
            let desc = (self.0.get_desc)(ptr);
            let list = (self.0.append_child)(desc, c"channels".as_ptr());
            for label in channels {
                let channel = (self.0.append_child)(list, c"channel".as_ptr());
                let l = c_string(call, label)?;
                (self.0.append_child_value)(channel, c"label".as_ptr(), l.as_ptr());
            }
        }
        Ok(info)
    }
}

/// A stream's description (`lsl_streaminfo`).
pub struct StreamInfo {
    lsl: Lsl,
    ptr: Info,
}

// SAFETY: liblsl's stream infos are plain objects it allows using from any thread.
unsafe impl Send for StreamInfo {}

impl Drop for StreamInfo {
    fn drop(&mut self) {
        // SAFETY: owned, destroyed once.
        unsafe { (self.lsl.0.destroy_streaminfo)(self.ptr) }
    }
}

impl StreamInfo {
    pub fn name(&self) -> String {
        // SAFETY: the info lives; the string is owned by it.
        unsafe { owned((self.lsl.0.get_name)(self.ptr)) }
    }
    pub fn kind(&self) -> String {
        // SAFETY: as name.
        unsafe { owned((self.lsl.0.get_type)(self.ptr)) }
    }
    pub fn source_id(&self) -> String {
        // SAFETY: as name.
        unsafe { owned((self.lsl.0.get_source_id)(self.ptr)) }
    }
    pub fn channel_count(&self) -> usize {
        // SAFETY: the info lives.
        unsafe { (self.lsl.0.get_channel_count)(self.ptr) }.max(0) as usize
    }
    pub fn nominal_rate(&self) -> f64 {
        // SAFETY: the info lives.
        unsafe { (self.lsl.0.get_nominal_srate)(self.ptr) }
    }
    pub fn format(&self) -> Format {
        // SAFETY: the info lives.
        Format::from_c(unsafe { (self.lsl.0.get_channel_format)(self.ptr) })
    }
    /// The whole description as XML (with `desc/channels/channel/label`).
    pub fn xml(&self) -> String {
        // SAFETY: liblsl returns a string the caller frees with lsl_destroy_string.
        unsafe {
            let p = (self.lsl.0.get_xml)(self.ptr);
            let s = owned(p);
            if !p.is_null() {
                (self.lsl.0.destroy_string)(p);
            }
            s
        }
    }
}

/// How an inlet's time stamps are post-processed (`lsl_set_postprocessing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Processing {
    /// Add the clock offset to the sender's machine: every stream on this machine's clock.
    pub clocksync: bool,
    /// Smooth the time stamps of a regular stream (a linear fit of its arrival times).
    pub dejitter: bool,
    /// Never let time stamps go back.
    pub monotonize: bool,
}

impl Processing {
    fn flags(self) -> u32 {
        u32::from(self.clocksync) | u32::from(self.dejitter) << 1 | u32::from(self.monotonize) << 2 | 8
    }
}

/// An inlet: a stream's samples pulled in chunks.
pub struct Inlet {
    lsl: Lsl,
    ptr: *mut c_void,
    channels: usize,
    numeric: bool,
    /// The buffers chunks are pulled into, kept from one pull to the next.
    data: Vec<f64>,
    text: Vec<*mut c_char>,
    stamps: Vec<f64>,
}

// SAFETY: liblsl inlets are used from one thread at a time here (`&mut self`), and with
// `proc_threadsafe` set liblsl guards its own state.
unsafe impl Send for Inlet {}

impl Drop for Inlet {
    fn drop(&mut self) {
        // SAFETY: owned, destroyed once.
        unsafe { (self.lsl.0.destroy_inlet)(self.ptr) }
    }
}

impl Inlet {
    /// Opens an inlet on `info`, buffering up to `buffer_seconds`, recovering a lost stream
    /// when its source comes back, and opens the stream (waiting up to `timeout`).
    pub fn open(
        info: &StreamInfo,
        buffer_seconds: i32,
        processing: Processing,
        timeout: f64,
    ) -> Result<Self, LslError> {
        let lsl = info.lsl.clone();
        // SAFETY: a live info; liblsl copies what it needs.
        let ptr = unsafe { (lsl.0.create_inlet)(info.ptr, buffer_seconds, 0, 1) };
        if ptr.is_null() {
            return Err(LslError::Call { call: "lsl_create_inlet", why: "no inlet".into() });
        }
        let (channels, numeric) = (info.channel_count(), info.format().is_numeric());
        let inlet = Self { lsl, ptr, channels, numeric, data: Vec::new(), text: Vec::new(), stamps: Vec::new() };
        let mut ec = 0;
        // SAFETY: a live inlet; ec is written.
        unsafe {
            (inlet.lsl.0.set_postprocessing)(ptr, processing.flags());
            (inlet.lsl.0.open_stream)(ptr, timeout, &mut ec);
        }
        check("lsl_open_stream", ec)?;
        Ok(inlet)
    }

    /// The numeric samples that have come, up to `max` of them: (time stamp, channels).
    pub fn pull_numbers(&mut self, max: usize, out: &mut Vec<(f64, Vec<f64>)>) -> Result<(), LslError> {
        let c = self.channels.max(1);
        self.data.resize(max * c, 0.0);
        self.stamps.resize(max, 0.0);
        let mut ec = 0;
        // SAFETY: the buffers hold max * c values and max stamps, as told.
        let n = unsafe {
            (self.lsl.0.pull_chunk_d)(
                self.ptr,
                self.data.as_mut_ptr(),
                self.stamps.as_mut_ptr(),
                self.data.len() as c_ulong,
                max as c_ulong,
                0.0,
                &mut ec,
            )
        } as usize;
        check("lsl_pull_chunk_d", ec)?;
        for k in 0..n / c {
            out.push((self.stamps[k], self.data[k * c..(k + 1) * c].to_vec()));
        }
        Ok(())
    }

    /// The string samples (markers) that have come, their first channel each.
    pub fn pull_strings(&mut self, max: usize, out: &mut Vec<(f64, String)>) -> Result<(), LslError> {
        let c = self.channels.max(1);
        self.text.resize(max * c, std::ptr::null_mut());
        self.stamps.resize(max, 0.0);
        let mut ec = 0;
        // SAFETY: the buffers are as large as told; liblsl allocates each string, freed below.
        let n = unsafe {
            (self.lsl.0.pull_chunk_str)(
                self.ptr,
                self.text.as_mut_ptr(),
                self.stamps.as_mut_ptr(),
                self.text.len() as c_ulong,
                max as c_ulong,
                0.0,
                &mut ec,
            )
        } as usize;
        let (text, stamps) = (&mut self.text, &self.stamps);
        for (k, p) in text.iter_mut().take(n).enumerate() {
            // SAFETY: liblsl's strings, each freed once.
            let s = unsafe { owned(*p) };
            if !p.is_null() {
                unsafe { (self.lsl.0.destroy_string)(*p) };
                *p = std::ptr::null_mut();
            }
            if k % c == 0 {
                out.push((stamps[k / c], s));
            }
        }
        check("lsl_pull_chunk_str", ec)
    }

    /// The stream's whole description, with its `desc` (channel labels), from its source.
    pub fn full_info(&mut self, timeout: f64) -> Result<StreamInfo, LslError> {
        let mut ec = 0;
        // SAFETY: a live inlet; the info returned is the caller's to destroy.
        let ptr = unsafe { (self.lsl.0.get_fullinfo)(self.ptr, timeout, &mut ec) };
        check("lsl_get_fullinfo", ec)?;
        if ptr.is_null() {
            return Err(LslError::Call { call: "lsl_get_fullinfo", why: "no description came".into() });
        }
        Ok(StreamInfo { lsl: self.lsl.clone(), ptr })
    }

    /// Whether the stream's samples are numbers.
    pub fn is_numeric(&self) -> bool {
        self.numeric
    }

    /// The offset to add to the sender's time stamps for this machine's clock.
    pub fn time_correction(&mut self, timeout: f64) -> Result<f64, LslError> {
        let mut ec = 0;
        // SAFETY: a live inlet.
        let dt = unsafe { (self.lsl.0.time_correction)(self.ptr, timeout, &mut ec) };
        check("lsl_time_correction", ec)?;
        Ok(dt)
    }
}

/// An outlet: samples pushed to whoever listens.
pub struct Outlet {
    lsl: Lsl,
    ptr: *mut c_void,
    channels: usize,
}

// SAFETY: liblsl outlets may be pushed to from any thread.
unsafe impl Send for Outlet {}

impl Drop for Outlet {
    fn drop(&mut self) {
        // SAFETY: owned, destroyed once.
        unsafe { (self.lsl.0.destroy_outlet)(self.ptr) }
    }
}

impl Outlet {
    pub fn new(info: &StreamInfo) -> Result<Self, LslError> {
        // SAFETY: a live info; liblsl copies it.
        let ptr = unsafe { (info.lsl.0.create_outlet)(info.ptr, 0, 360) };
        if ptr.is_null() {
            return Err(LslError::Call { call: "lsl_create_outlet", why: "no outlet".into() });
        }
        Ok(Self { lsl: info.lsl.clone(), ptr, channels: info.channel_count() })
    }

    /// Pushes one numeric sample stamped `t` (LSL's clock), sent at once.
    pub fn push_numbers(&mut self, values: &[f64], t: f64) -> Result<(), LslError> {
        if values.len() != self.channels {
            return Err(LslError::Call {
                call: "lsl_push_sample_dtp",
                why: format!("{} values for {} channels", values.len(), self.channels),
            });
        }
        // SAFETY: `channels` values, as the outlet was made for.
        check("lsl_push_sample_dtp", unsafe { (self.lsl.0.push_sample_dtp)(self.ptr, values.as_ptr(), t, 1) })
    }

    /// Pushes one string sample (a one-channel marker stream) stamped `t`.
    pub fn push_string(&mut self, value: &str, t: f64) -> Result<(), LslError> {
        let v = c_string("lsl_push_sample_strtp", value)?;
        let ptrs = [v.as_ptr()];
        // SAFETY: one string for a one-channel stream.
        check("lsl_push_sample_strtp", unsafe { (self.lsl.0.push_sample_strtp)(self.ptr, ptrs.as_ptr(), t, 1) })
    }

    /// Whether an inlet listens.
    pub fn has_consumers(&self) -> bool {
        // SAFETY: a live outlet.
        unsafe { (self.lsl.0.have_consumers)(self.ptr) > 0 }
    }
}
