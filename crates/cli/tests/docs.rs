//! The README's command table says what `uee --help` says: every command once, and every option
//! the table shows is one that command takes (`uee COMMAND --help`).

use std::collections::BTreeSet;
use std::path::Path;

mod common;
use common::uee;

/// Each row of the README's command table: the command and the options its cell names.
fn readme_rows() -> Vec<(String, BTreeSet<String>)> {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md")).unwrap();
    let table = readme.split("| command | what it does |").nth(1).expect("the README has a command table");
    table
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|row| {
            let cell = row.split('|').nth(1).unwrap().trim().trim_matches('`');
            let mut words = cell.split_whitespace();
            assert_eq!(words.next(), Some("uee"), "{row}");
            let command = words.next().unwrap().to_string();
            let options = cell
                .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
                .filter(|w| w.starts_with("--") && w.len() > 2)
                .map(str::to_string)
                .collect();
            (command, options)
        })
        .collect()
}

/// The commands `uee --help` lists (help aside).
fn help_commands() -> BTreeSet<String> {
    let help = String::from_utf8(uee(&["--help"]).stdout).unwrap();
    let commands = help.split("Commands:").nth(1).unwrap().split("Options:").next().unwrap();
    commands.lines().filter_map(|l| l.split_whitespace().next()).filter(|c| *c != "help").map(str::to_string).collect()
}

#[test]
fn the_readme_command_table_is_uee_help() {
    let rows = readme_rows();
    let documented: BTreeSet<String> = rows.iter().map(|(c, _)| c.clone()).collect();
    assert_eq!(documented.len(), rows.len(), "a command has two rows in the README's table");
    assert_eq!(documented, help_commands(), "the README's command table and `uee --help` list different commands");
    for (command, options) in rows {
        let help = String::from_utf8(uee(&[&command, "--help"]).stdout).unwrap();
        for option in options {
            assert!(
                help.split_whitespace()
                    .any(|w| w.trim_end_matches(',') == option || w.starts_with(&format!("{option}="))),
                "the README shows `uee {command} {option}`, which `uee {command} --help` does not list"
            );
        }
    }
}
