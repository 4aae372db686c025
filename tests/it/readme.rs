//! Integration tests: the README and the guides in `docs/` stay true. Every `$ ` line in
//! their code blocks is run and must print the lines that follow it; every `wavegate`
//! command line they show must name a real subcommand and real flags.

use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The README and every guide in `docs/`.
fn documents() -> Vec<PathBuf> {
    let mut docs: Vec<PathBuf> = std::fs::read_dir(repo().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    assert!(docs.len() >= 6, "docs/ holds the guides: {docs:?}");
    docs.insert(0, repo().join("README.md"));
    docs
}

/// The lines inside the documents' fenced code blocks, each block apart.
fn code_blocks() -> Vec<Vec<String>> {
    documents().iter().flat_map(|p| blocks_of(p)).collect()
}

/// The lines inside one document's fenced code blocks, each block apart.
fn blocks_of(path: &std::path::Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut blocks = Vec::new();
    let mut current: Option<Vec<String>> = None;
    for line in text.lines() {
        if line.starts_with("```") {
            match current.take() {
                Some(b) => blocks.push(b),
                None => current = Some(Vec::new()),
            }
        } else if let Some(b) = current.as_mut() {
            b.push(line.to_string());
        }
    }
    blocks
}

/// Shell words of a simple command line: spaces separate, double or single quotes group.
fn words(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut word = String::new();
    let mut quote = None;
    let mut any = false;
    for c in line.chars() {
        match (quote, c) {
            (None, '"' | '\'') => (quote, any) = (Some(c), true),
            (Some(q), c) if c == q => quote = None,
            (None, ' ') => {
                if any {
                    out.push(std::mem::take(&mut word));
                }
                any = false;
            }
            _ => (word.push(c), any = true).0,
        }
    }
    if any {
        out.push(word);
    }
    out
}

/// One `$ ` command of a transcript and the output the README shows for it.
struct Transcript {
    command: String,
    expected: Vec<String>,
}

fn transcripts() -> Vec<Transcript> {
    let mut out: Vec<Transcript> = Vec::new();
    for block in code_blocks() {
        let mut open = false;
        for line in block {
            if let Some(cmd) = line.strip_prefix("$ ") {
                out.push(Transcript {
                    command: cmd.to_string(),
                    expected: Vec::new(),
                });
                open = true;
            } else if open {
                out.last_mut().unwrap().expected.push(line);
            }
        }
    }
    out
}

/// A scratch copy of what the README's commands touch: the demo gallery is copied (a
/// decision appends to its audit log), `tests` is linked.
fn scratch() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("gallery");
    crate::cli_output::copy_dir(&repo().join("gallery"), &g);
    std::os::unix::fs::symlink(repo().join("tests"), dir.path().join("tests")).unwrap();
    dir
}

#[test]
fn readme_transcripts_print_what_they_show() {
    let all = transcripts();
    assert!(
        all.len() >= 3,
        "the README shows the checkpoint's transcripts"
    );
    let dir = scratch();
    for t in &all {
        let mut w = words(&t.command).into_iter().peekable();
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_wavegate"));
        cmd.current_dir(dir.path())
            .env_remove("WAVEGATE_KEY")
            .env("WAVEGATE_STATE", dir.path().join("state.json"));
        while let Some((k, v)) = w.peek().and_then(|s| s.split_once('=')) {
            cmd.env(k, v);
            w.next();
        }
        assert_eq!(w.next().as_deref(), Some("wavegate"), "{}", t.command);
        let o = cmd.args(w).output().unwrap();
        let got = String::from_utf8_lossy(&o.stdout);
        let got: Vec<&str> = got.lines().collect();
        assert_eq!(
            got,
            t.expected,
            "README transcript `{}` (exit {:?}, stderr {})",
            t.command,
            o.status.code(),
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

/// `wavegate <words> --help`, if it succeeds.
fn help(path: &[&str]) -> Option<String> {
    let o = Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .args(path)
        .arg("--help")
        .output()
        .unwrap();
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).into_owned())
}

#[test]
fn readme_commands_name_real_subcommands_and_flags() {
    let mut checked = 0;
    for line in code_blocks().into_iter().flatten() {
        let line = line.strip_prefix("$ ").unwrap_or(&line);
        let Some(at) = line.find("wavegate ").filter(|&i| {
            i == 0 || line[..i].ends_with("| ") || line[..i].trim_end().ends_with("--")
        }) else {
            continue;
        };
        let rest: Vec<String> = words(&line[at + "wavegate ".len()..]);
        let Some(first) = rest.first() else { continue };
        let top = help(&[first])
            .unwrap_or_else(|| panic!("README or docs: no subcommand `{first}`: {line}"));
        let (text, path) = match rest.get(1) {
            Some(sub) if top.contains("Commands:") => (
                help(&[first, sub])
                    .unwrap_or_else(|| panic!("README or docs: no `{first} {sub}`: {line}")),
                format!("{first} {sub}"),
            ),
            _ => (top, first.clone()),
        };
        for w in &rest {
            let w = w.trim_start_matches(['[', '(']);
            let Some(flag) = w.strip_prefix("--") else {
                continue;
            };
            let name: String = flag
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect();
            if name.is_empty() || name == "help" {
                continue;
            }
            assert!(
                text.contains(&format!("--{name}")),
                "README or docs: `wavegate {path}` has no --{name}: {line}"
            );
        }
        checked += 1;
    }
    assert!(
        checked >= 20,
        "only {checked} command lines found in the README and docs"
    );
}
