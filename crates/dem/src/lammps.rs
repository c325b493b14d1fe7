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
//!
//! # The input script
//! [`input_script`] writes a readable LAMMPS input for the same packing and
//! strain path as `densify dem compaction`: the box compressed at a
//! constant rate (`fix deform`, atoms remapped: the affine map of a densify
//! load step) on the axes of the load mode until the packing density
//! reaches ρ_max, with damped dynamics (`fix viscous`), radical-cell
//! densities every step, the six walls of §2 (walls) and thermo output of ρ
//! and `F_wall_over_K2R2` (the mean force on the compressed walls over
//! K2 R̄², as densify's `curve.csv`). Whether the rate is slow enough to be
//! quasi-static is not checked by the script.

use crate::{BoundaryKind, Contact, LoadMode, Packing, Partner, SolverOptions};
use std::fmt::Write;

/// What the input script needs beyond the packing.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    pub mode: LoadMode,
    /// Packing density at which the compaction ends.
    pub rho_max: f64,
    /// K2 (MPa) and the scaled S2 cap (`None`: no cap) of the law.
    pub k2: f64,
    pub cap: Option<f64>,
    /// Time steps of the run (the strain rate is the total strain over them).
    pub steps: u64,
    /// Thermo output every this many steps.
    pub every: u64,
}

/// The LAMMPS input script of `packing` compacted by `script` (module docs),
/// reading `data.lmp`, `state.txt` and `law.toml` from its own folder.
pub fn input_script(packing: &Packing, script: &Script) -> String {
    let d = &packing.domain;
    let periodic = d.is_periodic();
    let n = packing.len();
    let r_min = packing.radii.iter().fold(f64::INFINITY, |m, &r| m.min(r));
    let r_max = packing.radii.iter().fold(0.0f64, |m, &r| m.max(r));
    let skin = SolverOptions::default().skin * r_min;
    let rho0 = packing.density();
    let axes = script.mode.axes();
    // Each compressed axis scaled by the same factor to reach ρ_max.
    let factor = (rho0 / script.rho_max).powf(1.0 / axes.len() as f64);
    let c = d.centre();
    let mut deform = String::new();
    for &a in axes {
        let half = 0.5 * (d.hi[a] - d.lo[a]) * factor;
        let name = ["x", "y", "z"][a];
        let _ = write!(deform, " {name} final {} {}", c[a] - half, c[a] + half);
    }
    let mode = match script.mode {
        LoadMode::Hydrostatic => "hydrostatic",
        LoadMode::Die => "die (z)",
    };
    let cap = script.cap.map_or("none".to_string(), |c| c.to_string());
    let walls_used: Vec<String> = axes
        .iter()
        .flat_map(|&a| [2 * a + 1, 2 * a + 2])
        .map(|k| format!("f_walls[{k}]"))
        .collect();
    let (walls, force) = if periodic {
        (
            String::new(),
            "# periodic: no walls; LAMMPS's pressure (pxx pyy pzz) instead
             thermo_style custom step v_rho pxx pyy pzz ke
"
            .to_string(),
        )
    } else {
        (
            "fix walls all densify/wall
"
            .to_string(),
            format!(
                "variable F_wall_over_K2R2 equal ({})/{}/(v_K2*v_R^2)
                 thermo_style custom step v_rho v_F_wall_over_K2R2 ke
",
                walls_used.join("+"),
                walls_used.len()
            ),
        )
    };
    // One line per command, without the source's indentation.
    let text = format!(
        "# LAMMPS input written by `densify dem export-lammps`: {mode} compaction of
         # {n} spheres ({boundary}) from rho {rho0:.4} to {rho_max} with the Harthong law
         # of law.toml through the densify plugin (lammps/README.md).
         #   lmp -in in.lmp -var plugin /path/to/densify_lammps.so [-var steps N]
         # Damped dynamics at a constant strain rate; whether it is slow enough to be
         # quasi-static is not checked here.
         variable plugin index densify_lammps.so
         variable steps index {steps}
         variable every index {every}
         plugin load ${{plugin}}
         units si                      # densify's mm, N, MPa; masses and time are numerical
         atom_style sphere
         boundary {b} {b} {b}
         read_data data.lmp
         neighbor {skin} bin           # densify's Verlet skin, 0.2 r_min
         comm_modify cutoff {ghost}    # radical cells need their neighbours as ghosts: 6 r_max
         
         # densities from the radical cells every step; histories from densify's start
         variable r atom radius
         compute cells all voronoi/atom radius v_r
         fix store all densify/store state state.txt voronoi cells every 1 maxcontacts 48
         pair_style densify harthong law.toml k2 {k2} cap {cap}
         pair_coeff * *
         {walls}         
         # the strain path: the box (and the atoms in it) compressed at a constant rate
         fix move all nve/sphere
         fix damp all viscous 0.5
         timestep 1e-3
         fix compact all deform 1{deform} units box
         
         variable K2 equal {k2}
         variable R equal {r_mean}
         variable vsph atom 4.0/3.0*PI*radius^3
         compute solid all reduce sum v_vsph
         variable rho equal c_solid/vol
         {force}         thermo_modify format float %.10g
         thermo ${{every}}
         run ${{steps}}
",
        boundary = if periodic { "periodic" } else { "walls" },
        rho_max = script.rho_max,
        steps = script.steps,
        every = script.every,
        b = if periodic { "p" } else { "f" },
        ghost = 6.0 * r_max,
        k2 = script.k2,
        r_mean = packing.mean_radius(),
    );
    let lines: Vec<&str> = text.lines().map(str::trim_start).collect();
    lines.join("\n") + "\n"
}

/// The four files of an exported case, by name: `data.lmp`, `state.txt`
/// (densities and contact histories of `sim`), `law.toml` (`law`, its
/// text) and `in.lmp` (`script`).
pub fn case_files(
    sim: &crate::Simulation,
    law: &str,
    script: &Script,
) -> [(&'static str, String); 4] {
    [
        ("data.lmp", data_file(&sim.packing, 1.0)),
        ("state.txt", state_file(&sim.densities, &sim.contacts)),
        ("law.toml", law.to_string()),
        ("in.lmp", input_script(&sim.packing, script)),
    ]
}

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

    #[test]
    fn the_script_compresses_the_load_axes_to_rho_max_and_averages_their_walls() {
        let p = Packing {
            positions: vec![Vec3([0.5, 0.5, 0.5])],
            radii: vec![0.25],
            domain: Domain::walls(Vec3([0.0; 3]), Vec3([1.0, 1.0, 2.0])),
        };
        let spec = Script {
            mode: LoadMode::Die,
            rho_max: 2.0 * p.density(),
            k2: 20.26,
            cap: Some(1234.5),
            steps: 1000,
            every: 10,
        };
        let s = input_script(&p, &spec);
        // Die: z alone, from [0, 2] to half its length about the centre 1.
        assert!(
            s.contains("fix compact all deform 1 z final 0.5 1.5 units box"),
            "{s}"
        );
        assert!(s.contains("cap 1234.5") && s.contains("k2 20.26"), "{s}");
        assert!(s.contains("(f_walls[5]+f_walls[6])/2/(v_K2*v_R^2)"), "{s}");
        assert!(s.contains("boundary f f f") && s.contains("fix walls all densify/wall"));
        let hydro = input_script(
            &p,
            &Script {
                mode: LoadMode::Hydrostatic,
                rho_max: 8.0 * p.density(),
                cap: None,
                ..spec
            },
        );
        // Each axis scaled by 8^(-1/3) = 1/2 (to rounding); the cap written as none.
        let ends: Vec<f64> = hydro
            .lines()
            .find(|l| l.starts_with("fix compact"))
            .unwrap()
            .split_whitespace()
            .filter_map(|w| w.parse().ok())
            .collect();
        let want = [1.0, 0.25, 0.75, 0.25, 0.75, 0.5, 1.5];
        assert!(
            ends.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
            "{ends:?}"
        );
        assert!(hydro.contains("cap none") && hydro.contains("f_walls[1]+f_walls[2]"));
    }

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
