//! Run outputs: `curve.csv`, the contact-appearance table, and VTK point
//! files of the spheres for ParaView.
//!
//! # `curve.csv`
//! One row per quasi-static state. The first six columns are fixed:
//!
//! | column | meaning |
//! |---|---|
//! | `rho` | packing density Σ V_sphere / V_box |
//! | `F_wall_over_K2R2` | mean force on the compressed walls / (K2 R̄²) (periodic: mean normal stress × face area) |
//! | `h_max_over_R`, `h_av_over_R` | largest and mean approach of the closed contacts / R̄, walls counted by the mirror convention h = 2δ |
//! | `contacts` | closed contacts (h > 0) |
//! | `unbalanced` | unbalanced-force ratio of the state |
//!
//! followed by `h_max_pair_over_R`, `h_av_pair_over_R` (sphere–sphere contacts
//! only), `Fx_over_K2R2`, `Fy_over_K2R2`, `Fz_over_K2R2`, `iterations`,
//! `capped` (S2 evaluations replaced by the cap in that load step),
//! `wall_balance`, `newton` and `step`.
//!
//! # `contacts.csv`
//! `rho,step,i,partner,j,shift_x,shift_y,shift_z`: the packing density and
//! load step at which each contact closed; `partner` is `sphere` (j, shift)
//! or `wall` (j = wall index 2·axis + side).
//!
//! # VTK
//! Legacy ASCII POLYDATA, one vertex per sphere, point data `radius`, `rho`
//! (ρ_i), `force` (sum of the normal forces of the sphere's contacts, N) and
//! the vector `net_force`. In ParaView: Glyph, sphere, scale by `radius`.

use crate::contact::Partner;
use crate::{Appearance, Record, Simulation};
use std::fmt::Write as _;
use std::io;
use std::path::Path;

/// The fixed start of the `curve.csv` header.
pub const CURVE_HEADER: &str = "rho,F_wall_over_K2R2,h_max_over_R,h_av_over_R,contacts,unbalanced";

/// `curve.csv` text for `records`, forces scaled by `k2 R̄²`.
pub fn curve_csv(records: &[Record], k2: f64, r_mean: f64) -> String {
    let scale = 1.0 / (k2 * r_mean * r_mean);
    let mut s = format!(
        "{CURVE_HEADER},h_max_pair_over_R,h_av_pair_over_R,Fx_over_K2R2,Fy_over_K2R2,\
         Fz_over_K2R2,iterations,capped,wall_balance,newton,step\n"
    );
    for r in records {
        let f = r.axis_force * scale;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:e},{},{},{},{},{},{},{},{:e},{:e},{}",
            r.rho,
            r.wall_force * scale,
            r.h_max,
            r.h_av,
            r.contacts,
            r.unbalanced,
            r.h_max_pair,
            r.h_av_pair,
            f[0],
            f[1],
            f[2],
            r.iterations,
            r.capped,
            r.wall_balance,
            r.newton,
            r.step
        );
    }
    s
}

/// `contacts.csv` text.
pub fn appearances_csv(appearances: &[Appearance]) -> String {
    let mut s = String::from("rho,step,i,partner,j,shift_x,shift_y,shift_z\n");
    for a in appearances {
        let _ = match a.partner {
            Partner::Sphere { j, shift } => writeln!(
                s,
                "{},{},{},sphere,{},{},{},{}",
                a.rho, a.step, a.i, j, shift[0], shift[1], shift[2]
            ),
            Partner::Wall(w) => writeln!(s, "{},{},{},wall,{},0,0,0", a.rho, a.step, a.i, w),
        };
    }
    s
}

/// Sum of the normal forces of each sphere's closed contacts.
pub fn sphere_force_sums(sim: &Simulation) -> Vec<f64> {
    let mut sums = vec![0.0; sim.packing.len()];
    for c in sim.contacts.iter().filter(|c| c.active) {
        sums[c.i] += c.force;
        if let Partner::Sphere { j, .. } = c.partner {
            sums[j] += c.force;
        }
    }
    sums
}

/// Legacy VTK POLYDATA text of the spheres (module docs).
pub fn vtk_points(sim: &Simulation, title: &str) -> String {
    let p = &sim.packing;
    let n = p.len();
    let mut s = format!(
        "# vtk DataFile Version 3.0\n{}\nASCII\nDATASET POLYDATA\nPOINTS {n} double\n",
        title.replace('\n', " ")
    );
    for x in &p.positions {
        let _ = writeln!(s, "{} {} {}", x[0], x[1], x[2]);
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(s, "1 {i}");
    }
    let _ = writeln!(s, "POINT_DATA {n}");
    let forces = sphere_force_sums(sim);
    for (name, values) in [
        ("radius", &p.radii),
        ("rho", &sim.densities),
        ("force", &forces),
    ] {
        let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
        for v in values {
            let _ = writeln!(s, "{v}");
        }
    }
    let _ = writeln!(s, "VECTORS net_force double");
    for f in &sim.net_forces {
        let _ = writeln!(s, "{} {} {}", f[0], f[1], f[2]);
    }
    s
}

/// Write `text` to `path`, naming the file in the error.
pub fn write(path: &Path, text: &str) -> io::Result<()> {
    std::fs::write(path, text)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
}

/// A record linearly interpolated at packing density `rho` between the
/// recorded states around it (`None` outside the recorded range). Only the
/// continuous fields are interpolated; counts come from the state below.
pub fn at_density(records: &[Record], rho: f64) -> Option<Record> {
    let k = records
        .windows(2)
        .position(|w| w[0].rho <= rho && rho <= w[1].rho)?;
    let (a, b) = (&records[k], &records[k + 1]);
    let t = if b.rho > a.rho {
        (rho - a.rho) / (b.rho - a.rho)
    } else {
        0.0
    };
    let lerp = |x: f64, y: f64| x + t * (y - x);
    Some(Record {
        rho,
        wall_force: lerp(a.wall_force, b.wall_force),
        axis_force: a.axis_force + (b.axis_force - a.axis_force) * t,
        h_max: lerp(a.h_max, b.h_max),
        h_av: lerp(a.h_av, b.h_av),
        h_max_pair: lerp(a.h_max_pair, b.h_max_pair),
        h_av_pair: lerp(a.h_av_pair, b.h_av_pair),
        ..a.clone()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{lattice, BoundaryKind, ContactLaw, Lattice, SolverOptions, Vec3};

    fn record(rho: f64, h: f64) -> Record {
        Record {
            step: 1,
            rho,
            wall_force: 2.0 * h,
            axis_force: Vec3::new(h, h, h),
            h_max: h,
            h_av: h,
            h_max_pair: h,
            h_av_pair: h,
            contacts: 3,
            unbalanced: 1e-4,
            iterations: 1,
            capped: 0,
            wall_balance: 0.0,
            newton: 0.0,
        }
    }

    #[test]
    fn curve_header_starts_with_the_fixed_columns() {
        let text = curve_csv(&[record(0.6, 0.1)], 2.0, 0.5);
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        assert!(header.starts_with(CURVE_HEADER));
        let row: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(row.len(), header.split(',').count());
        assert_eq!(row[1].parse::<f64>().unwrap(), 0.4); // 0.2 / (2 · 0.25)
    }

    #[test]
    fn interpolation_between_states() {
        let recs = [record(0.8, 0.2), record(0.9, 0.4)];
        let r = at_density(&recs, 0.85).unwrap();
        assert!((r.h_max - 0.3).abs() < 1e-12);
        assert!(at_density(&recs, 0.95).is_none());
    }

    #[test]
    fn vtk_has_one_value_per_sphere() {
        let p = lattice(Lattice::Bcc, 1.0, [1, 1, 1], BoundaryKind::Periodic).unwrap();
        let law = ContactLaw::Linear { stiffness: 1.0 };
        let sim = Simulation::new(p, law, SolverOptions::default()).unwrap();
        let text = vtk_points(&sim, "bcc");
        assert!(text.contains("POINTS 2 double") && text.contains("POINT_DATA 2"));
        assert_eq!(text.matches("LOOKUP_TABLE default").count(), 3);
    }
}
