//! Calculus on canonical expressions: derivatives, expansion, substitution, evaluation,
//! dependency queries and coefficient extraction.

use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::sync::Arc;

use super::{Atom, Coef, Ctx, ExprId, Func, FxMap, Node, SymError, TermMap, rat_to_f64};

/// What a derivative is taken with respect to.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Wrt {
    /// A partial derivative with respect to one atom.
    Atom(Atom),
    /// The total time derivative.
    Time,
}

impl Ctx {
    // ----- dependency -----------------------------------------------------------------------

    /// The atoms occurring in `e` (integration variables bound inside it included), sorted.
    pub fn atoms(&mut self, e: ExprId) -> Arc<[Atom]> {
        if let Some(Some(a)) = self.atoms.get(e.index()) {
            return a.clone();
        }
        let out: Arc<[Atom]> = match self.node(e) {
            Node::Num(_) => self.no_atoms.clone(),
            Node::Atom(a) => Arc::from([*a]),
            // one child: share its set
            Node::Pow(b, _) | Node::Func(_, b) | Node::Basis { arg: b, .. } => {
                let b = *b;
                self.atoms(b)
            }
            _ => {
                let mut kids = self.take_ids();
                self.children_into(e, &mut kids);
                let mut all: Vec<Atom> = Vec::new();
                let mut widest: Option<Arc<[Atom]>> = None;
                for &c in &kids {
                    let a = self.atoms(c);
                    all.extend(a.iter().copied());
                    if widest.as_ref().is_none_or(|w| w.len() < a.len()) {
                        widest = Some(a);
                    }
                }
                self.put_ids(kids);
                all.sort();
                all.dedup();
                // the union is a superset of every child's set: equal length means equal
                match widest {
                    Some(w) if w.len() == all.len() => w,
                    _ => Arc::from(all),
                }
            }
        };
        if self.atoms.len() <= e.index() {
            self.atoms.resize(self.nodes.len().max(e.index() + 1), None);
        }
        self.atoms[e.index()] = Some(out.clone());
        out
    }

    /// Adds the atoms of `e` to `out` without touching the cache (for read-only users).
    pub fn collect_atoms(&self, e: ExprId, out: &mut BTreeSet<Atom>) {
        let mut seen = HashSet::new();
        let mut stack = vec![e];
        while let Some(x) = stack.pop() {
            if !seen.insert(x) {
                continue;
            }
            match self.node(x) {
                Node::Atom(a) => {
                    out.insert(*a);
                }
                _ => stack.extend(self.children(x)),
            }
        }
    }

    /// Whether `e` contains the atom `a`.
    pub fn depends_on(&mut self, e: ExprId, a: Atom) -> bool {
        self.atoms(e).binary_search(&a).is_ok()
    }

    /// Whether `e` contains any atom satisfying `pred`.
    pub fn depends_on_any(&mut self, e: ExprId, pred: impl Fn(Atom) -> bool) -> bool {
        self.atoms(e).iter().any(|a| pred(*a))
    }

    // ----- derivatives ----------------------------------------------------------------------

    /// The partial derivative `∂e/∂a`, treating every other atom as independent (so
    /// `∂q̇/∂q = 0`). Integration variables bound by an integral are not affected.
    pub fn diff(&mut self, e: ExprId, a: Atom) -> ExprId {
        if let Some(d) = self.diff_monomial(e, a) {
            return d;
        }
        let mut memo = FxMap::default();
        self.deriv(e, Wrt::Atom(a), &mut memo)
    }

    /// `∂t/∂a` for a term whose only dependence on `a` is a direct factor `a^n`: the same
    /// canonical product the product rule gives, `n a^(n-1) · rest`, without the walk.
    fn diff_monomial(&mut self, t: ExprId, a: Atom) -> Option<ExprId> {
        if !matches!(self.node(t), Node::Mul(_) | Node::Pow(..) | Node::Atom(_)) {
            return None;
        }
        let target = self.atom(a);
        let mut fs = self.take_ids();
        self.factors_into(t, &mut fs);
        let mut hit = None;
        let mut ok = true;
        for (i, &f) in fs.iter().enumerate() {
            let (base, n) = match self.node(f) {
                Node::Pow(b, n) => (*b, *n),
                _ => (f, 1),
            };
            if base == target && hit.is_none() {
                hit = Some((i, n));
            } else if !self.is_monomial_factor(f) && self.depends_on(f, a) {
                ok = false;
                break;
            }
        }
        let out = match (ok, hit) {
            (true, Some((i, n))) => Some(self.lower_degree(&mut fs, i, target, n)),
            (true, None) => Some(self.zero()),
            _ => None,
        };
        self.put_ids(fs);
        out
    }

    /// `n · Π fs` with `fs[i] = target^n` lowered to `target^(n−1)`, for the canonical factor
    /// list `fs` of a term: the factor keeps its place (the order compares bases first),
    /// so the product is interned as is, without sorting again.
    fn lower_degree(&mut self, fs: &mut Vec<ExprId>, i: usize, target: ExprId, n: i64) -> ExprId {
        let c = match self.node(fs[0]) {
            Node::Num(r) => Coef::from_big(r),
            _ => Coef::ONE,
        };
        let c = c.mul(&Coef::Small(n, 1));
        match n - 1 {
            0 => {
                fs.remove(i);
            }
            1 => fs[i] = target,
            k => fs[i] = self.intern(Node::Pow(target, k)),
        }
        if fs
            .first()
            .is_some_and(|&f| matches!(self.node(f), Node::Num(_)))
        {
            fs.remove(0);
        }
        if !c.is_one() {
            let cn = self.num_coef(&c);
            fs.insert(0, cn);
        }
        match fs.len() {
            0 => self.one(),
            1 => fs[0],
            _ => self.intern_list(true, fs),
        }
    }

    /// The total time derivative `de/dt`: coordinates and prescribed functions gain one
    /// derivative order, `t` has derivative 1, parameters and integration variables 0;
    /// integrals differentiate under the sign (Leibniz's rule if the bounds move).
    pub fn dt(&mut self, e: ExprId) -> ExprId {
        let mut memo = FxMap::default();
        self.deriv(e, Wrt::Time, &mut memo)
    }

    fn skip(&mut self, e: ExprId, wrt: Wrt) -> bool {
        match wrt {
            Wrt::Atom(a) => !self.depends_on(e, a),
            Wrt::Time => !self.depends_on_any(e, Atom::is_time_dependent),
        }
    }

    fn deriv(&mut self, e: ExprId, wrt: Wrt, memo: &mut FxMap<ExprId, ExprId>) -> ExprId {
        if let Some(&d) = memo.get(&e) {
            return d;
        }
        if self.skip(e, wrt) {
            return self.zero();
        }
        let node = match self.node(e) {
            // the children are read by index below; no copy of the list
            Node::Add(_) => Node::Add(Vec::new()),
            Node::Mul(_) => Node::Mul(Vec::new()),
            n => n.clone(),
        };
        let d = match node {
            Node::Num(_) => self.zero(),
            Node::Atom(a) => match wrt {
                Wrt::Atom(b) => {
                    if a == b {
                        self.one()
                    } else {
                        self.zero()
                    }
                }
                Wrt::Time => match a {
                    Atom::Coord { index, order } => self.atom(Atom::Coord {
                        index,
                        order: order.saturating_add(1),
                    }),
                    Atom::Prescribed { index, order } => self.atom(Atom::Prescribed {
                        index,
                        order: order.saturating_add(1),
                    }),
                    Atom::Time => self.one(),
                    _ => self.zero(),
                },
            },
            Node::Add(_) => {
                let mut ts = self.take_ids();
                self.children_into(e, &mut ts);
                let mut acc = TermMap::default();
                for &t in &ts {
                    let dt = self.deriv(t, wrt, memo);
                    acc.push_one(self, dt);
                }
                self.put_ids(ts);
                acc.build(self)
            }
            Node::Mul(_) => {
                let mut fs = self.take_ids();
                self.children_into(e, &mut fs);
                let mut prod = self.take_ids();
                let mut acc = TermMap::default();
                for i in 0..fs.len() {
                    let df = self.deriv(fs[i], wrt, memo);
                    if self.is_zero(df) {
                        continue;
                    }
                    prod.clear();
                    prod.extend_from_slice(&fs);
                    prod[i] = df;
                    let p = self.mul_slice(&prod);
                    acc.push_one(self, p);
                }
                self.put_ids(fs);
                self.put_ids(prod);
                acc.build(self)
            }
            Node::Pow(b, n) => {
                let db = self.deriv(b, wrt, memo);
                let c = self.int(n);
                let p = self.pow(b, n - 1);
                self.mul_slice(&[c, p, db])
            }
            Node::Func(f, a) => {
                let da = self.deriv(a, wrt, memo);
                let outer = self.func_deriv(f, a);
                self.mul_slice(&[outer, da])
            }
            Node::Basis {
                family,
                mode,
                deriv,
                arg,
            } => {
                let da = self.deriv(arg, wrt, memo);
                let b = self.basis(family, mode, deriv.saturating_add(1), arg);
                self.mul_slice(&[b, da])
            }
            Node::Integral { var, lo, hi, body } => {
                if wrt == Wrt::Atom(Atom::Var(var)) {
                    // The integral is not a function of its own bound variable.
                    self.zero()
                } else {
                    // Inner derivatives must not see the bound variable as the target.
                    let db = {
                        let mut inner = FxMap::default();
                        self.deriv(body, wrt, &mut inner)
                    };
                    let mut terms = vec![self.integral(var, lo, hi, db)];
                    let dhi = self.deriv(hi, wrt, memo);
                    if !self.is_zero(dhi) {
                        let at_hi = self.subs(body, Atom::Var(var), hi);
                        terms.push(self.mul(vec![at_hi, dhi]));
                    }
                    let dlo = self.deriv(lo, wrt, memo);
                    if !self.is_zero(dlo) {
                        let at_lo = self.subs(body, Atom::Var(var), lo);
                        let m = self.mul(vec![at_lo, dlo]);
                        terms.push(self.neg(m));
                    }
                    self.add(terms)
                }
            }
        };
        memo.insert(e, d);
        d
    }

    /// `f'(a)` for an elementary function.
    fn func_deriv(&mut self, f: Func, a: ExprId) -> ExprId {
        match f {
            Func::Sin => self.func(Func::Cos, a),
            Func::Cos => {
                let s = self.func(Func::Sin, a);
                self.neg(s)
            }
            Func::Tan => {
                let t = self.func(Func::Tan, a);
                let t2 = self.pow(t, 2);
                let one = self.one();
                self.add(vec![one, t2])
            }
            Func::Sinh => self.func(Func::Cosh, a),
            Func::Cosh => self.func(Func::Sinh, a),
            Func::Tanh => {
                let t = self.func(Func::Tanh, a);
                let t2 = self.pow(t, 2);
                let one = self.one();
                let m = self.neg(t2);
                self.add(vec![one, m])
            }
            Func::Exp => self.func(Func::Exp, a),
            Func::Ln => self.pow(a, -1),
            Func::Sqrt => {
                let s = self.func(Func::Sqrt, a);
                let inv = self.pow(s, -1);
                let half = self.rational(1, 2);
                self.mul(vec![half, inv])
            }
        }
    }

    // ----- expansion ------------------------------------------------------------------------

    /// Distributes products and positive integer powers over sums, everywhere (also inside
    /// function arguments and integral bodies), combining like terms as it goes.
    ///
    /// Fails with [`SymError::TooLarge`] rather than exhausting memory.
    pub fn expand(&mut self, e: ExprId) -> Result<ExprId, SymError> {
        if let Some(x) = self.expanded.get(e) {
            return Ok(x);
        }
        let node = match self.node(e) {
            // a monomial of atoms is already expanded
            Node::Mul(fs) if fs.iter().all(|&f| self.is_monomial_factor(f)) => {
                self.expanded.insert(e, e);
                return Ok(e);
            }
            // the children are read below; no copy of the list
            Node::Add(_) => Node::Add(Vec::new()),
            Node::Mul(_) => Node::Mul(Vec::new()),
            n => n.clone(),
        };
        let out = match node {
            Node::Num(_) | Node::Atom(_) => e,
            Node::Add(_) => {
                let mut ts = self.take_ids();
                self.children_into(e, &mut ts);
                let mut xs = self.take_ids();
                let mut res = Ok(());
                for &t in &ts {
                    match self.expand(t) {
                        Ok(x) => xs.push(x),
                        Err(err) => {
                            res = Err(err);
                            break;
                        }
                    }
                }
                // A canonical sum whose terms are all expanded is its own expansion.
                let same = xs == ts;
                let ts_len = ts.len();
                self.put_ids(ts);
                if res.is_ok() && !same {
                    let mut acc = TermMap::with_capacity(xs.len());
                    for &x in &xs {
                        acc.push_one(self, x);
                        res = self.check_size(acc.len());
                        if res.is_err() {
                            break;
                        }
                    }
                    if res.is_ok() {
                        let sum = acc.build(self);
                        self.put_ids(xs);
                        return Ok(self.note_expanded(e, sum));
                    }
                }
                self.put_ids(xs);
                res?;
                // as if its terms had been pushed one by one
                self.check_size(ts_len.min(self.max_terms.saturating_add(1)))?;
                e
            }
            Node::Mul(_) => {
                let mut fs = self.take_ids();
                self.children_into(e, &mut fs);
                let mut xs = Vec::with_capacity(fs.len());
                let mut res = Ok(());
                for &f in &fs {
                    match self.expand(f) {
                        Ok(x) => xs.push(x),
                        Err(err) => {
                            res = Err(err);
                            break;
                        }
                    }
                }
                // a product of expanded non-sums is its own expansion
                let same = res.is_ok()
                    && xs == fs
                    && !xs.iter().any(|&x| matches!(self.node(x), Node::Add(_)));
                self.put_ids(fs);
                res?;
                if same { e } else { self.expand_product(&xs)? }
            }
            Node::Pow(b, n) => {
                let x = self.expand(b)?;
                if n > 1 && matches!(self.node(x), Node::Add(_)) {
                    let xs = vec![x; n as usize];
                    self.expand_product(&xs)?
                } else {
                    self.pow(x, n)
                }
            }
            Node::Func(f, a) => {
                let x = self.expand(a)?;
                self.func(f, x)
            }
            Node::Basis {
                family,
                mode,
                deriv,
                arg,
            } => {
                let x = self.expand(arg)?;
                self.basis(family, mode, deriv, x)
            }
            Node::Integral { var, lo, hi, body } => {
                let (l, h, b) = (self.expand(lo)?, self.expand(hi)?, self.expand(body)?);
                self.integral(var, l, h, b)
            }
        };
        Ok(self.note_expanded(e, out))
    }

    /// Records that `e` expands to `out` (and `out` to itself).
    fn note_expanded(&mut self, e: ExprId, out: ExprId) -> ExprId {
        self.expanded.insert(e, out);
        self.expanded.insert(out, out);
        out
    }

    fn is_monomial_factor(&self, f: ExprId) -> bool {
        match self.node(f) {
            Node::Num(_) | Node::Atom(_) => true,
            Node::Pow(b, _) => matches!(self.node(*b), Node::Atom(_)),
            _ => false,
        }
    }

    fn check_size(&self, n: usize) -> Result<(), SymError> {
        if n > self.max_terms {
            Err(SymError::TooLarge {
                terms: n,
                limit: self.max_terms,
            })
        } else {
            Ok(())
        }
    }

    /// The expanded product of already-expanded factors.
    fn expand_product(&mut self, xs: &[ExprId]) -> Result<ExprId, SymError> {
        // Non-sum factors multiply every term: gather them first.
        let mut plain = self.take_ids();
        let mut sums = self.take_ids();
        for &x in xs {
            if matches!(self.node(x), Node::Add(_)) {
                sums.push(x);
            } else {
                plain.push(x);
            }
        }
        let mut acc = self.mul_slice(&plain);
        self.put_ids(plain);
        let mut a_terms = self.take_ids();
        let mut s_terms = self.take_ids();
        let mut res = Ok(());
        for &s in &sums {
            a_terms.clear();
            s_terms.clear();
            self.terms_into(acc, &mut a_terms);
            self.terms_into(s, &mut s_terms);
            res = self.check_size(a_terms.len().saturating_mul(s_terms.len()));
            if res.is_err() {
                break;
            }
            let mut map = TermMap::with_capacity(a_terms.len() * s_terms.len());
            for &a in &a_terms {
                for &b in &s_terms {
                    let p = self.mul_terms(a, b);
                    map.push_one(self, p);
                }
            }
            acc = map.build(self);
        }
        self.put_ids(sums);
        self.put_ids(a_terms);
        self.put_ids(s_terms);
        res.map(|()| acc)
    }

    // ----- substitution ---------------------------------------------------------------------

    /// `e` with the atom `a` replaced by `value` (not inside integrals that bind `a`).
    pub fn subs(&mut self, e: ExprId, a: Atom, value: ExprId) -> ExprId {
        let mut map = BTreeMap::new();
        map.insert(a, value);
        self.subs_map(e, &map)
    }

    /// `e` with every atom in `map` replaced at once.
    pub fn subs_map(&mut self, e: ExprId, map: &BTreeMap<Atom, ExprId>) -> ExprId {
        let mut memo = FxMap::default();
        self.subs_rec(e, map, &mut memo)
    }

    fn subs_rec(
        &mut self,
        e: ExprId,
        map: &BTreeMap<Atom, ExprId>,
        memo: &mut FxMap<ExprId, ExprId>,
    ) -> ExprId {
        if let Some(&x) = memo.get(&e) {
            return x;
        }
        if !self.depends_on_any(e, |a| map.contains_key(&a)) {
            return e;
        }
        let node = self.node(e).clone();
        let out = match &node {
            Node::Atom(a) => map.get(a).copied().unwrap_or(e),
            Node::Integral { var, lo, hi, body } if map.contains_key(&Atom::Var(*var)) => {
                let mut inner = map.clone();
                inner.remove(&Atom::Var(*var));
                let l = self.subs_rec(*lo, map, memo);
                let h = self.subs_rec(*hi, map, memo);
                let mut m2 = FxMap::default();
                let b = self.subs_rec(*body, &inner, &mut m2);
                self.integral(*var, l, h, b)
            }
            _ => {
                let mut kids = self.take_ids();
                self.children_into(e, &mut kids);
                let mut new = self.take_ids();
                for &k in &kids {
                    let x = self.subs_rec(k, map, memo);
                    new.push(x);
                }
                let out = self.rebuild(&node, &new);
                self.put_ids(kids);
                self.put_ids(new);
                out
            }
        };
        memo.insert(e, out);
        out
    }

    // ----- evaluation -----------------------------------------------------------------------

    /// The value of `e` with every atom given by `value`. Basis functions and integrals
    /// (which need the runtime's mode shapes) evaluate to NaN; evaluate linearised
    /// expressions.
    pub fn eval(&self, e: ExprId, value: &dyn Fn(Atom) -> f64) -> f64 {
        let mut memo = FxMap::default();
        self.eval_rec(e, value, &mut memo)
    }

    fn eval_rec(
        &self,
        e: ExprId,
        value: &dyn Fn(Atom) -> f64,
        memo: &mut FxMap<ExprId, f64>,
    ) -> f64 {
        if let Some(&v) = memo.get(&e) {
            return v;
        }
        let v = match self.node(e) {
            Node::Num(r) => rat_to_f64(r),
            Node::Atom(a) => value(*a),
            Node::Add(ts) => ts.iter().map(|&t| self.eval_rec(t, value, memo)).sum(),
            Node::Mul(fs) => fs.iter().map(|&f| self.eval_rec(f, value, memo)).product(),
            Node::Pow(b, n) => {
                let b = self.eval_rec(*b, value, memo);
                match i32::try_from(*n) {
                    Ok(k) => b.powi(k),
                    Err(_) => b.powf(*n as f64),
                }
            }
            Node::Func(f, a) => f.apply(self.eval_rec(*a, value, memo)),
            Node::Basis { .. } | Node::Integral { .. } => f64::NAN,
        };
        memo.insert(e, v);
        v
    }

    // ----- coefficients ---------------------------------------------------------------------

    /// The degree of the atom `a` as a direct factor of the term `t` (`t = a^d · rest` with
    /// `rest` a product of other factors); `None` if `a` also occurs inside a factor (in a
    /// function argument, a sum, a basis argument).
    pub fn degree_in(&mut self, t: ExprId, a: Atom) -> Option<(i64, ExprId)> {
        let target = self.atom(a);
        let mut degree = 0;
        let mut fs = self.take_ids();
        self.factors_into(t, &mut fs);
        let mut rest = self.take_ids();
        let mut ok = true;
        for &f in &fs {
            let (base, e) = match self.node(f) {
                Node::Pow(b, e) => (*b, *e),
                _ => (f, 1),
            };
            if base == target {
                degree += e;
            } else if self.depends_on(f, a) {
                ok = false;
                break;
            } else {
                rest.push(f);
            }
        }
        let out = ok.then(|| (degree, self.mul_slice(&rest)));
        self.put_ids(fs);
        self.put_ids(rest);
        out
    }

    /// The coefficient of `a^degree` in the expanded polynomial `e` (terms where `a` occurs
    /// other than as a power are ignored; use [`Ctx::collect`] to detect them).
    pub fn coefficient(&mut self, e: ExprId, a: Atom, degree: i64) -> ExprId {
        let mut acc = TermMap::default();
        for t in self.terms(e) {
            if let Some((d, rest)) = self.degree_in(t, a)
                && d == degree
            {
                acc.push_one(self, rest);
            }
        }
        acc.build(self)
    }

    /// Collects the expanded `e` by powers of `a`: degree → coefficient. `None` if `a`
    /// occurs other than as an integer power of itself (inside a function, say).
    pub fn collect(&mut self, e: ExprId, a: Atom) -> Option<BTreeMap<i64, ExprId>> {
        let mut by: BTreeMap<i64, TermMap> = BTreeMap::new();
        for t in self.terms(e) {
            let (d, rest) = self.degree_in(t, a)?;
            by.entry(d).or_default().push_one(self, rest);
        }
        Some(by.into_iter().map(|(d, m)| (d, m.build(self))).collect())
    }
}
