//! The C header of a model's library, written from the model's tables.
//!
//! Why not cbindgen: the exported functions are defined by the [`export_c!`](crate::export_c)
//! macro, and cbindgen reads source, not macro expansions (it expands macros only through
//! nightly rustc); and the useful part of the header — the index of every parameter,
//! coordinate, prescribed slot and modal integral, with units and docs — is in the model's
//! tables, not in any Rust signature. So the header is printed here, deterministically, from
//! the same tables the library is built from ([`CModelInfo::of`] for a compiled model, the
//! command line's for a derived one: both give the same bytes, tested).

use std::fmt::Write as _;

use flexdyn_runtime::{GeneratedModel, Quantity};

use crate::wrapper::Status;

/// A named quantity: flattened name, unit as written, doc string.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Named {
    /// `delta_1_2`, `m`.
    pub name: String,
    /// The unit as written (`N/m`), empty when none.
    pub unit: String,
    /// The doc string, empty when none.
    pub doc: String,
}

impl From<&Quantity> for Named {
    fn from(q: &Quantity) -> Self {
        Self {
            name: q.name.into(),
            unit: q.unit.into(),
            doc: q.doc.into(),
        }
    }
}

/// What the header needs of a model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CModelInfo {
    /// The model's name: the prefix of every function.
    pub name: String,
    /// Its description, empty when none.
    pub description: String,
    /// Parameters, in declaration order.
    pub params: Vec<Named>,
    /// Generalized coordinates, in the order of `q`.
    pub coords: Vec<Named>,
    /// Prescribed coordinates, in declaration order.
    pub prescribed: Vec<Named>,
    /// Modal integrals, in table order.
    pub integrals: Vec<String>,
}

impl CModelInfo {
    /// The information of a compiled model.
    pub fn of<M: GeneratedModel<N, P>, const N: usize, const P: usize>() -> Self {
        Self {
            name: M::NAME.into(),
            description: M::DESCRIPTION.into(),
            params: M::PARAMETERS.iter().map(Named::from).collect(),
            coords: M::COORDINATE_QUANTITIES.iter().map(Named::from).collect(),
            prescribed: M::PRESCRIBED_QUANTITIES.iter().map(Named::from).collect(),
            integrals: M::INTEGRALS.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// The exported name of function `what` (`new`, `mass`, …).
    pub fn function(&self, what: &str) -> String {
        format!("{}_{what}", self.name)
    }
}

/// Text safe inside a C block comment.
fn comment(s: &str) -> String {
    s.replace("*/", "* /").replace(['\n', '\r'], " ")
}

fn describe(n: &Named) -> (String, String) {
    let mut s = n.name.clone();
    if !n.unit.is_empty() {
        s += &format!(" [{}]", n.unit);
    }
    if !n.doc.is_empty() {
        s += &format!(": {}", n.doc);
    }
    (n.name.clone(), comment(&s))
}

/// The header `<name>.h`.
pub fn header(info: &CModelInfo) -> String {
    let name = &info.name;
    let up = name.to_uppercase();
    let n = info.coords.len();
    let p = info.prescribed.len();
    let mut h = String::new();
    let w = &mut h;
    let _ = writeln!(
        w,
        "/* {name}.h: C interface of the flexdyn model `{name}`{}.\n \
         * Written by `flexdyn emit-c`; do not edit (it is rewritten from the model).\n \
         *\n \
         * The equations of motion are M(t, q) q'' = rhs(t, q, q', p), with q the {n}\n \
         * generalized coordinates and p the prescribed motion: {p} value(s), then their\n \
         * rates, then their accelerations (an array of {} doubles; NULL with length 0\n \
         * when the model prescribes nothing).\n \
         *\n \
         * Every function but _free and _last_error returns a status code: FLEXDYN_OK (0)\n \
         * or one of the FLEXDYN_ERROR_* codes below, with a message from\n \
         * {name}_last_error(). Ownership and lifetimes:\n \
         *  - a handle from {name}_new belongs to the caller until {name}_free (once);\n \
         *    the library keeps no pointer to any array passed in;\n \
         *  - a handle is not changed by evaluations, so one handle may be evaluated on\n \
         *    several threads at once;\n \
         *  - the message of {name}_last_error is owned by the library, never NULL, and\n \
         *    valid until the next failing call on the same thread; copy it to keep it.\n \
         */",
        if info.description.is_empty() {
            String::new()
        } else {
            format!(" ({})", comment(&info.description))
        },
        3 * p
    );
    let _ = writeln!(w, "#ifndef FLEXDYN_{up}_H\n#define FLEXDYN_{up}_H\n");
    let _ = writeln!(w, "#include <stddef.h>\n#include <stdint.h>\n");
    let _ = writeln!(w, "#ifdef __cplusplus\nextern \"C\" {{\n#endif\n");
    let _ = writeln!(
        w,
        "/* Status codes, the same in every flexdyn model's header. */\n\
         #ifndef FLEXDYN_STATUS_CODES\n#define FLEXDYN_STATUS_CODES"
    );
    for (s, cname, meaning) in Status::ALL {
        let _ = writeln!(w, "#define {cname} {} /* {meaning} */", s as i32);
    }
    let _ = writeln!(w, "#endif\n");
    let _ = writeln!(
        w,
        "/* Sizes. */\n\
         #define {up}_N {n} /* generalized coordinates: length of q, qd, rhs, accelerations */\n\
         #define {up}_P {p} /* prescribed coordinates: the p array has 3 * {up}_P values */\n\
         #define {up}_NUM_PARAMS {} /* length of the params array of {name}_new */\n\
         #define {up}_NUM_INTEGRALS {} /* length of the integrals array of {name}_new */\n",
        info.params.len(),
        info.integrals.len()
    );
    let mut list = |title: &str, tag: &str, items: Vec<(String, String)>| {
        if items.is_empty() {
            return;
        }
        let _ = writeln!(w, "/* {title} */");
        for (k, (id, text)) in items.iter().enumerate() {
            let _ = writeln!(w, "#define {up}_{tag}_{id} {k} /* {text} */");
        }
        let _ = writeln!(w);
    };
    list(
        "Parameters: indices into the params array of _new.",
        "PARAM",
        info.params.iter().map(describe).collect(),
    );
    list(
        "Generalized coordinates: indices into q, qd, rhs and accelerations.",
        "COORD",
        info.coords.iter().map(describe).collect(),
    );
    list(
        "Prescribed coordinates: index k is the value, k + P the rate, k + 2P the acceleration in p.",
        "PRESCRIBED",
        info.prescribed.iter().map(describe).collect(),
    );
    list(
        "Modal integrals: indices into the integrals array of _new.",
        "INTEGRAL",
        info.integrals
            .iter()
            .map(|i| (i.clone(), i.clone()))
            .collect(),
    );
    let _ = writeln!(
        w,
        "/* The model for one set of values (opaque). */\n\
         typedef struct {name}_model {name}_model;\n"
    );
    let _ = writeln!(
        w,
        "/* Builds the model: params holds {up}_NUM_PARAMS values and integrals\n \
         * {up}_NUM_INTEGRALS values (the modal integrals of the model's basis functions,\n \
         * computed by the caller for its mode shapes), each in the order of the indices\n \
         * above; or integrals NULL with 0: the library computes them from the parameters\n \
         * (the 3-RPR link's clamped-clamped modes from L, rho1, rhoI, EI, KAG; a model\n \
         * whose bases have no such recipe gets FLEXDYN_ERROR_MODEL; a model without bases\n \
         * has no integrals). Every constant part is computed here once.\n \
         * On success *out is the new handle; on failure *out is NULL. */\n\
         int32_t {name}_new(const double *params, size_t n_params, const double *integrals,\n    \
         size_t n_integrals, {name}_model **out);\n"
    );
    let _ = writeln!(
        w,
        "/* Frees a handle from {name}_new; NULL is ignored. */\n\
         void {name}_free({name}_model *model);\n"
    );
    let _ = writeln!(
        w,
        "/* The mass matrix M(t, q), row-major: out holds n_out = {up}_N * {up}_N values.\n \
         * q holds n_q = {up}_N values, p holds n_p = 3 * {up}_P. */\n\
         int32_t {name}_mass(const {name}_model *model, double t, const double *q, size_t n_q,\n    \
         const double *p, size_t n_p, double *out, size_t n_out);\n"
    );
    let _ = writeln!(
        w,
        "/* The right-hand side of M q'' = rhs, that is F - K0 q - K(t) q - N a_p - C:\n \
         * q and qd hold n_q = {up}_N values each, out n_out = {up}_N. */\n\
         int32_t {name}_rhs(const {name}_model *model, double t, const double *q,\n    \
         const double *qd, size_t n_q, const double *p, size_t n_p, double *out, size_t n_out);\n"
    );
    let _ = writeln!(
        w,
        "/* The accelerations q'' = M^-1 rhs (Cholesky; FLEXDYN_ERROR_SINGULAR_MASS when M is\n \
         * not positive definite). Arrays as for {name}_rhs. */\n\
         int32_t {name}_accelerations(const {name}_model *model, double t, const double *q,\n    \
         const double *qd, size_t n_q, const double *p, size_t n_p, double *out, size_t n_out);\n"
    );
    let _ = writeln!(
        w,
        "/* The kinetic energy T into *kinetic and the potential energy V into *potential,\n \
         * in joules. Arrays as for {name}_rhs. */\n\
         int32_t {name}_energy(const {name}_model *model, double t, const double *q,\n    \
         const double *qd, size_t n_q, const double *p, size_t n_p, double *kinetic,\n    \
         double *potential);\n"
    );
    let _ = writeln!(
        w,
        "/* The message of the last failed call on this thread, naming the function; an\n \
         * empty string when none failed yet. Never NULL. */\n\
         const char *{name}_last_error(void);\n"
    );
    let _ = writeln!(
        w,
        "#ifdef __cplusplus\n}}\n#endif\n\n#endif /* FLEXDYN_{up}_H */"
    );
    h
}
