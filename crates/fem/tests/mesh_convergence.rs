//! Mesh convergence of the three lead SC cells (release only, about four
//! minutes): `F/(K2R²)` near `h/R = 0.3` on the committed coarse (414 TET10),
//! default (1199) and fine (5792) eighth-sphere meshes, whose element sizes
//! are 1.6, 1 and 0.55 times the default's. The three runs of a cell take the
//! same fixed increments `Δ(h/R) = 0.01`, so they share one time
//! discretisation and the differences are the mesh's.
//!
//! Measured (release, lead, flow continuation): `F/(K2R²)` at `h/R = 0.3`,
//! coarse / default / fine, simple 0.9573 / 0.9523 / 0.9468, die
//! 0.9875 / 0.9865 / 0.9776, hydrostatic 1.6492 / 1.6375 / 1.6325; means
//! over `0.2 ≤ h/R ≤ 0.3` 0.8364 / 0.8364 / 0.8325, 0.8576 / 0.8557 /
//! 0.8511, 1.1939 / 1.1902 / 1.1856. The differences shrink only for the
//! hydrostatic cell at `h/R = 0.3` (simple 0.0049 then 0.0056, die 0.0010
//! then 0.0089): with element sizes in ratios 1.6 and 1.8 and a
//! first-order rate, the two differences would be nearly equal, and the
//! force at one `h` carries a ripple of a few tenths of a percent as the
//! contact rim crosses surface nodes. The surface element size sets the
//! error: gmsh meshes with the coarse surface size (0.88 mm) and the
//! default core, the default surface (0.55 mm) and the coarse core, and the
//! fine surface (0.30 mm) and the default core give simple 0.9570, 0.9498,
//! 0.9474 and die 0.9909, 0.9822, 0.9785 at `h/R = 0.3`, close to the
//! coarse, default and fine meshes; equal differences over surface sizes
//! in ratios 1.6 and 1.8 mean a rate of about `h^0.5` (a rate of 1 would
//! put the default 1.3 % above the limit, 0.5 about 2 %).
//!
//! A fourth mesh, finer again (gmsh, `level = 2`, `size_surface = 0.2`:
//! about 14 000 TET10, not committed: 5 to 7.5 minutes per cell), gives at
//! `h/R = 0.3` simple 0.9439, die 0.9757, hydrostatic 1.6352. The last
//! differences, fine to finer, are 0.0029, 0.0019 and −0.0027: below the
//! default-to-fine ones (0.0055, 0.0089, 0.0050) for all three cells, and
//! the default mesh is within 0.9 %, 1.1 % and 0.1 % of the finer one
//! (`gmsh fem_models/eighth_sphere.geo -3 -setnumber level 2 -setnumber
//! size_surface 0.2 -o finer.msh`, then the `bench_sc` example with `--mesh
//! finer.msh --set initial_step=0.01 --set max_step=0.01 --x-end 0.3`). The
//! coarse and default levels are not in the asymptotic range (die: coarse
//! to default 0.0010); the fine and finer ones agree within 0.3 %.
//!
//! Nested meshes separate the discretisation error from the change of
//! topology between independent gmsh runs: `densify mesh refine` splits
//! every element into eight on the mesh's own geometry (element size
//! halved exactly, `crates/mesh/src/refine.rs`). The nested family here is
//! `data/meshes/eighth_sphere_root230.msh`, gmsh at twice the default
//! level's element sizes (`size_surface = 1.1`, `size_core = 2.77`: 230
//! TET10), refined once (1840, the default level's sizes) and twice (14 720).
//! Measured `F/(K2R²)` at `h/R = 0.3` (increments 0.01): simple 0.9556 /
//! 0.9471 / 0.9450 (differences −0.0085, −0.0021, ratio 0.25), die 0.9911 /
//! 0.9785 / 0.9768 (−0.0126, −0.0017, 0.13), hydrostatic 1.6782 / 1.6295 /
//! 1.6342 (−0.0487, +0.0047, 0.10). The twice-refined values are within
//! 0.15 % of the 14 000-TET10 gmsh mesh's above. The family is not the
//! committed levels because its once-refined mesh (about 27 ms per f32
//! factorisation against the default's 13.5) runs the SC cells in 7.2 /
//! 8.1 / 9.2 s, over the 5 s limit of the default mesh.
//!
//! A coarser root does not order the hydrostatic cell: from 146 TET10
//! (`size_surface = 1.2`, `size_core = 4.5`; 1168 and 9344 refined)
//! simple 0.9649 / 0.9497 / 0.9455 and die 1.0085 / 0.9817 / 0.9772 shrink
//! (ratios 0.28, 0.16) but hydrostatic 1.6403 / 1.6377 / 1.6312 does not
//! (2.5), whether with a 10× stiffer penalty (1.6440 / 1.6436 / 1.6356)
//! or increments of 0.0025 (1.6477 / 1.6443 / 1.6352): its coarse value is
//! within 0.16 % of the once-refined one, below the 0.2–0.3 % by which
//! equal-sized meshes scatter at ρ = 0.85, where the three contacts are
//! large and the material is forced into the cell's edges.
//!
//! Asserted on the committed levels: the default mesh within 1.5 % of the
//! fine one, at `h/R = 0.3` and in the mean over `[0.2, 0.3]`, and the
//! coarse within 3 %. On the nested family, for each cell: the second
//! difference at `h/R = 0.3` less than half the first (the differences
//! shrink, at an observed order above 1).
//!
//! # What CI runs and what is opt-in
//! The twice-refined runs take 4 to 6 minutes each and the fine level about
//! a minute per cell (three times that on a slow CI machine), so the default
//! test run makes neither:
//! 1. CI (`cargo test --release`) runs, per cell, the root and the
//!    once-refined mesh of the nested family and the committed coarse and
//!    default levels, and takes the twice-refined force from
//!    `data/mesh_convergence/nested_root230.toml`. The ratio check still
//!    fails when a change breaks the convergence order: the root and
//!    once-refined forces are recomputed, only the finest is stored. The
//!    coarse and default levels must lie within 3 % and 1.5 % of the
//!    twice-refined force at `h/R = 0.3` (measured: simple +1.30 / +0.78 %,
//!    die +1.10 / +0.99 %, hydrostatic +0.92 / +0.20 %).
//! 2. Opt-in, `cargo test --release -p densify-fem --test mesh_convergence -- --ignored --nocapture`
//!    (about 20 minutes on 2 cores): the whole nested study, all three
//!    levels run, with the committed file compared with the new
//!    twice-refined forces (1e-4 relative; the test prints the file's text
//!    for an update when a deliberate change moves them), and the committed
//!    coarse / default / fine levels against each other (the bounds
//!    below).

use densify_fem::output::{interpolate, CurvePoint};
use densify_fem::run::{run, RunOptions};
use densify_fem::unit_cell::UnitCell;
use densify_mesh::models::{committed_mesh, Level, Model};
use densify_mesh::refine::{refine, snap_to_sphere};
use densify_mesh::{read_msh, Mesh};
use std::path::Path;

const X: f64 = 0.3;

/// The curve of `model` on `mesh` (`None`: the committed mesh of `level`)
/// to `h/R = X` in fixed increments of 0.01.
fn curve(model: &str, mesh: Option<Mesh>, tag: &str, dir: &Path) -> Vec<CurvePoint> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fem_models")
        .join(model);
    let mut cell = UnitCell::read(&path, None, None).unwrap();
    if let Some(m) = mesh {
        cell.mesh = m;
    }
    cell.x_end = cell.x_end.min(X);
    cell.solver.initial_step = 0.01;
    cell.solver.max_step = 0.01;
    let opts = RunOptions {
        out_dir: dir.join(format!("{model}-{tag}")),
        snapshot_every: 0,
    };
    let r = run(&cell, &opts, &mut |_| {}).unwrap();
    assert!(
        r.summary.completed,
        "{model} {tag}: {}",
        r.summary.stop_reason
    );
    r.points
}

/// `F/(K2R²)` of a curve at `h/R = x`.
fn force_at(points: &[CurvePoint], x: f64) -> f64 {
    interpolate(points, x, |p| p.force_scaled).expect("the curve reaches x")
}

/// `F/(K2R²)` at `h/R = X` and its mean over `[X − 0.1, X]` for `model` on
/// the committed mesh of `level`.
fn forces(model: &str, level: Level, dir: &Path) -> (f64, f64) {
    let path = committed_mesh(Model::EighthSphere, level).expect("committed level");
    let mesh = read_msh(path).unwrap();
    let points = curve(model, Some(mesh), level.name(), dir);
    let at = |x: f64| force_at(&points, x);
    // Trapezoids on a 0.005 grid (the increments are 0.01).
    let n = 20;
    let mean = (0..n)
        .map(|i| {
            let (a, b) = (
                X - 0.1 + 0.1 * i as f64 / n as f64,
                X - 0.1 + 0.1 * (i + 1) as f64 / n as f64,
            );
            0.5 * (at(a) + at(b))
        })
        .sum::<f64>()
        / n as f64;
    (at(X), mean)
}

/// Run the three levels and check them (module docs).
fn close_to_the_fine_mesh(model: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let r = Level::ALL.map(|level| forces(model, level, tmp.path()));
    let (f, m) = (r.map(|x| x.0), r.map(|x| x.1));
    let diffs = |v: [f64; 3]| ((v[1] - v[0]).abs(), (v[2] - v[1]).abs());
    let ((f1, f2), (m1, m2)) = (diffs(f), diffs(m));
    println!(
        "{model}: F/(K2R^2) at h/R = {X}: coarse {:.4}, default {:.4}, fine {:.4} (|differences| {f1:.4}, {f2:.4}); \
         mean over [0.2, 0.3]: {:.4}, {:.4}, {:.4} ({m1:.4}, {m2:.4})",
        f[0], f[1], f[2], m[0], m[1], m[2]
    );
    assert!(
        f2 < 0.015 * f[2],
        "{model}: default vs fine at h/R = {X}: {f:?}"
    );
    assert!(m2 < 0.015 * m[2], "{model}: default vs fine, mean: {m:?}");
    for v in [f, m] {
        assert!(
            (v[0] - v[2]).abs() < 0.03 * v[2],
            "{model}: coarse vs fine: {v:?}"
        );
    }
}

#[test]
#[ignore = "opt-in: the fine mesh (5792 TET10); cargo test --release -p densify-fem --test mesh_convergence -- --ignored"]
fn simple_compression_default_mesh_is_within_1_5_percent_of_fine() {
    close_to_the_fine_mesh("sc_simple.toml");
}

#[test]
#[ignore = "opt-in: the fine mesh (5792 TET10); cargo test --release -p densify-fem --test mesh_convergence -- --ignored"]
fn die_compaction_default_mesh_is_within_1_5_percent_of_fine() {
    close_to_the_fine_mesh("sc_die.toml");
}

#[test]
#[ignore = "opt-in: the fine mesh (5792 TET10); cargo test --release -p densify-fem --test mesh_convergence -- --ignored"]
fn hydrostatic_compaction_default_mesh_is_within_1_5_percent_of_fine() {
    close_to_the_fine_mesh("sc_hydro.toml");
}

/// The nested family's curve of `model` at refinement `level` (0: the root;
/// 1, 2: refined once, twice, each refinement's surface snapped to the
/// sphere).
fn nested_curve(model: &str, level: usize, dir: &Path) -> Vec<CurvePoint> {
    let root =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/meshes/eighth_sphere_root230.msh");
    let mut mesh = read_msh(root).unwrap();
    for _ in 0..level {
        mesh = refine(&mesh).unwrap();
        snap_to_sphere(&mut mesh, "surface", 5.0).unwrap();
    }
    curve(model, Some(mesh), &format!("nested{level}"), dir)
}

/// The committed twice-refined results (`data/mesh_convergence/nested_root230.toml`).
#[derive(serde::Deserialize)]
struct Twice {
    cells: std::collections::BTreeMap<String, TwiceCell>,
}

/// `F/(K2R²)` of one cell on the twice-refined mesh.
#[derive(serde::Deserialize)]
struct TwiceCell {
    force_at_0_2: f64,
    force_at_0_3: f64,
}

const TWICE: &str = "../../data/mesh_convergence/nested_root230.toml";

fn twice(model: &str) -> TwiceCell {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(TWICE);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut t: Twice = toml::from_str(&text).unwrap();
    t.cells
        .remove(model)
        .unwrap_or_else(|| panic!("{}: no [cells.\"{model}\"]", path.display()))
}

/// The ratio of the second difference to the first at `h/R = x` for the
/// forces `f` of the three levels, printed with the observed order.
fn ratio(name: &str, x: f64, f: [f64; 3]) -> f64 {
    let (d1, d2) = (f[1] - f[0], f[2] - f[1]);
    let ratio = (d2 / d1).abs();
    println!(
        "{name} nested, h/R = {x}: {:.4} / {:.4} / {:.4} (differences {d1:+.4}, {d2:+.4}, ratio {ratio:.2}, observed order {:.2})",
        f[0], f[1], f[2], -ratio.log2()
    );
    ratio
}

/// CI's check (module docs, "What CI runs"): the root and the once-refined
/// mesh are run, the twice-refined force is the committed one, and the
/// second difference at `h/R = X` is less than half the first; the committed
/// coarse and default levels are within 3 % and 1.5 % of that twice-refined
/// force.
fn converges_against_committed_twice(model: &str, name: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let curves = [0, 1].map(|l| nested_curve(model, l, tmp.path()));
    let t = twice(model);
    for (x, f2) in [(0.2, t.force_at_0_2), (X, t.force_at_0_3)] {
        let f = [force_at(&curves[0], x), force_at(&curves[1], x), f2];
        let r = ratio(name, x, f);
        if x == X {
            assert!(
                r < 0.5,
                "{name}: differences at h/R = {X} do not halve (twice-refined from {TWICE}): {f:?}"
            );
        }
    }
    for (level, bound) in [(Level::Coarse, 0.03), (Level::Default, 0.015)] {
        let path = committed_mesh(Model::EighthSphere, level).expect("committed level");
        let points = curve(
            model,
            Some(read_msh(path).unwrap()),
            level.name(),
            tmp.path(),
        );
        let (f, f2) = (force_at(&points, X), t.force_at_0_3);
        println!(
            "{name}: {} mesh {f:.4} at h/R = {X}, {:+.2} % from the twice-refined {f2:.4}",
            level.name(),
            100.0 * (f / f2 - 1.0)
        );
        assert!(
            (f - f2).abs() < bound * f2,
            "{name}: the {} mesh is more than {} % from the twice-refined force: {f} vs {f2}",
            level.name(),
            100.0 * bound
        );
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn simple_compression_converges_under_nested_refinement() {
    converges_against_committed_twice("sc_simple.toml", "simple");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn die_compaction_converges_under_nested_refinement() {
    converges_against_committed_twice("sc_die.toml", "die");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn hydrostatic_compaction_converges_under_nested_refinement() {
    converges_against_committed_twice("sc_hydro.toml", "hydrostatic");
}

/// The whole nested study (opt-in, module docs): all three levels run, the
/// ratio asserted for each cell, and the twice-refined forces compared with
/// the committed file (1e-4 relative), whose text is printed for an update.
#[test]
#[ignore = "opt-in nested study, about 15 minutes on 2 cores: cargo test --release -p densify-fem --test mesh_convergence -- --ignored"]
fn nested_study_all_three_levels() {
    let tmp = tempfile::tempdir().unwrap();
    let mut text = String::new();
    let mut stale = Vec::new();
    for (model, name) in [
        ("sc_simple.toml", "simple"),
        ("sc_die.toml", "die"),
        ("sc_hydro.toml", "hydrostatic"),
    ] {
        let curves = [0, 1, 2].map(|l| nested_curve(model, l, tmp.path()));
        let f = |x: f64| [0, 1, 2].map(|l| force_at(&curves[l], x));
        ratio(name, 0.2, f(0.2));
        let r = ratio(name, X, f(X));
        assert!(
            r < 0.5,
            "{name}: differences at h/R = {X} do not halve: {:?}",
            f(X)
        );
        let t = twice(model);
        for (committed, now) in [(t.force_at_0_2, f(0.2)[2]), (t.force_at_0_3, f(X)[2])] {
            if (committed - now).abs() > 1e-4 * now.abs() {
                stale.push(format!("{name}: committed {committed}, now {now}"));
            }
        }
        text += &format!(
            "[cells.\"{model}\"]\nforce_at_0_2 = {}\nforce_at_0_3 = {}\n",
            f(0.2)[2],
            f(X)[2]
        );
    }
    println!("twice-refined results ({TWICE}):\n{text}");
    assert!(stale.is_empty(), "{TWICE} is stale: {stale:?}");
}

/// The models' whole paths (simple to h/R = 1, die to ρ = 0.95) with their
/// production stepping on the committed coarse, default and fine meshes
/// (opt-in: the fine runs take about 8 minutes each). Measured `F/(K2R²)`,
/// coarse / default / fine: simple at h/R = 0.8 2.2909 / 2.2893 / 2.2875
/// (default +0.08 % from fine), at 1.0 3.1555 / 3.1592 / 3.1530 (+0.20 %);
/// die at h/R = 0.8 3.6023 / 3.5884 / 3.5746 (+0.39 %), at ρ = 0.9
/// 4.2421 / 4.1827 / 4.1678 (+0.36 %), at ρ = 0.95 5.9002 / 5.8697 /
/// 5.8419 (+0.48 %). At the end the smallest scaled Jacobian is 0.119 /
/// 0.112 / 0.071 (simple) and 0.077 / 0.093 / 0.107 (die) against 0.215 /
/// 0.183 / 0.257 undeformed; the volume change −1.98e-4 (simple) and
/// −9.5e-4 (die), elastic only (`incompressibility.rs`); the largest
/// penetration 3.6e-4 to 5.2e-4 R. Asserted: default within 1 % of fine.
#[test]
#[ignore = "opt-in: the whole paths on the fine mesh, about 17 minutes on 2 cores: cargo test --release -p densify-fem --test mesh_convergence -- --ignored"]
fn extended_paths_default_mesh_is_within_1_percent_of_fine() {
    let tmp = tempfile::tempdir().unwrap();
    for (model, at_x, at_rho) in [
        ("sc_simple.toml", &[0.8, 1.0][..], &[][..]),
        ("sc_die.toml", &[0.8][..], &[0.9, 0.95][..]),
    ] {
        let curves = [Level::Default, Level::Fine].map(|level| {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../fem_models")
                .join(model);
            let mut cell = UnitCell::read(&path, None, None).unwrap();
            let mesh = committed_mesh(Model::EighthSphere, level).expect("committed level");
            cell.mesh = read_msh(mesh).unwrap();
            let opts = RunOptions {
                out_dir: tmp.path().join(format!("{model}-{}-whole", level.name())),
                snapshot_every: 0,
            };
            let r = run(&cell, &opts, &mut |_| {}).unwrap();
            assert!(r.summary.completed, "{model}: {}", r.summary.stop_reason);
            r.points
        });
        let by_x = |c: &[CurvePoint], x: f64| force_at(c, x);
        let by_rho = |c: &[CurvePoint], rho: f64| {
            let i = c
                .windows(2)
                .position(|w| w[0].rho <= rho && rho <= w[1].rho)
                .expect("the curve reaches rho");
            let (a, b) = (&c[i], &c[i + 1]);
            a.force_scaled + (b.force_scaled - a.force_scaled) * (rho - a.rho) / (b.rho - a.rho)
        };
        let checks = at_x
            .iter()
            .map(|&x| {
                (
                    format!("h/R = {x}"),
                    by_x(&curves[0], x),
                    by_x(&curves[1], x),
                )
            })
            .chain(at_rho.iter().map(|&r| {
                (
                    format!("rho = {r}"),
                    by_rho(&curves[0], r),
                    by_rho(&curves[1], r),
                )
            }));
        for (at, default, fine) in checks {
            let d = default / fine - 1.0;
            println!(
                "{model} at {at}: default {default:.4}, fine {fine:.4} ({:+.2} %)",
                100.0 * d
            );
            assert!(
                d.abs() < 0.01,
                "{model} at {at}: default {default} vs fine {fine}"
            );
        }
    }
}
