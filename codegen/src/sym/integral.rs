//! Integral linearisation: integrals of expanded bodies become sums of named modal
//! integrals (products of basis functions and a power of the variable).

use std::collections::HashSet;

use super::{Atom, Ctx, ExprId, FxMap, Node, SymError, TermMap};

/// One basis-function factor of a modal integral: `family[mode]` differentiated `deriv`
/// times.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct Factor {
    /// Family number (declaration order of the bases).
    pub family: u32,
    /// Mode number, as the index value written in the model.
    pub mode: i64,
    /// Order of the spatial derivative.
    pub deriv: u32,
}

/// A named modal integral `∫_lo^hi x^n Π factors dx`, evaluated by the runtime by
/// quadrature once per parameter set.
#[derive(Clone, Debug, PartialEq)]
pub struct ModalIntegral {
    /// Deterministic, readable, Rust-safe name, e.g. `i_phi_1_dpsi_2_x1`.
    pub name: String,
    /// The basis factors, sorted (∫φ_jφ_k and ∫φ_kφ_j are one integral).
    pub factors: Vec<Factor>,
    /// The power of the integration variable.
    pub x_power: u32,
    /// Lower bound (numbers and parameters only).
    pub lo: ExprId,
    /// Upper bound (numbers and parameters only).
    pub hi: ExprId,
    /// Human-readable form, e.g. `∫_0^L phi_1 phi_2' x dx`.
    pub text: String,
}

/// Builds the modal-integral table while linearising expressions.
#[derive(Clone, Debug, Default)]
pub struct Linearizer {
    /// The table so far, in order of first appearance.
    pub integrals: Vec<ModalIntegral>,
    /// (x power, lo, hi) → sorted factors → table position.
    index: FxMap<(u32, ExprId, ExprId), FxMap<Vec<Factor>, u32>>,
    taken: HashSet<String>,
}

impl Ctx {
    /// Whether `e` holds an `Integral` node (cached per node).
    pub(crate) fn contains_integral(&mut self, e: ExprId) -> bool {
        const UNKNOWN: u8 = 0;
        const NO: u8 = 1;
        const YES: u8 = 2;
        match self.has_integral.get(e.index()) {
            Some(&NO) => return false,
            Some(&YES) => return true,
            _ => {}
        }
        let yes = match self.node(e) {
            Node::Num(_) | Node::Atom(_) => false,
            Node::Integral { .. } => true,
            _ => {
                let mut kids = self.take_ids();
                self.children_into(e, &mut kids);
                let mut yes = false;
                for &k in &kids {
                    if self.contains_integral(k) {
                        yes = true;
                        break;
                    }
                }
                self.put_ids(kids);
                yes
            }
        };
        if self.has_integral.len() <= e.index() {
            self.has_integral
                .resize(self.len().max(e.index() + 1), UNKNOWN);
        }
        self.has_integral[e.index()] = if yes { YES } else { NO };
        yes
    }
}

impl Linearizer {
    /// Expands `e` and replaces every integral in it by a sum of modal integrals (or, where
    /// the integrand has no basis function, by the exact integral of the power of the
    /// variable). The result contains no `Integral`, `Basis` or `Var` node.
    pub fn linearize(&mut self, ctx: &mut Ctx, e: ExprId) -> Result<ExprId, SymError> {
        let x = ctx.expand(e)?;
        let mut memo = FxMap::default();
        let y = self.walk(ctx, x, &mut memo)?;
        ctx.expand(y)
    }

    fn walk(
        &mut self,
        ctx: &mut Ctx,
        e: ExprId,
        memo: &mut FxMap<ExprId, ExprId>,
    ) -> Result<ExprId, SymError> {
        if let Some(&x) = memo.get(&e) {
            return Ok(x);
        }
        // A canonical node rebuilt from unchanged children is itself: skip what holds no
        // integral.
        if !ctx.contains_integral(e) {
            return Ok(e);
        }
        let node = match ctx.node(e) {
            // the children are read below; no copy of the list
            Node::Add(_) => Node::Add(Vec::new()),
            Node::Mul(_) => Node::Mul(Vec::new()),
            n => n.clone(),
        };
        let out = match node {
            Node::Integral { var, lo, hi, body } => {
                let body = self.linearize(ctx, body)?;
                self.integrate(ctx, var, lo, hi, body)?
            }
            _ => {
                let kids = ctx.children(e);
                let mut new = Vec::with_capacity(kids.len());
                for &k in &kids {
                    new.push(self.walk(ctx, k, memo)?);
                }
                if new == kids {
                    e
                } else {
                    ctx.rebuild(&node, &new)
                }
            }
        };
        memo.insert(e, out);
        Ok(out)
    }

    fn integrate(
        &mut self,
        ctx: &mut Ctx,
        var: u32,
        lo: ExprId,
        hi: ExprId,
        body: ExprId,
    ) -> Result<ExprId, SymError> {
        let x = Atom::Var(var);
        let var_name = ctx.atom_name(x);
        for b in [lo, hi] {
            if ctx.depends_on_any(b, |a| a.is_time_dependent() || matches!(a, Atom::Var(_))) {
                return Err(SymError::BoundNotConstant {
                    var: var_name,
                    bound: ctx.text(b),
                });
            }
        }
        let x_id = ctx.atom(x);
        let mut terms = ctx.take_ids();
        ctx.terms_into(body, &mut terms);
        let mut acc = TermMap::with_capacity(terms.len());
        let mut fs = ctx.take_ids();
        let mut outside = ctx.take_ids();
        let mut factors = Vec::new();
        let res = self.integrate_terms(
            ctx,
            (x, x_id, &var_name, var, lo, hi),
            &terms,
            (&mut fs, &mut outside, &mut factors),
            &mut acc,
        );
        ctx.put_ids(terms);
        ctx.put_ids(fs);
        ctx.put_ids(outside);
        res?;
        Ok(acc.build(ctx))
    }

    /// The terms of [`Linearizer::integrate`], into `acc`, with reused buffers.
    #[allow(clippy::type_complexity)]
    fn integrate_terms(
        &mut self,
        ctx: &mut Ctx,
        (x, x_id, var_name, var, lo, hi): (Atom, ExprId, &str, u32, ExprId, ExprId),
        terms: &[ExprId],
        (fs, outside, factors): (&mut Vec<ExprId>, &mut Vec<ExprId>, &mut Vec<Factor>),
        acc: &mut TermMap,
    ) -> Result<(), SymError> {
        for &t in terms {
            outside.clear();
            factors.clear();
            fs.clear();
            ctx.factors_into(t, fs);
            let mut power: i64 = 0;
            for &f in fs.iter() {
                if !ctx.depends_on(f, x) {
                    outside.push(f);
                    continue;
                }
                let (base, n) = match ctx.node(f) {
                    Node::Pow(b, n) => (*b, *n),
                    _ => (f, 1),
                };
                let bad = || SymError::NotIntegrable {
                    var: var_name.to_string(),
                    factor: ctx.text(f),
                };
                if n < 1 {
                    return Err(bad());
                }
                match ctx.node(base) {
                    Node::Atom(a) if *a == x => power += n,
                    Node::Basis {
                        family,
                        mode,
                        deriv,
                        arg,
                    } if *arg == x_id => {
                        for _ in 0..n {
                            factors.push(Factor {
                                family: *family,
                                mode: *mode,
                                deriv: *deriv,
                            });
                        }
                    }
                    _ => return Err(bad()),
                }
            }
            let power = u32::try_from(power).unwrap_or(u32::MAX);
            let value = if factors.is_empty() {
                // ∫ x^n dx = (hi^{n+1} − lo^{n+1}) / (n+1)
                let k = i64::from(power) + 1;
                let h = ctx.pow(hi, k);
                let l = ctx.pow(lo, k);
                let d = ctx.sub(h, l);
                let c = ctx.rational(1, k);
                ctx.mul(vec![c, d])
            } else {
                factors.sort();
                let i = self.intern(ctx, factors, power, lo, hi, var);
                ctx.atom(Atom::ModalIntegral(i))
            };
            outside.push(value);
            let term = ctx.mul_slice(outside);
            acc.push_one(ctx, term);
        }
        Ok(())
    }

    fn intern(
        &mut self,
        ctx: &mut Ctx,
        factors: &[Factor],
        x_power: u32,
        lo: ExprId,
        hi: ExprId,
        var: u32,
    ) -> u32 {
        let key = (x_power, lo, hi);
        if let Some(&i) = self.index.get(&key).and_then(|m| m.get(factors)) {
            return i;
        }
        let factors = factors.to_vec();
        let basis = |f: &Factor| {
            ctx.names
                .bases
                .get(f.family as usize)
                .cloned()
                .unwrap_or_else(|| format!("b{}", f.family))
        };
        let mut name = String::from("i");
        let mut text = format!("∫_{}^{} ", ctx.text(lo), ctx.text(hi));
        for f in &factors {
            let d = match f.deriv {
                0 => String::new(),
                1 => "d".to_string(),
                k => format!("d{k}"),
            };
            let mode = if f.mode < 0 {
                format!("m{}", f.mode.unsigned_abs())
            } else {
                f.mode.to_string()
            };
            name.push_str(&format!("_{d}{}_{mode}", basis(f)));
            let primes = if f.deriv <= 3 {
                "'".repeat(f.deriv as usize)
            } else {
                format!("^({})", f.deriv)
            };
            text.push_str(&format!("{}_{}{} ", basis(f), f.mode, primes));
        }
        let v = ctx.atom_name(Atom::Var(var));
        match x_power {
            0 => {}
            1 => text.push_str(&format!("{v} ")),
            n => text.push_str(&format!("{v}^{n} ")),
        }
        if x_power > 0 {
            name.push_str(&format!("_{v}{x_power}"));
        }
        text.push_str(&format!("d{v}"));
        let taken = |n: &str| self.taken.contains(n);
        if taken(&name) {
            let mut k = 2;
            while taken(&format!("{name}_{k}")) {
                k += 1;
            }
            name = format!("{name}_{k}");
        }
        let i = self.integrals.len() as u32;
        ctx.names.integrals.push(name.clone());
        self.index
            .entry(key)
            .or_default()
            .insert(factors.clone(), i);
        self.taken.insert(name.clone());
        self.integrals.push(ModalIntegral {
            name,
            factors,
            x_power,
            lo,
            hi,
            text,
        });
        i
    }
}
