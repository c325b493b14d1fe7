//! A DEM state as the LAMMPS plugin (`lammps/`, docs/design.md §12) reads
//! it: a LAMMPS data file of the spheres and a `densify-lammps-state 1` file
//! of the per-sphere densities and the contact histories.
//!
//! # The data file
//! `atom_style sphere`, one atom type, atom `k + 1` is sphere `k`:
//! `id type diameter density x y z` with diameter `2 r` (exact) and the given
//! mass density; the box is the domain (`lo hi` per axis), walls or periodic
//! (the input script's `boundary` says which). Periodic centres are wrapped
//! into `[lo, hi)`.
//!
//! # The state file
//! ```text
//! # comment lines
//! format densify-lammps-state 1
//! atoms N
//! <tag> <rho>                                   (N lines)
//! contacts M
//! <tag_i> <partner> <h> <force> <rho> <rho0> <closed>   (M lines)
//! ```
//! `partner` is the other sphere's tag or `w0`…`w5` for wall `w = 2 axis +
//! side`; each sphere pair is listed once and the plugin gives it to both
//! atoms. `h = -inf` marks a candidate never updated.
//!
//! Numbers are written in Rust's shortest round-trip form, so the plugin
//! reads back the same bits.

use crate::{BoundaryKind, Contact, Packing, Partner};
use std::fmt::Write;

/// The LAMMPS data file of `packing` with mass density `density` (module docs).
pub fn data_file(packing: &Packing, density: f64) -> String {
    let d = &packing.domain;
    let boundary = if d.is_periodic() {
        BoundaryKind::Periodic
    } else {
        BoundaryKind::Walls
    };
    let mut s = format!(
        "LAMMPS data file: densify packing, {} spheres, {boundary}\n\n{} atoms\n1 atom types\n\n",
        packing.len(),
        packing.len()
    );
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(s, "{} {} {name}lo {name}hi", d.lo[a], d.hi[a]);
    }
    s.push_str("\nAtoms # sphere\n\n");
    for (k, (&x, &r)) in packing.positions.iter().zip(&packing.radii).enumerate() {
        let p = d.wrap(x);
        let _ = writeln!(
            s,
            "{} 1 {} {density} {} {} {}",
            k + 1,
            2.0 * r,
            p[0],
            p[1],
            p[2]
        );
    }
    s
}

/// The state file of per-sphere `densities` and `contacts` (module docs).
pub fn state_file(densities: &[f64], contacts: &[Contact]) -> String {
    let mut s = String::from(
        "# densify DEM state for the LAMMPS plugin: densities, then contact histories\n\
         format densify-lammps-state 1\n",
    );
    let _ = writeln!(s, "atoms {}", densities.len());
    for (k, rho) in densities.iter().enumerate() {
        let _ = writeln!(s, "{} {rho}", k + 1);
    }
    let _ = writeln!(s, "contacts {}", contacts.len());
    for c in contacts {
        let partner = match c.partner {
            Partner::Sphere { j, .. } => (j + 1).to_string(),
            Partner::Wall(w) => format!("w{w}"),
        };
        let _ = writeln!(
            s,
            "{} {partner} {} {} {} {} {}",
            c.i + 1,
            c.h,
            c.force,
            c.rho,
            c.rho0,
            u8::from(c.active)
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Domain, Vec3};

    fn two() -> Packing {
        Packing {
            positions: vec![Vec3([0.25, 0.5, 0.5]), Vec3([1.1, 0.5, 0.5])],
            radii: vec![0.25, 0.1 + 0.2],
            domain: Domain::periodic(Vec3([0.0; 3]), Vec3([1.0, 1.0, 1.0])),
        }
    }

    #[test]
    fn the_data_file_wraps_periodic_centres_and_keeps_every_bit() {
        let text = data_file(&two(), 1.0);
        assert!(text.contains("\n2 atoms\n1 atom types\n"), "{text}");
        assert!(text.contains("\n0 1 xlo xhi\n"), "{text}");
        // 1.1 wraps to 1.1 − 1; the diameter is 2 r with r = 0.1 + 0.2.
        let want = format!("\n2 1 {} 1 {} 0.5 0.5\n", 2.0 * (0.1 + 0.2), 1.1 - 1.0);
        assert!(text.contains(&want), "{text}");
        let row = text.lines().last().unwrap();
        let d: f64 = row.split(' ').nth(2).unwrap().parse().unwrap();
        assert_eq!(d.to_bits(), (2.0 * (0.1 + 0.2f64)).to_bits());
    }

    #[test]
    fn the_state_file_lists_densities_and_contacts_with_walls_by_name() {
        let mut c = Contact::new(0, Partner::Wall(3), 0.25);
        c.h = 0.01;
        c.force = 2.5;
        c.rho = 0.7;
        c.rho0 = 0.6;
        c.active = true;
        let open = Contact::new(
            0,
            Partner::Sphere {
                j: 1,
                shift: [1, 0, 0],
            },
            0.27,
        );
        let text = state_file(&[0.7, 0.65], &[c, open]);
        let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(
            lines,
            [
                "format densify-lammps-state 1",
                "atoms 2",
                "1 0.7",
                "2 0.65",
                "contacts 2",
                "1 w3 0.01 2.5 0.7 0.6 1",
                "1 2 -inf 0 0 0 0"
            ]
        );
    }
}
