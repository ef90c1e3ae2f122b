//! The command-line docs match the binary: every `$ flexdyn …` example in `docs/cli.md` and
//! `docs/cli/*.md` is run and its output compared with the one printed in the docs, and
//! `docs/cli.md` holds every subcommand's `--help` verbatim.
//!
//! An example block is a fenced block whose lines start with `$ flexdyn ARGS` (a trailing `\`
//! continues the command); the lines after it, up to the next `$` line or the end of the
//! block, are its output. A command that succeeds must print exactly that on standard output,
//! unless its line ends with `# excerpt`: then each shown line (`...` skips) must appear, in
//! order, among the output's lines. A command that fails must print the shown text on standard
//! error (compared with miette's line wrapping undone; `…` elides part of a message).
//!
//! `FLEXDYN_UPDATE_DOCS=1 cargo test --test docs_cli` rewrites the output of every exact
//! example that succeeds, and adds a `--help` block for every subcommand that has none.

mod support;

use std::path::{Path, PathBuf};

use support::flexdyn;

/// One `$ flexdyn …` example.
struct Example {
    /// The arguments after `flexdyn`.
    args: Vec<String>,
    /// Whether the shown output is an excerpt.
    excerpt: bool,
    /// Line range of the shown output in the file (start inclusive, end exclusive).
    output: std::ops::Range<usize>,
}

fn examples(lines: &[String]) -> Vec<Example> {
    let mut out = Vec::new();
    let mut in_fence = false;
    let mut i = 0;
    while i < lines.len() {
        let line = &lines[i];
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
            i += 1;
            continue;
        }
        if !(in_fence && line.starts_with("$ flexdyn")) {
            i += 1;
            continue;
        }
        let mut command = String::new();
        loop {
            let l = lines[i].trim_end();
            match l.strip_suffix('\\') {
                Some(head) => {
                    command.push_str(head);
                    command.push(' ');
                    i += 1;
                }
                None => {
                    command.push_str(l);
                    i += 1;
                    break;
                }
            }
        }
        let (command, excerpt) = match command.split_once('#') {
            Some((c, note)) => (c.to_string(), note.trim() == "excerpt"),
            None => (command, false),
        };
        let start = i;
        while i < lines.len()
            && !lines[i].starts_with("$ ")
            && !lines[i].trim_start().starts_with("```")
        {
            i += 1;
        }
        // Blank lines after the output separate it from what follows.
        let mut end = i;
        while end > start && lines[end - 1].trim().is_empty() {
            end -= 1;
        }
        let args = command
            .trim_start_matches("$ flexdyn")
            .split_whitespace()
            .map(str::to_string)
            .collect();
        out.push(Example {
            args,
            excerpt,
            output: start..end,
        });
    }
    out
}

/// A report with miette's wrapping undone, whitespace collapsed.
fn unwrapped(text: &str) -> String {
    text.lines()
        .map(|l| l.trim_start().trim_start_matches(['│', '×']).trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

fn doc_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = vec![root.join("docs/cli.md")];
    let mut pages: Vec<PathBuf> = std::fs::read_dir(root.join("docs/cli"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    pages.sort();
    files.extend(pages);
    files
}

fn updating() -> bool {
    std::env::var_os("FLEXDYN_UPDATE_DOCS").is_some_and(|v| v == "1")
}

/// Checks (or, when updating, rewrites) the examples of one file; returns the problems.
fn check_file(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut problems = Vec::new();
    let shown = path
        .strip_prefix(env!("CARGO_MANIFEST_DIR"))
        .unwrap_or(path);
    // Later examples first, so that rewriting one keeps the line numbers of the earlier ones.
    for ex in examples(&lines).into_iter().rev() {
        let line = ex.output.start;
        let help = ex.args.iter().any(|a| a == "--help");
        assert!(
            help || !ex
                .args
                .iter()
                .any(|a| a == "--out" || a == "-o" || a == "reproduce"),
            "{}:{line}: examples that write files are not run: {:?}",
            shown.display(),
            ex.args
        );
        let (ok, stdout, stderr) = flexdyn(&ex.args);
        let doc: Vec<&str> = lines[ex.output.clone()]
            .iter()
            .map(String::as_str)
            .collect();
        let place = format!(
            "{}:{line}: `flexdyn {}`",
            shown.display(),
            ex.args.join(" ")
        );
        if !ok {
            // `…` elides part of a long message: the pieces around it must appear in order.
            let got = unwrapped(&stderr);
            let want = unwrapped(&doc.join("\n"));
            let mut from = 0;
            let found = want
                .split('…')
                .map(str::trim)
                .all(|piece| match got[from..].find(piece) {
                    Some(at) => {
                        from += at + piece.len();
                        true
                    }
                    None => false,
                });
            if !found {
                problems.push(format!(
                    "{place} fails with\n{stderr}\nbut the docs show\n{}",
                    doc.join("\n")
                ));
            }
            continue;
        }
        let actual: Vec<&str> = stdout.lines().map(str::trim_end).collect();
        if ex.excerpt {
            let mut rest = actual.iter();
            for want in doc.iter().map(|l| l.trim()).filter(|l| *l != "...") {
                if !rest.any(|a| a.trim() == want) {
                    problems.push(format!(
                        "{place}: the excerpt line `{want}` is not in the output (in order):\n{stdout}"
                    ));
                    break;
                }
            }
            continue;
        }
        let doc_trimmed: Vec<&str> = doc.iter().map(|l| l.trim_end()).collect();
        if doc_trimmed != actual {
            if updating() {
                lines.splice(ex.output.clone(), actual.iter().map(|l| l.to_string()));
            } else {
                problems.push(format!(
                    "{place}: the output differs from the docs. It is now:\n{stdout}"
                ));
            }
        }
    }
    if updating() {
        std::fs::write(path, lines.join("\n") + "\n").unwrap();
    }
    problems
}

/// The subcommands `flexdyn --help` lists (without `help`).
fn subcommands() -> Vec<String> {
    let (ok, help, err) = flexdyn(&["--help".to_string()]);
    assert!(ok, "{err}");
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

/// docs/cli.md holds `flexdyn --help` and every subcommand's `--help` (when updating, adds the
/// missing ones as empty examples for the example check to fill in).
fn missing_help_blocks() -> Vec<String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/cli.md");
    let mut text = std::fs::read_to_string(&path).unwrap();
    let mut wanted = vec!["$ flexdyn --help".to_string()];
    wanted.extend(
        subcommands()
            .iter()
            .map(|c| format!("$ flexdyn {c} --help")),
    );
    let missing: Vec<String> = wanted
        .into_iter()
        .filter(|w| !text.lines().any(|l| l.trim_end() == w.as_str()))
        .collect();
    if missing.is_empty() || !updating() {
        return missing;
    }
    if !text.contains("\n## Every option\n") {
        text.push_str(
            "\n## Every option\n\nWhat `--help` prints, for the program and each command \
             (checked against the binary by `tests/docs_cli.rs`).\n",
        );
    }
    for m in &missing {
        text.push_str(&format!("\n```text\n{m}\n```\n"));
    }
    std::fs::write(&path, text).unwrap();
    Vec::new()
}

/// Every page of the command-line docs prints what the binary prints, and docs/cli.md holds
/// every `--help`.
#[test]
fn the_docs_match_the_binary() {
    let missing = missing_help_blocks();
    let mut problems: Vec<String> = doc_files().iter().flat_map(|f| check_file(f)).collect();
    if !missing.is_empty() {
        problems.push(format!("docs/cli.md lacks the blocks {missing:?}"));
    }
    assert!(
        problems.is_empty(),
        "{}\n\n(add missing --help blocks and rewrite exact examples with \
         FLEXDYN_UPDATE_DOCS=1 cargo test --test docs_cli)",
        problems.join("\n\n")
    );
}
