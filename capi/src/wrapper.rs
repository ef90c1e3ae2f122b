//! The C library's operations in safe Rust, generic over the model.
//!
//! The boundary ([`crate::abi`]) turns the caller's pointers into slices and hands them here;
//! every length, every non-finite number and every refusal of the model becomes a [`CError`]
//! with a [`Status`] code and a sentence, so the C side sees a code and a message, never a
//! panic or a silently wrong answer.

use flexdyn_runtime::basis::recipe::{FromParamsError, model_from_params};
use flexdyn_runtime::nalgebra::{SMatrix, SVector};
use flexdyn_runtime::{BuildError, DynamicsError, GeneratedModel, Prescribed};

/// The status codes every exported function returns (`FLEXDYN_OK` … in the header).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Success.
    Ok = 0,
    /// A pointer that must not be null was null.
    NullPointer = 1,
    /// An array length does not match the model.
    Length = 2,
    /// A parameter or modal integral value was refused (not finite, or link values that
    /// give no mode shapes).
    Parameter = 3,
    /// The mass matrix has no Cholesky factor (singular or not positive definite).
    SingularMass = 4,
    /// An input or a result is NaN or infinite.
    NonFinite = 5,
    /// The model could not be built from the values (for example a constant mass matrix that
    /// is not positive definite), or its integrals were left to the library and its bases
    /// have no shape recipe.
    Model = 6,
    /// An internal error (a panic, caught at the boundary); please report it.
    Internal = 7,
}

impl Status {
    /// Every code with its header name and meaning, in order (the header is written from
    /// this table).
    pub const ALL: [(Status, &'static str, &'static str); 8] = [
        (Status::Ok, "FLEXDYN_OK", "success"),
        (
            Status::NullPointer,
            "FLEXDYN_ERROR_NULL_POINTER",
            "a pointer that must not be NULL was NULL",
        ),
        (
            Status::Length,
            "FLEXDYN_ERROR_LENGTH",
            "an array length does not match the model",
        ),
        (
            Status::Parameter,
            "FLEXDYN_ERROR_PARAMETER",
            "a parameter or modal integral value is not finite, or link values give no mode shapes",
        ),
        (
            Status::SingularMass,
            "FLEXDYN_ERROR_SINGULAR_MASS",
            "the mass matrix is not symmetric positive definite",
        ),
        (
            Status::NonFinite,
            "FLEXDYN_ERROR_NON_FINITE",
            "an input or a result is NaN or infinite",
        ),
        (
            Status::Model,
            "FLEXDYN_ERROR_MODEL",
            "the model refused the values (for example a constant mass that is not positive definite), or has bases with no shape recipe",
        ),
        (
            Status::Internal,
            "FLEXDYN_ERROR_INTERNAL",
            "an internal error (a caught panic); please report it",
        ),
    ];
}

/// A failed call: its code and the message `*_last_error` returns.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CError {
    /// The status code returned.
    pub status: Status,
    /// What went wrong and what to do, in a sentence.
    pub message: String,
}

impl CError {
    /// An error of `status` with `message`.
    pub fn new(status: Status, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }
}

impl From<DynamicsError> for CError {
    fn from(e: DynamicsError) -> Self {
        let status = match e {
            DynamicsError::SingularMass { .. } => Status::SingularMass,
            DynamicsError::ConstantMassNotPositiveDefinite => Status::Model,
            DynamicsError::NonFinite { .. } => Status::NonFinite,
        };
        CError::new(status, e.to_string())
    }
}

fn names(list: impl IntoIterator<Item = &'static str>) -> String {
    let v: Vec<&str> = list.into_iter().collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// Checks that `what` has `want` values.
fn length(what: &str, got: usize, want: usize, of: &str) -> Result<(), CError> {
    if got == want {
        Ok(())
    } else {
        Err(CError::new(
            Status::Length,
            format!("{what} has length {got}, but the model needs {want} ({of})"),
        ))
    }
}

fn finite(what: &str, names: &[&str], values: &[f64]) -> Result<(), CError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => Err(CError::new(
            Status::NonFinite,
            format!(
                "{what}[{k}] ({}) is {}; every input must be a finite number",
                names.get(k).copied().unwrap_or("?"),
                values[k]
            ),
        )),
    }
}

/// Builds the model from parameter values and modal integral values, each in the model's
/// table order (`M::PARAMETERS`, `M::INTEGRALS`). No integrals (an empty slice) for a model
/// that has some: they are computed from the parameters, by the runtime's shape recipe
/// (`model_from_params`, the FMU's way), so any model with that recipe needs parameters only.
///
/// # Errors
/// A wrong length, a non-finite value (naming the parameter), link values the mode shapes
/// refuse, bases without a recipe (`Status::Model`), or the model's refusal.
pub fn build<M: GeneratedModel<N, P>, const N: usize, const P: usize>(
    params: &[f64],
    integrals: &[f64],
) -> Result<M, CError> {
    let pnames: Vec<&'static str> = M::PARAMETERS.iter().map(|q| q.name).collect();
    length(
        "params",
        params.len(),
        pnames.len(),
        &format!("parameters {}", names(pnames.iter().copied())),
    )?;
    // No integrals given for a model that has some: computed here from the parameters.
    let computed = integrals.is_empty() && !M::INTEGRALS.is_empty();
    if !computed {
        length(
            "integrals",
            integrals.len(),
            M::INTEGRALS.len(),
            &format!(
                "modal integrals {}, or none to compute them from the parameters",
                names(M::INTEGRALS.iter().copied())
            ),
        )?;
    }
    let bad = |kind: &str, list: &[&str], values: &[f64]| -> Result<(), CError> {
        match values.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(k) => Err(CError::new(
                Status::Parameter,
                format!(
                    "{kind} `{}` (index {k}) is {}; give a finite value",
                    list[k], values[k]
                ),
            )),
        }
    };
    bad("parameter", &pnames, params)?;
    bad("modal integral", M::INTEGRALS, integrals)?;
    let by_name = |list: &[&str], values: &[f64], n: &str| {
        list.iter().position(|x| *x == n).map(|k| values[k])
    };
    if computed {
        return match model_from_params::<M, N, P>(|n| by_name(&pnames, params, n)) {
            Ok((m, _)) => Ok(m),
            Err(FromParamsError::Build(BuildError::Model(e))) => Err(e.into()),
            Err(e @ FromParamsError::Recipe(_)) => Err(CError::new(Status::Model, e.to_string())),
            Err(e) => Err(CError::new(Status::Parameter, e.to_string())),
        };
    }
    let p = M::params_from_lookup(|n| by_name(&pnames, params, n))
        .map_err(|e| CError::new(Status::Parameter, e.to_string()))?;
    let i = M::integrals_from_lookup(|n| by_name(M::INTEGRALS, integrals, n))
        .map_err(|e| CError::new(Status::Parameter, e.to_string()))?;
    Ok(M::build(p, i)?)
}

/// One evaluation point: time, coordinates, velocities and the prescribed motion, checked.
struct Point<const N: usize, const P: usize> {
    t: f64,
    q: SVector<f64, N>,
    qd: SVector<f64, N>,
    p: Prescribed<P>,
}

fn point<M: GeneratedModel<N, P>, const N: usize, const P: usize>(
    t: f64,
    q: &[f64],
    qd: Option<&[f64]>,
    p: &[f64],
) -> Result<Point<N, P>, CError> {
    let coords = names(M::COORDINATES);
    length("q", q.len(), N, &format!("coordinates {coords}"))?;
    if !t.is_finite() {
        return Err(CError::new(
            Status::NonFinite,
            format!("the time t is {t}; it must be a finite number"),
        ));
    }
    finite("q", &M::COORDINATES, q)?;
    let qd_vec = match qd {
        Some(qd) => {
            length("qd", qd.len(), N, &format!("velocities of {coords}"))?;
            finite("qd", &M::COORDINATES, qd)?;
            SVector::from_column_slice(qd)
        }
        None => SVector::zeros(),
    };
    length(
        "p",
        p.len(),
        3 * P,
        &format!(
            "values, then rates, then accelerations of the prescribed coordinates {}",
            names(M::PRESCRIBED)
        ),
    )?;
    let slot_names: Vec<&str> = M::PRESCRIBED.iter().copied().cycle().take(3 * P).collect();
    finite("p", &slot_names, p)?;
    Ok(Point {
        t,
        q: SVector::from_column_slice(q),
        qd: qd_vec,
        p: Prescribed {
            value: SVector::from_column_slice(&p[..P]),
            rate: SVector::from_column_slice(&p[P..2 * P]),
            accel: SVector::from_column_slice(&p[2 * P..]),
        },
    })
}

fn result_finite(what: &str, t: f64, values: &[f64]) -> Result<(), CError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => Err(CError::new(
            Status::NonFinite,
            format!(
                "{what}[{k}] is {} at t = {t} s; check the state and the parameter values",
                values[k]
            ),
        )),
    }
}

/// The mass matrix `M(t, q)`, row-major into `out` (N·N values).
///
/// # Errors
/// Wrong lengths, non-finite inputs or results.
pub fn mass<M: GeneratedModel<N, P>, const N: usize, const P: usize>(
    model: &M,
    t: f64,
    q: &[f64],
    p: &[f64],
    out: &mut [f64],
) -> Result<(), CError> {
    let x = point::<M, N, P>(t, q, None, p)?;
    length(
        "out",
        out.len(),
        N * N,
        "the N·N entries of the mass matrix",
    )?;
    let m: SMatrix<f64, N, N> = model.mass(x.t, &x.q, &x.p);
    for i in 0..N {
        for j in 0..N {
            out[i * N + j] = m[(i, j)];
        }
    }
    result_finite("the mass matrix (row-major)", t, out)
}

/// The right-hand side of `M q̈ = rhs` into `out` (N values).
///
/// # Errors
/// Wrong lengths, non-finite inputs or results.
pub fn rhs<M: GeneratedModel<N, P>, const N: usize, const P: usize>(
    model: &M,
    t: f64,
    q: &[f64],
    qd: &[f64],
    p: &[f64],
    out: &mut [f64],
) -> Result<(), CError> {
    let x = point::<M, N, P>(t, q, Some(qd), p)?;
    length("out", out.len(), N, "one value per coordinate")?;
    out.copy_from_slice(model.rhs(x.t, &x.q, &x.qd, &x.p).as_slice());
    result_finite("the right-hand side", t, out)
}

/// The accelerations `q̈` into `out` (N values).
///
/// # Errors
/// Wrong lengths, non-finite inputs, a singular mass matrix, non-finite accelerations.
pub fn accelerations<M: GeneratedModel<N, P>, const N: usize, const P: usize>(
    model: &M,
    t: f64,
    q: &[f64],
    qd: &[f64],
    p: &[f64],
    out: &mut [f64],
) -> Result<(), CError> {
    let x = point::<M, N, P>(t, q, Some(qd), p)?;
    length("out", out.len(), N, "one value per coordinate")?;
    let a = model.accelerations(x.t, &x.q, &x.qd, &x.p)?;
    out.copy_from_slice(a.as_slice());
    result_finite("the accelerations", t, out)
}

/// The kinetic and potential energy `(T, V)`.
///
/// # Errors
/// Wrong lengths, non-finite inputs or results.
pub fn energy<M: GeneratedModel<N, P>, const N: usize, const P: usize>(
    model: &M,
    t: f64,
    q: &[f64],
    qd: &[f64],
    p: &[f64],
) -> Result<(f64, f64), CError> {
    let x = point::<M, N, P>(t, q, Some(qd), p)?;
    let (k, v) = model.energy(x.t, &x.q, &x.qd, &x.p);
    result_finite("the energies (T, V)", t, &[k, v])?;
    Ok((k, v))
}
