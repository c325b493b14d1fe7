//! Same state, same numbers (issue 35): densify's DEM and the LAMMPS plugin
//! (`lammps/`) from one state.
//!
//! 1. densify places a polydisperse packing (±30 %, random sequential
//!    addition at ρ 0.35), and compresses it hydrostatically under lead's
//!    calibrated Harthong law by affine load steps of 1 % strain, one force
//!    evaluation each, to ρ 0.62 (a history of increments, not an
//!    equilibrium), and keeps that state's contact histories;
//! 2. one more load step is prescribed (the affine map of the centres) and
//!    densify evaluates the forces once at the new centres: every contact
//!    advanced from the kept history, the radical-cell densities of the new
//!    centres, the net force of each sphere;
//! 3. the plugin is built (lammps/build.sh against this test's static
//!    library) and LAMMPS reads the new centres (data file), the densities
//!    and the kept histories (state file), does `run 0` (one force
//!    evaluation: the same increment) on 1 and on 2 MPI ranks, and dumps
//!    each closed pair's h, S, F, ρ_ij, ρ0, each atom's force, the density
//!    the plugin used and the one of `compute voronoi/atom` (radius option),
//!    and the six wall forces; with ρ from the state file, from densify's
//!    cells in the plugin (`fix densify/store ... cells`) and from LAMMPS's
//!    own radical cells (`fix densify/store ... voronoi`);
//! 4. they must agree: h to 1e-9 R, S and F to 1e-9 relative, each net force
//!    to 1e-9 of the largest, the wall forces and each ρ to 1e-9 relative,
//!    the same set of closed pairs; 1 and 2 ranks the same pair states (with
//!    densify's ρ, bit for bit) and ρ to 1e-9. The largest differences are
//!    printed.
//!
//! Without `lmp`, `mpiexec` or `mpicxx` on PATH the test prints a notice,
//! or fails under DENSIFY_REQUIRE_TOOLS=1 (docs/design.md §9).

mod common;

use common::{crate_dir, run, static_lib};
use densify_dem::lammps::{data_file, state_file};
use densify_dem::{
    random_sequential, BoundaryKind, ContactLaw, LoadMode, Partner, Simulation, SolverOptions,
};
use densify_law::{HarthongCoefficients, LawConstants, LawFile, StiffnessCap};
use densify_mesh::tools::not_run;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Lead's fitted law (a `densify calibrate` law.toml, digits as written)
/// with the calibration's K2 and the bulk-modulus cap of lead.
const K2: f64 = 20.26;
fn coefficients() -> HarthongCoefficients {
    HarthongCoefficients {
        alpha1: 0.12937065712300458,
        beta1: 3.936430182503763,
        gamma1: 4.546446052486636,
        delta1: 2.8009069392427115,
        alpha2: 12.789548066068352,
    }
}

/// The strain of each prescribed (hydrostatic) increment.
const STRAIN: f64 = 0.004;

/// A closed pair: (h, S, F, ρ_ij, ρ0).
type Pairs = BTreeMap<(usize, usize), [f64; 5]>;

/// densify's side (steps 1–2).
struct Reference {
    data: String,
    state: String,
    skin: f64,
    /// Ghost cutoff for compute voronoi/atom: a cell's neighbours must be
    /// ghosts on every rank.
    ghost: f64,
    pairs: Pairs,
    net: Vec<[f64; 3]>,
    rho: Vec<f64>,
    walls: [f64; 6],
    radius: f64,
}

fn reference(boundary: BoundaryKind, n: usize, seed: u64, steps: usize) -> Reference {
    let start = random_sequential(n, 0.19, 0.3, 0.35, boundary, seed).unwrap();
    let constants = LawConstants {
        k2: K2,
        n2: 0.236,
        cap: StiffnessCap::bulk_modulus(10_000.0, 0.435, K2),
    };
    let law = ContactLaw::harthong(&constants, coefficients());
    let mut sim = Simulation::new(start, law, SolverOptions::default()).unwrap();
    // Affine load steps, each with one force evaluation (no relaxation: the
    // state need not be in equilibrium, only a history of increments).
    let mode = LoadMode::Hydrostatic;
    while sim.packing.density() < 0.62 {
        sim.apply_strain(mode, 0.01);
        sim.evaluate_forces().unwrap();
    }
    // The kept histories, the state after the first prescribed increment
    // (what LAMMPS reads), then `steps − 1` more increments.
    let kept = sim.contacts.clone();
    sim.apply_strain(mode, STRAIN);
    sim.evaluate_forces().unwrap();
    let (data, state) = (
        data_file(&sim.packing, 1.0),
        state_file(&sim.densities, &kept),
    );
    let mut kept = kept;
    for _ in 1..steps {
        kept = sim.contacts.clone();
        sim.apply_strain(mode, STRAIN);
        sim.evaluate_forces().unwrap();
    }
    let r_min = sim
        .packing
        .radii
        .iter()
        .fold(f64::INFINITY, |m, &r| m.min(r));
    let r_max = sim.packing.radii.iter().fold(0.0f64, |m, &r| m.max(r));
    let mut pairs = Pairs::new();
    let mut stiffness = BTreeMap::new();
    for c in &sim.contacts {
        if let (Partner::Sphere { j, .. }, true) = (c.partner, c.active && c.h > 0.0) {
            // S of the increment: the law at the midpoint (the same call).
            let before = kept
                .iter()
                .find(|k| k.i == c.i && k.partner == c.partner)
                .map(|k| k.state())
                .unwrap_or(densify_law::ContactState::NEW);
            let ContactLaw::Harthong { law, k2 } = sim.law else {
                unreachable!()
            };
            let mut s = before;
            let u =
                densify_law::NormalLaw::Harthong { law, k2 }.update(&mut s, c.radius, c.h, c.rho);
            assert_eq!(s.force, c.force, "the replayed update is the DEM's");
            stiffness.insert((c.i, j), u.stiffness);
            pairs.insert(
                (c.i.min(j) + 1, c.i.max(j) + 1),
                [c.h, u.stiffness, c.force, c.rho, c.rho0],
            );
        }
    }
    assert!(
        pairs.len() > n,
        "a loaded packing: {} closed pairs",
        pairs.len()
    );
    let with_s2 = pairs.values().filter(|v| v[3] > v[4]).count();
    assert!(with_s2 > pairs.len() / 2, "S2 active on {with_s2} pairs");
    Reference {
        data,
        state,
        skin: SolverOptions::default().skin * r_min,
        ghost: 6.0 * r_max,
        pairs,
        net: sim.net_forces.iter().map(|f| [f[0], f[1], f[2]]).collect(),
        rho: sim.densities.clone(),
        walls: sim.wall_reactions,
        radius: sim.packing.mean_radius(),
    }
}

/// The tools of step 3, or the notice.
fn tools(test: &str) -> bool {
    let found = |p: &str| {
        std::env::var_os("PATH")
            .is_some_and(|path| std::env::split_paths(&path).any(|d| d.join(p).is_file()))
    };
    for tool in ["lmp", "mpiexec", "mpicxx"] {
        if !found(tool) {
            not_run(
                test,
                &format!("no `{tool}` on PATH (pip install lammps==2025.7.22.4.0 mpich==4.3.2)"),
            );
            return false;
        }
    }
    true
}

/// The plugin, built once per test run (lammps/build.sh against this
/// test's static library) into a directory kept until the process ends.
fn build_plugin() -> PathBuf {
    static PLUGIN: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, so) = PLUGIN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("densify_lammps.so");
        run(Command::new(crate_dir().join("../../lammps/build.sh"))
            .env("DENSIFY_CAPI_LIB", static_lib())
            .env("OUT", &out));
        (dir, out)
    });
    so.clone()
}

/// The input script of step 3.
/// With `steps` > 1, the first `run 0` is followed by `steps − 1` more,
/// each after `change_box` scaling the box about its centre by 1 − STRAIN
/// with the atoms remapped (densify's affine load step); periodic boxes
/// are also translated by `shift` (mm) along x, which moves atoms across
/// ranks and through the periodic boundary without changing the physics.
/// Where the plugin's ρ comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rho {
    /// The state file (densify's cells).
    State,
    /// `fix densify/store ... cells`: densify's cells through the C ABI.
    Cells,
    /// `fix densify/store ... voronoi`: LAMMPS's compute voronoi/atom.
    Voronoi,
}

impl Rho {
    fn label(self) -> &'static str {
        match self {
            Rho::State => "rho of densify",
            Rho::Cells => "rho of the plugin's densify cells",
            Rho::Voronoi => "rho of voronoi/atom",
        }
    }
}

fn input(
    plugin: &Path,
    r: &Reference,
    periodic: bool,
    rho: Rho,
    steps: usize,
    shift: f64,
) -> String {
    let f = 1.0 - STRAIN;
    let step = if periodic {
        format!("change_box all x scale {f:e} y scale {f:e} z scale {f:e} remap\ndisplace_atoms all move {shift:e} 0 0 units box\n")
    } else {
        format!("change_box all x scale {f:e} y scale {f:e} z scale {f:e} remap\n")
    };
    let mut path = String::new();
    if steps > 1 {
        path.push_str("run 0 post no\n");
        for _ in 2..steps {
            path.push_str(&step);
            path.push_str("run 0 post no\n");
        }
        path.push_str(&step);
    }
    let cells = match rho {
        Rho::State => "",
        Rho::Cells => " cells every 1",
        Rho::Voronoi => " voronoi vor every 1",
    };
    let walls = if periodic {
        ""
    } else {
        "fix walls all densify/wall\n"
    };
    let thermo = if periodic {
        "thermo_style custom step\n".to_string()
    } else {
        "thermo_style custom step f_walls[1] f_walls[2] f_walls[3] f_walls[4] f_walls[5] f_walls[6]\n\
         thermo_modify format float %.17g\n"
            .to_string()
    };
    let cap = StiffnessCap::bulk_modulus(10_000.0, 0.435, K2);
    let StiffnessCap::Scaled(cap) = cap else {
        unreachable!()
    };
    format!(
        "plugin load {plugin}\n\
         units si\n\
         atom_style sphere\n\
         boundary {b} {b} {b}\n\
         read_data data.lmp\n\
         neighbor {skin:e} bin\n\
         comm_modify cutoff {ghost:e}\n\
         fix store all densify/store state state.txt maxcontacts 48{cells}\n\
         pair_style densify harthong law.toml k2 {K2:e} cap {cap:e}\n\
         pair_coeff * *\n\
         {walls}\
         variable r atom radius\n\
         compute vor all voronoi/atom radius v_r\n\
         {path}\
         compute pl all pair/local p1 p2 p3 p4 p5 p6 p7 p8 cutoff radius\n\
         dump pairs all local 1 pairs.txt c_pl[*]\n\
         dump_modify pairs format float %.17g\n\
         variable vrho atom 4.0/3.0*PI*radius^3/c_vor[1]\n\
         dump atoms all custom 1 atoms.txt id fx fy fz f_store v_vrho\n\
         dump_modify atoms format float %.17g sort id\n\
         {thermo}\
         run 0\n",
        plugin = plugin.display(),
        b = if periodic { "p" } else { "f" },
        skin = r.skin,
        ghost = r.ghost,
    )
}

/// LAMMPS's side on `ranks` ranks: pairs, net forces, wall forces.
/// What LAMMPS reports: pairs, per atom (fx, fy, fz, ρ used, ρ of compute
/// voronoi/atom), the wall forces.
type Lammps = (Pairs, Vec<[f64; 5]>, Option<[f64; 6]>);

fn lammps(dir: &Path, ranks: usize) -> Lammps {
    let mut cmd = Command::new("mpiexec");
    cmd.current_dir(dir)
        .args(["-n", &ranks.to_string(), "lmp", "-in", "in.lmp"])
        .args(["-log", "log.lammps", "-screen", "none"]);
    run(&mut cmd);
    let text = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let num = |s: &str| s.parse::<f64>().unwrap_or_else(|e| panic!("{s}: {e}"));
    let mut pairs = Pairs::new();
    let dump = text("pairs.txt");
    let rows = dump
        .lines()
        .skip_while(|l| !l.starts_with("ITEM: ENTRIES"))
        .skip(1);
    for row in rows {
        let v: Vec<f64> = row.split_whitespace().map(num).collect();
        let (a, b) = (v[0] as usize, v[1] as usize);
        assert_eq!(v[7], 1.0, "pair {a} {b} closed");
        let old = pairs.insert((a.min(b), a.max(b)), [v[2], v[3], v[4], v[5], v[6]]);
        assert!(old.is_none(), "pair {a} {b} dumped twice");
    }
    let dump = text("atoms.txt");
    let net = dump
        .lines()
        .skip_while(|l| !l.starts_with("ITEM: ATOMS"))
        .skip(1)
        .enumerate()
        .map(|(k, row)| {
            let v: Vec<f64> = row.split_whitespace().map(num).collect();
            assert_eq!(v[0] as usize, k + 1, "atoms sorted by id");
            [v[1], v[2], v[3], v[4], v[5]]
        })
        .collect();
    let log = text("log.lammps");
    // The thermo header of the last run: the one with the wall forces.
    let mut lines = log
        .lines()
        .skip_while(|l| !(l.trim_start().starts_with("Step") && l.contains("f_walls")));
    let walls = lines.next().map(|_| {
        let v: Vec<f64> = lines.next().unwrap().split_whitespace().map(num).collect();
        [v[1], v[2], v[3], v[4], v[5], v[6]]
    });
    (pairs, net, walls)
}

/// 1 and 2 ranks with the plugin's densify cells: the same pair states and
/// the same bits of every atom's net force and ρ used (the ρ of compute
/// voronoi/atom, the fifth column, may differ in its last bits).
fn assert_same_bits(one: &Lammps, two: &Lammps, what: &str) {
    assert_eq!(one.0, two.0, "{what}: 1 and 2 ranks, the same pair states");
    let used = |l: &Lammps| {
        l.1.iter()
            .map(|a| [a[0], a[1], a[2], a[3]])
            .collect::<Vec<_>>()
    };
    assert_eq!(
        used(one),
        used(two),
        "{what}: 1 and 2 ranks, the same net forces and ρ used"
    );
}

/// Step 4; returns the largest differences (h/R, S rel, F rel, net/max,
/// walls rel, voronoi ρ rel, ρ used rel).
fn compare(r: &Reference, got: &Lammps, rho_source: Rho, what: &str) -> [f64; 7] {
    let (pairs, net, walls) = got;
    let missing: Vec<_> = r.pairs.keys().filter(|k| !pairs.contains_key(k)).collect();
    let extra: Vec<_> = pairs.keys().filter(|k| !r.pairs.contains_key(k)).collect();
    assert!(
        missing.is_empty() && extra.is_empty(),
        "{what}: pairs missing {missing:?}, extra {extra:?}"
    );
    let rel = |a: f64, b: f64| if a == b { 0.0 } else { (a - b).abs() / b.abs() };
    let mut worst = [0.0f64; 7];
    for (k, want) in &r.pairs {
        let g = pairs[k];
        worst[0] = worst[0].max((g[0] - want[0]).abs() / r.radius);
        worst[1] = worst[1].max(rel(g[1], want[1]));
        worst[2] = worst[2].max(rel(g[2], want[2]));
        // ρ_ij and ρ0 of the pair, with the densities used.
        worst[6] = worst[6].max(rel(g[3], want[3])).max(rel(g[4], want[4]));
    }
    assert_eq!(net.len(), r.net.len(), "{what}: atoms");
    let largest = r.net.iter().flatten().fold(0.0f64, |m, f| m.max(f.abs()));
    for ((g, w), rho) in net.iter().zip(&r.net).zip(&r.rho) {
        for a in 0..3 {
            worst[3] = worst[3].max((g[a] - w[a]).abs() / largest);
        }
        if rho_source != Rho::State {
            worst[6] = worst[6].max(rel(g[3], *rho));
        } else {
            assert_eq!(
                g[3], *rho,
                "{what}: the density the plugin used is densify's"
            );
        }
        worst[5] = worst[5].max(rel(g[4], *rho));
    }
    if let Some(walls) = walls {
        for (g, w) in walls.iter().zip(&r.walls) {
            worst[4] = worst[4].max(rel(*g, *w));
        }
    }
    println!(
        "{what}: {} closed pairs, {} atoms: largest |Δh|/R {:.2e}, ΔS/S {:.2e}, ΔF/F {:.2e}, \
         Δ net force / largest {:.2e}, Δ wall force / wall force {:.2e}, \
         Δρ/ρ of compute voronoi/atom {:.2e}, Δρ/ρ used (ρ_i, ρ_ij, ρ0) {:.2e}",
        pairs.len(),
        net.len(),
        worst[0],
        worst[1],
        worst[2],
        worst[3],
        worst[4],
        worst[5],
        worst[6]
    );
    let names = [
        "h/R",
        "S",
        "F",
        "net force",
        "wall force",
        "voronoi ρ",
        "ρ used",
    ];
    for (name, w) in names.iter().zip(worst) {
        assert!(w <= 1e-9, "{what}: {name} differs by {w:e}");
    }
    worst
}

fn same_state_same_numbers(boundary: BoundaryKind, test: &str) {
    if !tools(test) {
        return;
    }
    let n: usize = std::env::var("DENSIFY_LAMMPS_SPHERES")
        .map(|v| v.parse().expect("DENSIFY_LAMMPS_SPHERES: a count"))
        .unwrap_or(1000);
    let r = reference(boundary, n, 3, 1);
    let dir = tempfile::tempdir().unwrap();
    let plugin = build_plugin();
    let periodic = boundary == BoundaryKind::Periodic;
    let law = LawFile {
        form: densify_law::LawForm::Eq10,
        form_version: 1,
        material: Some("lead".into()),
        n2: Some(0.236),
        source: Some("lammps equality test".into()),
        date: None,
        coefficients: coefficients().into(),
        std_errors: None,
    };
    std::fs::write(dir.path().join("law.toml"), law.to_toml()).unwrap();
    std::fs::write(dir.path().join("data.lmp"), &r.data).unwrap();
    std::fs::write(dir.path().join("state.txt"), &r.state).unwrap();
    // ρ from densify's cells (the state file), then from the plugin's
    // radical cells (densify's through the C ABI, then voro++'s).
    for rho in [Rho::State, Rho::Cells, Rho::Voronoi] {
        let script = input(&plugin, &r, periodic, rho, 1, 0.0);
        std::fs::write(dir.path().join("in.lmp"), script).unwrap();
        let one = lammps(dir.path(), 1);
        assert_eq!(one.2.is_some(), !periodic, "wall forces in the log");
        compare(
            &r,
            &one,
            rho,
            &format!("{boundary}, {}, 1 rank", rho.label()),
        );
        let two = lammps(dir.path(), 2);
        compare(
            &r,
            &two,
            rho,
            &format!("{boundary}, {}, 2 ranks", rho.label()),
        );
        // The pair states do not depend on the decomposition; ρ per atom
        // from voro++'s cells of 1 and 2 ranks to 1e-9, from densify's the
        // same bits, and then the net forces too.
        let d_rho = one
            .1
            .iter()
            .zip(&two.1)
            .fold(0.0f64, |m, (a, b)| m.max(((a[3] - b[3]) / b[3]).abs()));
        println!(
            "{boundary}, {}: 1 against 2 ranks, largest Δρ/ρ {d_rho:.2e}",
            rho.label()
        );
        assert!(d_rho <= 1e-9);
        if rho == Rho::Voronoi {
            let d = one.0.iter().zip(&two.0).fold(0.0f64, |m, (a, b)| {
                m.max(((a.1[2] - b.1[2]) / b.1[2]).abs())
            });
            println!(
                "{boundary}, {}: 1 against 2 ranks, largest ΔF/F {d:.2e}",
                rho.label()
            );
            assert!(d <= 1e-9);
        } else {
            assert_same_bits(&one, &two, &format!("{boundary}, {}", rho.label()));
        }
    }
}

#[test]
fn walls_same_state_same_numbers() {
    same_state_same_numbers(BoundaryKind::Walls, "lammps::walls_same_state_same_numbers");
}

#[test]
fn periodic_same_state_same_numbers() {
    same_state_same_numbers(
        BoundaryKind::Periodic,
        "lammps::periodic_same_state_same_numbers",
    );
}

/// A bad law.toml, or a missing argument, stops LAMMPS with one line that
/// names the file, the field and the value.
#[test]
fn a_bad_law_stops_lammps_naming_the_file_and_the_field() {
    let test = "lammps::a_bad_law_stops_lammps_naming_the_file_and_the_field";
    if !tools(test) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let plugin = build_plugin();
    std::fs::write(
        dir.path().join("bad_law.toml"),
        "[coefficients]\nalpha1 = 1\nbeta1 = 1\ngamma1 = 1\ndelta1 = 8\n",
    )
    .unwrap();
    let good = LawFile {
        form: densify_law::LawForm::Eq10,
        form_version: 1,
        material: None,
        n2: None,
        source: None,
        date: None,
        coefficients: coefficients().into(),
        std_errors: None,
    };
    std::fs::write(dir.path().join("good_law.toml"), good.to_toml()).unwrap();
    let cases = [
        (
            "harthong bad_law.toml k2 20 cap none",
            vec!["bad_law.toml", "alpha2"],
        ),
        (
            "harthong missing.toml k2 20 cap none",
            vec!["missing.toml", "cannot read"],
        ),
        ("harthong bad_law.toml cap none", vec!["missing k2"]),
        ("storakers k2 20 n2 1.5", vec!["n2 = 1.5", "[0, 1]"]),
        (
            "harthong good_law.toml k2 20 cap -1",
            vec!["good_law.toml", "cap = -1"],
        ),
        (
            "harthong good_law.toml k2 20",
            vec!["good_law.toml", "missing cap"],
        ),
    ];
    for (args, want) in cases {
        let script = format!(
            "plugin load {}\nunits si\natom_style sphere\nregion b block 0 1 0 1 0 1\n\
             create_box 1 b\npair_style densify {args}\n",
            plugin.display()
        );
        std::fs::write(dir.path().join("in.bad"), script).unwrap();
        let out = Command::new("lmp")
            .current_dir(dir.path())
            .args(["-in", "in.bad", "-log", "none"])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).into_owned()
            + &String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args}: LAMMPS went on:\n{text}");
        let line = text
            .lines()
            .find(|l| l.starts_with("ERROR"))
            .unwrap_or_else(|| panic!("{args}: no ERROR line:\n{text}"));
        for w in want {
            assert!(line.contains(w), "{args}: `{w}` not in: {line}");
        }
    }
}

/// Ten prescribed increments from the same state, ρ from the plugin's cells
/// (densify's, `fix densify/store ... cells`) at each: the histories advance through ten updates, neighbour rebuilds and
/// (periodic, translated by 0.3 mm per increment) atoms migrating between
/// the two ranks; the last increment's pairs and forces against densify's
/// to 1e-9, and 1 against 2 ranks bit for bit.
fn path_of_increments(boundary: BoundaryKind, test: &str) {
    if !tools(test) {
        return;
    }
    let steps = 10;
    let r = reference(boundary, 1000, 3, steps);
    let dir = tempfile::tempdir().unwrap();
    let plugin = build_plugin();
    let periodic = boundary == BoundaryKind::Periodic;
    let law = LawFile {
        form: densify_law::LawForm::Eq10,
        form_version: 1,
        material: None,
        n2: None,
        source: None,
        date: None,
        coefficients: coefficients().into(),
        std_errors: None,
    };
    std::fs::write(dir.path().join("law.toml"), law.to_toml()).unwrap();
    std::fs::write(dir.path().join("data.lmp"), &r.data).unwrap();
    std::fs::write(dir.path().join("state.txt"), &r.state).unwrap();
    let script = input(&plugin, &r, periodic, Rho::Cells, steps, 0.3);
    std::fs::write(dir.path().join("in.lmp"), script).unwrap();
    let one = lammps(dir.path(), 1);
    assert_eq!(one.2.is_some(), !periodic, "wall forces in the log");
    compare(
        &r,
        &one,
        Rho::Cells,
        &format!("{boundary}, {steps} increments, 1 rank"),
    );
    let two = lammps(dir.path(), 2);
    compare(
        &r,
        &two,
        Rho::Cells,
        &format!("{boundary}, {steps} increments, 2 ranks"),
    );
    // Each atom advances its own copy of a contact, so the dumped copy of
    // each pair and every atom's force and ρ are the same bits on 1 and 2
    // ranks.
    assert_same_bits(&one, &two, &format!("{boundary}, {steps} increments"));
}

#[test]
fn walls_path_of_ten_increments() {
    path_of_increments(BoundaryKind::Walls, "lammps::walls_path_of_ten_increments");
}

#[test]
fn periodic_path_of_ten_increments() {
    path_of_increments(
        BoundaryKind::Periodic,
        "lammps::periodic_path_of_ten_increments",
    );
}

/// The lead law of the tests with the calibration's K2 and lead's cap.
fn lead_law() -> ContactLaw {
    let constants = LawConstants {
        k2: K2,
        n2: 0.236,
        cap: StiffnessCap::bulk_modulus(10_000.0, 0.435, K2),
    };
    ContactLaw::harthong(&constants, coefficients())
}

/// The jammed 15-sphere start of `densify dem compaction --packing random
/// --n 15 --seed <seed>` (walls).
fn jammed_15(seed: u64) -> densify_dem::Packing {
    use densify_dem::{jam, JamOptions};
    let start = random_sequential(15, 0.19, 0.0, 0.15, BoundaryKind::Walls, seed).unwrap();
    jam(start, JamOptions::default()).unwrap().packing
}

/// The case of `sim`'s start (`densify dem compaction --engine lammps`)
/// written into a new folder.
fn write_case(sim: &Simulation, script: &densify_dem::lammps::Script) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let law_file = LawFile {
        form: densify_law::LawForm::Eq10,
        form_version: 1,
        material: None,
        n2: None,
        source: None,
        date: None,
        coefficients: coefficients().into(),
        std_errors: None,
    };
    let files = densify_dem::lammps::case_files(sim, &law_file.to_toml(), script);
    densify_dem::lammps_run::write_case(dir.path(), &files).unwrap();
    dir
}

/// Runs `in.lmp` of `dir` on `ranks` ranks with the `-var` settings `vars`;
/// the log's records.
fn run_case(
    dir: &Path,
    ranks: usize,
    vars: &[(&str, String)],
    script: &densify_dem::lammps::Script,
    packing: &densify_dem::Packing,
) -> Vec<densify_dem::lammps_run::LammpsRecord> {
    use densify_dem::lammps_run::{parse_thermo, records, run, Runner};
    let runner = Runner {
        lmp: "lmp".into(),
        mpiexec: "mpiexec".into(),
        ranks,
        plugin: build_plugin(),
    };
    let log = run(dir, &runner, vars).unwrap_or_else(|e| panic!("{e}"));
    let rows = parse_thermo(&log);
    records(
        &rows,
        script.mode,
        packing.mean_radius(),
        packing.len(),
        &dir.join("log.lammps"),
    )
    .unwrap()
}

/// The case `densify dem export-lammps` writes (data file, state, law.toml,
/// input script of densify_dem::lammps) for a jammed 15-sphere start: at
/// step 0 LAMMPS's `F_wall_over_K2R2` is densify's for that start (one
/// force evaluation, the preloaded contacts) to 1e-9, and the script's
/// compaction on 2 ranks, squeezed into 200 steps, ends at ρ_max with finite
/// wall forces (a run check; not quasi-static at that rate).
#[test]
fn an_exported_case_starts_from_densify_s_wall_force() {
    use densify_dem::lammps::Script;
    let test = "lammps::an_exported_case_starts_from_densify_s_wall_force";
    if !tools(test) {
        return;
    }
    let packing = jammed_15(7);
    let law = lead_law();
    let sim = Simulation::new(packing, law, SolverOptions::default()).unwrap();
    let mut evaluated =
        Simulation::new(sim.packing.clone(), law, SolverOptions::default()).unwrap();
    evaluated.evaluate_forces().unwrap();
    let r_mean = sim.packing.mean_radius();
    let want = evaluated.wall_reactions.iter().sum::<f64>() / 6.0 / (K2 * r_mean * r_mean);
    assert!(want > 0.0, "a loaded start");
    let script = Script::of(&sim, LoadMode::Hydrostatic, 0.8, 1e-4, 10).unwrap();
    let dir = write_case(&sim, &script);
    let first = run_case(
        dir.path(),
        1,
        &[("steps", "0".into())],
        &script,
        &sim.packing,
    );
    let got = first[0].record.wall_force / (K2 * r_mean * r_mean);
    let d = (got - want).abs() / want;
    println!("exported 15-sphere start: F_wall_over_K2R2 at step 0 {got} (LAMMPS) against {want} (densify), {d:.2e}");
    assert!(d < 1e-9, "{got} against {want}");
    let rho0 = sim.packing.density();
    assert!(
        (first[0].record.rho - rho0).abs() < 1e-12 * rho0,
        "{} against {rho0}",
        first[0].record.rho
    );
    let run = run_case(
        dir.path(),
        2,
        &[("steps", "200".into()), ("every", "20".into())],
        &script,
        &sim.packing,
    );
    let last = &run.last().unwrap().record;
    assert_eq!(run.len(), 11, "thermo every 20 steps");
    assert!(
        (last.rho - 0.8).abs() < 1e-9 && last.wall_force.is_finite() && last.wall_force > 0.0,
        "{last:?}"
    );
}

/// F_wall/(K2 R̄²) of `curve` at `rho`, linear between its states.
fn force_at(curve: &[(f64, f64)], rho: f64) -> f64 {
    let k = curve
        .windows(2)
        .position(|w| w[0].0 <= rho && rho <= w[1].0)
        .unwrap_or_else(|| panic!("rho {rho} outside the curve"));
    let ((a, fa), (b, fb)) = (curve[k], curve[k + 1]);
    fa + (fb - fa) * (rho - a) / (b - a)
}

/// Same path (issue 35): the 15-sphere hydrostatic compaction of seed 1
/// under lead's fitted law to ρ 0.95, densify's quasi-static DEM against
/// the LAMMPS case at the default rate (`densify dem compaction --engine
/// lammps`): F_wall/(K2 R̄²) within 1 % at ρ 0.6, 0.7, 0.8, 0.85, 0.9,
/// 0.95, and every LAMMPS state near-static (kinetic energy below 1e-3 of
/// the elastic energy from ρ 0.6).
#[test]
fn the_same_path_gives_densify_s_wall_force_within_one_percent() {
    use densify_dem::lammps::{Script, STRAIN_PER_STEP};
    use densify_dem::Compaction;
    let test = "lammps::the_same_path_gives_densify_s_wall_force_within_one_percent";
    if !tools(test) {
        return;
    }
    let packing = jammed_15(1);
    let law = lead_law();
    let scale = K2 * packing.mean_radius().powi(2);
    let mut sim = Simulation::new(packing.clone(), law, SolverOptions::default()).unwrap();
    let mode = LoadMode::Hydrostatic;
    let mut densify = Vec::new();
    let stop = sim
        .compact::<densify_dem::DemError>(
            &Compaction {
                mode,
                rho_max: 0.95,
            },
            |_, r| {
                densify.push((r.rho, r.wall_force / scale));
                Ok(())
            },
        )
        .unwrap();
    assert_eq!(stop, densify_dem::Stop::Reached);
    let start = Simulation::new(packing.clone(), law, SolverOptions::default()).unwrap();
    let script = Script::of(&start, mode, 0.95, STRAIN_PER_STEP, 200).unwrap();
    let dir = write_case(&start, &script);
    let lammps = run_case(dir.path(), 1, &[], &script, &packing);
    let curve: Vec<(f64, f64)> = lammps
        .iter()
        .map(|r| (r.record.rho, r.record.wall_force / scale))
        .collect();
    let mut worst = 0.0f64;
    for rho in [0.6f64, 0.7, 0.8, 0.85, 0.9, 0.95] {
        // The last states sit at 0.95 to rounding.
        let at = rho.min(0.95 - 1e-9);
        let (a, b) = (force_at(&densify, at), force_at(&curve, at));
        let d = (b - a) / a;
        println!(
            "rho {rho}: F_wall/(K2 R^2) densify {a:.5}, LAMMPS {b:.5} ({:+.2} %)",
            100.0 * d
        );
        worst = worst.max(d.abs());
    }
    let dynamic = lammps
        .iter()
        .filter(|r| r.record.rho >= 0.6)
        .fold(0.0f64, |m, r| m.max(r.ke_over_elastic));
    let unbalanced = lammps
        .iter()
        .filter(|r| r.record.rho >= 0.6)
        .fold(0.0f64, |m, r| m.max(r.record.unbalanced));
    println!("LAMMPS from rho 0.6: largest ke/elastic {dynamic:.1e}, unbalanced {unbalanced:.1e}");
    assert!(worst < 0.01, "largest difference {:.2} %", 100.0 * worst);
    assert!(dynamic < 1e-3, "ke/elastic {dynamic:e}");
}

/// One and two ranks (issue 35): the 15-sphere case of seed 1 compacted to
/// ρ 0.95 at ten times the default rate on 1 and on 2 MPI ranks: every
/// atom's ρ and position the same bits at step 3000 (ρ ≈ 0.5) and at the
/// end (ρ 0.95), and F_wall/(K2 R̄²) the same to 1e-12 at every thermo row
/// (the sum over the atoms of the two ranks is reduced in another order).
/// The cells are densify's (`fix densify/store ... cells`) and each atom's
/// pair forces are summed in the order of the partners' tags, so nothing
/// an atom integrates depends on the decomposition. With voro++'s cells
/// and the neighbour-list order the two differed by 2e-14 at step 1000 and
/// 5e-5 at the end (docs/notes/lammps_compaction.md).
#[test]
fn one_and_two_ranks_give_the_same_densities_at_the_same_step() {
    use densify_dem::lammps::{Script, STRAIN_PER_STEP};
    let test = "lammps::one_and_two_ranks_give_the_same_densities_at_the_same_step";
    if !tools(test) {
        return;
    }
    let packing = jammed_15(1);
    let start = Simulation::new(packing.clone(), lead_law(), SolverOptions::default()).unwrap();
    let script = Script::of(
        &start,
        LoadMode::Hydrostatic,
        0.95,
        10.0 * STRAIN_PER_STEP,
        20,
    )
    .unwrap();
    let dir = write_case(&start, &script);
    // The same run in two parts (fix deform's path over the whole, by
    // start/stop), ρ and x of every atom written between them and at the end.
    let path = dir.path().join("in.lmp");
    let dump = |name: &str| {
        format!("write_dump all custom {name} id f_store x y z modify format float %.17g sort id")
    };
    let text = std::fs::read_to_string(&path).unwrap().replace(
        "run ${steps}",
        &format!(
            "run 3000 start 0 stop ${{steps}}\n{}\nrun ${{steps}} upto start 0 stop ${{steps}}\n{}",
            dump("mid.txt"),
            dump("end.txt")
        ),
    );
    std::fs::write(&path, text).unwrap();
    let read = |name: &str| {
        let dump = std::fs::read_to_string(dir.path().join(name)).unwrap();
        let step: u64 = dump.lines().nth(1).unwrap().trim().parse().unwrap();
        let atoms: Vec<[f64; 4]> = dump
            .lines()
            .skip_while(|l| !l.starts_with("ITEM: ATOMS"))
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l
                    .split_whitespace()
                    .skip(1)
                    .map(|x| x.parse().unwrap())
                    .collect();
                [v[0], v[1], v[2], v[3]]
            })
            .collect();
        (step, atoms)
    };
    let run = |ranks: usize| {
        let rows = run_case(dir.path(), ranks, &[], &script, &packing);
        (read("mid.txt"), read("end.txt"), rows)
    };
    let (mid1, end1, rows1) = run(1);
    let (mid2, end2, rows2) = run(2);
    assert_eq!(rows1.len(), rows2.len());
    let last = &rows1.last().unwrap().record;
    assert!((last.rho - 0.95).abs() < 1e-9, "{last:?}");
    assert_eq!((mid1.0, mid2.0), (3000, 3000));
    assert_eq!((end1.0, end2.0), (last.step as u64, last.step as u64));
    for ((step, one), (_, two)) in [(&mid1, &mid2), (&end1, &end2)] {
        assert_eq!((one.len(), two.len()), (15, 15));
        let d = one.iter().zip(two).fold(0.0f64, |m, (a, b)| {
            (0..4).fold(m, |m, k| {
                m.max((a[k] - b[k]).abs() / b[k].abs().max(1e-300))
            })
        });
        let mean = one.iter().map(|a| a[0]).sum::<f64>() / 15.0;
        println!(
            "15 spheres, 1 against 2 ranks at step {step} (mean rho_i {mean:.4}): \
             largest relative difference of rho_i and x_i {d:.2e}"
        );
        assert!(
            one == two,
            "1 against 2 ranks at step {step}: rho or x differ by {d:e}"
        );
    }
    let df = rows1.iter().zip(&rows2).fold(0.0f64, |m, (a, b)| {
        assert_eq!(a.record.step, b.record.step);
        let (a, b) = (a.record.wall_force, b.record.wall_force);
        m.max(if a == b { 0.0 } else { ((a - b) / a).abs() })
    });
    println!(
        "to rho 0.95 ({} steps): largest |d F_wall|/F_wall {df:.2e}",
        last.step
    );
    assert!(df <= 1e-12, "1 against 2 ranks: F_wall differs by {df:e}");
}

/// Scale (issue 35, opt-in: `cargo test --release -p densify-law-capi
/// --test lammps -- --ignored die_compaction`): a die compaction of 10 000
/// spheres (±30 %, random sequential addition at ρ 0.35, walls) under
/// lead's law to ρ 0.9 on 2 ranks, written as `curve.csv` into
/// `$DENSIFY_LAMMPS_OUT` (default `target/lammps_die_10000/`). The rate is
/// `$DENSIFY_LAMMPS_STRAIN_PER_STEP` (default 1e-4: a run check, not
/// quasi-static at that size) and the cells are recomputed every
/// `$DENSIFY_LAMMPS_CELLS_EVERY` steps (default 1). Measured at 2e-4 with
/// cells every 10 steps: 3056 steps in 155 s on two shared cores.
#[test]
#[ignore]
fn die_compaction_of_10000_spheres_on_two_ranks() {
    use densify_dem::lammps::Script;
    use densify_dem::lammps_run::curve_csv;
    let test = "lammps::die_compaction_of_10000_spheres_on_two_ranks";
    if !tools(test) {
        return;
    }
    let env = |name: &str, default: f64| -> f64 {
        std::env::var(name).map_or(default, |v| {
            v.parse().unwrap_or_else(|e| panic!("{name} = {v}: {e}"))
        })
    };
    let n = env("DENSIFY_LAMMPS_SPHERES", 10_000.0) as usize;
    let packing = random_sequential(n, 0.19, 0.3, 0.35, BoundaryKind::Walls, 1).unwrap();
    let start = Simulation::new(packing.clone(), lead_law(), SolverOptions::default()).unwrap();
    let script = Script {
        cells_every: env("DENSIFY_LAMMPS_CELLS_EVERY", 1.0) as u64,
        ..Script::of(
            &start,
            LoadMode::Die,
            0.9,
            env("DENSIFY_LAMMPS_STRAIN_PER_STEP", 1e-4),
            100,
        )
        .unwrap()
    };
    let out = std::env::var_os("DENSIFY_LAMMPS_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| crate_dir().join("../../target/lammps_die_10000"));
    let law_file = LawFile {
        form: densify_law::LawForm::Eq10,
        form_version: 1,
        material: Some("lead".into()),
        n2: Some(0.236),
        source: Some("lammps scale test".into()),
        date: None,
        coefficients: densify_law::LawCoefficients::Eq10(coefficients()),
        std_errors: None,
    };
    let files = densify_dem::lammps::case_files(&start, &law_file.to_toml(), &script);
    densify_dem::lammps_run::write_case(&out, &files).unwrap();
    let t = std::time::Instant::now();
    let rows = run_case(&out, 2, &[], &script, &packing);
    let r_mean = packing.mean_radius();
    std::fs::write(out.join("curve.csv"), curve_csv(&rows, K2, r_mean)).unwrap();
    let last = &rows.last().unwrap();
    println!(
        "{n} spheres, die to rho 0.9 on 2 ranks: {} steps in {:.0} s, {} rows, F_wall/(K2 R^2) {:.4}, unbalanced {:.1e}, ke/elastic {:.1e} -> {}",
        last.record.step,
        t.elapsed().as_secs_f64(),
        rows.len(),
        last.record.wall_force / (K2 * r_mean * r_mean),
        last.record.unbalanced,
        last.ke_over_elastic,
        out.join("curve.csv").display()
    );
    assert!((last.record.rho - 0.9).abs() < 1e-9, "{:?}", last.record);
    assert!(rows.len() > 50 && last.record.wall_force > 0.0);
    // The force on the punch grows with the density.
    let f: Vec<f64> = rows.iter().map(|r| r.record.wall_force).collect();
    assert!(f[f.len() - 1] > f[f.len() / 2] && f[f.len() / 2] > f[f.len() / 4]);
}

/// `lmp -in <input>` in `dir` on `ranks` ranks (the plugin as `-var
/// plugin`): its screen output, or the output as the error when it fails.
fn lmp_in(dir: &Path, ranks: usize, input: &str) -> Result<String, String> {
    let mut cmd = if ranks > 1 {
        let mut c = Command::new("mpiexec");
        c.arg("-n").arg(ranks.to_string()).arg("lmp");
        c
    } else {
        Command::new("lmp")
    };
    let out = cmd
        .current_dir(dir)
        .args(["-in", input, "-log", "none", "-var", "plugin"])
        .arg(build_plugin())
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    if out.status.success() && !text.contains("ERROR") {
        Ok(text)
    } else {
        Err(text)
    }
}

/// The state at the end of a run: per atom (by tag) x, y, z, fx, fy, fz,
/// and the six wall forces.
struct EndState {
    atoms: Vec<[f64; 6]>,
    walls: Vec<f64>,
}

/// The commands appended to a script: the dump and the wall forces of
/// `EndState`, under `name`.
fn end_commands(name: &str) -> String {
    let walls: Vec<String> = (1..=6).map(|w| format!("$(f_walls[{w}]:%.17g)")).collect();
    format!(
        "write_dump all custom {name}.txt id x y z fx fy fz modify format float %.17g sort id\n\
         print \"WALLS {}\"\n",
        walls.join(" ")
    )
}

fn end_state(dir: &Path, name: &str, screen: &str) -> EndState {
    let dump = std::fs::read_to_string(dir.join(format!("{name}.txt"))).unwrap();
    let atoms = dump
        .lines()
        .skip_while(|l| !l.starts_with("ITEM: ATOMS"))
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .skip(1)
                .map(|t| t.parse().unwrap())
                .collect();
            [v[0], v[1], v[2], v[3], v[4], v[5]]
        })
        .collect();
    let walls = screen
        .lines()
        .rfind(|l| l.starts_with("WALLS "))
        .unwrap_or_else(|| panic!("no WALLS line in\n{screen}"))
        .split_whitespace()
        .skip(1)
        .map(|t| t.parse().unwrap())
        .collect();
    EndState { atoms, walls }
}

/// Largest differences of two end states: positions over the largest
/// coordinate, net forces over the largest wall force (the contact forces'
/// scale; the net forces of a near-static packing are a small remainder of
/// them), wall forces over the largest wall force; and the net forces over
/// the largest net force component.
fn end_difference(a: &EndState, b: &EndState) -> (f64, f64, f64, f64) {
    assert_eq!(a.atoms.len(), b.atoms.len());
    let scale = |k: std::ops::Range<usize>| {
        a.atoms
            .iter()
            .flat_map(|v| v[k.clone()].to_vec())
            .fold(0.0f64, |m, x| m.max(x.abs()))
    };
    let (sx, sf) = (scale(0..3), scale(3..6));
    let sw = a.walls.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (mut dx, mut df) = (0.0f64, 0.0f64);
    for (p, q) in a.atoms.iter().zip(&b.atoms) {
        for k in 0..3 {
            dx = dx.max((p[k] - q[k]).abs() / sx);
            df = df.max((p[k + 3] - q[k + 3]).abs());
        }
    }
    let (df, dnet) = (df / sw, df / sf);
    let dw = a
        .walls
        .iter()
        .zip(&b.walls)
        .fold(0.0f64, |m, (p, q)| m.max((p - q).abs() / sw));
    (dx, df, dw, dnet)
}

/// Restart files carry the contact histories: the exported 15-sphere case
/// (seed 1) compacted in `STEPS` steps, straight, and stopped at `AT` with
/// `write_restart`, then continued by a fresh `lmp` that reads the restart
/// and re-issues the styles (lammps/README.md, "Restart"); at the last step
/// every atom's position and force and the six wall forces are the straight
/// run's to 1e-12 on one rank (and on two, the restart written and read on
/// two). A restart re-read with the store fix under another ID, or under
/// another law, stops LAMMPS naming the ID or both laws.
#[test]
fn a_restarted_run_continues_as_the_uninterrupted_one() {
    use densify_dem::lammps::Script;
    const STEPS: u64 = 600;
    const AT: u64 = 500;
    let test = "lammps::a_restarted_run_continues_as_the_uninterrupted_one";
    if !tools(test) {
        return;
    }
    let start = Simulation::new(jammed_15(1), lead_law(), SolverOptions::default()).unwrap();
    let script = Script::of(&start, LoadMode::Hydrostatic, 0.7, 1e-4, 100).unwrap();
    let dir = write_case(&start, &script);
    let d = dir.path();
    let text = std::fs::read_to_string(d.join("in.lmp")).unwrap();
    let text = text.replace(
        "variable steps index",
        &format!("variable steps equal {STEPS}\n#"),
    );
    assert!(text.contains("run ${steps}\n") && text.contains(" state state.txt"));
    // The straight run, and its first part ending in a restart file.
    std::fs::write(
        d.join("in.straight"),
        text.clone() + &end_commands("straight"),
    )
    .unwrap();
    std::fs::write(
        d.join("in.first"),
        text.replace(
            "run ${steps}\n",
            &format!("run {AT} start 0 stop ${{steps}}\nwrite_restart part.restart\n"),
        ),
    )
    .unwrap();
    // The continuation: read_restart for read_data (the box, units, atom
    // style and boundary come from it), the styles re-issued, the store
    // without `state`, fix deform to the same final box up to the same step.
    let second: String = text
        .lines()
        .filter(|l| {
            !["units ", "atom_style ", "boundary "]
                .iter()
                .any(|p| l.starts_with(p))
        })
        .map(|l| match l {
            "read_data data.lmp" => "read_restart part.restart".to_string(),
            "run ${steps}" => "run ${steps} upto".to_string(),
            _ => l.replace(" state state.txt", ""),
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    std::fs::write(
        d.join("in.second"),
        second.clone() + &end_commands("restarted"),
    )
    .unwrap();
    let mut worst = 0.0f64;
    for ranks in [1, 2] {
        let straight = lmp_in(d, ranks, "in.straight").unwrap_or_else(|e| panic!("{e}"));
        lmp_in(d, ranks, "in.first").unwrap_or_else(|e| panic!("{e}"));
        let restarted = lmp_in(d, ranks, "in.second").unwrap_or_else(|e| panic!("{e}"));
        assert!(
            restarted.contains("Resetting peratom fix info from restart file"),
            "{restarted}"
        );
        let (a, b) = (
            end_state(d, "straight", &straight),
            end_state(d, "restarted", &restarted),
        );
        let (dx, df, dw, dnet) = end_difference(&a, &b);
        println!(
            "15 spheres, {ranks} rank(s), {AT} + {} steps against {STEPS}: largest |dx| {dx:.1e} \
             (of the largest coordinate), |df| {df:.1e} (of the largest wall force; {dnet:.1e} of \
             the largest net force), |dF_wall| {dw:.1e}",
            STEPS - AT
        );
        let sw = a.walls.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(sw > 0.0, "loaded walls: {:?}", a.walls);
        if ranks == 1 {
            worst = dx.max(df).max(dw);
        }
    }
    assert!(
        worst <= 1e-12,
        "one rank: the restarted run differs by {worst:e}"
    );
    // The same restart, the store fix under another ID: refused.
    std::fs::write(
        d.join("in.other_id"),
        second.replace("fix store all densify/store", "fix hist all densify/store"),
    )
    .unwrap();
    let e = lmp_in(d, 1, "in.other_id").expect_err("another store ID must stop LAMMPS");
    assert!(
        e.contains("contact histories of fix store densify/store, but fix hist did not"),
        "{e}"
    );
    // Another law (K2 changed): refused, naming both.
    let k2 = format!("k2 {}", script.k2);
    assert!(second.contains(&k2));
    std::fs::write(
        d.join("in.other_law"),
        second.replace(&k2, &format!("k2 {}", 2.0 * script.k2)),
    )
    .unwrap();
    let e = lmp_in(d, 1, "in.other_law").expect_err("another law must stop LAMMPS");
    assert!(
        e.contains("contact histories were made by the law `harthong law.toml k2 20.26")
            && e.contains("now gives `harthong law.toml k2 40.52"),
        "{e}"
    );
}
