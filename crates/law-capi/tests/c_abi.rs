//! The header against the Rust side: a C program (tests/c/abi_check.c)
//! compiled by the system C compiler against `include/densify_law.h` and the
//! crate's static library prints the struct layout and the state after each
//! update of one contact's history; the same history through
//! `densify_law::NormalLaw` must give the same bits.

mod common;

use common::{crate_dir, run, runs, static_lib};
use densify_law::{ContactState, Harthong, HarthongCoefficients, LawFile, NormalLaw, StiffnessCap};
use densify_law_capi::{DensifyContactState, DensifyUpdate};
use densify_mesh::tools::not_run;
use std::io::Write;
use std::mem::{offset_of, size_of};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Compile the C driver into `dir`; None (with the notice) without `cc`.
fn compile_driver(dir: &Path, test: &str) -> Option<PathBuf> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    if !runs(&cc) {
        not_run(test, &format!("no C compiler `{cc}` on PATH"));
        return None;
    }
    let exe = dir.join("abi_check");
    run(Command::new(&cc)
        .arg("-std=c11")
        .arg("-Wall")
        .arg("-Werror")
        .arg("-I")
        .arg(crate_dir().join("include"))
        .arg(crate_dir().join("tests/c/abi_check.c"))
        .arg(static_lib())
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe));
    Some(exe)
}

/// The neighbourhood of abi_check.c's cell, through `densify_law` directly.
fn fixed_cell() -> f64 {
    use densify_law::polyhedron::{ConvexPolyhedron, Vec3};
    use densify_law::radical_cell::{radical_cell, Candidate};
    let mut c: Vec<Candidate> = (0..14)
        .map(|k: usize| {
            let mut d = [0.0; 3];
            if k < 8 {
                for (a, x) in d.iter_mut().enumerate() {
                    *x = if (k >> a) & 1 == 1 {
                        1.3
                    } else {
                        -1.3 + 0.05 * a as f64
                    };
                }
            } else {
                d[(k - 8) / 2] = if (k - 8) % 2 == 1 { -2.1 } else { 1.9 };
            }
            let r = 0.8 + 0.4 * ((k * 5) % 14) as f64 / 13.0;
            Candidate::new(Vec3(d), r, (100 - k) as u64)
        })
        .collect();
    let (lo, hi) = (Vec3::new(-3.0, -3.0, -3.0), Vec3::new(3.0, 3.0, 3.0));
    radical_cell(
        &mut ConvexPolyhedron::default(),
        1.0,
        1.25,
        5.0,
        lo,
        hi,
        &mut c,
    )
    .unwrap()
}

fn write_law(dir: &Path) -> PathBuf {
    let path = dir.join("law.toml");
    let file = LawFile {
        form: densify_law::LawForm::Eq10,
        form_version: 1,
        material: Some("lead".into()),
        n2: Some(0.236),
        source: Some("c_abi test".into()),
        date: None,
        // A fitted set of lead (calibrate, Dec 2026), digits as written.
        coefficients: HarthongCoefficients {
            alpha1: 0.12937065712300458,
            beta1: 3.936430182503763,
            gamma1: 4.546446052486636,
            delta1: 2.8009069392427115,
            alpha2: 12.789548066068352,
        }
        .into(),
        std_errors: None,
    };
    std::fs::write(&path, file.to_toml()).unwrap();
    path
}

/// One contact's history (radius, h, ρ): approach, detection between two
/// updates, loading with S2 growing until the cap, unloading to zero force,
/// opening, and a second detection.
fn history() -> Vec<(f64, f64, f64)> {
    let r = 0.19;
    let mut rows = vec![(r, -0.002, 0.55), (r, 0.001, 0.58)];
    for k in 1..=40 {
        let t = k as f64 / 40.0;
        rows.push((r, 0.001 + 0.06 * t, 0.58 + 0.43 * t));
    }
    rows.extend([
        (r, 0.03, 0.9),
        (r, 0.0, 0.85),
        (r, -0.01, 0.8),
        (r, 0.004, 0.83),
    ]);
    rows
}

#[test]
fn the_header_layout_and_every_update_match_the_rust_law_bit_for_bit() {
    let test = "c_abi::the_header_layout_and_every_update_match_the_rust_law_bit_for_bit";
    let dir = tempfile::tempdir().unwrap();
    let Some(exe) = compile_driver(dir.path(), test) else {
        return;
    };
    let law_path = write_law(dir.path());
    let (k2, cap) = (20.26, 40.0);
    let input: String = history()
        .iter()
        .map(|(r, h, rho)| format!("{r:e} {h:e} {rho:e}\n"))
        .collect();
    let mut child = Command::new(&exe)
        .arg(&law_path)
        .arg(format!("{k2:e}"))
        .arg(format!("{cap:e}"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{:?}", out.status);
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();

    let layout: Vec<usize> = lines.next().unwrap()["layout ".len()..]
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    let want = [
        size_of::<DensifyContactState>(),
        offset_of!(DensifyContactState, h),
        offset_of!(DensifyContactState, force),
        offset_of!(DensifyContactState, rho),
        offset_of!(DensifyContactState, rho0),
        offset_of!(DensifyContactState, closed),
        size_of::<DensifyUpdate>(),
        offset_of!(DensifyUpdate, stiffness),
        offset_of!(DensifyUpdate, capped),
        offset_of!(DensifyUpdate, detected),
    ];
    assert_eq!(layout, want, "C layout against Rust layout");
    assert_eq!(lines.next(), Some("version densify-law-capi 1"));
    let cell: Vec<&str> = lines.next().unwrap().split(' ').collect();
    assert_eq!(
        cell[..2],
        ["cell", "0"],
        "the radical cell from C: {cell:?}"
    );
    let volume = fixed_cell();
    assert_eq!(
        cell[2].parse::<f64>().unwrap().to_bits(),
        volume.to_bits(),
        "{cell:?} against {volume}"
    );
    assert!(volume > 1.0 && volume < 27.0, "{volume}");

    let file = LawFile::read(&law_path).unwrap();
    let harthong = Harthong::new(file.coefficients, StiffnessCap::Scaled(cap));
    let law = NormalLaw::Harthong { law: harthong, k2 };
    let mut state = ContactState::NEW;
    let (mut detections, mut capped) = (0, 0);
    for &(r, h, rho) in &history() {
        let u = law.update(&mut state, r, h, rho);
        let c: Vec<&str> = lines.next().unwrap().split(' ').collect();
        assert_eq!(c[0], "state", "{c:?}");
        let f = |k: usize| c[k].parse::<f64>().unwrap().to_bits();
        let want = [state.h, state.force, state.rho, state.rho0, u.stiffness];
        let got = [f(1), f(2), f(3), f(4), f(6)];
        assert_eq!(
            got,
            want.map(f64::to_bits),
            "h = {h}: {c:?} against {state:?} {u:?}"
        );
        assert_eq!(
            (c[5], c[7], c[8]),
            (
                if state.closed { "1" } else { "0" },
                if u.capped { "1" } else { "0" },
                if u.detected { "1" } else { "0" }
            )
        );
        detections += usize::from(u.detected);
        capped += usize::from(u.capped);
        let s: Vec<&str> = lines.next().unwrap().split(' ').collect();
        let st = harthong.stiffness(h / r, rho, 0.6);
        assert_eq!(s[1], "0");
        assert_eq!(s[2].parse::<f64>().unwrap().to_bits(), st.s1.to_bits());
        assert_eq!(s[3].parse::<f64>().unwrap().to_bits(), st.s2.to_bits());
        assert_eq!(s[4], if st.capped { "1" } else { "0" });
    }
    // The history does what it is meant to exercise.
    assert_eq!(detections, 2, "two detections");
    assert!(capped > 0, "the cap is reached");
    assert!(lines.next().is_none());
}

#[test]
fn a_law_file_with_a_missing_coefficient_is_named_from_c() {
    let test = "c_abi::a_law_file_with_a_missing_coefficient_is_named_from_c";
    let dir = tempfile::tempdir().unwrap();
    let Some(exe) = compile_driver(dir.path(), test) else {
        return;
    };
    let bad = dir.path().join("bad_law.toml");
    std::fs::write(
        &bad,
        "[coefficients]\nalpha1 = 1\nbeta1 = 1\ngamma1 = 1\ndelta1 = 8\n",
    )
    .unwrap();
    let out = Command::new(&exe)
        .arg(&bad)
        .args(["20", "inf"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let text = String::from_utf8(out.stdout).unwrap();
    let line = text.lines().find(|l| l.starts_with("error")).unwrap();
    assert!(line.starts_with("error 1 "), "{line}");
    assert!(
        line.contains("bad_law.toml") && line.contains("alpha2"),
        "{line}"
    );

    // A good file with a bad K2 names the file and the value.
    let good = write_law(dir.path());
    let out = Command::new(&exe)
        .arg(&good)
        .args(["-3", "inf"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("law.toml: k2 = -3"), "{text}");
}

/// A `law.toml` of a form whose pair density the engine does not form is
/// refused, naming the file, the field and the value; `eq10` is taken.
#[test]
fn a_law_file_of_another_form_is_refused() {
    use densify_law_capi::*;
    let dir = tempfile::tempdir().unwrap();
    let c =
        "[coefficients]\nalpha1 = 0.83\nbeta1 = 1.96\ngamma1 = 4.72\ndelta1 = 8.0\nalpha2 = 13.2\n";
    let power_decay =
        "[coefficients]\na = 7.5\nm = 0.1\nb = -6.7\nc = 4.4\nalpha2 = 19\nc2 = 0.78\n";
    let open = |form: &str| {
        let p = dir.path().join(format!("{form}.toml"));
        let c = if form == "power-decay" {
            power_decay
        } else {
            c
        };
        std::fs::write(&p, format!("form = \"{form}\"\n{c}")).unwrap();
        let path = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
        let mut law: *mut DensifyLaw = std::ptr::null_mut();
        let mut err = [0 as std::ffi::c_char; 256];
        let rc = unsafe {
            densify_law_from_file(path.as_ptr(), 20.5, 1e3, &mut law, err.as_mut_ptr(), 256)
        };
        let msg = unsafe { std::ffi::CStr::from_ptr(err.as_ptr()) }
            .to_str()
            .unwrap()
            .to_string();
        if !law.is_null() {
            unsafe { densify_law_free(law) };
        }
        (rc, msg)
    };
    assert_eq!(open("eq10").0, DENSIFY_OK);
    let (rc, msg) = open("eq10-neighbourhood");
    assert_eq!(rc, DENSIFY_ERR_INPUT);
    assert!(
        msg.contains("eq10-neighbourhood.toml") && msg.contains("`form` = \"eq10-neighbourhood\""),
        "{msg}"
    );
    // A valid power-decay file: refused for its stiffness, not its fields.
    let (rc, msg) = open("power-decay");
    assert_eq!(rc, DENSIFY_ERR_INPUT);
    assert!(
        msg.contains("power-decay.toml")
            && msg.contains("`form` = \"power-decay\"")
            && msg.contains("Eq. 10's stiffness only"),
        "{msg}"
    );
}

/// The Rust entry points directly: errors and the panic-free boundary.
#[test]
fn constructors_reject_bad_numbers_with_a_message() {
    use densify_law_capi::*;
    let mut law: *mut DensifyLaw = std::ptr::null_mut();
    let mut err = [0 as std::ffi::c_char; 128];
    let c = HarthongCoefficients::paper(0.24).to_array();
    let rc =
        unsafe { densify_law_harthong(c.as_ptr(), 20.5, 0.0, &mut law, err.as_mut_ptr(), 128) };
    let msg = unsafe { std::ffi::CStr::from_ptr(err.as_ptr()) }
        .to_str()
        .unwrap();
    assert_eq!(rc, DENSIFY_ERR_INPUT);
    assert!(law.is_null() && msg.starts_with("cap = 0"), "{msg}");
    let mut nan = c;
    nan[4] = f64::NAN;
    let rc =
        unsafe { densify_law_harthong(nan.as_ptr(), 20.5, 1e3, &mut law, err.as_mut_ptr(), 128) };
    let msg = unsafe { std::ffi::CStr::from_ptr(err.as_ptr()) }
        .to_str()
        .unwrap();
    assert!(rc == DENSIFY_ERR_INPUT && msg.contains("alpha2"), "{msg}");
    // A message longer than the buffer is cut and still terminated.
    let mut small = [1 as std::ffi::c_char; 8];
    let rc = unsafe { densify_law_storakers(20.5, 2.0, &mut law, small.as_mut_ptr(), 8) };
    let msg = unsafe { std::ffi::CStr::from_ptr(small.as_ptr()) }
        .to_str()
        .unwrap();
    assert_eq!((rc, msg), (DENSIFY_ERR_INPUT, "n2 = 2:"));

    let rc = unsafe { densify_law_storakers(20.5, 0.24, &mut law, std::ptr::null_mut(), 0) };
    assert!(rc == DENSIFY_OK && !law.is_null());
    let mut s = densify_contact_new();
    let bad = unsafe { densify_law_update(law, -1.0, 0.1, 0.5, &mut s, std::ptr::null_mut()) };
    assert_eq!((bad, s), (DENSIFY_ERR_INPUT, densify_contact_new()));
    assert_eq!(unsafe { densify_law_needs_density(law) }, 0);
    unsafe { densify_law_free(law) };
    let cap = densify_cap_bulk_modulus(10_000.0, 0.435, 20.5);
    assert!((cap - 10_000.0 / 0.39 / 20.5).abs() < 1e-9, "{cap}");
    assert!(densify_cap_bulk_modulus(10_000.0, 0.5, 20.5).is_nan());
}
