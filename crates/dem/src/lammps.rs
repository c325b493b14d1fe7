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
//! reaches ρ_max, with damped dynamics (`fix damping/cundall`, the local
//! non-viscous damping of densify's relaxation, α = 0.7), radical-cell
//! densities every step, the six walls of §2 (walls) and thermo output of
//! every quantity a `curve.csv` row needs ([`THERMO`]; read back by
//! [`crate::lammps_run`]): ρ, `F_wall_over_K2R2` (the mean force on the
//! compressed walls over K2 R̄², as densify's `curve.csv`), the wall forces,
//! the sums over closed contacts (count, h, F, elastic energy F²/(2S),
//! capped), the net contact forces (`fix store/force` before the damping)
//! and the kinetic energy.
//!
//! # Time step and rate
//! Masses and time are numerical (unit mass density). The time step is
//! [`time_step`]: a fifth of `sqrt(m_min / S_max)` with S_max twice the
//! stiffest contact the law gives on the way to ρ_max (S1 at h = R/2 plus
//! S2 at the density half-way from ρ_max to 1, capped), a wall counting 2S.
//! The rate is a nominal strain per time step on each compressed axis
//! ([`Script::strain_per_step`]); the number of steps is the total strain
//! over it.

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
    /// Time step (numerical time; [`time_step`]).
    pub time_step: f64,
    /// Nominal strain per time step on each compressed axis (the rate).
    pub strain_per_step: f64,
    /// Thermo output (a `curve.csv` row) every this many steps.
    pub every: u64,
    /// Radical cells (and ρ) recomputed every this many steps (1: every
    /// step, as densify's DEM).
    pub cells_every: u64,
    /// Which code computes the radical cells in LAMMPS.
    pub cells: Cells,
}

/// The radical cells of the plugin's `fix densify/store` (lammps/README.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Cells {
    /// densify's own cell of each atom through the C ABI (`cells every N`):
    /// the DEM's per-sphere cell, the same bits on any number of ranks.
    #[default]
    Densify,
    /// LAMMPS's `compute voronoi/atom` with the radius option (voro++;
    /// `voronoi ID every N`): the same cells to about 1e-15, with last-bit
    /// differences between decompositions.
    Voro,
}

/// The quasi-static default of [`Script::strain_per_step`]: the rate from
/// which the 15-sphere hydrostatic curve no longer changes
/// (docs/notes/lammps_compaction.md).
pub const STRAIN_PER_STEP: f64 = 2e-6;

/// Cundall's local damping coefficient of the script (densify's α).
pub const DAMPING: f64 = 0.7;

impl Script {
    /// The script of `sim`'s start (its Harthong law's K2 and cap, the
    /// [`time_step`]) compacted by `mode` to `rho_max` at `strain_per_step`,
    /// with about `rows` thermo rows; `None` for a law other than Harthong's.
    pub fn of(
        sim: &crate::Simulation,
        mode: LoadMode,
        rho_max: f64,
        strain_per_step: f64,
        rows: u64,
    ) -> Option<Script> {
        let crate::ContactLaw::Harthong { law, k2 } = sim.law else {
            return None;
        };
        let mut script = Script {
            mode,
            rho_max,
            k2,
            cap: match law.cap {
                densify_law::StiffnessCap::Scaled(c) => Some(c),
                densify_law::StiffnessCap::None => None,
            },
            time_step: time_step(&sim.packing, &sim.law, rho_max),
            strain_per_step,
            every: 1,
            cells_every: 1,
            cells: Cells::Densify,
        };
        script.every = (script.steps(&sim.packing) / rows.max(1)).max(1);
        Some(script)
    }

    /// The nominal linear strain of each compressed axis from `packing`'s
    /// density to ρ_max.
    pub fn total_strain(&self, packing: &Packing) -> f64 {
        let k = self.mode.axes().len() as f64;
        1.0 - (packing.density() / self.rho_max).powf(1.0 / k)
    }

    /// Time steps of the run: the total strain at the script's rate.
    pub fn steps(&self, packing: &Packing) -> u64 {
        (self.total_strain(packing) / self.strain_per_step)
            .ceil()
            .max(1.0) as u64
    }
}

/// The time step of the module docs for `packing` under `law` to ρ_max.
pub fn time_step(packing: &Packing, law: &crate::ContactLaw, rho_max: f64) -> f64 {
    let r_min = packing.radii.iter().fold(f64::INFINITY, |m, &r| m.min(r));
    let r_max = packing.radii.iter().fold(0.0f64, |m, &r| m.max(r));
    let m_min = 4.0 / 3.0 * std::f64::consts::PI * r_min.powi(3);
    let scaled = match law {
        crate::ContactLaw::Harthong { law, .. } => {
            let rho = 1.0 - 0.5 * (1.0 - rho_max);
            law.stiffness(0.5, rho, packing.density().min(rho)).total()
        }
        // The total laws: a tangent of order K2 R, as the Harthong S1.
        _ => 10.0,
    };
    let s_max = 2.0 * scaled * law.stress_scale() * r_max;
    0.2 * (m_min / s_max).sqrt()
}

/// The thermo columns of the script, in order. A periodic box has no walls:
/// `f_walls[..]` are zeros there and `v_Fx` … come from the virial stress.
pub const THERMO: &str = "step v_rho v_F_wall_over_K2R2 v_Fx v_Fy v_Fz ke \
     f_walls[1] f_walls[2] f_walls[3] f_walls[4] f_walls[5] f_walls[6] \
     f_walls[7] f_walls[8] f_walls[9] f_walls[10] f_walls[11] \
     c_pairs[1] c_pairs[2] c_pairs[3] c_pairs[4] c_pairs[5] c_hpair \
     c_net[1] c_net[2] c_net[3] c_net[4]";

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
    let used: Vec<String> = axes
        .iter()
        .map(|a| format!("v_F{}", ["x", "y", "z"][*a]))
        .collect();
    let (walls, axis_forces) = if periodic {
        (
            "# periodic: no walls (f_walls, zeros, keeps the thermo columns of a walled box)
             variable zero equal 0
             fix walls all ave/time 1 1 1 v_zero v_zero v_zero v_zero v_zero v_zero v_zero v_zero v_zero v_zero v_zero
"
            .to_string(),
            "# periodic: the axis forces from the virial stress (as densify's)
             compute stress all pressure NULL virial
             variable Fx equal c_stress[1]*ly*lz
             variable Fy equal c_stress[2]*lx*lz
             variable Fz equal c_stress[3]*lx*ly
"
            .to_string(),
        )
    } else {
        (
            "fix walls all densify/wall             # before store/force: wall forces are contact forces
"
            .to_string(),
            "variable Fx equal (f_walls[1]+f_walls[2])/2
             variable Fy equal (f_walls[3]+f_walls[4])/2
             variable Fz equal (f_walls[5]+f_walls[6])/2
"
            .to_string(),
        )
    };
    let steps = script.steps(packing);
    // One line per command, without the source's indentation.
    let text = format!(
        "# LAMMPS input written by densify (densify_dem::lammps::input_script): {mode}
         # compaction of {n} spheres ({boundary}) from rho {rho0:.4} to {rho_max} with the
         # Harthong law of law.toml through the densify plugin (lammps/README.md).
         #   lmp -in in.lmp -var plugin /path/to/densify_lammps.so [-var steps N]
         # Damped dynamics at a constant strain rate of {rate:e} per step on each
         # compressed axis ({steps} steps); each thermo row is a curve.csv row.
         variable plugin index densify_lammps.so
         variable steps index {steps}
         variable every index {every}
         plugin load ${{plugin}}
         units si                      # densify's mm, N, MPa; masses and time are numerical
         atom_style sphere
         boundary {b} {b} {b}
         read_data data.lmp
         neighbor {skin} bin           # densify's Verlet skin, 0.2 r_min
         neigh_modify every 1 delay 0 check yes
         comm_modify cutoff {ghost}    # radical cells need their neighbours as ghosts: 6 r_max
         
         # densities from the radical cells (every {cells_every} steps); histories from densify's start
         {store}
         pair_style densify harthong law.toml k2 {k2} cap {cap}
         pair_coeff * *
         {walls}         fix contact all store/force            # the contact forces, before the damping
         
         # the strain path: the box (and the atoms in it) compressed at a constant rate,
         # damped dynamics (Cundall's local damping, densify's alpha)
         fix move all nve/sphere
         fix damp all damping/cundall {damping} {damping}
         timestep {dt:e}
         fix compact all deform 1{deform} units box
         
         # output: one curve.csv row per thermo row (densify_dem::lammps_run)
         variable K2 equal {k2}
         variable R equal {r_mean}
         variable vsph atom 4.0/3.0*PI*radius^3
         compute solid all reduce sum v_vsph
         variable rho equal c_solid/vol
         {axis_forces}         variable F_wall_over_K2R2 equal ({used})/{k}/(v_K2*v_R^2)
         # closed pairs: sums of h, F, closed, elastic energy F^2/(2S), capped; largest h
         compute pl all pair/local p3 p5 p8 p9 p10 cutoff radius
         compute pairs all reduce sum c_pl[1] c_pl[2] c_pl[3] c_pl[4] c_pl[5] inputs local
         compute hpair all reduce max c_pl[1] inputs local
         # net contact force per atom: the sum of |f|, and the vector sum
         variable fnet atom sqrt(f_contact[1]^2+f_contact[2]^2+f_contact[3]^2)
         compute net all reduce sum v_fnet f_contact[1] f_contact[2] f_contact[3]
         thermo_style custom {thermo}
         thermo_modify format float %.17g
         thermo ${{every}}
         run ${{steps}}
",
        boundary = if periodic { "periodic" } else { "walls" },
        rho_max = script.rho_max,
        rate = script.strain_per_step,
        every = script.every,
        b = if periodic { "p" } else { "f" },
        ghost = 6.0 * r_max,
        k2 = script.k2,
        r_mean = packing.mean_radius(),
        damping = DAMPING,
        cells_every = script.cells_every,
        store = match script.cells {
            Cells::Densify => format!(
                "fix store all densify/store state state.txt cells every {} maxcontacts 48",
                script.cells_every
            ),
            Cells::Voro => format!(
                "variable r atom radius
                 compute cells all voronoi/atom radius v_r
                 fix store all densify/store state state.txt voronoi cells every {} maxcontacts 48",
                script.cells_every
            ),
        },
        dt = script.time_step,
        used = used.join("+"),
        k = used.len(),
        thermo = THERMO.split_whitespace().collect::<Vec<_>>().join(" "),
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
            time_step: 1e-3,
            strain_per_step: 1e-4,
            every: 10,
            cells_every: 1,
            cells: Cells::Densify,
        };
        let s = input_script(&p, &spec);
        // Die: z alone, from [0, 2] to half its length about the centre 1.
        assert!(
            s.contains("fix compact all deform 1 z final 0.5 1.5 units box"),
            "{s}"
        );
        assert!(s.contains("cap 1234.5") && s.contains("k2 20.26"), "{s}");
        assert!(s.contains("equal (v_Fz)/1/(v_K2*v_R^2)"), "{s}");
        // Half of z: 5000 steps at 1e-4.
        assert!(s.contains("variable steps index 5000\n"), "{s}");
        assert!(s.contains("thermo_style custom step v_rho v_F_wall_over_K2R2 v_Fx"));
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
        assert!(hydro.contains("cap none") && hydro.contains("(v_Fx+v_Fy+v_Fz)/3/"));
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
