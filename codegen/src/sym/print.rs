//! Text and LaTeX printers.
//!
//! The text form is the DSL's expression syntax where it has one (`1/2*rho1*der(delta_1_1)^2`,
//! `der(u_1, 2)`, `sin(beta_1)`), with basis functions as `phi_1'(x)` and modal integrals by
//! their table name; [`Ctx::parse`] reads it back (module [`text`](super::text)). The LaTeX
//! form writes time derivatives as dots (`\dot{\delta}_{1,1}`), Greek names as letters and
//! modal integrals as `\mathcal{I}_{k}`.

use num_rational::BigRational;
use num_traits::{One, Signed};

use super::{Atom, Ctx, ExprId, Name, Node};

const GREEK: [&str; 34] = [
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon", "Phi", "Psi",
    "Omega",
];

/// Precedence levels for parenthesisation.
const P_ADD: u8 = 1;
const P_MUL: u8 = 2;
const P_POW: u8 = 3;

fn rat_text(r: &BigRational) -> String {
    if r.is_integer() {
        r.numer().to_string()
    } else {
        format!("{}/{}", r.numer(), r.denom())
    }
}

fn fallback(prefix: &str, i: u32) -> String {
    format!("{prefix}{i}")
}

/// LaTeX for a bare identifier: Greek letters become commands, a trailing number a
/// subscript, longer names upright.
pub fn latex_ident(base: &str) -> String {
    let digits = base.len() - base.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    let (stem, num) = base.split_at(base.len() - digits);
    let stem = stem.trim_end_matches('_');
    let stem_tex = if GREEK.contains(&stem) {
        format!("\\{stem}")
    } else if stem.chars().count() <= 1 {
        stem.to_string()
    } else {
        format!("\\mathrm{{{}}}", stem.replace('_', "\\_"))
    };
    if num.is_empty() {
        stem_tex
    } else {
        format!("{stem_tex}_{{{num}}}")
    }
}

fn latex_name(n: &Name) -> String {
    let mut s = latex_ident(&n.base);
    if !n.indices.is_empty() {
        let idx: Vec<String> = n.indices.iter().map(|i| i.to_string()).collect();
        if s.ends_with('}') && s.contains("_{") && !s.starts_with("\\mathrm") {
            // rho_{1} with indices: wrap as {rho_{1}}_{i,j}
            s = format!("{{{s}}}");
        }
        s.push_str(&format!("_{{{}}}", idx.join(",")));
    }
    s
}

impl Ctx {
    /// The flat printed name of an atom (`delta_1_2`, `t`, `x`); derivative orders are not shown.
    pub fn atom_name(&self, a: Atom) -> String {
        let get = |v: &Vec<Name>, i: u32, p: &str| {
            v.get(i as usize)
                .map(|n| n.flat.clone())
                .unwrap_or_else(|| fallback(p, i))
        };
        match a {
            Atom::Param(i) => get(&self.names.params, i, "p"),
            Atom::Coord { index, .. } => get(&self.names.coords, index, "q"),
            Atom::Prescribed { index, .. } => get(&self.names.prescribed, index, "u"),
            Atom::Input(i) => get(&self.names.inputs, i, "in"),
            Atom::Time => "t".to_string(),
            Atom::Var(i) => self
                .names
                .vars
                .get(i as usize)
                .cloned()
                .unwrap_or_else(|| fallback("x", i)),
            Atom::ModalIntegral(i) => self
                .names
                .integrals
                .get(i as usize)
                .cloned()
                .unwrap_or_else(|| fallback("I", i)),
        }
    }

    fn basis_name(&self, family: u32) -> String {
        self.names
            .bases
            .get(family as usize)
            .cloned()
            .unwrap_or_else(|| fallback("b", family))
    }

    /// The readable text form of `e`.
    pub fn text(&self, e: ExprId) -> String {
        let mut s = String::new();
        self.text_rec(e, 0, &mut s);
        s
    }

    fn text_rec(&self, e: ExprId, ctx_prec: u8, out: &mut String) {
        match self.node(e) {
            Node::Num(r) => {
                let t = rat_text(r);
                let needs =
                    (ctx_prec >= P_MUL && !r.is_integer()) || (ctx_prec > 0 && r.is_negative());
                if needs {
                    out.push('(');
                    out.push_str(&t);
                    out.push(')');
                } else {
                    out.push_str(&t);
                }
            }
            Node::Atom(a) => {
                let name = self.atom_name(*a);
                match a {
                    Atom::Coord { order, .. } | Atom::Prescribed { order, .. } if *order > 0 => {
                        if *order == 1 {
                            out.push_str(&format!("der({name})"));
                        } else {
                            out.push_str(&format!("der({name}, {order})"));
                        }
                    }
                    _ => out.push_str(&name),
                }
            }
            Node::Add(ts) => {
                if ctx_prec > P_ADD {
                    out.push('(');
                }
                for (i, &t) in ts.iter().enumerate() {
                    let (neg, body) = self.negated_text(t);
                    if i == 0 {
                        if neg {
                            out.push('-');
                        }
                    } else {
                        out.push_str(if neg { " - " } else { " + " });
                    }
                    out.push_str(&body);
                }
                if ctx_prec > P_ADD {
                    out.push(')');
                }
            }
            Node::Mul(_) => {
                let (neg, body) = self.negated_text(e);
                let paren = ctx_prec > P_MUL || (neg && ctx_prec > 0);
                if paren {
                    out.push('(');
                }
                if neg {
                    out.push('-');
                }
                out.push_str(&body);
                if paren {
                    out.push(')');
                }
            }
            Node::Pow(b, n) => {
                if *n < 0 && self.as_num(*b).is_some() {
                    // the unevaluated 1/0: `0^-2` reads back as itself, `1/0^2` would not
                    out.push_str(&self.pow_text(*b, *n));
                } else if *n < 0 {
                    if ctx_prec >= P_MUL {
                        out.push('(');
                    }
                    out.push_str("1/");
                    let p = self.pow_text(*b, -*n);
                    out.push_str(&p);
                    if ctx_prec >= P_MUL {
                        out.push(')');
                    }
                } else {
                    out.push_str(&self.pow_text(*b, *n));
                }
            }
            Node::Func(f, a) => {
                out.push_str(f.name());
                out.push('(');
                self.text_rec(*a, 0, out);
                out.push(')');
            }
            Node::Basis {
                family,
                mode,
                deriv,
                arg,
            } => {
                // a negative mode as in flat names (`phi_m1`), so the text reads back
                let sign = if *mode < 0 { "m" } else { "" };
                let m = mode.unsigned_abs();
                out.push_str(&format!("{}_{sign}{m}", self.basis_name(*family)));
                if *deriv <= 3 {
                    out.push_str(&"'".repeat(*deriv as usize));
                } else {
                    out.push_str(&format!("^({deriv})"));
                }
                out.push('(');
                self.text_rec(*arg, 0, out);
                out.push(')');
            }
            Node::Integral { var, lo, hi, body } => {
                out.push_str("integral(");
                out.push_str(&self.atom_name(Atom::Var(*var)));
                out.push_str(", ");
                self.text_rec(*lo, 0, out);
                out.push_str(", ");
                self.text_rec(*hi, 0, out);
                out.push_str(", ");
                self.text_rec(*body, 0, out);
                out.push(')');
            }
        }
    }

    fn pow_text(&self, b: ExprId, n: i64) -> String {
        let mut s = String::new();
        self.text_rec(b, P_POW + 1, &mut s);
        if n != 1 {
            s.push_str(&format!("^{n}"));
        }
        s
    }

    /// `(is_negative, text of the absolute value)` of a term, for sums and products.
    fn negated_text(&self, t: ExprId) -> (bool, String) {
        let fs = self.factors(t);
        let (coeff, rest): (BigRational, &[ExprId]) = match self.node(fs[0]) {
            Node::Num(r) if fs.len() > 1 => (r.clone(), &fs[1..]),
            Node::Num(r) => {
                return (r.is_negative(), rat_text(&r.abs()));
            }
            _ => (BigRational::one(), &fs[..]),
        };
        let neg = coeff.is_negative();
        let c = coeff.abs();
        let mut num: Vec<String> = Vec::new();
        let mut den: Vec<String> = Vec::new();
        if !c.is_one() {
            num.push(rat_text(&c));
        }
        for &f in rest {
            match self.node(f) {
                Node::Pow(b, n) if *n < 0 && self.as_num(*b).is_none() => {
                    den.push(self.pow_text(*b, -*n));
                }
                _ => {
                    let mut s = String::new();
                    self.text_rec(f, P_MUL, &mut s);
                    num.push(s);
                }
            }
        }
        let mut s = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("*")
        };
        if !den.is_empty() {
            s.push('/');
            if den.len() > 1 {
                s.push_str(&format!("({})", den.join("*")));
            } else {
                s.push_str(&den[0]);
            }
        }
        (neg, s)
    }

    // ----- LaTeX ----------------------------------------------------------------------------

    fn atom_latex(&self, a: Atom) -> String {
        let name = |v: &Vec<Name>, i: u32, p: &str| {
            v.get(i as usize)
                .map(latex_name)
                .unwrap_or_else(|| format!("{p}_{{{i}}}"))
        };
        let dotted = |s: String, order: u8| match order {
            0 => s,
            1 => format!("\\dot{{{s}}}"),
            2 => format!("\\ddot{{{s}}}"),
            3 => format!("\\dddot{{{s}}}"),
            n => format!("{s}^{{({n})}}"),
        };
        match a {
            Atom::Param(i) => name(&self.names.params, i, "p"),
            Atom::Coord { index, order } => {
                let n = self.names.coords.get(index as usize);
                match n {
                    Some(n) => {
                        let base = latex_ident(&n.base);
                        let idx: Vec<String> = n.indices.iter().map(|i| i.to_string()).collect();
                        let d = dotted(base, order);
                        if idx.is_empty() {
                            d
                        } else {
                            format!("{d}_{{{}}}", idx.join(","))
                        }
                    }
                    None => dotted(format!("q_{{{index}}}"), order),
                }
            }
            Atom::Prescribed { index, order } => {
                let n = self.names.prescribed.get(index as usize);
                match n {
                    Some(n) => {
                        let base = latex_ident(&n.base);
                        let idx: Vec<String> = n.indices.iter().map(|i| i.to_string()).collect();
                        let d = dotted(base, order);
                        if idx.is_empty() {
                            d
                        } else {
                            format!("{d}_{{{}}}", idx.join(","))
                        }
                    }
                    None => dotted(format!("u_{{{index}}}"), order),
                }
            }
            Atom::Time => "t".to_string(),
            Atom::Input(i) => match self.names.inputs.get(i as usize) {
                Some(n) if n.indices.is_empty() => latex_ident(&n.base),
                Some(n) => {
                    let idx: Vec<String> = n.indices.iter().map(|i| i.to_string()).collect();
                    format!("{}_{{{}}}", latex_ident(&n.base), idx.join(","))
                }
                None => format!(r"\mathrm{{in}}_{{{i}}}"),
            },
            Atom::Var(i) => latex_ident(&self.atom_name(Atom::Var(i))),
            Atom::ModalIntegral(i) => format!("\\mathcal{{I}}_{{{}}}", i + 1),
        }
    }

    /// The LaTeX form of `e` (math mode, no delimiters).
    pub fn latex(&self, e: ExprId) -> String {
        self.latex_rec(e, 0)
    }

    fn latex_rec(&self, e: ExprId, ctx_prec: u8) -> String {
        match self.node(e) {
            Node::Num(r) => {
                let s = if r.is_integer() {
                    r.numer().to_string()
                } else {
                    let sign = if r.is_negative() { "-" } else { "" };
                    format!("{sign}\\frac{{{}}}{{{}}}", r.numer().abs(), r.denom())
                };
                if r.is_negative() && ctx_prec > 0 {
                    format!("\\left({s}\\right)")
                } else {
                    s
                }
            }
            Node::Atom(a) => self.atom_latex(*a),
            Node::Add(ts) => {
                let mut s = String::new();
                for (i, &t) in ts.iter().enumerate() {
                    let (neg, body) = self.latex_term(t);
                    if i == 0 {
                        if neg {
                            s.push('-');
                        }
                    } else {
                        s.push_str(if neg { " - " } else { " + " });
                    }
                    s.push_str(&body);
                }
                if ctx_prec > P_ADD {
                    format!("\\left({s}\\right)")
                } else {
                    s
                }
            }
            Node::Mul(_) | Node::Pow(..) => {
                let (neg, body) = self.latex_term(e);
                let s = if neg { format!("-{body}") } else { body };
                if (neg && ctx_prec > 0) || ctx_prec > P_MUL {
                    format!("\\left({s}\\right)")
                } else {
                    s
                }
            }
            Node::Func(f, a) => {
                let arg = self.latex_rec(*a, 0);
                match f {
                    super::Func::Sqrt => format!("\\sqrt{{{arg}}}"),
                    _ => format!("\\{}\\left({arg}\\right)", f.name()),
                }
            }
            Node::Basis {
                family,
                mode,
                deriv,
                arg,
            } => {
                let base = latex_ident(&self.basis_name(*family));
                let primes = if *deriv <= 3 {
                    "'".repeat(*deriv as usize)
                } else {
                    format!("^{{({deriv})}}")
                };
                format!(
                    "{base}_{{{mode}}}{primes}\\left({}\\right)",
                    self.latex_rec(*arg, 0)
                )
            }
            Node::Integral { var, lo, hi, body } => format!(
                "\\int_{{{}}}^{{{}}} {} \\, d{}",
                self.latex_rec(*lo, 0),
                self.latex_rec(*hi, 0),
                self.latex_rec(*body, P_MUL),
                self.atom_latex(Atom::Var(*var))
            ),
        }
    }

    fn latex_pow(&self, b: ExprId, n: i64) -> String {
        let base = self.latex_rec(b, P_POW + 1);
        if n == 1 {
            base
        } else {
            format!("{base}^{{{n}}}")
        }
    }

    fn latex_term(&self, t: ExprId) -> (bool, String) {
        let fs = self.factors(t);
        let (coeff, rest): (BigRational, &[ExprId]) = match self.node(fs[0]) {
            Node::Num(r) if fs.len() > 1 => (r.clone(), &fs[1..]),
            Node::Num(r) => return (r.is_negative(), self.latex_rec(fs[0], 0).replace('-', "")),
            _ => (BigRational::one(), &fs[..]),
        };
        let neg = coeff.is_negative();
        let c = coeff.abs();
        let mut num: Vec<String> = Vec::new();
        let mut den: Vec<String> = Vec::new();
        for &f in rest {
            match self.node(f) {
                Node::Pow(b, n) if *n < 0 => den.push(self.latex_pow(*b, -*n)),
                Node::Pow(b, n) => num.push(self.latex_pow(*b, *n)),
                _ => num.push(self.latex_rec(f, P_MUL)),
            }
        }
        let cn = c.numer().to_string();
        let cd = c.denom().to_string();
        let body = num.join(" ");
        let s = if den.is_empty() {
            match (c.is_one(), c.is_integer()) {
                (true, _) => body,
                (false, true) => format!("{cn} {body}"),
                (false, false) => format!("\\frac{{{cn}}}{{{cd}}} {body}"),
            }
        } else {
            let top = if c.numer().is_one() && !body.is_empty() {
                body
            } else if body.is_empty() {
                cn
            } else {
                format!("{cn} {body}")
            };
            let mut bottom = den.join(" ");
            if !c.denom().is_one() {
                bottom = format!("{cd} {bottom}");
            }
            format!("\\frac{{{top}}}{{{bottom}}}")
        };
        (neg, s)
    }
}
