//! The experimenter's view of a session (`uee control --dashboard`, `uee dashboard LOG|XDF`,
//! `uee.LiveController(dashboard=True)`): one page, served from the binary (its script, styles
//! and uPlot embedded; nothing is fetched elsewhere), fed with the session's log records as they
//! are written (server-sent events), so a live session and a finished one's log show the same.
//!
//! - **Access.** The server listens where it is told, by default on loopback at a free port. The
//!   URL carries a random token (as Jupyter's does): a request without it is refused, and so is
//!   one naming another host (DNS rebinding) or coming from a page of another origin (`Origin`),
//!   so no other page can read the session or drive it.
//! - **Controls** ([`Controls`]): a marker (a note with its time, an `event` record in the log,
//!   and on LSL a marker), pause (the setting held: the controller's beliefs move, it chooses
//!   nothing; so a pause only narrows what it may do) and resume, and end. Nothing the page sends
//!   reaches the model, the preferences, the floor or the dwell.
//! - **Never in the controller's way.** The session hands each record to a channel (no wait);
//!   a thread of the dashboard's keeps the history (every decision and event; the samples
//!   thinned to 20 a second per stream, of the last minute) and broadcasts it. A client too
//!   slow to read falls behind on its own and is sent the history again when it reconnects.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::extract::{Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use futures_util::stream::{self, Stream, StreamExt};
use serde::Deserialize;
use uee_embodiment::{LiveSession, RecordSink, SessionEvent};

use crate::live::lock;
use crate::{Error, Result};

/// The page, its script and styles, and uPlot (vendored: assets/dashboard/VENDORED.md).
const PAGE: &str = include_str!("../assets/dashboard/index.html");
const SCRIPT: &str = include_str!("../assets/dashboard/app.js");
const STYLE: &str = include_str!("../assets/dashboard/app.css");
const UPLOT: &str = include_str!("../assets/dashboard/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("../assets/dashboard/uPlot.min.css");

/// The longest note a marker takes (characters).
pub const MAX_NOTE: usize = 500;

/// What the page's controls do to a live session.
pub struct Controls {
    session: Arc<Mutex<LiveSession>>,
    paused: AtomicBool,
    /// Whether the session holds for its streams (a stale one), as its loop says.
    held_by_streams: AtomicBool,
    /// Markers for the session's marker stream, taken by its loop.
    marks: Mutex<Vec<String>>,
    clock: Box<dyn Fn() -> f64 + Send + Sync>,
    end: Box<dyn Fn() + Send + Sync>,
}

impl Controls {
    /// The controls of `session`: `clock` tells the session's time for the events, `end` ends
    /// it (the front end's way: a stop flag, a close and exit).
    pub fn new(
        session: Arc<Mutex<LiveSession>>,
        clock: Box<dyn Fn() -> f64 + Send + Sync>,
        end: Box<dyn Fn() + Send + Sync>,
    ) -> Arc<Self> {
        Arc::new(Self {
            session,
            paused: AtomicBool::new(false),
            held_by_streams: AtomicBool::new(false),
            marks: Mutex::new(Vec::new()),
            clock,
            end,
        })
    }

    /// Whether the experimenter has paused the session.
    pub fn paused(&self) -> bool {
        self.paused.load(Ordering::SeqCst)
    }

    /// The session's loop says whether its streams hold it (the hold is theirs or the pause's).
    pub fn set_held_by_streams(&self, held: bool) {
        self.held_by_streams.store(held, Ordering::SeqCst);
    }

    /// The markers to send since the last call.
    pub fn take_marks(&self) -> Vec<String> {
        std::mem::take(&mut *self.marks.lock().unwrap_or_else(|p| p.into_inner()))
    }

    fn note(&self, event: &str, detail: String, hold: bool, mark: String) -> std::result::Result<(), String> {
        let note = SessionEvent { at: (self.clock)(), event: event.into(), about: "experimenter".into(), detail, hold };
        lock(&self.session).note(note).map_err(|e| e.to_string())?;
        self.marks.lock().unwrap_or_else(|p| p.into_inner()).push(mark);
        Ok(())
    }

    /// A note in the log (and on the marker stream), the hold as it is.
    pub fn mark(&self, note: &str) -> std::result::Result<(), String> {
        let hold = self.paused() || self.held_by_streams.load(Ordering::SeqCst);
        self.note("marker", note.to_string(), hold, format!("marker {note}"))
    }

    /// Holds the setting (`true`) or lets the controller choose again.
    pub fn pause(&self, on: bool) -> std::result::Result<(), String> {
        self.paused.store(on, Ordering::SeqCst);
        let hold = on || self.held_by_streams.load(Ordering::SeqCst);
        let (event, detail) =
            if on { ("pause", "paused from the dashboard") } else { ("resume", "resumed from the dashboard") };
        self.note(event, detail.into(), hold, event.into())
    }

    fn end(&self) {
        (self.end)()
    }
}

/// Serves the dashboard of a live session: its records from now on (the header at once), its
/// controls; `clock` tells the session's time for the controls' events, `end` ends the session.
pub fn attach(
    session: &Arc<Mutex<LiveSession>>,
    addr: SocketAddr,
    clock: Box<dyn Fn() -> f64 + Send + Sync>,
    end: Box<dyn Fn() + Send + Sync>,
) -> Result<(Dashboard, Arc<Controls>)> {
    let controls = Controls::new(Arc::clone(session), clock, end);
    let dashboard = Dashboard::start(addr, Some(Arc::clone(&controls)), Keep::LIVE)?;
    lock(session).on_record(dashboard.sink());
    Ok((dashboard, controls))
}

/// Serves the view of a finished session: a log of `uee control --log`, or the log in an XDF
/// recording ([`crate::recording`]).
pub fn finished(path: &std::path::Path, addr: SocketAddr) -> Result<Dashboard> {
    let shown = path.display().to_string();
    let text = if crate::recording::is_xdf(path) {
        crate::recording::log_text(&crate::recording::streams(path)?, &shown)?
    } else {
        crate::inputs::read_text(path)?
    };
    let first = text.lines().next().unwrap_or("");
    if serde_json::from_str::<Peek>(first).map(|p| p.kind != "header").unwrap_or(true) {
        return Err(Error::usage(format!("{shown}: line 1 is not the header of a session log of uee control")));
    }
    let dashboard = Dashboard::start(addr, None, Keep::FINISHED)?;
    let mut sink = dashboard.sink();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        sink(line, None);
    }
    Ok(dashboard)
}

/// The time now, in seconds since 1970 (the clock of a session's events without LSL).
pub fn wall_clock() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// Where the dashboard listens (by default loopback, a free port).
pub fn parse_addr(text: Option<&str>) -> Result<SocketAddr> {
    let Some(text) = text else { return Ok(SocketAddr::from(([127, 0, 0, 1], 0))) };
    text.parse().map_err(|_| {
        Error::argument("dashboard", format!("{text:?} is not an address and port (e.g. 127.0.0.1:8765, [::1]:0)"))
    })
}

/// One item for the page.
enum Frame {
    Record(String, Option<Duration>),
    /// A frame of the session's loop (LSL's stream health), as JSON.
    Other(String),
}

/// The frames handed over and not yet taken: the session only appends (no thread is woken at a
/// decision, when the controller's own output is due); the dashboard's thread takes them every
/// 20 ms.
#[derive(Default)]
struct Feed {
    frames: Mutex<Vec<Frame>>,
    closed: AtomicBool,
}

impl Feed {
    fn push(&self, frame: Frame) {
        if !self.closed.load(Ordering::Relaxed) {
            self.frames.lock().unwrap_or_else(|p| p.into_inner()).push(frame);
        }
    }
}

/// What a new client is sent first.
struct History {
    /// The header, every decision, event and the summary, and the other frames' latest.
    kept: Vec<Arc<str>>,
    /// The samples shown (thinned), of the last `window` seconds.
    samples: VecDeque<(f64, Arc<str>)>,
    latest_other: Option<Arc<str>>,
}

struct Shared {
    history: Mutex<History>,
    live: tokio::sync::broadcast::Sender<Arc<str>>,
    token: String,
    controls: Option<Arc<Controls>>,
    addr: SocketAddr,
}

/// A running dashboard.
pub struct Dashboard {
    url: String,
    feed: Arc<Feed>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    server: Option<std::thread::JoinHandle<()>>,
    feeder: Option<std::thread::JoinHandle<()>>,
}

/// How samples are kept for the page: one a stream every `every` s, of the last `window` s.
#[derive(Clone, Copy, Debug)]
pub struct Keep {
    pub every: f64,
    pub window: f64,
}

impl Keep {
    /// A live session's: 20 a second, the last minute.
    pub const LIVE: Self = Self { every: 0.05, window: 60.0 };
    /// A finished session's, for its time slider: 10 a second, all of it.
    pub const FINISHED: Self = Self { every: 0.1, window: f64::INFINITY };
}

fn random_token() -> Result<String> {
    let mut bytes = [0u8; 24];
    use std::io::Read;
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut bytes))
        .map_err(|e| Error::failed(format!("the dashboard's token: reading /dev/urandom: {e}")))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

impl Dashboard {
    /// Serves the page at `addr`, with `controls` for a live session (none: a finished one).
    pub fn start(addr: SocketAddr, controls: Option<Arc<Controls>>, keep: Keep) -> Result<Self> {
        let listener = std::net::TcpListener::bind(addr)
            .map_err(|e| Error::argument("dashboard", format!("cannot listen on {addr}: {e}")))?;
        listener.set_nonblocking(true).map_err(|e| Error::failed(e.to_string()))?;
        let addr = listener.local_addr().map_err(|e| Error::failed(e.to_string()))?;
        let token = random_token()?;
        let (live, _) = tokio::sync::broadcast::channel(4096);
        let history = History { kept: Vec::new(), samples: VecDeque::new(), latest_other: None };
        let shared = Arc::new(Shared { history: Mutex::new(history), live, token: token.clone(), controls, addr });
        let feed = Arc::new(Feed::default());
        let frames = Arc::clone(&feed);
        let feeder = {
            let shared = Arc::clone(&shared);
            std::thread::Builder::new()
                .name("uee-dashboard-feed".into())
                .spawn(move || feed_history(&shared, &frames, keep))
                .map_err(|e| Error::failed(e.to_string()))?
        };
        let (shutdown, stopped) = tokio::sync::oneshot::channel::<()>();
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_io()
            .enable_time()
            .build()
            .map_err(|e| Error::failed(format!("the dashboard's runtime: {e}")))?;
        let app = Router::new()
            .route("/", get(page))
            .route("/events", get(events))
            .route("/api/{action}", post(act))
            .with_state(Arc::clone(&shared));
        let server = std::thread::Builder::new()
            .name("uee-dashboard".into())
            .spawn(move || {
                runtime.block_on(async move {
                    let Ok(listener) = tokio::net::TcpListener::from_std(listener) else { return };
                    let serving = Box::pin(std::future::IntoFuture::into_future(axum::serve(listener, app)));
                    // Stopped: no waiting for the clients (an open page, one that never reads);
                    // the runtime's end drops their connections.
                    let _ = futures_util::future::select(serving, stopped).await;
                });
                drop(runtime);
            })
            .map_err(|e| Error::failed(e.to_string()))?;
        let url = format!("http://{addr}/?token={token}");
        Ok(Self { url, feed, shutdown: Some(shutdown), server: Some(server), feeder: Some(feeder) })
    }

    /// The page's address, with its token.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// What the session tells each record (give it to [`LiveSession::on_record`]).
    pub fn sink(&self) -> RecordSink {
        let feed = Arc::clone(&self.feed);
        Box::new(move |record, took| feed.push(Frame::Record(record.to_string(), took)))
    }

    /// A frame of the session's loop (JSON), e.g. LSL's stream health; the page keeps the latest.
    pub fn publish(&self, frame: String) {
        self.feed.push(Frame::Other(frame));
    }

    /// Stops serving after a moment, for the pages to receive the session's last records.
    pub fn linger(self) {
        std::thread::sleep(Duration::from_millis(300));
        self.stop();
    }

    /// Stops serving (clients are disconnected).
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        if let Some(s) = self.shutdown.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.server.take() {
            let _ = t.join();
        }
        self.feed.closed.store(true, Ordering::SeqCst);
        if let Some(t) = self.feeder.take() {
            let _ = t.join();
        }
    }

    /// Serves until `stop` is set.
    pub fn wait(&self, stop: &AtomicBool) {
        while !stop.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Dashboard {
    fn drop(&mut self) {
        self.halt();
    }
}

/// What the page needs to know of a record: its kind, and of a step its input's stream and
/// time and whether it decided.
#[derive(Deserialize)]
struct Peek {
    kind: String,
    #[serde(default)]
    input: Option<String>,
    #[serde(default)]
    outputs: Vec<serde::de::IgnoredAny>,
}

#[derive(Deserialize)]
struct Stamped {
    #[serde(default)]
    stream: Option<String>,
    #[serde(default)]
    t: Option<f64>,
}

/// The dashboard's own thread: records in, history kept, frames out.
fn feed_history(shared: &Shared, feed: &Feed, keep: Keep) {
    let mut last: Vec<(String, f64)> = Vec::new();
    while !feed.closed.load(Ordering::SeqCst) {
        let frames = std::mem::take(&mut *feed.frames.lock().unwrap_or_else(|p| p.into_inner()));
        if frames.is_empty() {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        for frame in frames {
            take_frame(shared, frame, keep, &mut last);
        }
    }
}

/// One frame into the history (a sample only if its stream's last shown is `keep.every` ago)
/// and out to the clients.
fn take_frame(shared: &Shared, frame: Frame, keep: Keep, last: &mut Vec<(String, f64)>) {
    let (text, sample) = match frame {
        Frame::Other(json) => {
            let text: Arc<str> = json.into();
            lock_history(shared).latest_other = Some(Arc::clone(&text));
            let _ = shared.live.send(text);
            return;
        }
        Frame::Record(record, took) => {
            let Ok(peek) = serde_json::from_str::<Peek>(&record) else { return };
            let stamped = peek
                .input
                .as_deref()
                .and_then(|i| serde_json::from_str::<Stamped>(i).ok())
                .filter(|_| peek.kind == "step");
            let sample = match stamped {
                Some(Stamped { stream: Some(stream), t: Some(t) }) if peek.outputs.is_empty() => Some((stream, t)),
                _ => None,
            };
            let us = took.map_or("null".to_string(), |d| d.as_micros().to_string());
            (format!("{{\"r\":{record},\"us\":{us}}}"), sample)
        }
    };
    if let Some((stream, t)) = &sample {
        match last.iter_mut().find(|(s, _)| s == stream) {
            Some((_, at)) if t - *at < keep.every && *t >= *at => return,
            Some((_, at)) => *at = *t,
            None => last.push((stream.clone(), *t)),
        }
    }
    let text: Arc<str> = text.into();
    {
        let mut h = lock_history(shared);
        match sample {
            Some((_, t)) => {
                h.samples.push_back((t, Arc::clone(&text)));
                while h.samples.front().is_some_and(|(first, _)| t - first > keep.window) {
                    h.samples.pop_front();
                }
            }
            None => h.kept.push(Arc::clone(&text)),
        }
    }
    let _ = shared.live.send(text);
}

fn lock_history(shared: &Shared) -> std::sync::MutexGuard<'_, History> {
    shared.history.lock().unwrap_or_else(|p| p.into_inner())
}

#[derive(Deserialize)]
struct Token {
    #[serde(default)]
    token: Option<String>,
}

/// Why a request is refused, if it is: no token or another, another host, another origin.
fn refused(shared: &Shared, token: Option<&str>, headers: &HeaderMap) -> Option<Response> {
    let given = token.or_else(|| headers.get("x-uee-token").and_then(|v| v.to_str().ok()));
    let same = given.is_some_and(|g| {
        g.len() == shared.token.len() && g.bytes().zip(shared.token.bytes()).fold(0u8, |acc, (a, b)| acc | (a ^ b)) == 0
    });
    if !same {
        return Some((StatusCode::FORBIDDEN, "a token is needed: open the URL uee printed\n").into_response());
    }
    let port = shared.addr.port();
    let host = headers.get(header::HOST).and_then(|v| v.to_str().ok()).unwrap_or("");
    let ours =
        [shared.addr.to_string(), format!("localhost:{port}"), format!("127.0.0.1:{port}"), format!("[::1]:{port}")];
    if !ours.iter().any(|o| o == host) {
        return Some((StatusCode::FORBIDDEN, format!("host {host:?} is not this dashboard's\n")).into_response());
    }
    if let Some(origin) = headers.get(header::ORIGIN) {
        let origin = origin.to_str().unwrap_or("");
        if origin != format!("http://{host}") {
            return Some(
                (StatusCode::FORBIDDEN, format!("origin {origin:?} may not use this dashboard\n")).into_response(),
            );
        }
    }
    None
}

async fn page(State(shared): State<Arc<Shared>>, Query(q): Query<Token>, headers: HeaderMap) -> Response {
    if let Some(no) = refused(&shared, q.token.as_deref(), &headers) {
        return no;
    }
    let live = if shared.controls.is_some() { "live" } else { "finished" };
    let html = PAGE
        .replace("/*UPLOT_CSS*/", UPLOT_CSS)
        .replace("/*STYLE*/", STYLE)
        .replace("/*UPLOT*/", UPLOT)
        .replace("/*SCRIPT*/", SCRIPT)
        .replace("@MODE@", live);
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            // Nothing is fetched but this server's own events and controls.
            (
                header::CONTENT_SECURITY_POLICY,
                "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; connect-src 'self'; img-src data:",
            ),
            (header::CACHE_CONTROL, "no-store"),
            (header::REFERRER_POLICY, "no-referrer"),
        ],
        html,
    )
        .into_response()
}

async fn events(State(shared): State<Arc<Shared>>, Query(q): Query<Token>, headers: HeaderMap) -> Response {
    if let Some(no) = refused(&shared, q.token.as_deref(), &headers) {
        return no;
    }
    // The history and the subscription under one lock: no frame missed, none twice.
    let (first, live) = {
        let h = lock_history(&shared);
        let mut first: Vec<Arc<str>> = h.kept.clone();
        first.extend(h.samples.iter().map(|(_, s)| Arc::clone(s)));
        first.extend(h.latest_other.iter().cloned());
        (first, shared.live.subscribe())
    };
    let history = stream::iter(first).map(Ok::<_, std::convert::Infallible>);
    let live_stream = stream::unfold(live, |mut rx| async move {
        match rx.recv().await {
            Ok(frame) => Some((Ok(frame), rx)),
            // Fallen behind: the stream ends, and the page reconnects for the history.
            Err(_) => None,
        }
    });
    let all =
        history.chain(live_stream).map(|f: std::result::Result<Arc<str>, _>| f.map(|t| Event::default().data(&*t)));
    Sse::new(boxed(all)).keep_alive(KeepAlive::new().interval(Duration::from_secs(5))).into_response()
}

fn boxed(
    s: impl Stream<Item = std::result::Result<Event, std::convert::Infallible>> + Send + 'static,
) -> std::pin::Pin<Box<dyn Stream<Item = std::result::Result<Event, std::convert::Infallible>> + Send>> {
    Box::pin(s)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Note {
    note: String,
}

async fn act(
    State(shared): State<Arc<Shared>>,
    axum::extract::Path(action): axum::extract::Path<String>,
    headers: HeaderMap,
    body: axum::body::Bytes,
) -> Response {
    if let Some(no) = refused(&shared, None, &headers) {
        return no;
    }
    let Some(controls) = shared.controls.clone() else {
        return (StatusCode::CONFLICT, Json(Reply::error("the session has ended: its view only"))).into_response();
    };
    let done = match action.as_str() {
        "marker" => match serde_json::from_slice::<Note>(&body) {
            Ok(n) if n.note.trim().is_empty() => Err("note: write something".to_string()),
            Ok(n) if n.note.chars().count() > MAX_NOTE => Err(format!("note: at most {MAX_NOTE} characters")),
            Ok(n) if n.note.chars().any(char::is_control) => Err("note: one line, no control characters".into()),
            Ok(n) => controls.mark(n.note.trim()),
            Err(e) => Err(format!("the body must be {{\"note\": \"...\"}}: {e}")),
        },
        "pause" => controls.pause(true),
        "resume" => controls.pause(false),
        "end" => {
            controls.end();
            Ok(())
        }
        other => {
            return (
                StatusCode::NOT_FOUND,
                Json(Reply::error(&format!("no action {other:?}: marker, pause, resume, end"))),
            )
                .into_response()
        }
    };
    match done {
        Ok(()) => Json(Reply { ok: true, error: None }).into_response(),
        Err(why) => (StatusCode::BAD_REQUEST, Json(Reply::error(&why))).into_response(),
    }
}

#[derive(serde::Serialize)]
struct Reply {
    ok: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
}

impl Reply {
    fn error(why: &str) -> Self {
        Self { ok: false, error: Some(why.to_string()) }
    }
}
