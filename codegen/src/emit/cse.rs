//! Dependency analysis and common-subexpression elimination for emission.
//!
//! Every node of a derived model falls in one of three classes: *constant* (numbers,
//! parameters and modal integrals only — computed once per parameter set, in `Model::new`),
//! *time-varying* (also prescribed values or `t`) and *state-varying* (also `q` or `q̇`). A
//! function body is planned over a set of roots: constant subexpressions of varying roots are
//! hoisted into the model's constant pool, and every other interior node used more than once
//! becomes a `let` temporary, emitted in dependency order.

// Keyed by expression ids: the fast non-cryptographic hasher of the symbolic engine.
use crate::sym::FxMap as HashMap;

use crate::sym::{Atom, Ctx, ExprId, Node};

/// What an expression depends on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Deps {
    /// Depends on a generalized coordinate.
    pub q: bool,
    /// Depends on a generalized velocity.
    pub qd: bool,
    /// Depends on a generalized acceleration.
    pub qdd: bool,
    /// Depends on a prescribed coordinate or one of its derivatives.
    pub prescribed: bool,
    /// Depends on the time explicitly.
    pub time: bool,
    /// Depends on a run-time input.
    pub input: bool,
    /// Contains something that cannot be emitted (a basis, an integral, a variable).
    pub symbolic: bool,
}

impl Deps {
    fn union(self, o: Deps) -> Deps {
        Deps {
            q: self.q || o.q,
            qd: self.qd || o.qd,
            qdd: self.qdd || o.qdd,
            prescribed: self.prescribed || o.prescribed,
            time: self.time || o.time,
            input: self.input || o.input,
            symbolic: self.symbolic || o.symbolic,
        }
    }

    /// Free of state, time and prescribed motion: a per-parameter-set constant.
    pub fn is_constant(self) -> bool {
        !(self.q
            || self.qd
            || self.qdd
            || self.prescribed
            || self.time
            || self.input
            || self.symbolic)
    }

    /// Free of `q`, `q̇` and `q̈`.
    pub fn is_state_free(self) -> bool {
        !(self.q || self.qd || self.qdd)
    }
}

/// Memoised dependency analysis over one context.
#[derive(Default)]
pub struct Analysis {
    memo: HashMap<ExprId, Deps>,
}

impl Analysis {
    /// An empty analysis (the context is passed to each query: emission grows it).
    pub fn new() -> Self {
        Self::default()
    }

    /// What `id` depends on.
    pub fn deps(&mut self, ctx: &Ctx, id: ExprId) -> Deps {
        if let Some(d) = self.memo.get(&id) {
            return *d;
        }
        let d = match ctx.node(id) {
            Node::Num(_) => Deps::default(),
            Node::Atom(a) => match a {
                Atom::Param(_) | Atom::ModalIntegral(_) => Deps::default(),
                Atom::Coord { order, .. } => Deps {
                    q: *order == 0,
                    qd: *order == 1,
                    qdd: *order >= 2,
                    ..Deps::default()
                },
                Atom::Prescribed { .. } => Deps {
                    prescribed: true,
                    ..Deps::default()
                },
                Atom::Time => Deps {
                    time: true,
                    ..Deps::default()
                },
                Atom::Input(_) => Deps {
                    input: true,
                    ..Deps::default()
                },
                Atom::Var(_) => Deps {
                    symbolic: true,
                    ..Deps::default()
                },
            },
            Node::Basis { .. } | Node::Integral { .. } => Deps {
                symbolic: true,
                ..Deps::default()
            },
            Node::Add(xs) | Node::Mul(xs) => {
                let xs = xs.clone();
                xs.iter()
                    .fold(Deps::default(), |acc, &x| acc.union(self.deps(ctx, x)))
            }
            Node::Pow(b, _) | Node::Func(_, b) => {
                let b = *b;
                self.deps(ctx, b)
            }
        };
        self.memo.insert(id, d);
        d
    }
}

/// True for nodes that are cheaper to recompute than to name: numbers and atoms.
pub fn is_leaf(ctx: &Ctx, id: ExprId) -> bool {
    matches!(ctx.node(id), Node::Num(_) | Node::Atom(_))
}

/// The per-parameter-set constants that varying code refers to, in first-use order.
#[derive(Default)]
pub struct Pool {
    /// The hoisted expressions; `self.c[k]` in generated code is `exprs[k]`.
    pub exprs: Vec<ExprId>,
    index: HashMap<ExprId, usize>,
}

impl Pool {
    /// The slot of `id`, adding it if new.
    pub fn slot(&mut self, id: ExprId) -> usize {
        if let Some(&k) = self.index.get(&id) {
            return k;
        }
        let k = self.exprs.len();
        self.exprs.push(id);
        self.index.insert(id, k);
        k
    }
}

/// The plan of one function body: which nodes become temporaries, in emission order.
pub struct Plan {
    /// Temporaries in dependency order (each refers only to earlier ones).
    pub temps: Vec<ExprId>,
    /// Temporary number of a node.
    pub temp_of: HashMap<ExprId, usize>,
    /// Nodes replaced by a constant-pool slot.
    pub hoisted: HashMap<ExprId, usize>,
}

/// Plans a body computing `roots`. With `hoist`, maximal constant interior subexpressions
/// go to `pool` (for varying code); without, everything is computed in place (the
/// constructor, which computes the pool itself).
pub fn plan(ctx: &Ctx, an: &mut Analysis, roots: &[ExprId], pool: &mut Pool, hoist: bool) -> Plan {
    // Use counts over the DAG restricted to what is not hoisted.
    let mut uses: HashMap<ExprId, usize> = HashMap::default();
    let mut hoisted: HashMap<ExprId, usize> = HashMap::default();
    let mut order: Vec<ExprId> = Vec::new(); // post-order of first visits
    let mut visited: HashMap<ExprId, ()> = HashMap::default();
    for &r in roots {
        *uses.entry(r).or_default() += 1;
        visit(
            ctx,
            an,
            r,
            hoist,
            pool,
            &mut uses,
            &mut hoisted,
            &mut visited,
            &mut order,
        );
    }
    let mut temps = Vec::new();
    let mut temp_of = HashMap::default();
    for id in order {
        if hoisted.contains_key(&id) || is_leaf(ctx, id) {
            continue;
        }
        let n = uses.get(&id).copied().unwrap_or(0);
        // Anything used once is emitted in place; anything shared becomes a temporary.
        if n >= 2 {
            temp_of.insert(id, temps.len());
            temps.push(id);
        }
    }
    Plan {
        temps,
        temp_of,
        hoisted,
    }
}

#[allow(clippy::too_many_arguments)]
fn visit(
    ctx: &Ctx,
    an: &mut Analysis,
    id: ExprId,
    hoist: bool,
    pool: &mut Pool,
    uses: &mut HashMap<ExprId, usize>,
    hoisted: &mut HashMap<ExprId, usize>,
    visited: &mut HashMap<ExprId, ()>,
    order: &mut Vec<ExprId>,
) {
    if visited.insert(id, ()).is_some() {
        return;
    }
    if hoist && !is_leaf(ctx, id) && an.deps(ctx, id).is_constant() {
        hoisted.insert(id, pool.slot(id));
        return;
    }
    for c in ctx.children(id) {
        *uses.entry(c).or_default() += 1;
        visit(ctx, an, c, hoist, pool, uses, hoisted, visited, order);
    }
    order.push(id);
}
