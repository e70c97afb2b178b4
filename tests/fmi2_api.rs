//! The exported FMI 2.0 C API, called directly: the state machine as a table (every function in
//! every reachable state), misuse, FMU state, resources, logging, independence of instances.

mod common;
use common::*;
use fmi_sys::fmi2::*;
use hevfmu::fmi2::exports::*;
use std::ffi::CString;

const M: &str = "VehicleBody";

#[derive(Clone, Copy, Debug, PartialEq)]
enum S {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}
use S::*;
const ALL: [S; 6] = [
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
];

/// A fresh instance driven into state `s` through legal calls only.
fn instance_in(s: S) -> fmi2Component {
    let c = instantiate(M);
    unsafe {
        if s == Instantiated {
            return c;
        }
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        if s == InitializationMode {
            return c;
        }
        assert_eq!(fmi2ExitInitializationMode(c), OK);
        match s {
            StepComplete => {}
            StepFailed => {
                // A finite but absurd torque overflows the state to inf: the step is discarded.
                assert_eq!(set_real(c, vr(M, "drive_torque"), 1e300), OK);
                assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), DISCARD);
            }
            Terminated => assert_eq!(fmi2Terminate(c), OK),
            Error => assert_eq!(get_real(c, 99_999).0, ERROR),
            _ => unreachable!(),
        }
    }
    assert_eq!(state_name(c), format!("{s:?}"));
    c
}

type Call = fn(fmi2Component) -> fmi2Status;

fn calls() -> Vec<(&'static str, Call, &'static [S], bool)> {
    // (function, call with valid arguments, states where FMI 2.0 allows it, supported?)
    const INIT_ON: &[S] = &[
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ];
    const RESETTABLE: &[S] = &[
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ];
    const SETTABLE: &[S] = &[Instantiated, InitializationMode, StepComplete];
    const STATUS: &[S] = &[StepComplete, StepFailed, Terminated];
    vec![
        (
            "fmi2SetDebugLogging",
            |c| unsafe { fmi2SetDebugLogging(c, 1, 0, std::ptr::null()) },
            RESETTABLE,
            true,
        ),
        (
            "fmi2SetupExperiment",
            |c| unsafe { fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) },
            &[Instantiated],
            true,
        ),
        (
            "fmi2EnterInitializationMode",
            |c| unsafe { fmi2EnterInitializationMode(c) },
            &[Instantiated],
            true,
        ),
        (
            "fmi2ExitInitializationMode",
            |c| unsafe { fmi2ExitInitializationMode(c) },
            &[InitializationMode],
            true,
        ),
        (
            "fmi2Terminate",
            |c| unsafe { fmi2Terminate(c) },
            &[StepComplete, StepFailed],
            true,
        ),
        ("fmi2Reset", |c| unsafe { fmi2Reset(c) }, RESETTABLE, true),
        (
            "fmi2GetReal",
            |c| get_real(c, vr(M, "speed")).0,
            INIT_ON,
            true,
        ),
        (
            "fmi2GetInteger",
            |c| unsafe { fmi2GetInteger(c, std::ptr::null(), 0, std::ptr::null_mut()) },
            INIT_ON,
            true,
        ),
        (
            "fmi2GetBoolean",
            |c| {
                let v = vr(M, "held");
                let mut b = 0;
                unsafe { fmi2GetBoolean(c, &v, 1, &mut b) }
            },
            INIT_ON,
            true,
        ),
        (
            "fmi2GetString",
            |c| unsafe { fmi2GetString(c, std::ptr::null(), 0, std::ptr::null_mut()) },
            INIT_ON,
            true,
        ),
        (
            "fmi2SetReal",
            |c| set_real(c, vr(M, "drive_torque"), 10.0),
            SETTABLE,
            true,
        ),
        (
            "fmi2SetInteger",
            |c| unsafe { fmi2SetInteger(c, std::ptr::null(), 0, std::ptr::null()) },
            SETTABLE,
            true,
        ),
        (
            "fmi2SetBoolean",
            |c| unsafe { fmi2SetBoolean(c, std::ptr::null(), 0, std::ptr::null()) },
            SETTABLE,
            true,
        ),
        (
            "fmi2SetString",
            |c| unsafe { fmi2SetString(c, std::ptr::null(), 0, std::ptr::null()) },
            SETTABLE,
            true,
        ),
        (
            "fmi2GetFMUstate",
            |c| unsafe {
                let mut st: fmi2FMUstate = std::ptr::null_mut();
                let s = fmi2GetFMUstate(c, &mut st);
                if s == OK {
                    assert_eq!(fmi2FreeFMUstate(c, &mut st), OK);
                }
                s
            },
            RESETTABLE,
            true,
        ),
        (
            "fmi2DoStep",
            |c| unsafe { fmi2DoStep(c, 0.0, 0.01, 1) },
            &[StepComplete],
            true,
        ),
        (
            "fmi2CancelStep",
            |c| unsafe { fmi2CancelStep(c) },
            &[],
            false,
        ),
        (
            "fmi2GetDirectionalDerivative",
            |c| unsafe {
                fmi2GetDirectionalDerivative(
                    c,
                    std::ptr::null(),
                    0,
                    std::ptr::null(),
                    0,
                    std::ptr::null(),
                    std::ptr::null_mut(),
                )
            },
            INIT_ON,
            false,
        ),
        (
            "fmi2SetRealInputDerivatives",
            |c| unsafe {
                fmi2SetRealInputDerivatives(
                    c,
                    std::ptr::null(),
                    0,
                    std::ptr::null(),
                    std::ptr::null(),
                )
            },
            SETTABLE,
            false,
        ),
        (
            "fmi2GetRealOutputDerivatives",
            |c| unsafe {
                fmi2GetRealOutputDerivatives(
                    c,
                    std::ptr::null(),
                    0,
                    std::ptr::null(),
                    std::ptr::null_mut(),
                )
            },
            &[StepComplete, StepFailed, Terminated, Error],
            false,
        ),
        (
            "fmi2GetStatus",
            |c| unsafe {
                let mut s = 0;
                fmi2GetStatus(c, fmi2StatusKind_fmi2DoStepStatus, &mut s)
            },
            STATUS,
            false,
        ),
        (
            "fmi2GetRealStatus",
            |c| unsafe {
                let mut t = 0.0;
                fmi2GetRealStatus(c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut t)
            },
            STATUS,
            true,
        ),
        (
            "fmi2GetIntegerStatus",
            |c| unsafe {
                let mut i = 0;
                fmi2GetIntegerStatus(c, fmi2StatusKind_fmi2DoStepStatus, &mut i)
            },
            STATUS,
            false,
        ),
        (
            "fmi2GetBooleanStatus",
            |c| unsafe {
                let mut b = 0;
                fmi2GetBooleanStatus(c, fmi2StatusKind_fmi2Terminated, &mut b)
            },
            STATUS,
            true,
        ),
        (
            "fmi2GetStringStatus",
            |c| unsafe {
                let mut p: fmi2String = std::ptr::null();
                fmi2GetStringStatus(c, fmi2StatusKind_fmi2PendingStatus, &mut p)
            },
            STATUS,
            false,
        ),
    ]
}

#[test]
fn state_machine_table_every_function_in_every_state() {
    let mut checked = 0;
    for (name, call, allowed, supported) in calls() {
        for s in ALL {
            let c = instance_in(s);
            clear_log(c);
            let status = call(c);
            let log = log_history(c).join("\n");
            if allowed.contains(&s) {
                assert!(
                    !log.contains("illegal call sequence"),
                    "{name} must be allowed in {s:?}: {log}"
                );
                if supported {
                    assert!(
                        status == OK || status == WARNING,
                        "{name} in {s:?} returned {status}: {log}"
                    );
                } else {
                    assert_eq!(status, ERROR, "{name} is unsupported");
                    assert!(log.contains("not supported"), "{name}: {log}");
                }
            } else {
                assert_eq!(status, ERROR, "{name} must be refused in {s:?}");
                assert!(
                    log.contains(name)
                        && log.contains("illegal call sequence")
                        && log.contains(&format!("{s:?}")),
                    "{name} in {s:?}: the log must name the function and the state: {log}"
                );
                // fmi2Error: only get, reset, set-state and free remain allowed.
                assert_eq!(state_name(c), "Error");
            }
            unsafe { fmi2FreeInstance(c) };
            checked += 1;
        }
    }
    assert_eq!(checked, calls().len() * ALL.len());
}

#[test]
fn platform_and_version() {
    assert_eq!(c_str(fmi2GetTypesPlatform()), "default");
    assert_eq!(c_str(fmi2GetVersion()), "2.0");
}

#[test]
fn instantiate_refuses_unknown_guid_model_exchange_and_bad_resources() {
    let dir = unpack_resources(M);
    let uri = file_uri(&dir);
    let guid = (entry(M).info)().guid;
    assert!(instantiate_at(
        M,
        "{00000000-0000-0000-0000-000000000000}",
        Some(&uri),
        fmi2Type_fmi2CoSimulation
    )
    .is_null());
    assert!(instantiate_at(M, guid, Some(&uri), fmi2Type_fmi2ModelExchange).is_null());
    assert!(instantiate_at(M, guid, None, fmi2Type_fmi2CoSimulation).is_null());
    assert!(instantiate_at(
        M,
        guid,
        Some("http://example.invalid/r"),
        fmi2Type_fmi2CoSimulation
    )
    .is_null());
    // Authority forms and plain paths are accepted.
    for u in [
        uri.clone(),
        uri.replacen("file://", "file://localhost", 1),
        uri.replacen("file://", "file:", 1),
    ] {
        let c = instantiate_at(M, guid, Some(&u), fmi2Type_fmi2CoSimulation);
        assert!(!c.is_null(), "{u}");
        unsafe { fmi2FreeInstance(c) };
    }
    // Corrupt and missing manifest.
    std::fs::write(dir.join("manifest.json"), b"{\"schema\": 3").unwrap();
    assert!(instantiate_at(M, guid, Some(&uri), fmi2Type_fmi2CoSimulation).is_null());
    std::fs::remove_file(dir.join("manifest.json")).unwrap();
    assert!(instantiate_at(M, guid, Some(&uri), fmi2Type_fmi2CoSimulation).is_null());
    // NULL callbacks and empty names never crash.
    let name = CString::new("x").unwrap();
    let g = CString::new(guid).unwrap();
    let u = CString::new(uri).unwrap();
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            fmi2Type_fmi2CoSimulation,
            g.as_ptr(),
            u.as_ptr(),
            std::ptr::null(),
            0,
            0,
        )
    };
    assert!(c.is_null());
    let cb = callbacks();
    let c = unsafe {
        fmi2Instantiate(
            std::ptr::null(),
            fmi2Type_fmi2CoSimulation,
            g.as_ptr(),
            u.as_ptr(),
            &cb,
            0,
            0,
        )
    };
    assert!(c.is_null());
}

#[test]
fn misuse_returns_errors_and_never_crashes() {
    unsafe {
        // Calls on NULL, freed and foreign pointers.
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 0.1, 1), ERROR);
        let c = instantiate(M);
        fmi2FreeInstance(c);
        fmi2FreeInstance(c); // double free: ignored
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), ERROR);
        let mut junk = [0u64; 8];
        assert_eq!(fmi2Terminate(junk.as_mut_ptr() as fmi2Component), ERROR);

        // DoStep before initialization.
        let c = instantiate(M);
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), ERROR);
        assert_eq!(
            fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
            ERROR,
            "in Error state now"
        );
        assert_eq!(fmi2Reset(c), OK);
        init(c, 0.0);
        // NULL arrays with nvr > 0.
        assert_eq!(
            fmi2GetReal(c, std::ptr::null(), 1, std::ptr::null_mut()),
            ERROR
        );
        fmi2Reset(c);
        init(c, 0.0);
        let v = vr(M, "speed");
        assert_eq!(fmi2GetReal(c, &v, 1, std::ptr::null_mut()), ERROR);
        assert!(log_history(c).iter().any(|m| m.contains("NULL")));
        fmi2FreeInstance(c);

        // Setting an output, a fixed parameter after init, a bad vr, a wrong type.
        for (what, f) in [
            ("output", (|c| set_real(c, vr(M, "speed"), 1.0)) as Call),
            ("fixed parameter", |c| set_real(c, vr(M, "mass"), 1000.0)),
            ("unknown vr", |c| set_real(c, 12345, 1.0)),
            ("NaN input", |c| {
                set_real(c, vr(M, "drive_torque"), f64::NAN)
            }),
            ("inf input", |c| {
                set_real(c, vr(M, "drive_torque"), f64::INFINITY)
            }),
            ("boolean as real", |c| set_real(c, vr(M, "held"), 1.0)),
            ("wrong time", |c| fmi2DoStep(c, 5.0, 0.1, 1)),
            ("zero step", |c| fmi2DoStep(c, 0.0, 0.0, 1)),
            ("negative step", |c| fmi2DoStep(c, 0.0, -0.1, 1)),
            ("NaN step", |c| fmi2DoStep(c, 0.0, f64::NAN, 1)),
        ] {
            let c = instantiate(M);
            init(c, 0.0);
            assert_eq!(f(c), ERROR, "{what}");
            assert!(!log_history(c).is_empty(), "{what} must be logged");
            // After an error, stepping is refused until reset.
            assert_eq!(
                fmi2DoStep(c, 0.0, 0.1, 1),
                ERROR,
                "{what}: step after error"
            );
            assert_eq!(fmi2Reset(c), OK);
            init(c, 0.0);
            assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), OK, "{what}: usable after reset");
            fmi2FreeInstance(c);
        }

        // A batch set before (remembered by the set fast path) still has its values checked,
        // and is refused in a state that does not allow setting it.
        let c = instantiate(M);
        init(c, 0.0);
        let torque = vr(M, "drive_torque");
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(set_real(c, torque, 10.0), OK);
            assert_eq!(set_real(c, torque, 20.0), OK);
            assert_eq!(set_real(c, torque, bad), ERROR, "{bad} after accepted sets");
            assert_eq!(fmi2Reset(c), OK);
            init(c, 0.0);
        }
        assert_eq!(set_real(c, torque, 10.0), OK);
        assert_eq!(fmi2Terminate(c), OK);
        assert_eq!(set_real(c, torque, 10.0), ERROR, "set after terminate");
        fmi2FreeInstance(c);

        // A parameter outside its range is refused before initialization too.
        let c = instantiate(M);
        assert_eq!(set_real(c, vr(M, "mass"), -5.0), ERROR);
        assert!(log_history(c)
            .iter()
            .any(|m| m.contains("mass") && m.contains("range")));
        fmi2FreeInstance(c);

        // A tunable parameter can change between steps; a fixed one cannot.
        let c = instantiate(M);
        init(c, 0.0);
        assert_eq!(set_real(c, vr(M, "air_density"), 1.1), OK);
        fmi2FreeInstance(c);

        // Unknown log category.
        let c = instantiate(M);
        let cat = CString::new("logNothing").unwrap();
        let p = cat.as_ptr();
        assert_eq!(fmi2SetDebugLogging(c, 1, 1, &p), ERROR);
        fmi2FreeInstance(c);
    }
}

fn run_steps(c: fmi2Component, t0: f64, n: usize, h: f64, torque: f64) -> Vec<Vec<f64>> {
    let outs: Vec<u32> = [
        "speed",
        "acceleration",
        "jerk",
        "distance",
        "dissipated_energy",
    ]
    .iter()
    .map(|n| vr(M, n))
    .collect();
    let mut rows = Vec::new();
    for i in 0..n {
        let t = t0 + i as f64 * h;
        assert_eq!(
            set_real(
                c,
                vr(M, "drive_torque"),
                torque + 50.0 * (i as f64 * 0.3).sin()
            ),
            OK
        );
        assert_eq!(unsafe { fmi2DoStep(c, t, h, 1) }, OK);
        rows.push(get_reals(c, &outs));
    }
    rows
}

#[test]
fn fmu_state_restore_and_serialization_give_bit_identical_continuations() {
    unsafe {
        let c = instantiate(M);
        assert_eq!(set_real(c, vr(M, "initial_speed"), 3.0), OK);
        init(c, 0.0);
        run_steps(c, 0.0, 50, 0.01, 400.0);
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut st), OK);
        let first = run_steps(c, 0.5, 100, 0.01, 400.0);
        assert_eq!(fmi2SetFMUstate(c, st), OK);
        let second = run_steps(c, 0.5, 100, 0.01, 400.0);
        assert_eq!(first, second, "get/set state");

        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(c, st, &mut size), OK);
        let mut buf = vec![0 as fmi2Byte; size];
        assert_eq!(fmi2SerializeFMUstate(c, st, buf.as_mut_ptr(), size), OK);
        assert_eq!(
            fmi2SerializeFMUstate(c, st, buf.as_mut_ptr(), size - 1),
            ERROR
        );
        assert_eq!(fmi2Reset(c), OK);
        init(c, 0.0);
        let mut st2: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fmi2DeSerializeFMUstate(c, buf.as_ptr(), size, &mut st2), OK);
        assert_eq!(fmi2SetFMUstate(c, st2), OK);
        let third = run_steps(c, 0.5, 100, 0.01, 400.0);
        assert_eq!(first, third, "serialize/deserialize");

        // Truncated, corrupted and foreign blobs are refused (each puts the instance in Error,
        // from which a valid state recovers it).
        let mut bad = Vec::new();
        bad.push(buf[..size / 2].to_vec());
        let mut flipped = buf.clone();
        flipped[size / 2] ^= 0x55;
        bad.push(flipped);
        let mut foreign = buf.clone();
        foreign[20] ^= 0x01; // inside the GUID
        bad.push(foreign);
        let mut version = buf.clone();
        version[8] = 99;
        bad.push(version);
        bad.push(Vec::new());
        for b in bad {
            let mut s3: fmi2FMUstate = std::ptr::null_mut();
            assert_eq!(
                fmi2DeSerializeFMUstate(c, b.as_ptr(), b.len(), &mut s3),
                ERROR
            );
            assert!(s3.is_null());
            assert_eq!(
                fmi2SetFMUstate(c, st),
                OK,
                "recover from error with a saved state"
            );
        }
        let fourth = run_steps(c, 0.5, 100, 0.01, 400.0);
        assert_eq!(first, fourth);

        assert_eq!(fmi2FreeFMUstate(c, &mut st), OK);
        assert!(st.is_null());
        let mut stale = st2;
        assert_eq!(fmi2FreeFMUstate(c, &mut st2), OK);
        assert_eq!(
            fmi2FreeFMUstate(c, &mut stale),
            ERROR,
            "double free of a state"
        );
        assert_eq!(fmi2Reset(c), OK);
        fmi2FreeInstance(c);
    }
}

#[test]
fn two_instances_stepped_alternately_stay_independent() {
    let a_alone = {
        let c = instantiate(M);
        init(c, 0.0);
        let r = run_steps(c, 0.0, 200, 0.01, 500.0);
        unsafe { fmi2FreeInstance(c) };
        r
    };
    let a = instantiate(M);
    let b = instantiate(M);
    init(a, 0.0);
    init(b, 0.0);
    let mut ra = Vec::new();
    for i in 0..200 {
        ra.extend(run_steps(a, i as f64 * 0.01, 1, 0.01, 500.0));
        run_steps(b, i as f64 * 0.01, 1, 0.01, -300.0);
    }
    // A step counter-based input in run_steps restarts at 0 for each call, so compare with the
    // same single-step sequence run alone.
    let alone_single = {
        let c = instantiate(M);
        init(c, 0.0);
        let mut r = Vec::new();
        for i in 0..200 {
            r.extend(run_steps(c, i as f64 * 0.01, 1, 0.01, 500.0));
        }
        unsafe { fmi2FreeInstance(c) };
        r
    };
    assert_eq!(ra, alone_single);
    assert_ne!(
        ra, a_alone,
        "the input sequences differ, so must the results"
    );
    unsafe {
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

#[test]
fn logging_honours_categories_and_warnings_are_reported_once() {
    unsafe {
        let c = instantiate(M); // loggingOn = false
        init(c, 0.0);
        assert_eq!(set_real(c, vr(M, "brake_torque"), -10.0), OK);
        // Clamped with a warning, but the category is off: nothing is delivered.
        assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), OK);
        assert!(log_history(c).is_empty(), "{:?}", log_history(c));
        fmi2FreeInstance(c);

        let c = instantiate(M);
        let cat = CString::new("logStatusWarning").unwrap();
        let p = cat.as_ptr();
        assert_eq!(fmi2SetDebugLogging(c, 1, 1, &p), OK);
        init(c, 0.0);
        assert_eq!(set_real(c, vr(M, "brake_torque"), -10.0), OK);
        assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), WARNING);
        assert_eq!(
            fmi2DoStep(c, 0.01, 0.01, 1),
            OK,
            "the warning is given once"
        );
        let warnings: Vec<_> = log_history(c)
            .into_iter()
            .filter(|m| m.contains("brake_torque"))
            .collect();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        // Errors are always delivered, even with every category switched off.
        assert_eq!(fmi2SetDebugLogging(c, 0, 0, std::ptr::null()), OK);
        clear_log(c);
        assert_eq!(fmi2DoStep(c, 3.0, 0.01, 1), ERROR);
        assert_eq!(log_history(c).len(), 1);
        fmi2FreeInstance(c);
    }
}

#[test]
fn internal_step_is_independent_of_the_communication_step() {
    // The same 10 s with communication steps of 1 ms and of 0.25 s agree closely, and exactly at
    // the internal step when H is a multiple of it.
    let speed_after = |h: f64| {
        let c = instantiate(M);
        assert_eq!(set_real(c, vr(M, "initial_speed"), 20.0), OK);
        init(c, 0.0);
        let n = (10.0 / h).round() as usize;
        for i in 0..n {
            assert_eq!(unsafe { fmi2DoStep(c, i as f64 * h, h, 1) }, OK);
        }
        let v = get_real(c, vr(M, "speed")).1;
        unsafe { fmi2FreeInstance(c) };
        v
    };
    let a = speed_after(0.001);
    let b = speed_after(0.25);
    let c = speed_after(0.0008);
    assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    assert!((a - c).abs() < 1e-7, "{a} vs {c}");
}
