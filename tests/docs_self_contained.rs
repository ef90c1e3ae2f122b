//! The repository stands alone: no file refers to a document that is not in it (the notes the
//! project was started from live outside the repository), and every reference to a section
//! of `docs/errata.md` names a section that exists.

use std::path::{Path, PathBuf};

/// Every text file of the repository, outside build output and version control.
fn text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        let name = path.file_name().unwrap().to_string_lossy();
        if path.is_dir() {
            if !matches!(name.as_ref(), ".git" | "target" | "out") {
                text_files(&path, out);
            }
        } else if std::fs::read_to_string(&path).is_ok() {
            out.push(path);
        }
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn no_file_refers_to_a_document_outside_the_repository() {
    // Spelled in pieces so that this file does not match itself.
    let outside = [
        ["DESIGN", ".md"].concat(),
        ["ERRATA", ".md"].concat(),
        ["ERR", "ATA "].concat(),
        ["../", "shared"].concat(),
        ["/work/", "shared"].concat(),
    ];
    let mut files = Vec::new();
    text_files(&root(), &mut files);
    assert!(files.len() > 100, "only {} files found", files.len());
    let mut found = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            if let Some(p) = outside.iter().find(|p| line.contains(p.as_str())) {
                let rel = f.strip_prefix(root()).unwrap().display();
                found.push(format!("{rel}:{}: `{p}` in: {}", n + 1, line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "references to documents outside the repository (point them at docs/errata.md):\n{}",
        found.join("\n")
    );
}

/// The section a reference to the errata page names (the `§` and what follows the file name):
/// `3.15`, `A.2`, `Table 1`, or a quoted title.
fn section_id(after: &str) -> Option<String> {
    let rest = after.trim_start_matches('`').trim_start();
    let rest = rest.strip_prefix('§')?;
    if let Some(q) = rest.strip_prefix('"') {
        return q.split('"').next().map(str::to_string);
    }
    if let Some(t) = rest.strip_prefix("Table ") {
        let n: String = t.chars().take_while(char::is_ascii_digit).collect();
        return Some(format!("Table {n}"));
    }
    let id: String = rest
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '.')
        .collect();
    Some(id.trim_end_matches('.').to_string())
}

#[test]
fn every_errata_reference_names_an_existing_section() {
    let errata = std::fs::read_to_string(root().join("docs/errata.md")).unwrap();
    let headings: Vec<&str> = errata
        .lines()
        .filter_map(|l| l.strip_prefix("## "))
        .collect();
    assert!(headings.len() >= 10, "{headings:?}");
    let mut files = Vec::new();
    text_files(&root(), &mut files);
    let mut refs = 0;
    let mut bad = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            for (at, _) in line.match_indices("docs/errata.md") {
                let Some(id) = section_id(&line[at + "docs/errata.md".len()..]) else {
                    continue;
                };
                refs += 1;
                // A heading is `ID title` (`3.15 Frequency equation`, `Table 1: the shear
                // modulus`) or the title itself.
                let ok = !id.is_empty()
                    && headings.iter().any(|h| {
                        h.strip_prefix(id.as_str())
                            .is_some_and(|rest| rest.is_empty() || rest.starts_with([' ', ':']))
                    });
                if !ok {
                    let rel = f.strip_prefix(root()).unwrap().display();
                    bad.push(format!("{rel}:{}: §{id}", n + 1));
                }
            }
        }
    }
    assert!(refs >= 20, "only {refs} section references found");
    assert!(
        bad.is_empty(),
        "references to sections docs/errata.md does not have:\n{}",
        bad.join("\n")
    );
}
