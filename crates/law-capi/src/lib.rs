//! # densify-law-capi
//!
//! The C ABI of densify's normal contact laws, declared in
//! `include/densify_law.h`, so that a C or C++ engine (the LAMMPS plugin in
//! `lammps/`) calls the very code densify's DEM calls: the per-contact update
//! of `densify_law::contact_update` (detection with its interpolated ρ0,
//! the midpoint increment of Eq. 6 with Eq. 10 and its S2 cap, no tension,
//! or Storåkers' total Eq. 14) and the stiffness of Eq. 10. No formula of a
//! law is written anywhere else (docs/design.md §12).
//!
//! # Conventions
//! 1. A law is an opaque handle made by `densify_law_from_file` (a
//!    `law.toml` as `densify calibrate` writes it, with K2 and the S2 cap,
//!    which the file does not carry), `densify_law_harthong` (the five
//!    coefficients) or `densify_law_storakers` (K2, n2), and released by
//!    `densify_law_free`.
//! 2. The S2 cap is a scaled value `S2/(K2 R) ≤ cap`, `cap > 0`; `+∞` means
//!    no cap. `densify_cap_bulk_modulus(E, ν, K2)` gives the DEM's default.
//! 3. Every function returns `DENSIFY_OK` (0) or an error code; constructors
//!    write a one-line message naming the file, field and value into the
//!    caller's buffer (truncated to fit, always NUL-terminated).
//! 4. No Rust panic crosses the boundary: each body runs under
//!    `catch_unwind` and a panic becomes `DENSIFY_ERR_PANIC`.
//! 5. Units are densify's (mm, N, MPa); `h = r_i + r_j − d`, walls `h = 2δ`
//!    with pair radius `r_i` (docs/design.md §2).
//! 6. The radical Voronoi cell of one sphere, `densify_radical_cell_volume`
//!    ([`cells`]), is the DEM's per-sphere cell, for engines that want
//!    cells independent of their domain decomposition.

pub mod cells;
pub use cells::DENSIFY_ERR_UNRESOLVED;

use densify_law::{
    ContactState, Harthong, HarthongCoefficients, LawFile, NormalLaw, StiffnessCap, Storakers,
};
use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

/// Success.
pub const DENSIFY_OK: i32 = 0;
/// A bad argument (message in the buffer for constructors).
pub const DENSIFY_ERR_INPUT: i32 = 1;
/// A null pointer where a value was required.
pub const DENSIFY_ERR_NULL: i32 = 2;
/// A Rust panic, caught at the boundary (a bug of densify).
pub const DENSIFY_ERR_PANIC: i32 = 3;

/// The opaque law handle of the header.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DensifyLaw {
    law: NormalLaw,
}

/// `densify_contact_state` of the header: [`ContactState`] with `closed`
/// as 0/1.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DensifyContactState {
    pub h: f64,
    pub force: f64,
    pub rho: f64,
    pub rho0: f64,
    pub closed: i32,
    pub reserved: i32,
}

/// `densify_update` of the header: [`densify_law::Update`] with flags as 0/1.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DensifyUpdate {
    pub stiffness: f64,
    pub capped: i32,
    pub detected: i32,
}

impl From<ContactState> for DensifyContactState {
    fn from(s: ContactState) -> Self {
        DensifyContactState {
            h: s.h,
            force: s.force,
            rho: s.rho,
            rho0: s.rho0,
            closed: i32::from(s.closed),
            reserved: 0,
        }
    }
}

impl From<DensifyContactState> for ContactState {
    fn from(s: DensifyContactState) -> Self {
        ContactState {
            h: s.h,
            force: s.force,
            rho: s.rho,
            rho0: s.rho0,
            closed: s.closed != 0,
        }
    }
}

/// Copy `message` into `buf` of `len` bytes, truncated, NUL-terminated.
///
/// # Safety
/// `buf` is null or valid for `len` bytes.
unsafe fn write_message(buf: *mut c_char, len: usize, message: &str) {
    if buf.is_null() || len == 0 {
        return;
    }
    let bytes = message.as_bytes();
    let n = bytes.len().min(len - 1);
    std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf.cast::<u8>(), n);
    *buf.add(n) = 0;
}

/// Run `body` with panics caught (convention 4).
fn guarded(body: impl FnOnce() -> i32) -> i32 {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or(DENSIFY_ERR_PANIC)
}

/// The checks of the scalar inputs of the constructors, one line each.
fn check_k2(k2: f64) -> Result<(), String> {
    if k2.is_finite() && k2 > 0.0 {
        Ok(())
    } else {
        Err(format!("k2 = {k2}: must be a positive finite stress (MPa)"))
    }
}

fn cap_of(cap: f64) -> Result<StiffnessCap, String> {
    if cap == f64::INFINITY {
        Ok(StiffnessCap::None)
    } else if cap.is_finite() && cap > 0.0 {
        Ok(StiffnessCap::Scaled(cap))
    } else {
        Err(format!(
            "cap = {cap}: the scaled S2 cap must be positive (or infinite for none)"
        ))
    }
}

/// Box a law into `out`, or write the message (convention 3).
///
/// # Safety
/// `out` is null or valid for a write; `err` as in [`write_message`].
unsafe fn finish(
    made: Result<NormalLaw, String>,
    out: *mut *mut DensifyLaw,
    err: *mut c_char,
    err_len: usize,
) -> i32 {
    if out.is_null() {
        write_message(err, err_len, "out: null pointer for the new law");
        return DENSIFY_ERR_NULL;
    }
    match made {
        Ok(law) => {
            *out = Box::into_raw(Box::new(DensifyLaw { law }));
            write_message(err, err_len, "");
            DENSIFY_OK
        }
        Err(message) => {
            *out = std::ptr::null_mut();
            write_message(err, err_len, &message);
            DENSIFY_ERR_INPUT
        }
    }
}

/// The Harthong law of a `law.toml` (its coefficients) with `k2` and `cap`.
/// The engine forms ρ_ij by Eq. 5 (the plugin's pair style), so a file of
/// another form (`densify_law::form`) is refused rather than run with the
/// wrong pair density.
fn law_from_file(path: &Path, k2: f64, cap: f64) -> Result<NormalLaw, String> {
    let file = LawFile::read(path).map_err(|e| e.to_string())?;
    let named = |m: String| format!("{}: {m}", path.display());
    if let Some(why) = file.form.engine_refusal() {
        return Err(named(why));
    }
    check_k2(k2).map_err(named)?;
    let cap = cap_of(cap).map_err(named)?;
    Ok(NormalLaw::Harthong {
        law: Harthong::new(file.coefficients, cap),
        k2,
    })
}

/// Create the Harthong law of the `law.toml` at `path` with K2 (MPa) and
/// the scaled S2 cap (`+∞`: none).
///
/// # Safety
/// `path` is null or a NUL-terminated string; `out` is null or writable;
/// `err` is null or valid for `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn densify_law_from_file(
    path: *const c_char,
    k2: f64,
    cap: f64,
    out: *mut *mut DensifyLaw,
    err: *mut c_char,
    err_len: usize,
) -> i32 {
    guarded(|| {
        if path.is_null() {
            write_message(err, err_len, "path: null pointer for the law.toml path");
            return DENSIFY_ERR_NULL;
        }
        let made = match CStr::from_ptr(path).to_str() {
            Ok(p) => law_from_file(Path::new(p), k2, cap),
            Err(_) => Err("path: not valid UTF-8".to_string()),
        };
        finish(made, out, err, err_len)
    })
}

/// Create the Harthong law of `coefficients` = (α1, β1, γ1, δ1, α2) with
/// K2 (MPa) and the scaled S2 cap (`+∞`: none).
///
/// # Safety
/// `coefficients` is null or valid for 5 reads; `out` and `err` as in
/// [`densify_law_from_file`].
#[no_mangle]
pub unsafe extern "C" fn densify_law_harthong(
    coefficients: *const f64,
    k2: f64,
    cap: f64,
    out: *mut *mut DensifyLaw,
    err: *mut c_char,
    err_len: usize,
) -> i32 {
    guarded(|| {
        if coefficients.is_null() {
            write_message(err, err_len, "coefficients: null pointer");
            return DENSIFY_ERR_NULL;
        }
        let mut a = [0.0; 5];
        a.copy_from_slice(std::slice::from_raw_parts(coefficients, 5));
        let c = HarthongCoefficients::from_array(a);
        let made = c
            .validate()
            .and_then(|()| check_k2(k2))
            .and_then(|()| cap_of(cap))
            .map(|cap| NormalLaw::Harthong {
                law: Harthong::new(c, cap),
                k2,
            });
        finish(made, out, err, err_len)
    })
}

/// Create Storåkers' law (Eq. 14) for K2 (MPa) and n2 ∈ [0, 1].
///
/// # Safety
/// `out` and `err` as in [`densify_law_from_file`].
#[no_mangle]
pub unsafe extern "C" fn densify_law_storakers(
    k2: f64,
    n2: f64,
    out: *mut *mut DensifyLaw,
    err: *mut c_char,
    err_len: usize,
) -> i32 {
    guarded(|| {
        let made = check_k2(k2).and_then(|()| {
            if (0.0..=1.0).contains(&n2) {
                Ok(NormalLaw::Storakers(Storakers { k2, n2 }))
            } else {
                Err(format!("n2 = {n2}: must lie in [0, 1]"))
            }
        });
        finish(made, out, err, err_len)
    })
}

/// Release a law made by one of the constructors (null: nothing).
///
/// # Safety
/// `law` is null or a handle from a constructor, not yet freed.
#[no_mangle]
pub unsafe extern "C" fn densify_law_free(law: *mut DensifyLaw) {
    if !law.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(law))));
    }
}

/// A new open candidate (`h = −∞`, F = 0, open).
#[no_mangle]
pub extern "C" fn densify_contact_new() -> DensifyContactState {
    ContactState::NEW.into()
}

/// Advance `state` to approach `h` (mm) at pair density `rho` for a contact
/// of pair radius `radius` (mm); the outcome in `out` (may be null).
/// `DENSIFY_ERR_INPUT` for a radius that is not positive and finite or a
/// NaN `h` or `rho`; the state is then unchanged.
///
/// # Safety
/// `law` is a live handle; `state` is valid for read and write; `out` is
/// null or writable.
#[no_mangle]
pub unsafe extern "C" fn densify_law_update(
    law: *const DensifyLaw,
    radius: f64,
    h: f64,
    rho: f64,
    state: *mut DensifyContactState,
    out: *mut DensifyUpdate,
) -> i32 {
    guarded(|| {
        if law.is_null() || state.is_null() {
            return DENSIFY_ERR_NULL;
        }
        if !(radius.is_finite() && radius > 0.0) || h.is_nan() || rho.is_nan() {
            return DENSIFY_ERR_INPUT;
        }
        let mut s: ContactState = (*state).into();
        let u = (*law).law.update(&mut s, radius, h, rho);
        *state = s.into();
        if !out.is_null() {
            *out = DensifyUpdate {
                stiffness: u.stiffness,
                capped: i32::from(u.capped),
                detected: i32::from(u.detected),
            };
        }
        DENSIFY_OK
    })
}

/// The scaled Harthong stiffness at `x = h/R`, pair density `rho` and
/// detection density `rho0`: `S1/(K2R)`, `S2/(K2R)` after the cap, and
/// whether the cap applied. For Storåkers' law, `DENSIFY_ERR_INPUT`.
///
/// # Safety
/// `law` is a live handle; the outputs are null or writable.
#[no_mangle]
pub unsafe extern "C" fn densify_law_stiffness(
    law: *const DensifyLaw,
    x: f64,
    rho: f64,
    rho0: f64,
    s1: *mut f64,
    s2: *mut f64,
    capped: *mut i32,
) -> i32 {
    guarded(|| {
        if law.is_null() {
            return DENSIFY_ERR_NULL;
        }
        let NormalLaw::Harthong { law, .. } = (*law).law else {
            return DENSIFY_ERR_INPUT;
        };
        let s = law.stiffness(x, rho, rho0);
        if !s1.is_null() {
            *s1 = s.s1;
        }
        if !s2.is_null() {
            *s2 = s.s2;
        }
        if !capped.is_null() {
            *capped = i32::from(s.capped);
        }
        DENSIFY_OK
    })
}

/// K2 (MPa) of the law, the stress scale of `F/(K2 R²)`; NaN for null.
///
/// # Safety
/// `law` is null or a live handle.
#[no_mangle]
pub unsafe extern "C" fn densify_law_k2(law: *const DensifyLaw) -> f64 {
    if law.is_null() {
        f64::NAN
    } else {
        (*law).law.k2()
    }
}

/// 1 if the law needs the pair density (Harthong), 0 if not (Storåkers).
///
/// # Safety
/// `law` is null or a live handle.
#[no_mangle]
pub unsafe extern "C" fn densify_law_needs_density(law: *const DensifyLaw) -> i32 {
    if law.is_null() {
        0
    } else {
        i32::from(matches!((*law).law, NormalLaw::Harthong { .. }))
    }
}

/// The DEM's default scaled S2 cap: the bulk modulus `E/(3(1 − 2ν))` over
/// K2 (docs/design.md §3); NaN when E, ν or K2 is out of range.
#[no_mangle]
pub extern "C" fn densify_cap_bulk_modulus(young: f64, poisson: f64, k2: f64) -> f64 {
    let ok = young.is_finite() && young > 0.0 && poisson > -1.0 && poisson < 0.5;
    match (
        ok && check_k2(k2).is_ok(),
        StiffnessCap::bulk_modulus(young, poisson, k2),
    ) {
        (true, StiffnessCap::Scaled(c)) => c,
        _ => f64::NAN,
    }
}

/// The version of this ABI ("densify-law-capi 1").
#[no_mangle]
pub extern "C" fn densify_law_abi_version() -> *const c_char {
    c"densify-law-capi 1".as_ptr()
}
