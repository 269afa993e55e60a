//! Renaming every scenario label in `experiments/*.toml` changes the labels in the outputs and
//! nothing else: code, merges and the labelled streams refer to scenarios by their `id`.
//!
//! Each shipped experiment runs twice at 8 operators (pilots too), as shipped and with a mark put
//! in front of every label; every results file (JSON, Markdown, CSV, TOML) and the printed tables
//! of the renamed run, the mark taken out, must equal the shipped run's (tables compared with runs
//! of spaces collapsed, as their columns widen with the labels). Figures and report.html draw the
//! labels and are only checked to exist in both.

use std::path::{Path, PathBuf};
use std::process::Command;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("uee-rename-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// What renaming puts in front of every label: the outputs of the renamed run, with it taken
/// out, must be those of the shipped run.
const MARK: &str = "~renamed~ ";

/// The file's text with every `operators = N` set to 8, and (with `rename`) each scenario's
/// `label = "X"` made `label = "~renamed~ X"`.
fn prepare(text: &str, rename: bool) -> String {
    let mut out = Vec::new();
    for line in text.lines() {
        let mut line = small(line);
        if let Some(rest) = line.strip_prefix("label = \"") {
            if rename {
                line = format!("label = \"{MARK}{rest}");
            }
        }
        out.push(line);
    }
    out.join("\n") + "\n"
}

fn small(line: &str) -> String {
    let mut s = line.to_string();
    let mut from = 0;
    while let Some(at) = s[from..].find("operators = ").map(|i| from + i + "operators = ".len()) {
        let digits = s[at..].chars().take_while(char::is_ascii_digit).count();
        if digits > 0 {
            s.replace_range(at..at + digits, "8");
        }
        from = at;
    }
    s
}

/// The text with runs of spaces made one, the tables' rules (`====`, `----`) of any width one
/// word and the run times (`in 0.12 s`) masked.
fn collapse(t: &str) -> String {
    let rule = |w: &str| w.len() >= 3 && (w.chars().all(|c| c == '=') || w.chars().all(|c| c == '-'));
    let words: Vec<&str> = t.split_whitespace().collect();
    let time = |i: usize| {
        i > 0
            && words[i - 1] == "in"
            && words.get(i + 1).is_some_and(|n| n.starts_with('s'))
            && words[i].parse::<f64>().is_ok()
    };
    let masked = (0..words.len()).map(|i| {
        if rule(words[i]) {
            "RULE"
        } else if time(i) {
            "TIME"
        } else {
            words[i]
        }
    });
    masked.collect::<Vec<_>>().join(" ")
}

/// Runs both files at once, one thread each: their printed output, the output folder as `OUT`.
fn run_both(files: [&Path; 2], outs: [&Path; 2]) -> [String; 2] {
    let start = |i: usize| {
        Command::new(env!("CARGO_BIN_EXE_uee"))
            .arg("run")
            .arg(files[i])
            .args(["--threads", "1", "--out"])
            .arg(outs[i])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let children = [start(0), start(1)];
    let mut printed = [String::new(), String::new()];
    for (i, child) in children.into_iter().enumerate() {
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{}: {}", files[i].display(), String::from_utf8_lossy(&o.stderr));
        printed[i] = String::from_utf8_lossy(&o.stdout).replace(outs[i].to_str().unwrap(), "OUT");
    }
    printed
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut all = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            all.extend(files(&p));
        } else {
            all.push(p);
        }
    }
    all.sort();
    all
}

/// Fails with the first place where the texts differ.
fn same(a: &str, b: &str, what: &str) {
    if a != b {
        let at = a.chars().zip(b.chars()).take_while(|(x, y)| x == y).count();
        let around = |t: &str| t.chars().skip(at.saturating_sub(80)).take(200).collect::<String>();
        panic!("{what} differs beyond its labels at character {at}:\n{}\n---\n{}", around(a), around(b));
    }
}

#[test]
fn renaming_every_label_changes_the_labels_and_nothing_else() {
    let experiments = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&experiments).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    let root = temp("all");
    let (mut compared, mut renamed_seen) = (0, false);
    for path in names.iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
        let name = path.file_stem().unwrap().to_str().unwrap();
        let text = std::fs::read_to_string(path).unwrap();
        let (original, changed) = (prepare(&text, false), prepare(&text, true));
        assert!(changed.contains(MARK), "{name}: no labels");
        let (a, b) = (root.join(format!("{name}-a")), root.join(format!("{name}-b")));
        let (fa, fb) = (root.join(format!("{name}-a.toml")), root.join(format!("{name}-b.toml")));
        std::fs::write(&fa, original).unwrap();
        std::fs::write(&fb, changed).unwrap();
        let [out_a, out_b] = run_both([&fa, &fb], [&a, &b]);
        renamed_seen |= out_b.contains(MARK);
        same(&collapse(&out_a), &collapse(&out_b.replace(MARK, "")), &format!("{name}: the printed tables"));
        let (list_a, list_b) = (files(&a), files(&b));
        let rel =
            |l: &[PathBuf], d: &Path| l.iter().map(|p| p.strip_prefix(d).unwrap().to_path_buf()).collect::<Vec<_>>();
        assert_eq!(rel(&list_a, &a), rel(&list_b, &b), "{name}: the files written");
        for (x, y) in list_a.iter().zip(&list_b) {
            if x.extension().is_some_and(|e| ["json", "md", "csv", "toml"].contains(&e.to_str().unwrap())) {
                let (tx, ty) = (std::fs::read_to_string(x).unwrap(), std::fs::read_to_string(y).unwrap());
                same(&tx, &ty.replace(MARK, ""), &format!("{name}: {}", y.display()));
                compared += 1;
                renamed_seen |= ty.contains(MARK);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(compared >= 11 && renamed_seen, "{compared} files compared");
}
