//! The exported functions called through their C signatures from Rust: bad calls return
//! their code and a message, good ones the generated model's own results.

use std::ffi::{CStr, c_void};

use flexdyn_capi::Status;
use flexdyn_models::spring_pendulum as sp;
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::{Dynamics, Prescribed};

flexdyn_capi::export_c!(sp::Model, sp::N, sp::P;
    new = sp_new, free = sp_free, mass = sp_mass, rhs = sp_rhs,
    accelerations = sp_accelerations, energy = sp_energy, last_error = sp_last_error);

const PARAMS: [f64; 4] = [1.5, 40.0, 0.5, 9.81];

fn last() -> String {
    // SAFETY: `sp_last_error` returns a valid NUL-terminated string, never NULL.
    unsafe { CStr::from_ptr(sp_last_error()) }
        .to_string_lossy()
        .into_owned()
}

fn build(params: &[f64]) -> (i32, *mut c_void) {
    let mut h = std::ptr::null_mut();
    // SAFETY: `params` holds `params.len()` values; `h` is writable.
    let s = unsafe { sp_new(params.as_ptr(), params.len(), std::ptr::null(), 0, &mut h) };
    (s, h)
}

#[test]
fn results_are_the_generated_models() {
    let (s, h) = build(&PARAMS);
    assert_eq!(s, Status::Ok as i32, "{}", last());
    let m = sp::Model::new(
        sp::Params::from_lookup(|n| {
            sp::Params::NAMES
                .iter()
                .position(|x| *x == n)
                .map(|k| PARAMS[k])
        })
        .unwrap(),
        sp::Integrals {},
    )
    .unwrap();
    let (q, qd) = ([0.6, 0.3], [0.1, -0.2]);
    let (qv, qdv) = (SVector::from(q), SVector::from(qd));
    let p = Prescribed::zero();
    let mut acc = [0.0; 2];
    let mut rhs = [0.0; 2];
    let mut mass = [0.0; 4];
    let (mut t_kin, mut v_pot) = (0.0, 0.0);
    // SAFETY: every array with its true length; `h` is live.
    unsafe {
        assert_eq!(
            sp_accelerations(
                h,
                0.2,
                q.as_ptr(),
                qd.as_ptr(),
                2,
                std::ptr::null(),
                0,
                acc.as_mut_ptr(),
                2
            ),
            0
        );
        assert_eq!(
            sp_rhs(
                h,
                0.2,
                q.as_ptr(),
                qd.as_ptr(),
                2,
                std::ptr::null(),
                0,
                rhs.as_mut_ptr(),
                2
            ),
            0
        );
        assert_eq!(
            sp_mass(
                h,
                0.2,
                q.as_ptr(),
                2,
                std::ptr::null(),
                0,
                mass.as_mut_ptr(),
                4
            ),
            0
        );
        assert_eq!(
            sp_energy(
                h,
                0.2,
                q.as_ptr(),
                qd.as_ptr(),
                2,
                std::ptr::null(),
                0,
                &mut t_kin,
                &mut v_pot
            ),
            0
        );
    }
    assert_eq!(acc, m.accelerations(0.2, &qv, &qdv).unwrap().as_slice());
    assert_eq!(rhs, Dynamics::rhs(&m, 0.2, &qv, &qdv, &p).as_slice());
    let mm = m.mass(0.2, &qv, &p);
    assert_eq!(mass, [mm[(0, 0)], mm[(0, 1)], mm[(1, 0)], mm[(1, 1)]]);
    assert_eq!((t_kin, v_pot), Dynamics::energy(&m, 0.2, &qv, &qdv, &p));
    // SAFETY: `h` is live and freed once.
    unsafe { sp_free(h) };
}

#[test]
fn bad_calls_return_codes_and_messages() {
    let q = [0.0, 0.3];
    let qd = [0.1, -0.2];
    let mut out = [0.0; 2];
    // SAFETY: a null handle is what is being tested; the arrays are valid.
    let s = unsafe {
        sp_accelerations(
            std::ptr::null(),
            0.0,
            q.as_ptr(),
            qd.as_ptr(),
            2,
            std::ptr::null(),
            0,
            out.as_mut_ptr(),
            2,
        )
    };
    assert_eq!(s, Status::NullPointer as i32);
    assert!(
        last().starts_with("sp_accelerations: `model` is NULL"),
        "{}",
        last()
    );

    let (s, h) = build(&PARAMS[..3]);
    assert_eq!(s, Status::Length as i32);
    assert!(h.is_null());
    assert!(
        last().contains("params has length 3, but the model needs 4 (parameters m, k, l0, g)"),
        "{}",
        last()
    );

    let (s, h) = build(&[1.5, f64::NAN, 0.5, 9.81]);
    assert_eq!(s, Status::Parameter as i32);
    assert!(h.is_null());
    assert!(
        last().contains("parameter `k` (index 1) is NaN"),
        "{}",
        last()
    );

    // SAFETY: `out` is null on purpose.
    let s = unsafe {
        sp_new(
            PARAMS.as_ptr(),
            4,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
        )
    };
    assert_eq!(s, Status::NullPointer as i32);

    let (s, h) = build(&PARAMS);
    assert_eq!(s, 0);
    // r = 0: the mass diag(m, m r²) has no Cholesky factor.
    // SAFETY: valid handle and arrays.
    let s = unsafe {
        sp_accelerations(
            h,
            0.0,
            q.as_ptr(),
            qd.as_ptr(),
            2,
            std::ptr::null(),
            0,
            out.as_mut_ptr(),
            2,
        )
    };
    assert_eq!(s, Status::SingularMass as i32);
    assert!(
        last().contains("the mass matrix is not symmetric positive definite"),
        "{}",
        last()
    );
    // A wrong q length, an output too short, a NaN velocity, a null output.
    // SAFETY: every pointer holds at least the length passed.
    unsafe {
        assert_eq!(
            sp_rhs(
                h,
                0.0,
                q.as_ptr(),
                qd.as_ptr(),
                1,
                std::ptr::null(),
                0,
                out.as_mut_ptr(),
                2
            ),
            Status::Length as i32
        );
        assert!(
            last().contains("q has length 1, but the model needs 2"),
            "{}",
            last()
        );
        let mut m = [0.0; 4];
        assert_eq!(
            sp_mass(
                h,
                0.0,
                q.as_ptr(),
                2,
                std::ptr::null(),
                0,
                m.as_mut_ptr(),
                2
            ),
            Status::Length as i32
        );
        let nan = [0.1, f64::NAN];
        assert_eq!(
            sp_rhs(
                h,
                0.0,
                q.as_ptr(),
                nan.as_ptr(),
                2,
                std::ptr::null(),
                0,
                out.as_mut_ptr(),
                2
            ),
            Status::NonFinite as i32
        );
        assert!(last().contains("qd[1] (theta) is NaN"), "{}", last());
        assert_eq!(
            sp_rhs(
                h,
                0.0,
                q.as_ptr(),
                qd.as_ptr(),
                2,
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                2
            ),
            Status::NullPointer as i32
        );
        let mut k = 0.0;
        assert_eq!(
            sp_energy(
                h,
                0.0,
                q.as_ptr(),
                qd.as_ptr(),
                2,
                std::ptr::null(),
                0,
                &mut k,
                std::ptr::null_mut()
            ),
            Status::NullPointer as i32
        );
        assert_eq!(
            sp_rhs(
                h,
                0.0,
                q.as_ptr(),
                qd.as_ptr(),
                2,
                [0.0].as_ptr(),
                1,
                out.as_mut_ptr(),
                2
            ),
            Status::Length as i32
        );
        sp_free(h);
        sp_free(std::ptr::null_mut());
    }
}
