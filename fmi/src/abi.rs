//! The FMI 2.0 C boundary: every `unsafe` of the FMU is in this module.
//!
//! The C types are written here from the FMI 2.0 headers (`fmi2TypesPlatform.h`,
//! `fmi2FunctionTypes.h`): they are a handful of typedefs, and the crate that has them,
//! `fmi-sys`, generates them with bindgen at build time (a C compiler and libclang on every
//! machine that builds an FMU) for importers; `fmi-export` targets FMI 3.0 only.
//!
//! [`export_fmi2!`](crate::export_fmi2) defines the 44 `fmi2*` functions of FMI 2.0 (no
//! prefix, as a binary FMU exports them) for one model; each forwards to a generic function
//! of [`Fmu`] here, which checks the pointers it can (null), turns them into slices, runs the
//! safe [`Instance`] method inside `catch_unwind` (no panic crosses the boundary: a panic is
//! an `fmi2Error` with a logger message) and reports every error through the logger
//! callback.

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::marker::PhantomData;
use std::panic::{AssertUnwindSafe, catch_unwind};

use flexdyn_runtime::GeneratedModel;

use crate::chain::Chain;
use crate::instance::{Build, FmiError, Instance, Kind, Phase, Status};
use crate::layout::DriveKind;

/// `fmi2Component`.
pub type Component = *mut c_void;
/// `fmi2ComponentEnvironment`.
pub type ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`.
pub type FmuState = *mut c_void;
/// `fmi2String`.
pub type FmiString = *const c_char;
/// `fmi2Boolean`.
pub type Boolean = c_int;
/// `fmi2Integer`.
pub type Integer = c_int;
/// `fmi2ValueReference`.
pub type ValueReference = c_uint;
/// `fmi2Status` as returned.
pub type StatusCode = c_int;
/// `fmi2StatusKind`.
pub type StatusKind = c_int;
/// `fmi2Type`.
pub type FmuType = c_int;

/// `fmi2CallbackLogger`: `printf`-style, so messages are passed as `"%s"`, message.
pub type Logger =
    unsafe extern "C" fn(ComponentEnvironment, FmiString, StatusCode, FmiString, FmiString, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct CallbackFunctions {
    /// `logger`.
    pub logger: Option<Logger>,
    /// `allocateMemory` (unused: the FMU allocates with Rust's allocator,
    /// `canNotUseMemoryManagementFunctions="true"`).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory` (unused).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished` (unused: `fmi2DoStep` is synchronous).
    pub step_finished: Option<unsafe extern "C" fn(ComponentEnvironment, StatusCode)>,
    /// `componentEnvironment`, passed back to the logger.
    pub component_environment: ComponentEnvironment,
}

/// `fmi2EventInfo`.
#[repr(C)]
pub struct EventInfo {
    /// `newDiscreteStatesNeeded`.
    pub new_discrete_states_needed: Boolean,
    /// `terminateSimulation`.
    pub terminate_simulation: Boolean,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_of_continuous_states_changed: Boolean,
    /// `valuesOfContinuousStatesChanged`.
    pub values_of_continuous_states_changed: Boolean,
    /// `nextEventTimeDefined`.
    pub next_event_time_defined: Boolean,
    /// `nextEventTime`.
    pub next_event_time: f64,
}

/// `fmi2GetTypesPlatform`'s answer.
pub const TYPES_PLATFORM: &CStr = c"default";
/// `fmi2GetVersion`'s answer.
pub const VERSION: &CStr = c"2.0";

/// What the FMU crate states about itself (written by `flexdyn fmu`).
#[derive(Clone, Copy, Debug)]
pub struct Spec {
    /// The GUID of the model description.
    pub guid: &'static str,
    /// The drive the FMU was built with.
    pub drive: DriveKind,
    /// A closed chain's independent coordinates (`flexdyn fmu --free`); empty otherwise.
    pub free: &'static [&'static str],
}

/// One instance behind an `fmi2Component`.
struct Slot<M, const N: usize, const P: usize, K> {
    instance: Instance<M, N, P, K>,
    name: CString,
    callbacks: CallbackFunctions,
    logging: bool,
}

impl<M, const N: usize, const P: usize, K> Slot<M, N, P, K> {
    fn log(&self, status: Status, category: &CStr, message: &str) {
        if status == Status::Ok && !self.logging {
            return;
        }
        log_with(&self.callbacks, &self.name, status, category, message);
    }
}

fn log_with(
    callbacks: &CallbackFunctions,
    name: &CStr,
    status: Status,
    category: &CStr,
    message: &str,
) {
    let Some(logger) = callbacks.logger else {
        return;
    };
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    // SAFETY: `logger` is the importer's callback from `fmi2Instantiate`, which FMI 2.0
    // requires to stay valid for the instance's life. Every string is a NUL-terminated
    // CString or CStr alive for the call, and the format "%s" consumes exactly the one
    // string argument passed.
    unsafe {
        logger(
            callbacks.component_environment,
            name.as_ptr(),
            status as StatusCode,
            category.as_ptr(),
            c"%s".as_ptr(),
            text.as_ptr(),
        );
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into())
}

/// An instance method that fills a slice of `nx` values (states, derivatives, nominals).
type Filler<M, const N: usize, const P: usize, K> =
    fn(&mut Instance<M, N, P, K>, &mut [f64]) -> Result<(), FmiError>;

/// The generic implementations of the exported functions for model `M`, an open or a closed
/// chain (`K`, see [`crate::chain`]).
pub struct Fmu<M, const N: usize, const P: usize, K>(PhantomData<(M, K)>);

impl<M, const N: usize, const P: usize, K> Fmu<M, N, P, K>
where
    M: GeneratedModel<N, P>,
    K: Chain<M, N, P>,
{
    /// Runs `f` on the instance behind `c`, inside `catch_unwind`, logging its error.
    ///
    /// # Safety
    /// `c` is null or a component returned by [`Fmu::instantiate`] and not yet freed, used by
    /// one thread at a time (FMI 2.0 requires both of the importer).
    unsafe fn with(
        c: Component,
        call: &str,
        f: impl FnOnce(&mut Instance<M, N, P, K>) -> Result<(), FmiError>,
    ) -> StatusCode {
        if c.is_null() {
            return Status::Error as StatusCode;
        }
        // SAFETY: per this function's contract `c` points to a live `Slot<M, N, P, K>` that
        // `instantiate` leaked from a Box, and no other reference to it exists during the call.
        let slot = unsafe { &mut *(c as *mut Slot<M, N, P, K>) };
        match catch_unwind(AssertUnwindSafe(|| f(&mut slot.instance))) {
            Ok(Ok(())) => Status::Ok as StatusCode,
            Ok(Err(e)) => {
                slot.log(
                    e.status,
                    c"logStatusError",
                    &format!("{call}: {}", e.message),
                );
                e.status as StatusCode
            }
            Err(payload) => {
                slot.instance.reset();
                slot.log(
                    Status::Error,
                    c"logStatusError",
                    &format!(
                        "{call}: internal error ({}); the instance was reset",
                        panic_message(payload.as_ref())
                    ),
                );
                Status::Error as StatusCode
            }
        }
    }

    /// `fmi2Instantiate`.
    ///
    /// # Safety
    /// The string arguments are null or NUL-terminated; `functions` is null or points to a
    /// valid `fmi2CallbackFunctions` (FMI 2.0).
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn instantiate(
        spec: &Spec,
        instance_name: FmiString,
        fmu_type: FmuType,
        guid: FmiString,
        resource_location: FmiString,
        functions: *const CallbackFunctions,
        _visible: Boolean,
        logging_on: Boolean,
    ) -> Component {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-null, and FMI 2.0 requires it to point to a valid struct; it is copied.
        let callbacks = unsafe { *functions };
        let text = |p: FmiString| {
            if p.is_null() {
                None
            } else {
                // SAFETY: non-null, and FMI 2.0 requires a NUL-terminated string.
                Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
            }
        };
        let name = CString::new(text(instance_name).unwrap_or_default()).unwrap_or_default();
        let result = catch_unwind(|| -> Result<Component, String> {
            let kind = match fmu_type {
                0 => Kind::ModelExchange,
                1 => Kind::CoSimulation,
                t => return Err(format!("fmi2Instantiate: unknown fmuType {t}")),
            };
            let given = text(guid).unwrap_or_default();
            if given != spec.guid {
                return Err(format!(
                    "fmi2Instantiate: GUID {given} does not match this binary's {} (the \
                     modelDescription.xml is from another build)",
                    spec.guid
                ));
            }
            let resources = text(resource_location).unwrap_or_default();
            let build = Build {
                drive: spec.drive,
                free: spec.free,
            };
            let instance = Instance::<M, N, P, K>::from_resources(kind, &build, &resources)
                .map_err(|e| format!("fmi2Instantiate: {}", e.message))?;
            let slot = Box::new(Slot {
                instance,
                name: name.clone(),
                callbacks,
                logging: logging_on != 0,
            });
            Ok(Box::into_raw(slot) as Component)
        });
        let message = match result {
            Ok(Ok(c)) => return c,
            Ok(Err(m)) => m,
            Err(p) => format!(
                "fmi2Instantiate: internal error ({})",
                panic_message(p.as_ref())
            ),
        };
        log_with(
            &callbacks,
            &name,
            Status::Error,
            c"logStatusError",
            &message,
        );
        std::ptr::null_mut()
    }

    /// `fmi2FreeInstance`.
    ///
    /// # Safety
    /// `c` is null or a live component; it is not used afterwards.
    pub unsafe fn free_instance(c: Component) {
        if c.is_null() {
            return;
        }
        // SAFETY: `c` came from `Box::into_raw` in `instantiate` and is freed once (FMI 2.0
        // forbids any use after fmi2FreeInstance).
        let slot = unsafe { Box::from_raw(c as *mut Slot<M, N, P, K>) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(slot)));
    }

    /// `fmi2SetDebugLogging`.
    ///
    /// # Safety
    /// See [`Fmu::with`].
    pub unsafe fn set_debug_logging(
        c: Component,
        logging_on: Boolean,
        _n: usize,
        _categories: *const FmiString,
    ) -> StatusCode {
        if c.is_null() {
            return Status::Error as StatusCode;
        }
        // SAFETY: as in `with`: a live slot, used by one thread.
        let slot = unsafe { &mut *(c as *mut Slot<M, N, P, K>) };
        slot.logging = logging_on != 0;
        Status::Ok as StatusCode
    }

    /// `fmi2SetupExperiment`.
    ///
    /// # Safety
    /// See [`Fmu::with`].
    pub unsafe fn setup_experiment(
        c: Component,
        _tolerance_defined: Boolean,
        _tolerance: f64,
        start: f64,
        _stop_defined: Boolean,
        _stop: f64,
    ) -> StatusCode {
        // SAFETY: forwarded contract.
        unsafe { Self::with(c, "fmi2SetupExperiment", |i| i.setup_experiment(start)) }
    }

    /// A call without arguments.
    ///
    /// # Safety
    /// See [`Fmu::with`].
    pub unsafe fn simple(
        c: Component,
        call: &str,
        f: fn(&mut Instance<M, N, P, K>) -> Result<(), FmiError>,
    ) -> StatusCode {
        // SAFETY: forwarded contract.
        unsafe { Self::with(c, call, f) }
    }

    /// `fmi2Reset`.
    ///
    /// # Safety
    /// See [`Fmu::with`].
    pub unsafe fn reset(c: Component) -> StatusCode {
        // SAFETY: forwarded contract.
        unsafe {
            Self::with(c, "fmi2Reset", |i| {
                i.reset();
                Ok(())
            })
        }
    }

    /// `fmi2GetReal`.
    ///
    /// # Safety
    /// See [`Fmu::with`]; `vr` and `value` point to `nvr` elements (or `nvr` is 0).
    pub unsafe fn get_real(
        c: Component,
        vr: *const ValueReference,
        nvr: usize,
        value: *mut f64,
    ) -> StatusCode {
        if nvr > 0 && (vr.is_null() || value.is_null()) {
            return Status::Error as StatusCode;
        }
        let (vrs, out): (&[u32], &mut [f64]) = if nvr == 0 {
            (&[], &mut [])
        } else {
            // SAFETY: non-null, and FMI 2.0 requires both arrays to hold `nvr` elements;
            // they do not overlap (different element types from the importer's arrays).
            unsafe {
                (
                    std::slice::from_raw_parts(vr, nvr),
                    std::slice::from_raw_parts_mut(value, nvr),
                )
            }
        };
        // SAFETY: forwarded contract.
        unsafe { Self::with(c, "fmi2GetReal", |i| i.get_real(vrs, out)) }
    }

    /// `fmi2SetReal`.
    ///
    /// # Safety
    /// See [`Fmu::get_real`].
    pub unsafe fn set_real(
        c: Component,
        vr: *const ValueReference,
        nvr: usize,
        value: *const f64,
    ) -> StatusCode {
        if nvr > 0 && (vr.is_null() || value.is_null()) {
            return Status::Error as StatusCode;
        }
        let (vrs, vals): (&[u32], &[f64]) = if nvr == 0 {
            (&[], &[])
        } else {
            // SAFETY: non-null, and FMI 2.0 requires both arrays to hold `nvr` elements.
            unsafe {
                (
                    std::slice::from_raw_parts(vr, nvr),
                    std::slice::from_raw_parts(value, nvr),
                )
            }
        };
        // SAFETY: forwarded contract.
        unsafe { Self::with(c, "fmi2SetReal", |i| i.set_real(vrs, vals)) }
    }

    /// Getters and setters of a type the FMU has no variables of (Integer, Boolean, String):
    /// fine for none, an error for any.
    ///
    /// # Safety
    /// See [`Fmu::with`].
    pub unsafe fn no_variables(c: Component, call: &str, nvr: usize) -> StatusCode {
        // SAFETY: forwarded contract.
        unsafe {
            Self::with(c, call, |_| {
                if nvr == 0 {
                    Ok(())
                } else {
                    Err(FmiError::error(
                        "the FMU has no variables of this type: all its variables are Real",
                    ))
                }
            })
        }
    }

    /// A function the FMU does not support (FMU state, directional derivatives, input
    /// derivatives, asynchronous steps), as its capability flags say.
    ///
    /// # Safety
    /// See [`Fmu::with`].
    pub unsafe fn unsupported(c: Component, call: &str) -> StatusCode {
        // SAFETY: forwarded contract.
        unsafe {
            Self::with(c, call, |_| {
                Err(FmiError::error(
                    "not supported by this FMU (see its capability flags in modelDescription.xml)",
                ))
            })
        }
    }

    /// Model Exchange calls on a state vector: `fmi2SetContinuousStates`.
    ///
    /// # Safety
    /// See [`Fmu::with`]; `x` points to `nx` elements.
    pub unsafe fn set_continuous_states(c: Component, x: *const f64, nx: usize) -> StatusCode {
        if nx > 0 && x.is_null() {
            return Status::Error as StatusCode;
        }
        let xs: &[f64] = if nx == 0 {
            &[]
        } else {
            // SAFETY: non-null, and FMI 2.0 requires `nx` elements.
            unsafe { std::slice::from_raw_parts(x, nx) }
        };
        // SAFETY: forwarded contract.
        unsafe {
            Self::with(c, "fmi2SetContinuousStates", |i| {
                i.set_continuous_states(xs)
            })
        }
    }

    /// `fmi2GetContinuousStates`, `fmi2GetDerivatives`, `fmi2GetNominalsOfContinuousStates`,
    /// `fmi2GetEventIndicators`: the instance fills `nx` values.
    ///
    /// # Safety
    /// See [`Fmu::with`]; `x` points to `nx` writable elements.
    pub unsafe fn fill(
        c: Component,
        call: &str,
        x: *mut f64,
        nx: usize,
        f: Filler<M, N, P, K>,
    ) -> StatusCode {
        if nx > 0 && x.is_null() {
            return Status::Error as StatusCode;
        }
        let xs: &mut [f64] = if nx == 0 {
            &mut []
        } else {
            // SAFETY: non-null, and FMI 2.0 requires `nx` writable elements.
            unsafe { std::slice::from_raw_parts_mut(x, nx) }
        };
        // SAFETY: forwarded contract.
        unsafe { Self::with(c, call, |i| f(i, xs)) }
    }

    /// `fmi2NewDiscreteStates`: no events, nothing changes.
    ///
    /// # Safety
    /// See [`Fmu::with`]; `info` points to a writable `fmi2EventInfo`.
    pub unsafe fn new_discrete_states(c: Component, info: *mut EventInfo) -> StatusCode {
        if info.is_null() {
            return Status::Error as StatusCode;
        }
        // SAFETY: non-null and writable per FMI 2.0.
        unsafe {
            info.write(EventInfo {
                new_discrete_states_needed: 0,
                terminate_simulation: 0,
                nominals_of_continuous_states_changed: 0,
                values_of_continuous_states_changed: 0,
                next_event_time_defined: 0,
                next_event_time: 0.0,
            });
        }
        // SAFETY: forwarded contract.
        unsafe { Self::with(c, "fmi2NewDiscreteStates", |i| i.new_discrete_states()) }
    }

    /// `fmi2CompletedIntegratorStep`: never an event, never terminate.
    ///
    /// # Safety
    /// See [`Fmu::with`]; the two flags point to writable booleans.
    pub unsafe fn completed_integrator_step(
        c: Component,
        _no_set_prior: Boolean,
        enter_event_mode: *mut Boolean,
        terminate: *mut Boolean,
    ) -> StatusCode {
        if enter_event_mode.is_null() || terminate.is_null() {
            return Status::Error as StatusCode;
        }
        // SAFETY: non-null and writable per FMI 2.0.
        unsafe {
            enter_event_mode.write(0);
            terminate.write(0);
        }
        // SAFETY: forwarded contract.
        unsafe {
            Self::with(c, "fmi2CompletedIntegratorStep", |i| {
                if i.phase() == Phase::ContinuousTime {
                    Ok(())
                } else {
                    Err(FmiError::error(format!(
                        "not allowed in the {:?} state (only in ContinuousTime)",
                        i.phase()
                    )))
                }
            })
        }
    }

    /// `fmi2SetTime`.
    ///
    /// # Safety
    /// See [`Fmu::with`].
    pub unsafe fn set_time(c: Component, t: f64) -> StatusCode {
        // SAFETY: forwarded contract.
        unsafe { Self::with(c, "fmi2SetTime", |i| i.set_time(t)) }
    }

    /// `fmi2DoStep`.
    ///
    /// # Safety
    /// See [`Fmu::with`].
    pub unsafe fn do_step(c: Component, t: f64, h: f64, _no_set_prior: Boolean) -> StatusCode {
        // SAFETY: forwarded contract.
        unsafe { Self::with(c, "fmi2DoStep", |i| i.do_step(t, h)) }
    }

    /// `fmi2GetStatus` and its typed variants: no asynchronous steps, so nothing to report.
    ///
    /// # Safety
    /// See [`Fmu::with`].
    pub unsafe fn get_status(c: Component, call: &str) -> StatusCode {
        // SAFETY: forwarded contract.
        unsafe {
            Self::with(c, call, |_| {
                Err(FmiError {
                    status: Status::Discard,
                    message: "fmi2DoStep is synchronous: there is no pending step to report on"
                        .into(),
                })
            })
        }
    }
}

/// Defines the 44 exported `fmi2*` functions of FMI 2.0 for one generated model.
///
/// `export_fmi2!(path::Model, N, P, SPEC)` with `SPEC` a `flexdyn_fmi::abi::Spec` constant,
/// for an open chain; `export_fmi2!(path::Model, N, P, SPEC, constraints = C)` for a closed
/// one (Co-Simulation only). Written into the FMU crate by `flexdyn fmu`.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty, $n:expr, $p:expr, $spec:expr) => {
        $crate::export_fmi2!(@chain $model, $n, $p, $spec, $crate::chain::Open);
    };
    ($model:ty, $n:expr, $p:expr, $spec:expr, constraints = $c:expr) => {
        $crate::export_fmi2!(@chain $model, $n, $p, $spec, $crate::chain::Closed<{ $c }>);
    };
    (@chain $model:ty, $n:expr, $p:expr, $spec:expr, $chain:ty) => {
        type __Fmu = $crate::abi::Fmu<$model, { $n }, { $p }, $chain>;
        use $crate::abi::{
            Boolean as __B, CallbackFunctions as __Cb, Component as __C, EventInfo as __Ei,
            FmiString as __S, FmuState as __St, FmuType as __T, Integer as __I,
            StatusCode as __R, StatusKind as __K, ValueReference as __Vr,
        };

        $crate::__fmi2_fn!(fmi2GetTypesPlatform() -> *const ::std::ffi::c_char {
            $crate::abi::TYPES_PLATFORM.as_ptr()
        });
        $crate::__fmi2_fn!(fmi2GetVersion() -> *const ::std::ffi::c_char {
            $crate::abi::VERSION.as_ptr()
        });
        $crate::__fmi2_fn!(fmi2Instantiate(name: __S, ty: __T, guid: __S, res: __S,
            f: *const __Cb, visible: __B, logging: __B) -> __C {
            __Fmu::instantiate(&$spec, name, ty, guid, res, f, visible, logging)
        });
        $crate::__fmi2_fn!(fmi2FreeInstance(c: __C) -> () { __Fmu::free_instance(c) });
        $crate::__fmi2_fn!(fmi2SetDebugLogging(c: __C, on: __B, n: usize, cats: *const __S) -> __R {
            __Fmu::set_debug_logging(c, on, n, cats)
        });
        $crate::__fmi2_fn!(fmi2SetupExperiment(c: __C, td: __B, tol: f64, t0: f64, sd: __B, t1: f64) -> __R {
            __Fmu::setup_experiment(c, td, tol, t0, sd, t1)
        });
        $crate::__fmi2_fn!(fmi2EnterInitializationMode(c: __C) -> __R {
            __Fmu::simple(c, "fmi2EnterInitializationMode", |i| i.enter_initialization())
        });
        $crate::__fmi2_fn!(fmi2ExitInitializationMode(c: __C) -> __R {
            __Fmu::simple(c, "fmi2ExitInitializationMode", |i| i.exit_initialization())
        });
        $crate::__fmi2_fn!(fmi2Terminate(c: __C) -> __R {
            __Fmu::simple(c, "fmi2Terminate", |i| i.terminate())
        });
        $crate::__fmi2_fn!(fmi2Reset(c: __C) -> __R { __Fmu::reset(c) });
        $crate::__fmi2_fn!(fmi2GetReal(c: __C, vr: *const __Vr, n: usize, v: *mut f64) -> __R {
            __Fmu::get_real(c, vr, n, v)
        });
        $crate::__fmi2_fn!(fmi2SetReal(c: __C, vr: *const __Vr, n: usize, v: *const f64) -> __R {
            __Fmu::set_real(c, vr, n, v)
        });
        $crate::__fmi2_fn!(fmi2GetInteger(c: __C, vr: *const __Vr, n: usize, v: *mut __I) -> __R {
            __Fmu::no_variables(c, "fmi2GetInteger", n)
        });
        $crate::__fmi2_fn!(fmi2SetInteger(c: __C, vr: *const __Vr, n: usize, v: *const __I) -> __R {
            __Fmu::no_variables(c, "fmi2SetInteger", n)
        });
        $crate::__fmi2_fn!(fmi2GetBoolean(c: __C, vr: *const __Vr, n: usize, v: *mut __B) -> __R {
            __Fmu::no_variables(c, "fmi2GetBoolean", n)
        });
        $crate::__fmi2_fn!(fmi2SetBoolean(c: __C, vr: *const __Vr, n: usize, v: *const __B) -> __R {
            __Fmu::no_variables(c, "fmi2SetBoolean", n)
        });
        $crate::__fmi2_fn!(fmi2GetString(c: __C, vr: *const __Vr, n: usize, v: *mut __S) -> __R {
            __Fmu::no_variables(c, "fmi2GetString", n)
        });
        $crate::__fmi2_fn!(fmi2SetString(c: __C, vr: *const __Vr, n: usize, v: *const __S) -> __R {
            __Fmu::no_variables(c, "fmi2SetString", n)
        });
        $crate::__fmi2_fn!(fmi2GetFMUstate(c: __C, s: *mut __St) -> __R {
            __Fmu::unsupported(c, "fmi2GetFMUstate")
        });
        $crate::__fmi2_fn!(fmi2SetFMUstate(c: __C, s: __St) -> __R {
            __Fmu::unsupported(c, "fmi2SetFMUstate")
        });
        $crate::__fmi2_fn!(fmi2FreeFMUstate(c: __C, s: *mut __St) -> __R {
            __Fmu::unsupported(c, "fmi2FreeFMUstate")
        });
        $crate::__fmi2_fn!(fmi2SerializedFMUstateSize(c: __C, s: __St, n: *mut usize) -> __R {
            __Fmu::unsupported(c, "fmi2SerializedFMUstateSize")
        });
        $crate::__fmi2_fn!(fmi2SerializeFMUstate(c: __C, s: __St, b: *mut u8, n: usize) -> __R {
            __Fmu::unsupported(c, "fmi2SerializeFMUstate")
        });
        $crate::__fmi2_fn!(fmi2DeSerializeFMUstate(c: __C, b: *const u8, n: usize, s: *mut __St) -> __R {
            __Fmu::unsupported(c, "fmi2DeSerializeFMUstate")
        });
        $crate::__fmi2_fn!(fmi2GetDirectionalDerivative(c: __C, u: *const __Vr, nu: usize,
            z: *const __Vr, nz: usize, dv: *const f64, dz: *mut f64) -> __R {
            __Fmu::unsupported(c, "fmi2GetDirectionalDerivative")
        });
        $crate::__fmi2_fn!(fmi2EnterEventMode(c: __C) -> __R {
            __Fmu::simple(c, "fmi2EnterEventMode", |i| i.enter_event_mode())
        });
        $crate::__fmi2_fn!(fmi2NewDiscreteStates(c: __C, info: *mut __Ei) -> __R {
            __Fmu::new_discrete_states(c, info)
        });
        $crate::__fmi2_fn!(fmi2EnterContinuousTimeMode(c: __C) -> __R {
            __Fmu::simple(c, "fmi2EnterContinuousTimeMode", |i| i.enter_continuous_time_mode())
        });
        $crate::__fmi2_fn!(fmi2CompletedIntegratorStep(c: __C, nsp: __B, e: *mut __B, t: *mut __B) -> __R {
            __Fmu::completed_integrator_step(c, nsp, e, t)
        });
        $crate::__fmi2_fn!(fmi2SetTime(c: __C, t: f64) -> __R { __Fmu::set_time(c, t) });
        $crate::__fmi2_fn!(fmi2SetContinuousStates(c: __C, x: *const f64, n: usize) -> __R {
            __Fmu::set_continuous_states(c, x, n)
        });
        $crate::__fmi2_fn!(fmi2GetDerivatives(c: __C, x: *mut f64, n: usize) -> __R {
            __Fmu::fill(c, "fmi2GetDerivatives", x, n, |i, x| i.get_derivatives(x))
        });
        $crate::__fmi2_fn!(fmi2GetEventIndicators(c: __C, x: *mut f64, n: usize) -> __R {
            __Fmu::fill(c, "fmi2GetEventIndicators", x, n, |_, x| {
                if x.is_empty() {
                    Ok(())
                } else {
                    Err($crate::instance::FmiError::error("the FMU has no event indicators"))
                }
            })
        });
        $crate::__fmi2_fn!(fmi2GetContinuousStates(c: __C, x: *mut f64, n: usize) -> __R {
            __Fmu::fill(c, "fmi2GetContinuousStates", x, n, |i, x| i.get_continuous_states(x))
        });
        $crate::__fmi2_fn!(fmi2GetNominalsOfContinuousStates(c: __C, x: *mut f64, n: usize) -> __R {
            __Fmu::fill(c, "fmi2GetNominalsOfContinuousStates", x, n, |i, x| i.get_nominals(x))
        });
        $crate::__fmi2_fn!(fmi2SetRealInputDerivatives(c: __C, vr: *const __Vr, n: usize,
            o: *const __I, v: *const f64) -> __R {
            __Fmu::unsupported(c, "fmi2SetRealInputDerivatives")
        });
        $crate::__fmi2_fn!(fmi2GetRealOutputDerivatives(c: __C, vr: *const __Vr, n: usize,
            o: *const __I, v: *mut f64) -> __R {
            __Fmu::unsupported(c, "fmi2GetRealOutputDerivatives")
        });
        $crate::__fmi2_fn!(fmi2DoStep(c: __C, t: f64, h: f64, nsp: __B) -> __R {
            __Fmu::do_step(c, t, h, nsp)
        });
        $crate::__fmi2_fn!(fmi2CancelStep(c: __C) -> __R {
            __Fmu::unsupported(c, "fmi2CancelStep")
        });
        $crate::__fmi2_fn!(fmi2GetStatus(c: __C, k: __K, v: *mut __R) -> __R {
            __Fmu::get_status(c, "fmi2GetStatus")
        });
        $crate::__fmi2_fn!(fmi2GetRealStatus(c: __C, k: __K, v: *mut f64) -> __R {
            __Fmu::get_status(c, "fmi2GetRealStatus")
        });
        $crate::__fmi2_fn!(fmi2GetIntegerStatus(c: __C, k: __K, v: *mut __I) -> __R {
            __Fmu::get_status(c, "fmi2GetIntegerStatus")
        });
        $crate::__fmi2_fn!(fmi2GetBooleanStatus(c: __C, k: __K, v: *mut __B) -> __R {
            __Fmu::get_status(c, "fmi2GetBooleanStatus")
        });
        $crate::__fmi2_fn!(fmi2GetStringStatus(c: __C, k: __K, v: *mut __S) -> __R {
            __Fmu::get_status(c, "fmi2GetStringStatus")
        });
    };
}

/// One exported function: `#[unsafe(no_mangle)] extern "C"`, forwarding to [`Fmu`].
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi2_fn {
    ($name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty $body:block) => {
        /// FMI 2.0 function; see the standard.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case, unused_variables, clippy::missing_safety_doc)]
        pub unsafe extern "C" fn $name($($arg: $ty),*) -> $ret {
            // SAFETY: the importing tool calls this function as FMI 2.0 specifies it: the
            // component is one this library instantiated and has not freed, used by one
            // thread at a time, and every pointer with its length is valid. The `Fmu`
            // function checks null pointers and catches every panic.
            unsafe { $body }
        }
    };
}
