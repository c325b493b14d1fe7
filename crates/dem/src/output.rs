//! Run outputs: `curve.csv`, the contact-appearance table, and VTK files of
//! the spheres and their box for ParaView.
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
//! # VTK states (ParaView)
//! VTK XML PolyData (`.vtp`, ASCII), two files per recorded state `k`, and
//! one collection that ParaView opens as the whole series:
//!
//! - `state_NNNN.vtp` ([`vtp_spheres`]): one vertex per sphere, point data
//!   `radius`, `rho` (ρ_i), `force` (sum of the normal forces of the sphere's
//!   contacts, N) and the vector `net_force`. Periodic centres are written as
//!   their image in the cell ([`crate::Domain::wrap`]), so the spheres stay
//!   inside the box drawn beside them; a sphere near a face is drawn once,
//!   cut by the face, not with its image. In ParaView: Glyph, sphere, scale
//!   by `radius`.
//! - `walls_NNNN.vtp` ([`vtp_walls`]): the box. With walls, the six wall
//!   rectangles as polygons, outward-oriented, cell data `wall`
//!   (w = 2·axis + side, as in `contacts.csv`) and `reaction` (the wall's
//!   reaction along its outward normal, N); in a periodic cell, which has no
//!   walls, the twelve edges of the cell as lines.
//! - `states.pvd` ([`pvd`]): the collection, state `k` at timestep `k` (row
//!   `k` of `curve.csv`, after the header) with its spheres as part 0 and
//!   its box as part 1.
//!
//! Both files of a state carry the field data (one tuple each) `box`
//! = `xmin xmax ymin ymax zmin zmax`, `periodic` = 0 or 1, `packing_rho` and
//! `step`, so that a state alone rebuilds the radical cells. Every number is
//! written in Rust's shortest round-trip form, so a reader gets the run's
//! `f64` values back bit for bit.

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

/// The file names of state `k`: spheres and box (module docs).
pub fn state_files(k: usize) -> [String; 2] {
    [format!("state_{k:04}.vtp"), format!("walls_{k:04}.vtp")]
}

/// Whitespace-separated shortest round-trip forms of `values`.
fn joined(values: impl IntoIterator<Item = f64>) -> String {
    let v: Vec<String> = values.into_iter().map(|x| x.to_string()).collect();
    v.join(" ")
}

/// One ASCII `DataArray` element.
fn data_array(s: &mut String, kind: &str, name: &str, components: usize, values: &str) {
    let name = if name.is_empty() {
        String::new()
    } else {
        format!(" Name=\"{name}\"")
    };
    let _ = writeln!(
        s,
        "<DataArray type=\"{kind}\"{name} NumberOfComponents=\"{components}\" \
         format=\"ascii\">\n{values}\n</DataArray>"
    );
}

/// The start of a PolyData file with the state's field data (module docs).
fn vtp_head(sim: &Simulation) -> String {
    let d = &sim.packing.domain;
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n<FieldData>\n",
    );
    let bounds = (0..3).flat_map(|a| [d.lo[a], d.hi[a]]);
    for (kind, name, values) in [
        ("Float64", "box", joined(bounds)),
        ("Int32", "periodic", u8::from(d.is_periodic()).to_string()),
        ("Float64", "packing_rho", sim.packing.density().to_string()),
        ("Int64", "step", sim.step.to_string()),
    ] {
        let n = values.split(' ').count();
        let _ = writeln!(
            s,
            "<DataArray type=\"{kind}\" Name=\"{name}\" NumberOfTuples=\"1\" \
             NumberOfComponents=\"{n}\" format=\"ascii\">{values}</DataArray>"
        );
    }
    s.push_str("</FieldData>\n");
    s
}

const VTP_TAIL: &str = "</Piece>\n</PolyData>\n</VTKFile>\n";

/// `Verts`, `Lines` or `Polys` of cells given by their point lists.
fn cells(s: &mut String, tag: &str, cells: &[Vec<usize>]) {
    let connectivity = cells.iter().flatten().map(|i| i.to_string());
    let mut end = 0;
    let offsets = cells.iter().map(|c| {
        end += c.len();
        end.to_string()
    });
    let _ = writeln!(s, "<{tag}>");
    let c: Vec<String> = connectivity.collect();
    let o: Vec<String> = offsets.collect();
    data_array(s, "Int64", "connectivity", 1, &c.join(" "));
    data_array(s, "Int64", "offsets", 1, &o.join(" "));
    let _ = writeln!(s, "</{tag}>");
}

/// VTK XML PolyData of the spheres of the current state (module docs).
pub fn vtp_spheres(sim: &Simulation) -> String {
    let p = &sim.packing;
    let n = p.len();
    let mut s = vtp_head(sim);
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("<PointData Scalars=\"radius\" Vectors=\"net_force\">\n");
    let forces = sphere_force_sums(sim);
    for (name, values) in [
        ("radius", &p.radii),
        ("rho", &sim.densities),
        ("force", &forces),
    ] {
        data_array(&mut s, "Float64", name, 1, &joined(values.iter().copied()));
    }
    let net = joined(sim.net_forces.iter().flat_map(|f| f.0));
    data_array(&mut s, "Float64", "net_force", 3, &net);
    s.push_str("</PointData>\n<Points>\n");
    let points = joined(p.positions.iter().flat_map(|&x| p.domain.wrap(x).0));
    data_array(&mut s, "Float64", "", 3, &points);
    s.push_str("</Points>\n");
    let verts: Vec<Vec<usize>> = (0..n).map(|i| vec![i]).collect();
    cells(&mut s, "Verts", &verts);
    s.push_str(VTP_TAIL);
    s
}

/// Corner `c` of the box: bit `a` of `c` set for `hi` on axis `a`.
fn corner(d: &crate::Domain, c: usize) -> [f64; 3] {
    [0, 1, 2].map(|a| if c >> a & 1 == 1 { d.hi[a] } else { d.lo[a] })
}

/// The corners of wall `w` in counter-clockwise order seen from outside
/// (the order whose normal is the outward normal).
pub fn wall_corners(w: usize) -> [usize; 4] {
    let (a, side) = (w / 2, w & 1);
    let (b, c) = ((a + 1) % 3, (a + 2) % 3);
    // e_b × e_c = e_a: the order (0,0), (1,0), (1,1), (0,1) in (b, c) turns
    // about +e_a, reversed for the low wall.
    let at = |u: usize, v: usize| side << a | u << b | v << c;
    if side == 1 {
        [at(0, 0), at(1, 0), at(1, 1), at(0, 1)]
    } else {
        [at(0, 0), at(0, 1), at(1, 1), at(1, 0)]
    }
}

/// VTK XML PolyData of the box of the current state (module docs): the six
/// walls with their reactions, or the edges of the periodic cell.
pub fn vtp_walls(sim: &Simulation) -> String {
    let d = &sim.packing.domain;
    let mut s = vtp_head(sim);
    let (lines, polys): (Vec<Vec<usize>>, Vec<Vec<usize>>) = if d.is_periodic() {
        let edges = (0..8)
            .flat_map(|c| (0..3).map(move |a| (c, a)))
            .filter(|&(c, a)| c >> a & 1 == 0)
            .map(|(c, a)| vec![c, c | 1 << a])
            .collect();
        (edges, Vec::new())
    } else {
        (
            Vec::new(),
            (0..6).map(|w| wall_corners(w).to_vec()).collect(),
        )
    };
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"8\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        lines.len(),
        polys.len()
    );
    if !d.is_periodic() {
        s.push_str("<CellData Scalars=\"reaction\">\n");
        data_array(&mut s, "Int32", "wall", 1, "0 1 2 3 4 5");
        data_array(
            &mut s,
            "Float64",
            "reaction",
            1,
            &joined(sim.wall_reactions),
        );
        s.push_str("</CellData>\n");
    }
    s.push_str("<Points>\n");
    let points = joined((0..8).flat_map(|c| corner(d, c)));
    data_array(&mut s, "Float64", "", 3, &points);
    s.push_str("</Points>\n");
    if d.is_periodic() {
        cells(&mut s, "Lines", &lines);
    } else {
        cells(&mut s, "Polys", &polys);
    }
    s.push_str(VTP_TAIL);
    s
}

/// The ParaView collection of `states` recorded states: state `k` at
/// timestep `k`, spheres as part 0 and box as part 1 ([`state_files`]).
pub fn pvd(states: usize) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" \
         byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for k in 0..states {
        for (part, file) in state_files(k).iter().enumerate() {
            let _ = writeln!(
                s,
                "<DataSet timestep=\"{k}\" group=\"\" part=\"{part}\" file=\"{file}\"/>"
            );
        }
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

/// Write `text` to `path`, creating its folder, naming the file in the error.
pub fn write(path: &Path, text: &str) -> io::Result<()> {
    let named = |e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", path.display()));
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(named)?;
    }
    std::fs::write(path, text).map_err(named)
}

/// A record linearly interpolated at packing density `rho` between the
/// recorded states around it ([`crate::validation::bracket`]; `None`
/// outside the recorded range). Only the continuous fields are
/// interpolated; counts come from the state at the interval's start.
pub fn at_density(records: &[Record], rho: f64) -> Option<Record> {
    let densities: Vec<f64> = records.iter().map(|r| r.rho).collect();
    let (k, t) = crate::validation::bracket(&densities, rho)?;
    let (a, b) = (&records[k], &records[k + 1]);
    let lerp = |x: f64, y: f64| crate::validation::lerp(x, y, t);
    Some(Record {
        rho,
        wall_force: lerp(a.wall_force, b.wall_force),
        axis_force: crate::Vec3(std::array::from_fn(|k| {
            lerp(a.axis_force[k], b.axis_force[k])
        })),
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

    /// The values of the first `DataArray` named `name` (`""`: the points)
    /// of a VTP text: a reader of its own, not the writer's code.
    fn array(text: &str, name: &str) -> Vec<f64> {
        let from = if name.is_empty() {
            text.find("<Points>").unwrap()
        } else {
            text.find(&format!("Name=\"{name}\"")).unwrap()
        };
        let body = &text[from..];
        let open = body.find('>').unwrap() + 1;
        let close = body.find("</DataArray>").unwrap();
        let body = if name.is_empty() {
            let inner = &body[open..close];
            &inner[inner.find('>').unwrap() + 1..]
        } else {
            &body[open..close]
        };
        body.split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect()
    }

    /// Rebuild the radical cells of a state from its `.vtp` text alone
    /// (centres, radii, `box`, `periodic`) and return the largest relative
    /// difference of ρ_i = V_sphere/V_cell from the `rho` it records, after
    /// checking that `rho` is the simulation's, bit for bit.
    fn rebuilt_rho_error(sim: &Simulation) -> f64 {
        let text = vtp_spheres(sim);
        let (b, periodic) = (array(&text, "box"), array(&text, "periodic"));
        let lo = Vec3::new(b[0], b[2], b[4]);
        let hi = Vec3::new(b[1], b[3], b[5]);
        let domain = if periodic == [1.0] {
            crate::Domain::periodic(lo, hi)
        } else {
            assert_eq!(periodic, [0.0]);
            crate::Domain::walls(lo, hi)
        };
        assert_eq!(domain, sim.packing.domain);
        let points = array(&text, "");
        let positions: Vec<Vec3> = points
            .chunks(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        for x in &positions {
            assert!((0..3).all(|a| lo[a] <= x[a] && x[a] <= hi[a]), "{x:?}");
        }
        let radii = array(&text, "radius");
        let rho = array(&text, "rho");
        assert_eq!(rho, sim.densities);
        assert_eq!(radii, sim.packing.radii);
        let spheres = crate::Spheres {
            positions: &positions,
            radii: &radii,
            domain: &domain,
        };
        let volumes = crate::cell_volumes(spheres).unwrap();
        volumes
            .iter()
            .zip(&radii)
            .zip(&rho)
            .map(|((v, r), rho)| {
                let rebuilt = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / v;
                (rebuilt - rho).abs() / rho
            })
            .fold(0.0, f64::max)
    }

    /// A written state rebuilds the run's ρ_i (walls and periodic, every
    /// recorded state of a short Harthong compaction of a jammed start).
    #[test]
    fn a_state_alone_rebuilds_the_densities() {
        use crate::{jam, random_sequential, Compaction, DemError, JamOptions, LoadMode};
        // Polydisperse starts whose relaxations are short (0.2 s in all).
        for (boundary, n, seed) in [
            (BoundaryKind::Walls, 12, 2),
            (BoundaryKind::Periodic, 10, 0),
        ] {
            let rsa = random_sequential(n, 0.19, 0.2, 0.15, boundary, seed).unwrap();
            let mut start = jam(rsa, JamOptions::default()).unwrap().packing;
            if boundary == BoundaryKind::Periodic {
                // A translation of the whole cell content changes nothing
                // physically but puts about half the centres outside the
                // box, which the writer must wrap.
                let shift = start.domain.lengths().mul_elem(Vec3::new(0.37, -0.52, 1.5));
                for x in &mut start.positions {
                    *x += shift;
                }
            }
            let spec = Compaction {
                mode: LoadMode::Hydrostatic,
                rho_max: start.density() + 0.02,
            };
            let mut sim =
                Simulation::new(start, crate::bench::harthong(), SolverOptions::default()).unwrap();
            let (mut worst, mut states, mut outside) = (0.0f64, 0, 0);
            sim.compact::<DemError>(&spec, |sim, _| {
                worst = worst.max(rebuilt_rho_error(sim));
                states += 1;
                let d = sim.packing.domain;
                outside += sim
                    .packing
                    .positions
                    .iter()
                    .filter(|x| (0..3).any(|a| x[a] < d.lo[a] || x[a] >= d.hi[a]))
                    .count();
                Ok(())
            })
            .unwrap();
            eprintln!(
                "{boundary}: {states} states, max relative rho error {worst:.2e} \
                 ({outside} centres outside the box before wrapping)"
            );
            assert!(states > 3);
            assert!(worst < 1e-9, "{boundary}: {worst:e}");
        }
    }

    #[test]
    fn vtp_has_one_value_per_sphere_and_the_field_data() {
        let p = lattice(Lattice::Bcc, 1.0, [1, 1, 1], BoundaryKind::Periodic).unwrap();
        let law = ContactLaw::Linear { stiffness: 1.0 };
        let sim = Simulation::new(p, law, SolverOptions::default()).unwrap();
        let text = vtp_spheres(&sim);
        assert!(text.contains("NumberOfPoints=\"2\" NumberOfVerts=\"2\""));
        for name in ["radius", "rho", "force"] {
            assert_eq!(array(&text, name).len(), 2, "{name}");
        }
        assert_eq!(array(&text, "net_force").len(), 6);
        assert_eq!(array(&text, "connectivity"), [0.0, 1.0]);
        assert_eq!(array(&text, "offsets"), [1.0, 2.0]);
        let a = 4.0 / 3f64.sqrt();
        assert_eq!(array(&text, "box"), [0.0, a, 0.0, a, 0.0, a]);
        assert_eq!(array(&text, "periodic"), [1.0]);
        assert_eq!(array(&text, "packing_rho"), [sim.packing.density()]);
    }

    /// The wall polygons lie on their planes and turn about the outward
    /// normal; the periodic outline is the 12 edges of the cell.
    #[test]
    fn walls_face_outwards_and_the_periodic_cell_is_outlined() {
        let law = ContactLaw::Linear { stiffness: 1.0 };
        let mut p = lattice(Lattice::Sc, 1.0, [1, 2, 3], BoundaryKind::Walls).unwrap();
        p.domain.lo = Vec3::new(-0.5, 0.0, 0.25);
        let sim = Simulation::new(p.clone(), law, SolverOptions::default()).unwrap();
        let text = vtp_walls(&sim);
        assert!(text.contains("NumberOfPolys=\"6\""));
        let pts = array(&text, "");
        let corner = |k: usize| Vec3::new(pts[3 * k], pts[3 * k + 1], pts[3 * k + 2]);
        let conn = array(&text, "connectivity");
        assert_eq!(array(&text, "offsets"), [4.0, 8.0, 12.0, 16.0, 20.0, 24.0]);
        assert_eq!(array(&text, "wall"), [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(array(&text, "reaction").len(), 6);
        for w in 0..6 {
            let q: Vec<Vec3> = (0..4).map(|k| corner(conn[4 * w + k] as usize)).collect();
            let (axis, plane) = (w / 2, if w & 1 == 0 { p.domain.lo } else { p.domain.hi });
            assert!(q.iter().all(|c| c[axis] == plane[axis]), "wall {w}: {q:?}");
            let n = (q[1] - q[0]).cross(q[2] - q[1]);
            let n = n * (1.0 / n.norm());
            assert!(
                (n - crate::Domain::wall_normal(w)).norm() < 1e-15,
                "wall {w}"
            );
        }
        p.domain.kind = BoundaryKind::Periodic;
        let sim = Simulation::new(p.clone(), law, SolverOptions::default()).unwrap();
        let text = vtp_walls(&sim);
        assert!(text.contains("NumberOfLines=\"12\" NumberOfStrips=\"0\" NumberOfPolys=\"0\""));
        let pts = array(&text, "");
        let corner = |k: usize| Vec3::new(pts[3 * k], pts[3 * k + 1], pts[3 * k + 2]);
        let conn = array(&text, "connectivity");
        let l = p.domain.lengths();
        let mut per_axis = [0; 3];
        for e in conn.chunks(2) {
            let d = corner(e[1] as usize) - corner(e[0] as usize);
            let a = (0..3).find(|&a| d[a] != 0.0).unwrap();
            assert_eq!(d, Vec3::axis(a, l[a]));
            per_axis[a] += 1;
        }
        assert_eq!(per_axis, [4, 4, 4]);
    }

    #[test]
    fn the_collection_lists_both_parts_of_every_state() {
        let text = pvd(2);
        let sets: Vec<&str> = text.lines().filter(|l| l.starts_with("<DataSet")).collect();
        assert_eq!(
            sets,
            [
                "<DataSet timestep=\"0\" group=\"\" part=\"0\" file=\"state_0000.vtp\"/>",
                "<DataSet timestep=\"0\" group=\"\" part=\"1\" file=\"walls_0000.vtp\"/>",
                "<DataSet timestep=\"1\" group=\"\" part=\"0\" file=\"state_0001.vtp\"/>",
                "<DataSet timestep=\"1\" group=\"\" part=\"1\" file=\"walls_0001.vtp\"/>",
            ]
        );
    }

    #[test]
    fn write_creates_the_folder() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a/b/c.csv");
        write(&path, "x\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "x\n");
    }
}
