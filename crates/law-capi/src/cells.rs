//! The radical cell of one sphere through the C ABI
//! (`densify_radical_cell_volume`): [`densify_law::radical_cell`], the step
//! densify's DEM tessellation takes per sphere, for the LAMMPS plugin's
//! `fix densify/store ... cells every N` (docs/design.md §12).
//!
//! The engine gathers every sphere and periodic image within `range` of the
//! centre (its owned and ghost atoms) in any order; the cell sorts them by
//! distance, ties by the engine's key (the atom tag) and then the branch
//! vector. So the cell of an atom does not depend on how the engine's
//! ranks split the box: one and two MPI ranks give the same bits.

use crate::{guarded, write_message, DENSIFY_ERR_INPUT, DENSIFY_ERR_NULL, DENSIFY_OK};
use densify_law::polyhedron::{ConvexPolyhedron, Vec3};
use densify_law::radical_cell::{radical_cell, Candidate};
use std::cell::RefCell;
use std::ffi::c_char;

/// The candidates cannot close the cell within `range`.
pub const DENSIFY_ERR_UNRESOLVED: i32 = 4;

thread_local! {
    /// The polyhedron and candidate buffers, reused from call to call.
    static BUFFERS: RefCell<(ConvexPolyhedron, Vec<Candidate>)> = RefCell::default();
}

/// The checks of the scalar and box inputs, one message each.
fn check(radius: f64, r_max: f64, range: f64, lo: [f64; 3], hi: [f64; 3]) -> Result<(), String> {
    if !(radius.is_finite() && radius > 0.0) {
        return Err(format!(
            "radius = {radius}: must be positive and finite (mm)"
        ));
    }
    if !(r_max.is_finite() && r_max >= radius) {
        return Err(format!(
            "r_max = {r_max}: must be finite and at least radius = {radius}"
        ));
    }
    if !(range.is_finite() && range > 0.0) {
        return Err(format!("range = {range}: must be positive and finite (mm)"));
    }
    for a in 0..3 {
        if !(lo[a].is_finite() && hi[a].is_finite() && lo[a] < 0.0 && hi[a] > 0.0) {
            return Err(format!(
                "box axis {a}: lo = {}, hi = {}: the box must hold the centre (lo < 0 < hi, relative)",
                lo[a], hi[a]
            ));
        }
    }
    Ok(())
}

/// The volume (mm³) of the radical cell of a sphere of radius `radius`:
/// the box `[lo, hi]` relative to its centre (walls, or `±L/2` along a
/// periodic axis) clipped by the `n` candidates with branch vectors
/// `branch[3k..3k+3]` (from the centre), radii `radii[k]` and tie keys
/// `keys[k]`, all within `range` of the centre, among spheres of radius at
/// most `r_max`. `DENSIFY_ERR_UNRESOLVED` when a sphere beyond `range`
/// could still cut the cell (the cell's reach in `*reach`, when not null);
/// `DENSIFY_ERR_INPUT` with a message naming the argument for a bad one.
///
/// # Safety
/// `lo`, `hi` are valid for 3 reads; for `n > 0`, `branch` for `3n`,
/// `radii` and `keys` for `n`; `volume` is writable; `reach` is null or
/// writable; `err` is null or valid for `err_len` bytes.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn densify_radical_cell_volume(
    radius: f64,
    r_max: f64,
    range: f64,
    lo: *const f64,
    hi: *const f64,
    n: usize,
    branch: *const f64,
    radii: *const f64,
    keys: *const u64,
    volume: *mut f64,
    reach: *mut f64,
    err: *mut c_char,
    err_len: usize,
) -> i32 {
    guarded(|| {
        if lo.is_null() || hi.is_null() || volume.is_null() {
            write_message(err, err_len, "lo, hi or volume: null pointer");
            return DENSIFY_ERR_NULL;
        }
        if n > 0 && (branch.is_null() || radii.is_null() || keys.is_null()) {
            write_message(
                err,
                err_len,
                "branch, radii or keys: null pointer with n > 0",
            );
            return DENSIFY_ERR_NULL;
        }
        let (lo, hi) = ([*lo, *lo.add(1), *lo.add(2)], [*hi, *hi.add(1), *hi.add(2)]);
        if let Err(m) = check(radius, r_max, range, lo, hi) {
            write_message(err, err_len, &m);
            return DENSIFY_ERR_INPUT;
        }
        let (branch, radii, keys) = if n > 0 {
            (
                std::slice::from_raw_parts(branch, 3 * n),
                std::slice::from_raw_parts(radii, n),
                std::slice::from_raw_parts(keys, n),
            )
        } else {
            (&[][..], &[][..], &[][..])
        };
        BUFFERS.with_borrow_mut(|(poly, cands)| {
            cands.clear();
            for k in 0..n {
                let d = Vec3::new(branch[3 * k], branch[3 * k + 1], branch[3 * k + 2]);
                let rj = radii[k];
                if !(d.norm2() > 0.0
                    && d.norm2().is_finite()
                    && rj.is_finite()
                    && rj > 0.0
                    && rj <= r_max)
                {
                    write_message(
                        err,
                        err_len,
                        &format!(
                            "candidate {k} (key {}): branch ({}, {}, {}), radius {rj}: \
                             must be a nonzero finite vector and a radius in (0, r_max = {r_max}]",
                            keys[k], d[0], d[1], d[2]
                        ),
                    );
                    return DENSIFY_ERR_INPUT;
                }
                cands.push(Candidate::new(d, rj, keys[k]));
            }
            let cell = radical_cell(poly, radius, r_max, range, Vec3(lo), Vec3(hi), cands);
            match cell {
                Ok(v) => {
                    *volume = v;
                    write_message(err, err_len, "");
                    DENSIFY_OK
                }
                Err(e) => {
                    if !reach.is_null() {
                        *reach = e.reach;
                    }
                    write_message(err, err_len, &e.to_string());
                    DENSIFY_ERR_UNRESOLVED
                }
            }
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Call the ABI on a candidate list; (status, volume, message).
    fn call(
        r: f64,
        r_max: f64,
        range: f64,
        half: f64,
        c: &[([f64; 3], f64, u64)],
    ) -> (i32, f64, String) {
        let branch: Vec<f64> = c.iter().flat_map(|x| x.0).collect();
        let radii: Vec<f64> = c.iter().map(|x| x.1).collect();
        let keys: Vec<u64> = c.iter().map(|x| x.2).collect();
        let (lo, hi) = ([-half; 3], [half; 3]);
        let (mut v, mut reach) = (f64::NAN, f64::NAN);
        let mut err = [0 as c_char; 256];
        let status = unsafe {
            densify_radical_cell_volume(
                r,
                r_max,
                range,
                lo.as_ptr(),
                hi.as_ptr(),
                c.len(),
                branch.as_ptr(),
                radii.as_ptr(),
                keys.as_ptr(),
                &mut v,
                &mut reach,
                err.as_mut_ptr(),
                err.len(),
            )
        };
        let m = unsafe { std::ffi::CStr::from_ptr(err.as_ptr()) }
            .to_string_lossy()
            .into_owned();
        (status, v, m)
    }

    fn cube_neighbours() -> Vec<([f64; 3], f64, u64)> {
        (0..6)
            .map(|k| {
                let mut d = [0.0; 3];
                d[k / 2] = if k % 2 == 0 { 2.0 } else { -2.0 };
                (d, 1.0, 10 + k as u64)
            })
            .collect()
    }

    #[test]
    fn the_simple_cubic_cell_through_the_abi_is_the_cube() {
        let (s, v, m) = call(1.0, 1.0, 4.0, 3.0, &cube_neighbours());
        assert_eq!((s, m.as_str()), (DENSIFY_OK, ""));
        assert!((v - 8.0).abs() < 1e-12, "{v}");
    }

    #[test]
    fn an_unclosed_cell_and_bad_arguments_are_refused_with_a_message() {
        let mut c = cube_neighbours();
        c.pop();
        let (s, _, m) = call(1.0, 1.0, 2.5, 3.0, &c);
        assert_eq!(s, DENSIFY_ERR_UNRESOLVED);
        assert!(m.contains("range 2.5"), "{m}");
        let (s, _, m) = call(-1.0, 1.0, 4.0, 3.0, &c);
        assert_eq!(s, DENSIFY_ERR_INPUT);
        assert!(m.starts_with("radius = -1"), "{m}");
        let (s, _, m) = call(1.0, 1.0, 4.0, -3.0, &c);
        assert_eq!(s, DENSIFY_ERR_INPUT);
        assert!(m.starts_with("box axis 0"), "{m}");
        c[2].1 = 2.0;
        let (s, _, m) = call(1.0, 1.0, 4.0, 3.0, &c);
        assert_eq!(s, DENSIFY_ERR_INPUT);
        assert!(m.starts_with("candidate 2 (key 12)"), "{m}");
    }
}
