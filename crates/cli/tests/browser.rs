//! The HTML report as a person meets it: rendered in headless Chromium (Debian's `chromium`,
//! which `.ci/run` installs), screenshot taken; fails on script errors, missing figures or a
//! blank page. Set UEE_SKIP_BROWSER=1 to skip on a machine without Chromium.

use std::path::{Path, PathBuf};
use std::process::Command;

fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser", "google-chrome"].iter().find_map(|name| {
        std::env::var_os("PATH")?.to_str()?.split(':').map(|d| Path::new(d).join(name)).find(|p| p.is_file())
    })
}

fn browser(bin: &Path, profile: &Path, args: &[&str], page: &Path) -> (String, String) {
    let out = Command::new(bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn attribute(body: &str, name: &str) -> Option<String> {
    let at = body.find(&format!("{name}=\""))? + name.len() + 2;
    Some(body[at..at + body[at..].find('"')?].to_string())
}

#[test]
fn the_report_renders_in_a_real_browser() {
    let Some(bin) = chromium() else {
        if std::env::var_os("UEE_SKIP_BROWSER").is_some() {
            eprintln!("skipped: no chromium and UEE_SKIP_BROWSER is set");
            return;
        }
        panic!("no chromium on PATH: install Debian's chromium (as .ci/run does) or set UEE_SKIP_BROWSER=1");
    };
    let dir = std::env::temp_dir().join(format!("uee-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run =
        Command::new(env!("CARGO_BIN_EXE_uee")).args(["reproduce", "--out", dir.to_str().unwrap()]).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    // Self-contained: nothing is fetched (the SVG namespace is a name, not a request).
    for needle in ["src=\"http", "href=\"http", "url(http", "@import"] {
        assert!(!html.contains(needle), "the report loads something: {needle}");
    }

    let (dom, log) = browser(&bin, &dir.join("profile-dom"), &["--dump-dom"], &page);
    let body = &dom[dom.find("<body").expect("a body")..];
    let body = &body[..body.find('>').unwrap()];
    let expected: usize = attribute(body, "data-expected-figures").unwrap().parse().unwrap();
    assert_eq!(expected, 10, "every figure of the paper is in the report");
    assert_eq!(attribute(body, "data-figures").as_deref(), Some("10"), "figures drawn in the browser: {body}");
    assert_eq!(attribute(body, "data-errors").as_deref(), Some("0"), "script errors: {body}");
    assert!(attribute(body, "data-tables").unwrap().parse::<usize>().unwrap() >= 7);
    for bad in ["Uncaught", "Refused to", "ERR_FILE_NOT_FOUND"] {
        assert!(!log.contains(bad), "console: {bad}\n{log}");
    }

    let shot = dir.join("screenshot.png");
    let (_, log) = browser(
        &bin,
        &dir.join("profile-shot"),
        &["--window-size=1200,3000", &format!("--screenshot={}", shot.display())],
        &page,
    );
    let file = std::fs::File::open(&shot).unwrap_or_else(|e| panic!("no screenshot ({e}):\n{log}"));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let pixels = &buf[..info.buffer_size()];
    let non_white = pixels.chunks(px).filter(|p| p.iter().take(3).any(|&c| c < 200)).count();
    let share = non_white as f64 / (pixels.len() / px) as f64;
    assert!(share > 0.02, "the page looks blank ({:.1}% ink)", 100.0 * share);
    let _ = std::fs::remove_dir_all(&dir);
}
