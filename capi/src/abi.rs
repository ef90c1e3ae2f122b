//! The C boundary: every `unsafe` of the C library is in this module.
//!
//! [`export_c!`](crate::export_c) defines a model's exported functions (`<model>_new`,
//! `_free`, `_mass`, `_rhs`, `_accelerations`, `_energy`, `_last_error`); each forwards to a
//! generic function of [`Api`] here, which checks every pointer for null, turns pointer and
//! length into a slice, runs the safe [`crate::wrapper`] function inside `catch_unwind` (no
//! panic crosses the boundary) and returns a [`Status`] code.
//!
//! Errors: a failing call returns a non-zero code and stores its message in a thread-local
//! buffer; `<model>_last_error()` returns it. Ownership and lifetimes:
//! - a handle from `<model>_new` is owned by the caller until it passes it to `<model>_free`
//!   (once); the library keeps no reference to the input arrays;
//! - a handle is immutable after `_new`: evaluations take it as `const` and may run on
//!   several threads at once;
//! - the message pointer is owned by the library, never NULL, and valid until the next
//!   failing call on the same thread (or the thread's end); copy it to keep it.

use std::cell::RefCell;
use std::ffi::{CString, c_char, c_void};
use std::marker::PhantomData;
use std::panic::{AssertUnwindSafe, catch_unwind};

use flexdyn_runtime::GeneratedModel;

use crate::wrapper::{self, CError, Status};

thread_local! {
    /// The message of the last failed call on this thread.
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Stores `message`, prefixed by the function's name, as this thread's last error.
fn store(function: &str, message: &str) {
    // An interior NUL (never produced by this crate's messages) is replaced, not a failure.
    let text = format!("{function}: {message}").replace('\0', " ");
    let c = CString::new(text).unwrap_or_default();
    let _ = LAST_ERROR.try_with(|e| *e.borrow_mut() = c);
}

/// Runs `f` inside `catch_unwind`; an error or a panic is stored and returned as its code.
fn guard(function: &str, f: impl FnOnce() -> Result<(), CError>) -> i32 {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => Status::Ok as i32,
        Ok(Err(e)) => {
            store(function, &e.message);
            e.status as i32
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            store(
                function,
                &format!("internal error (a panic: {what}); please report it"),
            );
            Status::Internal as i32
        }
    }
}

fn null(what: &str) -> CError {
    CError::new(
        Status::NullPointer,
        format!("`{what}` is NULL; pass a valid pointer"),
    )
}

/// The slice behind `ptr` and `len`; a null pointer is the empty slice when `len` is 0 (so
/// a model with no prescribed coordinates or no integrals takes NULL, 0) and an error
/// otherwise.
///
/// # Safety
/// A non-null `ptr` points to `len` initialised `f64`s that stay valid and unmodified for
/// `'a`.
unsafe fn slice<'a>(ptr: *const f64, len: usize, what: &str) -> Result<&'a [f64], CError> {
    if ptr.is_null() {
        return if len == 0 { Ok(&[]) } else { Err(null(what)) };
    }
    // SAFETY: non-null, and the caller guarantees `len` readable values for `'a`.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// The mutable slice behind `ptr` and `len` (null is an error: every output has values).
///
/// # Safety
/// A non-null `ptr` points to `len` writable `f64`s, not aliased by any other argument,
/// valid for `'a`.
unsafe fn slice_mut<'a>(ptr: *mut f64, len: usize, what: &str) -> Result<&'a mut [f64], CError> {
    if ptr.is_null() {
        return Err(null(what));
    }
    // SAFETY: non-null, and the caller guarantees `len` writable, unaliased values for `'a`.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

/// The model behind a handle.
///
/// # Safety
/// A non-null `h` is a handle that `Api::<M, N, P>::create` returned and `free` has not freed.
unsafe fn model<'a, M>(h: *const c_void) -> Result<&'a M, CError> {
    if h.is_null() {
        return Err(null("model"));
    }
    // SAFETY: by the caller's guarantee `h` came from `Box::<M>::into_raw` in `new` and is
    // still live; only shared references are ever made from it.
    Ok(unsafe { &*(h as *const M) })
}

/// The generic implementation of one model's exported functions.
pub struct Api<M, const N: usize, const P: usize>(PhantomData<M>);

impl<M: GeneratedModel<N, P>, const N: usize, const P: usize> Api<M, N, P> {
    /// `<model>_new`: builds the model; `*out` receives the handle (NULL on failure).
    ///
    /// # Safety
    /// `params` holds `n_params` values and `integrals` `n_integrals` values (or is NULL with
    /// 0); `out` is NULL or points to writable storage for one pointer.
    pub unsafe fn create(
        function: &str,
        params: *const f64,
        n_params: usize,
        integrals: *const f64,
        n_integrals: usize,
        out: *mut *mut c_void,
    ) -> i32 {
        guard(function, || {
            if out.is_null() {
                return Err(null("out"));
            }
            // SAFETY: `out` is non-null and writable by the caller's guarantee.
            unsafe { out.write(std::ptr::null_mut()) };
            // SAFETY: the caller guarantees the lengths of `params` and `integrals`.
            let (p, i) = unsafe {
                (
                    slice(params, n_params, "params")?,
                    slice(integrals, n_integrals, "integrals")?,
                )
            };
            let m: M = wrapper::build::<M, N, P>(p, i)?;
            let h = Box::into_raw(Box::new(m)) as *mut c_void;
            // SAFETY: as above.
            unsafe { out.write(h) };
            Ok(())
        })
    }

    /// `<model>_free`: frees a handle; NULL is ignored.
    ///
    /// # Safety
    /// `h` is NULL or a live handle of this model, not used again afterwards.
    pub unsafe fn free(h: *mut c_void) {
        if h.is_null() {
            return;
        }
        // SAFETY: `h` came from `Box::<M>::into_raw` in `new` and is freed only here, once.
        let b = unsafe { Box::from_raw(h as *mut M) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(b)));
    }

    /// `<model>_mass`.
    ///
    /// # Safety
    /// `h` as in [`Api::create`]'s output; each array holds the number of values its length
    /// argument states (or is NULL).
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn mass(
        function: &str,
        h: *const c_void,
        t: f64,
        q: *const f64,
        n_q: usize,
        p: *const f64,
        n_p: usize,
        out: *mut f64,
        n_out: usize,
    ) -> i32 {
        guard(function, || {
            // SAFETY: the caller guarantees the handle and the arrays with their lengths.
            let (m, q, p, out) = unsafe {
                (
                    model::<M>(h)?,
                    slice(q, n_q, "q")?,
                    slice(p, n_p, "p")?,
                    slice_mut(out, n_out, "out")?,
                )
            };
            wrapper::mass::<M, N, P>(m, t, q, p, out)
        })
    }

    /// `<model>_rhs` (`accel = false`) and `<model>_accelerations` (`accel = true`).
    ///
    /// # Safety
    /// As [`Api::mass`]; `qd` holds `n_q` values.
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn vector(
        function: &str,
        accel: bool,
        h: *const c_void,
        t: f64,
        q: *const f64,
        qd: *const f64,
        n_q: usize,
        p: *const f64,
        n_p: usize,
        out: *mut f64,
        n_out: usize,
    ) -> i32 {
        guard(function, || {
            // SAFETY: the caller guarantees the handle and the arrays with their lengths.
            let (m, q, qd, p, out) = unsafe {
                (
                    model::<M>(h)?,
                    slice(q, n_q, "q")?,
                    slice(qd, n_q, "qd")?,
                    slice(p, n_p, "p")?,
                    slice_mut(out, n_out, "out")?,
                )
            };
            if accel {
                wrapper::accelerations::<M, N, P>(m, t, q, qd, p, out)
            } else {
                wrapper::rhs::<M, N, P>(m, t, q, qd, p, out)
            }
        })
    }

    /// `<model>_energy`: `*kinetic = T`, `*potential = V`.
    ///
    /// # Safety
    /// As [`Api::vector`]; `kinetic` and `potential` are NULL or writable.
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn energy(
        function: &str,
        h: *const c_void,
        t: f64,
        q: *const f64,
        qd: *const f64,
        n_q: usize,
        p: *const f64,
        n_p: usize,
        kinetic: *mut f64,
        potential: *mut f64,
    ) -> i32 {
        guard(function, || {
            // SAFETY: the caller guarantees the handle and the arrays with their lengths.
            let (m, q, qd, p) = unsafe {
                (
                    model::<M>(h)?,
                    slice(q, n_q, "q")?,
                    slice(qd, n_q, "qd")?,
                    slice(p, n_p, "p")?,
                )
            };
            if kinetic.is_null() {
                return Err(null("kinetic"));
            }
            if potential.is_null() {
                return Err(null("potential"));
            }
            let (k, v) = wrapper::energy::<M, N, P>(m, t, q, qd, p)?;
            // SAFETY: both non-null and writable by the caller's guarantee.
            unsafe {
                kinetic.write(k);
                potential.write(v);
            }
            Ok(())
        })
    }
}

/// `<model>_last_error`: the message of the last failed call on this thread (empty when
/// none failed yet); never NULL, valid until the next failing call on this thread.
pub fn last_error() -> *const c_char {
    static EMPTY: &[u8; 1] = b"\0";
    catch_unwind(|| LAST_ERROR.try_with(|e| e.borrow().as_ptr()).ok())
        .ok()
        .flatten()
        .unwrap_or(EMPTY.as_ptr() as *const c_char)
}

/// Defines the exported C functions of one generated model.
///
/// ```ignore
/// flexdyn_capi::export_c!(model::Model, model::N, model::P;
///     new = m_new, free = m_free, mass = m_mass, rhs = m_rhs,
///     accelerations = m_accelerations, energy = m_energy, last_error = m_last_error);
/// ```
///
/// Written into the library crate by `flexdyn emit-c`, which also writes the header that
/// declares these functions ([`crate::header`]).
#[macro_export]
macro_rules! export_c {
    ($model:ty, $n:expr, $p:expr;
     new = $new:ident, free = $free:ident, mass = $mass:ident, rhs = $rhs:ident,
     accelerations = $acc:ident, energy = $energy:ident, last_error = $err:ident $(,)?) => {
        type __Api = $crate::abi::Api<$model, { $n }, { $p }>;

        /// See the header.
        #[unsafe(no_mangle)]
        #[allow(clippy::missing_safety_doc)]
        pub unsafe extern "C" fn $new(
            params: *const f64,
            n_params: usize,
            integrals: *const f64,
            n_integrals: usize,
            out: *mut *mut ::std::ffi::c_void,
        ) -> i32 {
            // SAFETY: the C caller upholds the header's contract (arrays as long as their
            // lengths say, `out` writable); `Api::create` checks null pointers and catches panics.
            unsafe {
                __Api::create(
                    stringify!($new),
                    params,
                    n_params,
                    integrals,
                    n_integrals,
                    out,
                )
            }
        }

        /// See the header.
        #[unsafe(no_mangle)]
        #[allow(clippy::missing_safety_doc)]
        pub unsafe extern "C" fn $free(h: *mut ::std::ffi::c_void) {
            // SAFETY: the caller passes NULL or a live handle of this model, once.
            unsafe { __Api::free(h) }
        }

        /// See the header.
        #[unsafe(no_mangle)]
        #[allow(clippy::missing_safety_doc, clippy::too_many_arguments)]
        pub unsafe extern "C" fn $mass(
            h: *const ::std::ffi::c_void,
            t: f64,
            q: *const f64,
            n_q: usize,
            p: *const f64,
            n_p: usize,
            out: *mut f64,
            n_out: usize,
        ) -> i32 {
            // SAFETY: the C caller upholds the header's contract (a live handle, arrays as
            // long as their lengths say); `Api::mass` checks null pointers and catches panics.
            unsafe { __Api::mass(stringify!($mass), h, t, q, n_q, p, n_p, out, n_out) }
        }

        /// See the header.
        #[unsafe(no_mangle)]
        #[allow(clippy::missing_safety_doc, clippy::too_many_arguments)]
        pub unsafe extern "C" fn $rhs(
            h: *const ::std::ffi::c_void,
            t: f64,
            q: *const f64,
            qd: *const f64,
            n_q: usize,
            p: *const f64,
            n_p: usize,
            out: *mut f64,
            n_out: usize,
        ) -> i32 {
            // SAFETY: as for the mass.
            unsafe {
                __Api::vector(
                    stringify!($rhs),
                    false,
                    h,
                    t,
                    q,
                    qd,
                    n_q,
                    p,
                    n_p,
                    out,
                    n_out,
                )
            }
        }

        /// See the header.
        #[unsafe(no_mangle)]
        #[allow(clippy::missing_safety_doc, clippy::too_many_arguments)]
        pub unsafe extern "C" fn $acc(
            h: *const ::std::ffi::c_void,
            t: f64,
            q: *const f64,
            qd: *const f64,
            n_q: usize,
            p: *const f64,
            n_p: usize,
            out: *mut f64,
            n_out: usize,
        ) -> i32 {
            // SAFETY: as for the mass.
            unsafe { __Api::vector(stringify!($acc), true, h, t, q, qd, n_q, p, n_p, out, n_out) }
        }

        /// See the header.
        #[unsafe(no_mangle)]
        #[allow(clippy::missing_safety_doc, clippy::too_many_arguments)]
        pub unsafe extern "C" fn $energy(
            h: *const ::std::ffi::c_void,
            t: f64,
            q: *const f64,
            qd: *const f64,
            n_q: usize,
            p: *const f64,
            n_p: usize,
            kinetic: *mut f64,
            potential: *mut f64,
        ) -> i32 {
            // SAFETY: as for the mass; `kinetic` and `potential` are checked for null.
            unsafe {
                __Api::energy(
                    stringify!($energy),
                    h,
                    t,
                    q,
                    qd,
                    n_q,
                    p,
                    n_p,
                    kinetic,
                    potential,
                )
            }
        }

        /// See the header.
        #[unsafe(no_mangle)]
        pub extern "C" fn $err() -> *const ::std::ffi::c_char {
            $crate::abi::last_error()
        }
    };
}
