//! Text mutations for the robustness property tests (`parse_fuzz.rs`, `parse_derive_fuzz.rs`):
//! deletions, fragment insertions and duplications, always at char boundaries.

use proptest::prelude::*;

/// One edit at a char boundary: delete a range, insert a fragment, or duplicate a range.
#[derive(Clone, Debug)]
pub enum Edit {
    /// Delete up to 40 bytes at a position.
    Delete(usize, usize),
    /// Insert fragment `k` (modulo the fragment count) at a position.
    Insert(usize, usize),
    /// Duplicate up to 60 bytes at a position.
    Duplicate(usize, usize),
}

fn floor(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Applies `edits` to `text`, inserting from `fragments`.
pub fn apply(text: &str, edits: &[Edit], fragments: &[&str]) -> String {
    let mut s = text.to_string();
    for e in edits {
        let n = s.len().max(1);
        match *e {
            Edit::Delete(a, len) => {
                let a = floor(&s, a % n);
                let b = floor(&s, a + len % 40);
                s.replace_range(a..b, "");
            }
            Edit::Insert(a, k) => {
                let a = floor(&s, a % n);
                s.insert_str(a, fragments[k % fragments.len()]);
            }
            Edit::Duplicate(a, len) => {
                let a = floor(&s, a % n);
                let b = floor(&s, a + len % 60);
                let piece = s[a..b].to_string();
                s.insert_str(b, &piece);
            }
        }
    }
    s
}

/// A random edit.
pub fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::Delete(a, b)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::Insert(a, b)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::Duplicate(a, b)),
    ]
}
