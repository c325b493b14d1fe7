//! MDEM packings (`densify_fem::packing`) against the unit cells they are by
//! symmetry (release only).
//!
//! * Two equal spheres pressed head-on between two walls: the plane midway
//!   between them is a symmetry plane, so each sphere is the SC simple cell
//!   (a sphere between two frictionless planes, `fem_models/sc_simple.toml`)
//!   with `h` the centres' approach.
//! * Eight spheres (SC 2 × 2 × 2) in a box of walls: every wall and every
//!   plane between two neighbours is a symmetry plane, so every contact is
//!   the SC hydrostatic (or die) cell's at the same density.
//!
//! The CI tests run the cells on an eighth-sphere mesh with the element
//! sizes of the coarse whole sphere (gmsh), so both sides have the same
//! surface resolution. The opt-in tests to ρ = 0.9 compare with the cells on
//! the committed fine eighth sphere (mesh-converged: the default eighth
//! sphere's curve wiggles by −2.2 % to +3.9 % about it, its facets), and
//! show the whole sphere's excess over it shrinking with the mesh. Every
//! cell curve is sampled every 0.01 in h/R. Every converged state is also checked for equilibrium (each
//! sphere's net contact force), action and reaction between the spheres of
//! a pair, and wall reactions equal to the sum of their contacts.

use densify_dem::{lattice, BoundaryKind, Domain, Lattice, LoadMode, Packing, Vec3};
use densify_fem::output::{interpolate, CurvePoint};
use densify_fem::packing::run::compact;
use densify_fem::packing::{PackingModel, PackingSettings, PackingStep, Passes};
use densify_fem::run::{run, RunOptions};
use densify_fem::solve::{SolverSettings, StepRecord};
use densify_fem::unit_cell::UnitCell;
use densify_law::Material;
use densify_mesh::models::{self, Level, MeshParams, Model, COMMITTED_RADIUS};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn lead() -> Material {
    Material::read(&root().join("calibration/materials/lead.toml")).unwrap()
}

/// The whole sphere's template sizes (fem_models/sphere.geo): surface
/// 0.168 R and centre 0.415 R, times the level's factor (coarse 1.6,
/// default 1, fine 0.55); `(surface, core)` relative to R.
fn whole_sphere_sizes(level: Level) -> (f64, f64) {
    let f = match level {
        Level::Coarse => 1.6,
        Level::Default => 1.0,
        Level::Fine => 0.55,
    };
    (0.168 * f, 0.415 * f)
}

/// The eighth sphere (R = 5) meshed by gmsh with the coarse whole sphere's
/// element sizes, written into `dir`; `None` (with the notice) without gmsh.
fn matching_eighth_mesh(test: &str, dir: &Path) -> Option<PathBuf> {
    let (surface, core) = whole_sphere_sizes(Level::Coarse);
    let params = MeshParams {
        radius: COMMITTED_RADIUS,
        level: Level::Coarse,
        size_surface: Some(surface * COMMITTED_RADIUS),
        size_core: Some(core * COMMITTED_RADIUS),
    };
    match models::load(Model::EighthSphere, &params) {
        Ok(mesh) => {
            let path = dir.join("eighth_matching.msh");
            densify_mesh::msh::write_msh22(&path, &mesh).unwrap();
            Some(path)
        }
        Err(e) => {
            densify_mesh::tools::not_run(test, &format!("gmsh: {e}"));
            None
        }
    }
}

/// The unit cell `model` on `mesh` to `x_end`, its curve sampled every
/// 0.01 in h/R (increments of at most 0.005, out-of-balance force 1e-5 of
/// the reaction): the reference is then interpolated over short spans of
/// its own faceted curve, whose slope changes by tens of percent from one
/// span of 0.05 to the next.
fn cell(model: &str, mesh: &Path, x_end: Option<f64>, dir: &Path) -> Vec<CurvePoint> {
    let path = root().join("fem_models").join(model);
    let mut cell = UnitCell::read(&path, None, Some(mesh)).unwrap();
    if let Some(x) = x_end {
        cell.x_end = x;
    }
    cell.solver.max_step = cell.solver.max_step.min(0.005);
    cell.solver.landmark_spacing = 0.01;
    cell.solver.residual_tol = cell.solver.residual_tol.min(1e-5);
    let opts = RunOptions {
        out_dir: dir.join(model),
        snapshot_every: 0,
    };
    let r = run(&cell, &opts, &mut |_| {}).unwrap();
    assert!(r.summary.completed, "{model}: {}", r.summary.stop_reason);
    r.points
}

/// Every converged state of a packing run.
struct Run {
    states: Vec<(StepRecord, PackingStep)>,
}

/// Compact `packing` by `mode` to `rho_max` on the coarse whole sphere,
/// with the translations `held` ([`PackingModel::with_held`]).
fn compact_packing(
    packing: &Packing,
    mode: LoadMode,
    rho_max: f64,
    held: &[(usize, usize)],
) -> Run {
    compact_packing_with(packing, mode, rho_max, held, Passes::Both)
}

/// [`compact_packing`] with the slave surfaces `passes`.
fn compact_packing_with(
    packing: &Packing,
    mode: LoadMode,
    rho_max: f64,
    held: &[(usize, usize)],
    passes: Passes,
) -> Run {
    // A single pass runs without face memory: with it the higher-slave pass
    // stalls at t = 0.066 (h/R = 0.13; cut back to increments of 1e-6).
    let settings = PackingSettings {
        passes,
        face_memory: passes == Passes::Both,
        ..PackingSettings::default()
    };
    compact_packing_on(packing, mode, rho_max, held, Level::Coarse, settings)
}

/// [`compact_packing`] on the whole sphere of `level` with `settings`.
fn compact_packing_on(
    packing: &Packing,
    mode: LoadMode,
    rho_max: f64,
    held: &[(usize, usize)],
    level: Level,
    settings: PackingSettings,
) -> Run {
    let mesh = models::load(Model::Sphere, &MeshParams::new(COMMITTED_RADIUS, level)).unwrap();
    let mut model = PackingModel::with_held(
        packing,
        &mesh,
        COMMITTED_RADIUS,
        &lead(),
        mode,
        settings,
        held,
    )
    .unwrap();
    let solver = SolverSettings {
        initial_step: 0.001,
        max_step: 0.004,
        easy_iterations: 8,
        ..SolverSettings::default()
    };
    let mut states = Vec::new();
    let outcome = compact(&mut model, rho_max, &solver, &mut |r, s, _| {
        states.push((r.clone(), s.clone()));
    })
    .unwrap();
    assert!(
        matches!(outcome.stop, densify_fem::solve::Stop::Completed),
        "{:?}",
        outcome.stop
    );
    Run { states }
}

/// Equilibrium (but along the `held` translations), action and reaction,
/// and wall sums at every state.
fn check_balance(run: &Run, held: &[(usize, usize)]) {
    for (r, s) in &run.states {
        let fmax = s.max_contact_force;
        assert!(fmax > 0.0);
        for (k, f) in s.net_forces.iter().enumerate() {
            let mut f = *f;
            for &(hs, axis) in held {
                if hs == k {
                    f[axis] = 0.0;
                }
            }
            assert!(
                f.norm() <= 1e-6 * fmax,
                "t = {}: sphere {k} net force {:.3e} N of max contact force {fmax:.3e} N",
                r.t,
                f.norm()
            );
        }
        for p in &s.pairs {
            let sum = (p.force_on_i + p.force_on_j).norm();
            assert!(
                sum <= 1e-10 * p.force.max(fmax),
                "t = {}: pair {}–{}: action + reaction = {sum:.3e} N",
                r.t,
                p.i,
                p.j
            );
        }
        for w in 0..6 {
            let sum: f64 = s
                .walls
                .iter()
                .filter(|c| c.wall == w)
                .map(|c| c.force)
                .sum();
            let reaction = s.wall_reactions[w];
            assert!(
                (sum - reaction).abs() <= 1e-12 * fmax.max(reaction),
                "t = {}: wall {w}: reaction {reaction} N, sum of its contacts {sum} N",
                r.t
            );
        }
    }
}

#[test]
fn two_spheres_head_on_are_the_sc_simple_cell() {
    let dir = tempfile::tempdir().unwrap();
    let name = "two_spheres_head_on_are_the_sc_simple_cell";
    let Some(mesh) = matching_eighth_mesh(name, dir.path()) else {
        return;
    };
    let r = 1.0;
    // Centres on z; the side walls 0.25 R clear of the spheres.
    let packing = Packing {
        positions: vec![Vec3([0.0, 0.0, -r]), Vec3([0.0, 0.0, r])],
        radii: vec![r, r],
        domain: Domain::walls(
            Vec3([-1.25 * r, -1.25 * r, -2.0 * r]),
            Vec3([1.25 * r, 1.25 * r, 2.0 * r]),
        ),
    };
    // h = 2 R t between the spheres: h/R = 0.3 at t = 0.15.
    let rho_max = packing.density() / (1.0 - 0.15);
    // The sideways slip of one sphere on the other is an unstable
    // equilibrium: the centres are held on the axis.
    let held = [(0, 0), (0, 1), (1, 0), (1, 1)];
    let run = compact_packing(&packing, LoadMode::Die, rho_max, &held);
    check_balance(&run, &held);
    let cell = cell("sc_simple.toml", &mesh, Some(0.31), dir.path());
    let k2 = densify_law::fit_power_law(&lead(), densify_law::PowerFitRange::default())
        .unwrap()
        .k2;
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for (rec, s) in &run.states {
        assert!(s.walls.iter().all(|w| w.wall >= 4), "side walls touched");
        let [p] = &s.pairs[..] else {
            panic!("t = {}: {} pairs", rec.t, s.pairs.len())
        };
        let x = p.h / r;
        // Below h/R = 0.1 the patch spans one or two coarse faces and the
        // two faceted surfaces differ from the cell's sphere on a plane by
        // up to 11 % (measured at h/R = 0.08); the trend is the mesh's.
        if x < 0.1 {
            continue;
        }
        let fe = p.force / (k2 * r * r);
        let fc = interpolate(&cell, x, |c| c.force_scaled).unwrap();
        let rel = fe / fc - 1.0;
        println!("h/R = {x:.4}: pair {fe:.5}, SC simple cell {fc:.5}, {rel:+.4}");
        worst = worst.max(rel.abs());
        checked += 1;
        // The pair's force along z is the walls' (equilibrium along z).
        let fz = p.force_on_i[2].abs();
        for w in [4, 5] {
            let fw = s.wall_reactions[w];
            assert!((fw / fz - 1.0).abs() < 1e-5, "wall {w}: {fw} vs {fz}");
        }
    }
    assert!(checked >= 10, "{checked} states compared");
    assert!(
        worst < 0.03,
        "largest difference from the SC simple cell {worst:.4}"
    );
}

/// Swapping the roles of the two surfaces: the head-on pair solved with each
/// surface alone as the slave (full penalty) gives the same force within
/// 0.5 % at h/R = 0.15 (a single pass stalls near h/R = 0.17 on the coarse
/// mesh: its gap is rougher than the two-pass one).
#[test]
fn swapping_the_slave_surface_changes_the_pair_force_by_less_than_half_a_percent() {
    let r = 1.0;
    let packing = Packing {
        positions: vec![Vec3([0.0, 0.0, -r]), Vec3([0.0, 0.0, r])],
        radii: vec![r, r],
        domain: Domain::walls(
            Vec3([-1.25 * r, -1.25 * r, -2.0 * r]),
            Vec3([1.25 * r, 1.25 * r, 2.0 * r]),
        ),
    };
    let rho_max = packing.density() / (1.0 - 0.075);
    let held = [(0, 0), (0, 1), (1, 0), (1, 1)];
    let force = |passes| {
        let run = compact_packing_with(&packing, LoadMode::Die, rho_max, &held, passes);
        let (_, s) = run.states.last().unwrap();
        s.wall_reactions[5]
    };
    let lower = force(Passes::LowerSlave);
    let higher = force(Passes::HigherSlave);
    let both = force(Passes::Both);
    let rel = (lower / higher - 1.0).abs();
    println!("h/R = 0.15: lower slave {lower:.6} N, higher slave {higher:.6} N, both {both:.6} N");
    assert!(rel < 0.005, "slave swap changes the force by {rel:.4}");
    assert!((both / lower - 1.0).abs() < 0.005 && (both / higher - 1.0).abs() < 0.005);
}

/// The largest differences `(single contact, mean of those contacts)`.
#[derive(Debug, Default, Clone, Copy)]
struct Spread {
    single: f64,
    mean: f64,
}

impl Spread {
    /// Widened by the contact forces `forces` against the reference `f`.
    fn add(&mut self, forces: &[f64], f: f64) -> (f64, f64, f64) {
        let mean = forces.iter().sum::<f64>() / forces.len() as f64 / f - 1.0;
        let (lo, hi) = forces
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x / f - 1.0), hi.max(x / f - 1.0))
            });
        self.mean = self.mean.max(mean.abs());
        self.single = self.single.max(lo.abs()).max(hi.abs());
        (mean, lo, hi)
    }
}

/// The contact forces of the SC 2 × 2 × 2 packing on the whole sphere of
/// `level` from ρ = 0.6 (h/R ≈ 0.1; below, a patch spans one or two coarse
/// faces, as in the tests above) against, at the same density, (1) one
/// sphere in a box of walls on the same mesh under the same compaction
/// (each lattice contact is a wall contact by symmetry: this isolates the
/// sphere–sphere contact from the mesh's discretisation) and (2) the
/// mesh-converged SC cell `model` ([`converged_cell`]; its force plane, z).
/// Every contact under hydrostatic compaction; the contacts along z (pairs
/// stacked in z, walls 4 and 5) under die compaction.
fn lattice_against_box_and_cell(
    mode: LoadMode,
    model: &str,
    rho_max: f64,
    x_end: f64,
    level: Level,
    settings: PackingSettings,
) -> (Spread, Spread) {
    let dir = tempfile::tempdir().unwrap();
    let r = 1.0;
    let packing = lattice(Lattice::Sc, r, [2, 2, 2], BoundaryKind::Walls).unwrap();
    let run = compact_packing_on(&packing, mode, rho_max, &[], level, settings);
    check_balance(&run, &[]);
    let one = lattice(Lattice::Sc, r, [1, 1, 1], BoundaryKind::Walls).unwrap();
    let boxed = compact_packing_on(&one, mode, rho_max, &[], level, settings);
    let k2 = densify_law::fit_power_law(&lead(), densify_law::PowerFitRange::default())
        .unwrap()
        .k2;
    let f0 = k2 * r * r;
    let boxed: Vec<(f64, f64)> = boxed
        .states
        .iter()
        .map(|(_, s)| (s.rho, s.wall_force / f0))
        .collect();
    let cell = curve_of(&converged_cell(model, x_end, dir.path()));
    let (mut vs_box, mut vs_cell) = (Spread::default(), Spread::default());
    for (_, s) in run.states.iter().filter(|(_, s)| s.rho >= 0.6) {
        let hydro = mode == LoadMode::Hydrostatic;
        let along_z = |i: usize, j: usize| {
            let d = s.centres[i] - s.centres[j];
            d[2].abs() > d[0].abs().max(d[1].abs())
        };
        let forces: Vec<f64> = s
            .pairs
            .iter()
            .filter(|p| hydro || along_z(p.i, p.j))
            .map(|p| p.force / f0)
            .chain(
                s.walls
                    .iter()
                    .filter(|w| hydro || w.wall >= 4)
                    .map(|w| w.force / f0),
            )
            .collect();
        let fb = curve_at(&boxed, s.rho).expect("the box reaches the packing's density");
        let fc = curve_at(&cell, s.rho).expect("the cell reaches the packing's density");
        let (bm, blo, bhi) = vs_box.add(&forces, fb);
        let (cm, clo, chi) = vs_cell.add(&forces, fc);
        println!(
            "rho {:.4}: {} contacts; vs box {bm:+.4} [{blo:+.4}, {bhi:+.4}], \
             vs cell {cm:+.4} [{clo:+.4}, {chi:+.4}]",
            s.rho,
            forces.len()
        );
    }
    (vs_box, vs_cell)
}

/// The unit cell `model` on the committed fine eighth-sphere mesh (1042
/// surface faces, 0.092 R on the surface) to `x_end`: the mesh-converged
/// reference of the trend and lattice tests (no gmsh needed).
fn converged_cell(model: &str, x_end: f64, dir: &Path) -> Vec<CurvePoint> {
    let mesh = root().join("fem_models/meshes/eighth_sphere_fine.msh");
    cell(model, &mesh, Some(x_end), dir)
}

/// A curve's `(ρ, F/(K2R²))` samples.
fn curve_of(cell: &[CurvePoint]) -> Vec<(f64, f64)> {
    cell.iter().map(|c| (c.rho, c.force_scaled)).collect()
}

/// The scaled force of the curve `(ρ, F/(K2R²))` at `rho`, linear between
/// its samples.
fn curve_at(curve: &[(f64, f64)], rho: f64) -> Option<f64> {
    let i = curve.iter().position(|c| c.0 >= rho)?;
    let (a, b) = (curve[i.checked_sub(1)?], curve[i]);
    Some(a.1 + (rho - a.0) / (b.0 - a.0) * (b.1 - a.1))
}

/// One sphere in a box of six walls on the whole sphere of `level`,
/// compacted hydrostatically to `rho_max`, against the SC hydrostatic
/// `cell` (each wall a mirror plane) from ρ = 0.6: the smallest and largest
/// relative difference of the curve's force (the mean of the six walls),
/// and the largest of a single wall.
fn one_sphere_against_cell(level: Level, rho_max: f64, cell: &[(f64, f64)]) -> (f64, f64, f64) {
    let r = 1.0;
    let packing = lattice(Lattice::Sc, r, [1, 1, 1], BoundaryKind::Walls).unwrap();
    let settings = PackingSettings::default();
    let run = compact_packing_on(
        &packing,
        LoadMode::Hydrostatic,
        rho_max,
        &[],
        level,
        settings,
    );
    check_balance(&run, &[]);
    let k2 = densify_law::fit_power_law(&lead(), densify_law::PowerFitRange::default())
        .unwrap()
        .k2;
    let (mut lo, mut hi, mut worst_wall) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    // Below ρ = 0.6 (h/R ≈ 0.1) a wall's patch spans one or two coarse
    // faces; there the walls differ from the cell by up to 11 %.
    for (_, s) in run.states.iter().filter(|(_, s)| s.rho >= 0.6) {
        let fc = curve_at(cell, s.rho).expect("the cell reaches the packing's density");
        for w in &s.walls {
            let rel = w.force / (k2 * r * r) / fc - 1.0;
            worst_wall = worst_wall.max(rel.abs());
        }
        let rel = s.wall_force / (k2 * r * r) / fc - 1.0;
        (lo, hi) = (lo.min(rel), hi.max(rel));
        println!("{level:?}: rho {:.4}: cell {fc:.5}, {rel:+.4}", s.rho);
    }
    (lo, hi, worst_wall)
}

/// One sphere in a box of six walls is the SC hydrostatic cell (each wall a
/// mirror plane): its wall force against the cell's at the same density, on
/// an eighth-sphere mesh of the same element sizes.
#[test]
fn one_sphere_in_a_box_is_the_sc_hydro_cell() {
    let dir = tempfile::tempdir().unwrap();
    let name = "one_sphere_in_a_box_is_the_sc_hydro_cell";
    let Some(mesh) = matching_eighth_mesh(name, dir.path()) else {
        return;
    };
    let cell = curve_of(&cell("sc_hydro.toml", &mesh, Some(0.2), dir.path()));
    // To ρ = 0.68: above, the coarse whole sphere grows stiffer than the
    // cell (+4.2 % at ρ = 0.70), which the opt-in
    // `one_sphere_in_a_box_converges_to_the_sc_hydro_cell_with_the_mesh`
    // shows to be the coarse discretisation's.
    let (lo, hi, worst_wall) = one_sphere_against_cell(Level::Coarse, 0.68, &cell);
    let worst = lo.abs().max(hi.abs());
    // The curve's force (the mean of the six walls) within 3 %; each wall
    // within 5 % (the six patches meet the walls on different facets of
    // the coarse mesh: 4.3 % measured at ρ = 0.6).
    assert!(worst < 0.03, "largest difference from the cell {worst:.4}");
    assert!(
        worst_wall < 0.05,
        "largest wall difference from the cell {worst_wall:.4}"
    );
}

/// Opt-in (about 5 minutes on 2 cores): to ρ = 0.9, against the
/// mesh-converged cell, the coarse whole sphere is stiffer by +3 % to +8 %
/// (measured), the default one by +1.0 % to +3.4 %: a whole sphere's excess
/// over the cell is its discretisation's, and it shrinks with the mesh.
#[test]
#[ignore]
fn one_sphere_in_a_box_converges_to_the_sc_hydro_cell_with_the_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let cell = curve_of(&converged_cell("sc_hydro.toml", 0.36, dir.path()));
    let (c_lo, c_hi, _) = one_sphere_against_cell(Level::Coarse, 0.9, &cell);
    let (d_lo, d_hi, _) = one_sphere_against_cell(Level::Default, 0.9, &cell);
    println!(
        "rho 0.6 to 0.9 against the converged cell: coarse {c_lo:+.4} to {c_hi:+.4}, \
         default {d_lo:+.4} to {d_hi:+.4}"
    );
    // Stiffer than the converged cell, and less so on the finer mesh.
    assert!(
        c_lo > 0.0 && d_lo > 0.0,
        "coarse {c_lo:+.4}, default {d_lo:+.4}"
    );
    assert!(d_hi < 0.04, "default mesh: up to {d_hi:+.4} from the cell");
    assert!(
        d_hi < c_hi,
        "no trend: coarse {c_hi:+.4}, default {d_hi:+.4}"
    );
}

/// The lattice runs of the opt-in tests below: the default whole sphere
/// (the coarse one is stiffer than the cell above ρ = 0.7, see
/// [`one_sphere_in_a_box_converges_to_the_sc_hydro_cell_with_the_mesh`])
/// with face memory (the default; without it the hydrostatic run stalls at
/// ρ ≈ 0.653 on the coarse mesh: docs/notes/packing_history.md).
///
/// Die compaction also carries the drag, relaxed away after every increment,
/// and the translation shift: without them the run crawls from the touching
/// lattice, whose lateral contacts sit at zero gap, so that the spheres'
/// lateral translations are held by nothing but the penalty's quadratic
/// onset (coarse: 21 increments to t = 0.0086 in 231 s; with them, t = 0.136
/// in 840 s beside two other runs; docs/notes/packing_history.md).
fn lattice_settings(mode: LoadMode) -> PackingSettings {
    let memory = PackingSettings {
        face_memory: true,
        ..PackingSettings::default()
    };
    match mode {
        LoadMode::Hydrostatic => memory,
        LoadMode::Die => PackingSettings {
            drag: 1e-4,
            drag_relaxations: 4,
            trust_length: 1e-2,
            ..memory
        },
    }
}

/// The opt-in lattice checks to ρ = 0.9 on the default mesh (bounds in the
/// hydrostatic test's docs), against the cell `model` run to `x_end`.
fn lattice_to_rho_0_9(mode: LoadMode, model: &str, x_end: f64) {
    let (vs_box, vs_cell) = lattice_against_box_and_cell(
        mode,
        model,
        0.9,
        x_end,
        Level::Default,
        lattice_settings(mode),
    );
    println!("against the box {vs_box:?}, against the converged cell {vs_cell:?}");
    assert!(vs_box.mean < 0.01 && vs_box.single < 0.03, "{vs_box:?}");
    assert!(vs_cell.mean < 0.04 && vs_cell.single < 0.055, "{vs_cell:?}");
}

/// Opt-in (about two hours on 2 cores beside other runs): every contact
/// against the wall contact of one sphere in a box on the same mesh within
/// 3 %, their mean within 1 % (measured to ρ 0.9: −2.0 % to +2.3 % and
/// −0.23 % to +0.48 %: the sphere–sphere contact is the mirror plane);
/// against the mesh-converged cell, the mean within 4 % and every contact
/// within 5.5 % (measured: +1.0 % to +3.5 % and −0.3 % to +5.3 %, largest
/// at ρ = 0.607 and 0.9: the default mesh's own excess, as one sphere's
/// +1.0 % to +3.35 %).
#[test]
#[ignore]
fn sc_2x2x2_hydrostatic_contacts_are_the_sc_hydro_cell_to_rho_0_9() {
    lattice_to_rho_0_9(LoadMode::Hydrostatic, "sc_hydro.toml", 0.36);
}

/// Opt-in (slow: the die run crawls from the touching lattice, whose
/// lateral contacts sit at zero gap; docs/notes/packing_history.md): die compaction
/// against one sphere in a box and against `sc_die`, as the hydrostatic
/// one.
#[test]
#[ignore]
fn sc_2x2x2_die_contacts_are_the_sc_die_cell_to_rho_0_9() {
    lattice_to_rho_0_9(LoadMode::Die, "sc_die.toml", 0.9);
}

/// Wall force and largest net-force ratio (states with contacts) of one
/// sphere set off-centre in a box of walls, compacted hydrostatically with
/// the drag `drag` relaxed at most `relaxations` times per increment.
fn off_centre_sphere(drag: f64, relaxations: usize) -> (Vec<(f64, f64)>, f64) {
    let mesh = models::load(
        Model::Sphere,
        &MeshParams::new(COMMITTED_RADIUS, Level::Coarse),
    )
    .unwrap();
    // 0.02 R off-centre along x: the near wall touches first and pushes the
    // free sphere towards the box centre.
    let packing = Packing {
        positions: vec![Vec3([0.02, 0.0, 0.0])],
        radii: vec![1.0],
        domain: Domain::walls(Vec3([-1.05, -1.05, -1.05]), Vec3([1.05, 1.05, 1.05])),
    };
    let settings = PackingSettings {
        drag,
        drag_relaxations: relaxations,
        ..PackingSettings::default()
    };
    let mut model = PackingModel::new(
        &packing,
        &mesh,
        COMMITTED_RADIUS,
        &lead(),
        LoadMode::Hydrostatic,
        settings,
    )
    .unwrap();
    let solver = SolverSettings {
        initial_step: 0.004,
        max_step: 0.004,
        easy_iterations: 8,
        ..SolverSettings::default()
    };
    let mut curve = Vec::new();
    let mut worst: f64 = 0.0;
    // Contacts below the force floor's tolerance (1e-12 E R², the packing's
    // `force_scale`) balance only to that absolute tolerance.
    let floor = 1e-6 * lead().elastic.young;
    let outcome = compact(&mut model, 0.56, &solver, &mut |_, s, _| {
        println!(
            "  drag {drag} relaxations {relaxations}: rho {:.4} F {:.6e} net {:.2e} max contact {:.3e}",
            s.rho,
            s.wall_force,
            s.net_forces.iter().map(|f| f.norm()).fold(0.0, f64::max),
            s.max_contact_force
        );
        if s.max_contact_force > floor {
            let net = s.net_forces.iter().map(|f| f.norm()).fold(0.0, f64::max);
            worst = worst.max(net / s.max_contact_force);
        }
        curve.push((s.rho, s.wall_force));
    })
    .unwrap();
    assert!(
        matches!(outcome.stop, densify_fem::solve::Stop::Completed),
        "drag {drag}, relaxations {relaxations}: {:?}",
        outcome.stop
    );
    (curve, worst)
}

/// The drag is a real force until relaxed: without re-anchoring its
/// reaction shows as a net contact force on the sphere; re-anchored, every
/// state with contacts is in balance to 1e-6 of its largest contact force
/// and its wall force is the undragged run's.
#[test]
fn a_relaxed_drag_leaves_the_undragged_equilibrium() {
    let (plain, plain_net) = off_centre_sphere(0.0, 0);
    let (dragged, dragged_net) = off_centre_sphere(1e-4, 0);
    let (relaxed, relaxed_net) = off_centre_sphere(1e-4, 8);
    let last = |c: &[(f64, f64)]| *c.last().unwrap();
    let ((rho_p, f_p), (rho_r, f_r)) = (last(&plain), last(&relaxed));
    println!(
        "net force ratio: no drag {plain_net:.2e}, drag {dragged_net:.2e}, relaxed {relaxed_net:.2e}; \
         wall force at rho {rho_p:.4}: no drag {f_p:.6e} N, relaxed {f_r:.6e} N, dragged {:.6e} N",
        last(&dragged).1
    );
    assert!(plain_net <= 1e-6, "{plain_net:e}");
    assert!(dragged_net > 1e-4, "the drag shows: {dragged_net:e}");
    assert!(relaxed_net <= 1e-6, "{relaxed_net:e}");
    assert!((rho_p - rho_r).abs() < 1e-12);
    assert!((f_r / f_p - 1.0).abs() < 1e-3, "{f_r} vs {f_p}");
}

/// A rattler (a sphere that touches nothing) changes nothing: one sphere
/// pressed between the z walls of a die (its sideways translations held,
/// as for the stacked pair), with and without a half-size sphere that
/// touches neither it nor a wall. The loads, the wall forces (to 1e-6, the
/// force tolerance, whose floor scales with R̄²) and
/// the pressed sphere's balance are the same, and the rattler stays where
/// it was and carries nothing.
#[test]
fn a_rattler_with_no_contact_changes_nothing() {
    let domain = Domain::walls(Vec3([-1.5, -1.5, -1.0]), Vec3([4.0, 1.5, 1.0]));
    let alone = Packing {
        positions: vec![Vec3([0.0, 0.0, 0.0])],
        radii: vec![1.0],
        domain,
    };
    let with_rattler = Packing {
        positions: vec![Vec3([0.0, 0.0, 0.0]), Vec3([3.0, 0.0, 0.0])],
        radii: vec![1.0, 0.5],
        domain,
    };
    let held = [(0, 0), (0, 1)];
    // ρ 0.1266 at the start; 0.1305 is t ≈ 0.03.
    let rho_max = 0.1305;
    // The settings scale with the mean radius R̄, 1 alone and 0.75 with the
    // rattler: alone they are rescaled to the same penalty, onset, margin
    // and stabilisation in mm.
    let d = PackingSettings::default();
    let k = 0.75;
    let same = PackingSettings {
        penalty: d.penalty / k,
        smoothing: d.smoothing * k,
        contact_margin: d.contact_margin * k,
        stabilisation: d.stabilisation * k,
        ..d
    };
    let a = compact_packing_on(&alone, LoadMode::Die, rho_max, &held, Level::Coarse, same);
    // The rattler adds an eighth of the pressed sphere's volume.
    let b = compact_packing_on(
        &with_rattler,
        LoadMode::Die,
        rho_max * 9.0 / 8.0,
        &held,
        Level::Coarse,
        d,
    );
    assert!(a.states.len() > 2, "{} states", a.states.len());
    assert_eq!(a.states.len(), b.states.len());
    assert!(
        a.states.last().unwrap().1.wall_force > 0.0,
        "the sphere is pressed"
    );
    for ((ra, sa), (rb, sb)) in a.states.iter().zip(&b.states) {
        assert!(
            (ra.t - rb.t).abs() <= 1e-12,
            "t = {} against {}",
            ra.t,
            rb.t
        );
        assert!(
            (sa.wall_force - sb.wall_force).abs() <= 1e-6 * sa.wall_force,
            "t = {}: wall force {} alone, {} with the rattler",
            ra.t,
            sa.wall_force,
            sb.wall_force
        );
        assert!(sb.pairs.is_empty() && sb.walls.iter().all(|w| w.sphere == 0));
        let moved = sb.centres[1] - nalgebra::Vector3::new(3.0, 0.0, 0.0);
        assert!(
            moved.norm() < 1e-12,
            "the rattler moved by {:e}",
            moved.norm()
        );
        assert_eq!(sb.net_forces[1].norm(), 0.0);
    }
    check_balance(&b, &held);
}
