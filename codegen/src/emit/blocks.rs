//! Structurally constant matrices as matrices: at many modes the stiffness, the mass and the
//! parametric stiffness are dense r × r blocks (one per chain), and writing them out as one
//! scalar statement per entry made the r = 32 module 54 000 lines that took rustc a minute.
//!
//! A matrix's entries are split as `varying × constant` (the constant factors of a product
//! against the rest); entries with the same varying factor form a constant matrix times that
//! factor. Each connected, contiguous, dense piece of one at least [`MIN_BLOCK`] × [`MIN_BLOCK`]
//! becomes a [`Block`]: its constant entries are computed once, in `Model::new`, into an
//! `SMatrix`, and the varying code multiplies it with nalgebra (`gemv`, a scaled copy). Smaller
//! pieces stay scalar statements, so the models with few modes read as before.

use crate::sym::{Atom, Ctx, ExprId, Node};

use super::cse::Analysis;

/// The smallest block, in rows and in columns, emitted as a constant matrix. At 8 × 8 a block
/// is 64 multiply-adds, which nalgebra's fixed-size products vectorise at least as well as the
/// unrolled scalar code; below it the scalar statements are as fast, compile in well under a
/// second, and name the integrals of each entry, which a reader of a small model wants.
pub const MIN_BLOCK: usize = 8;

/// An entry of a matrix: row, column, expression.
type Cell = (usize, usize, ExprId);

/// A coordinate (order 0) or velocity (order 1) factor: `(order, index)`.
type StateFactor = (u32, u32);

/// A dense piece of a constant matrix: rows `row0..row0 + rows`, columns `col0..col0 + cols`.
#[derive(Clone, PartialEq, Eq)]
pub struct Block {
    pub row0: usize,
    pub col0: usize,
    pub rows: usize,
    pub cols: usize,
    /// The constant entries, row-major; `None` where the matrix has a structural zero.
    pub coef: Vec<Option<ExprId>>,
}

impl Block {
    /// Whether the block is square and equal to its transpose, entry by entry (so only its
    /// upper triangle needs computing).
    pub fn symmetric(&self) -> bool {
        self.rows == self.cols
            && (0..self.rows).all(|i| {
                (0..i).all(|j| self.coef[i * self.cols + j] == self.coef[j * self.cols + i])
            })
    }

    /// The same constants at any position: blocks that agree here share one matrix.
    pub fn same_values(&self, other: &Block) -> bool {
        self.rows == other.rows && self.cols == other.cols && self.coef == other.coef
    }
}

/// A matrix split into blocks (each with its varying factor, `1` for a constant matrix) and
/// the entries left as scalars.
pub struct Split {
    pub blocks: Vec<(ExprId, Block)>,
    pub rest: Vec<(usize, usize, ExprId)>,
}

/// `id` as `(constant, varying)` with `id = constant × varying`.
fn factor(ctx: &mut Ctx, an: &mut Analysis, id: ExprId) -> (ExprId, ExprId) {
    if an.deps(ctx, id).is_constant() {
        return (id, ctx.one());
    }
    let factors = match ctx.node(id) {
        Node::Mul(f) => f.clone(),
        _ => return (ctx.one(), id),
    };
    let (consts, rest): (Vec<ExprId>, Vec<ExprId>) = factors
        .iter()
        .partition(|&&f| an.deps(ctx, f).is_constant());
    if consts.is_empty() {
        return (ctx.one(), id);
    }
    (ctx.mul(consts), ctx.mul(rest))
}

/// Splits the non-zero `entries` `(row, column, expression)` of one matrix into blocks and
/// scalar rest. Every block's region holds no entry but its own group's, so a block can be
/// written over its region.
pub fn split(ctx: &mut Ctx, an: &mut Analysis, entries: &[(usize, usize, ExprId)]) -> Split {
    let mut groups: Vec<(ExprId, Vec<Cell>)> = Vec::new();
    for &(i, j, id) in entries {
        let (c, v) = factor(ctx, an, id);
        match groups.iter_mut().find(|g| g.0 == v) {
            Some(g) => g.1.push((i, j, c)),
            None => groups.push((v, vec![(i, j, c)])),
        }
    }
    let occupied: std::collections::HashMap<(usize, usize), ExprId> =
        entries.iter().map(|&(i, j, id)| ((i, j), id)).collect();
    let mut blocks = Vec::new();
    let mut taken: std::collections::HashSet<(usize, usize)> = Default::default();
    for (v, group) in &groups {
        for comp in components(group) {
            let rows = span(comp.iter().map(|e| e.0));
            let cols = span(comp.iter().map(|e| e.1));
            let (Some((r0, nr)), Some((c0, nc))) = (rows, cols) else {
                continue;
            };
            // Contiguous rows and columns (`span` checks each is used), big and dense enough.
            if nr < MIN_BLOCK || nc < MIN_BLOCK || 2 * comp.len() < nr * nc {
                continue;
            }
            let inside: usize = occupied
                .keys()
                .filter(|(i, j)| (r0..r0 + nr).contains(i) && (c0..c0 + nc).contains(j))
                .count();
            if inside != comp.len() {
                continue;
            }
            let mut coef = vec![None; nr * nc];
            for &(i, j, c) in &comp {
                coef[(i - r0) * nc + (j - c0)] = Some(c);
                taken.insert((i, j));
            }
            let block = Block {
                row0: r0,
                col0: c0,
                rows: nr,
                cols: nc,
                coef,
            };
            blocks.push((*v, block));
        }
    }
    let rest = entries
        .iter()
        .copied()
        .filter(|&(i, j, _)| !taken.contains(&(i, j)))
        .collect();
    Split { blocks, rest }
}

/// A quadratic form `factor · x[rows]ᵀ B y[cols]` of a sum, where `x`, `y` are `q` (order 0)
/// or `q̇` (order 1).
pub struct Form {
    pub factor: ExprId,
    pub x: u32,
    pub y: u32,
    pub block: Block,
}

/// The state factors of a product: `(order, index)` of each coordinate or velocity factor
/// (a square counts twice), or `None` when the state enters in any other way.
fn state_factors(
    ctx: &Ctx,
    an: &mut Analysis,
    factors: &[ExprId],
) -> Option<(Vec<StateFactor>, Vec<ExprId>)> {
    let mut state = Vec::new();
    let mut rest = Vec::new();
    for &f in factors {
        let coord = |id: ExprId| match ctx.node(id) {
            Node::Atom(Atom::Coord { index, order }) if *order <= 1 => {
                Some((u32::from(*order), *index))
            }
            _ => None,
        };
        if let Some(c) = coord(f) {
            state.push(c);
        } else if let Node::Pow(base, 2) = ctx.node(f)
            && let Some(c) = coord(*base)
        {
            state.extend([c, c]);
        } else {
            let d = an.deps(ctx, f);
            if d.q || d.qd || d.qdd {
                return None;
            }
            rest.push(f);
        }
    }
    Some((state, rest))
}

/// Splits the `terms` of a sum into quadratic forms with constant blocks (each block at
/// least [`MIN_BLOCK`] square, contiguous and dense) and the terms left to write out.
pub fn quadratic_split(
    ctx: &mut Ctx,
    an: &mut Analysis,
    terms: &[ExprId],
) -> (Vec<Form>, Vec<ExprId>) {
    // (factor, x order, y order) → entries (x index, y index, constant, term).
    type Key = (ExprId, u32, u32);
    // (x index, y index, constant, term).
    type Entry = (usize, usize, ExprId, ExprId);
    let mut groups: Vec<(Key, Vec<Entry>)> = Vec::new();
    let mut rest = Vec::new();
    for &t in terms {
        let factors = match ctx.node(t) {
            Node::Mul(f) => f.clone(),
            _ => vec![t],
        };
        let Some((mut state, others)) = state_factors(ctx, an, &factors) else {
            rest.push(t);
            continue;
        };
        if state.len() != 2 {
            rest.push(t);
            continue;
        }
        state.sort_unstable();
        let (consts, varying): (Vec<ExprId>, Vec<ExprId>) =
            others.iter().partition(|&&f| an.deps(ctx, f).is_constant());
        let (c, v) = (ctx.mul(consts), ctx.mul(varying));
        let key = (v, state[0].0, state[1].0);
        let entry = (state[0].1 as usize, state[1].1 as usize, c, t);
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(entry),
            None => groups.push((key, vec![entry])),
        }
    }
    let mut forms = Vec::new();
    for ((v, x, y), group) in groups {
        let pattern: Vec<(usize, usize, usize)> = group
            .iter()
            .enumerate()
            .map(|(k, e)| (e.0, e.1, k))
            .collect();
        for comp in components(&pattern) {
            let rows = span(comp.iter().map(|e| e.0));
            let cols = span(comp.iter().map(|e| e.1));
            // The distinct positions must fill at least half the block.
            let mut cells: Vec<(usize, usize)> = comp.iter().map(|e| (e.0, e.1)).collect();
            cells.sort_unstable();
            cells.dedup();
            let (rs, cs) = match (rows, cols) {
                (Some(rs), Some(cs))
                    if rs.1 >= MIN_BLOCK && cs.1 >= MIN_BLOCK && 2 * cells.len() >= rs.1 * cs.1 =>
                {
                    (rs, cs)
                }
                _ => {
                    rest.extend(comp.iter().map(|e| group[e.2].3));
                    continue;
                }
            };
            let mut sums: Vec<Vec<ExprId>> = vec![Vec::new(); rs.1 * cs.1];
            for &(i, j, k) in &comp {
                sums[(i - rs.0) * cs.1 + (j - cs.0)].push(group[k].2);
            }
            let coef = sums
                .into_iter()
                .map(|cs| (!cs.is_empty()).then(|| ctx.add(cs)))
                .collect();
            forms.push(Form {
                factor: v,
                x,
                y,
                block: Block {
                    row0: rs.0,
                    col0: cs.0,
                    rows: rs.1,
                    cols: cs.1,
                    coef,
                },
            });
        }
    }
    (forms, rest)
}

/// `(first, count)` of a set of indices when they are contiguous.
fn span(xs: impl Iterator<Item = usize>) -> Option<(usize, usize)> {
    let mut v: Vec<usize> = xs.collect();
    v.sort_unstable();
    v.dedup();
    let (&lo, &hi) = (v.first()?, v.last()?);
    (hi - lo + 1 == v.len()).then_some((lo, v.len()))
}

/// The connected components of a pattern (entries linked through shared rows or columns), in
/// order of their first entry.
fn components<T: Copy>(entries: &[(usize, usize, T)]) -> Vec<Vec<(usize, usize, T)>> {
    fn find(
        root: &mut std::collections::HashMap<(bool, usize), (bool, usize)>,
        x: (bool, usize),
    ) -> (bool, usize) {
        let mut x = x;
        loop {
            let r = *root.entry(x).or_insert(x);
            if r == x {
                return x;
            }
            let rr = *root.entry(r).or_insert(r);
            root.insert(x, rr);
            x = rr;
        }
    }
    let mut root = std::collections::HashMap::new();
    for &(i, j, _) in entries {
        let (a, b) = (find(&mut root, (false, i)), find(&mut root, (true, j)));
        if a != b {
            root.insert(a.max(b), a.min(b));
        }
    }
    type Component<T> = ((bool, usize), Vec<(usize, usize, T)>);
    let mut out: Vec<Component<T>> = Vec::new();
    for &e in entries {
        let r = find(&mut root, (false, e.0));
        match out.iter_mut().find(|c| c.0 == r) {
            Some(c) => c.1.push(e),
            None => out.push((r, vec![e])),
        }
    }
    out.into_iter().map(|c| c.1).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 3-RPR model at `r` modes, derived.
    fn rpr(r: i64) -> crate::classify::Derived {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/compliant_3rpr.lag");
        let text = std::fs::read_to_string(path).expect("the 3-RPR model is shipped");
        let opts = crate::GenerateOptions::default().with_const("modes", r);
        crate::derive(path, &text, &opts).unwrap_or_else(|f| panic!("{f}"))
    }

    /// Splitting `K(t)` and `K0` loses and invents nothing: every entry is a block's constant
    /// times its factor (the same expression, by hash-consing) or is left as it was; and the
    /// blocks are the three r × r chain blocks from r = 8 on, none below.
    #[test]
    fn matrix_split_rebuilds_every_entry() {
        for r in [3, 8, 9] {
            let d = rpr(r);
            let mut ctx = d.ctx.clone();
            let mut an = Analysis::new();
            for pick in [
                |e: &crate::classify::Equation| e.kt.clone(),
                |e: &crate::classify::Equation| e.k0.clone(),
            ] {
                let mut entries = Vec::new();
                for (i, e) in d.equations.iter().enumerate() {
                    for (j, id) in pick(e).into_iter().enumerate() {
                        if !ctx.is_zero(id) {
                            entries.push((i, j, id));
                        }
                    }
                }
                let split = split(&mut ctx, &mut an, &entries);
                let expected = if r >= MIN_BLOCK as i64 { 3 } else { 0 };
                assert_eq!(split.blocks.len(), expected, "r = {r}");
                let mut seen = std::collections::HashMap::new();
                for (v, b) in &split.blocks {
                    assert_eq!((b.rows, b.cols), (r as usize, r as usize));
                    for i in 0..b.rows {
                        for j in 0..b.cols {
                            if let Some(c) = b.coef[i * b.cols + j] {
                                let rebuilt = ctx.mul(vec![c, *v]);
                                assert!(seen.insert((b.row0 + i, b.col0 + j), rebuilt).is_none());
                            }
                        }
                    }
                }
                for &(i, j, id) in &split.rest {
                    assert!(seen.insert((i, j), id).is_none(), "({i}, {j}) twice");
                }
                assert_eq!(seen.len(), entries.len(), "r = {r}");
                for (i, j, id) in entries {
                    assert_eq!(seen[&(i, j)], id, "entry ({i}, {j}) at r = {r}");
                }
            }
        }
    }

    /// The quadratic forms of the energy and the terms left add back to the energy.
    #[test]
    fn quadratic_split_adds_back_to_the_energy() {
        for r in [3, 8] {
            let d = rpr(r);
            let mut ctx = d.ctx.clone();
            let mut an = Analysis::new();
            for energy in [d.kinetic, d.potential] {
                let terms = ctx.terms(energy);
                let (forms, rest) = quadratic_split(&mut ctx, &mut an, &terms);
                if r < MIN_BLOCK as i64 {
                    assert!(forms.is_empty());
                }
                let mut sum = rest;
                for f in &forms {
                    for i in 0..f.block.rows {
                        for j in 0..f.block.cols {
                            let Some(c) = f.block.coef[i * f.block.cols + j] else {
                                continue;
                            };
                            let x = ctx.atom(Atom::Coord {
                                index: (f.block.row0 + i) as _,
                                order: f.x as _,
                            });
                            let y = ctx.atom(Atom::Coord {
                                index: (f.block.col0 + j) as _,
                                order: f.y as _,
                            });
                            sum.push(ctx.mul(vec![f.factor, c, x, y]));
                        }
                    }
                }
                let rebuilt = ctx.add(sum);
                let diff = ctx.sub(rebuilt, energy);
                let diff = ctx.expand(diff).expect("the difference expands");
                assert!(ctx.is_zero(diff), "r = {r}: {}", ctx.text(diff));
            }
            if r >= MIN_BLOCK as i64 {
                let (_, forms) = {
                    let terms = ctx.terms(d.potential);
                    let (f, rest) = quadratic_split(&mut ctx, &mut an, &terms);
                    (rest, f)
                };
                assert_eq!(forms.len(), 3, "one stiffness form per chain");
            }
        }
    }
}
