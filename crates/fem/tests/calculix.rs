//! CalculiX against densify on the same cell and mesh (release only): the
//! simple-compression cell (`fem_models/sc_simple.toml`) on the committed
//! coarse eighth-sphere mesh (414 TET10), stopped at `h/R = 0.2`, exported
//! by [`densify_fem::export::write_inp`] and run by `ccx` (CalculiX 2.20)
//! in a temporary folder, and run by densify with the model's own solver
//! settings.
//!
//! CalculiX's force is read from its `.dat`: the `*NODE PRINT` of the z
//! plate's nodes gives their displacement `u` and the total of their
//! reaction forces (`total force (fx,fy,fz) for set PLANE0_Z_NODES`), the
//! plane's reaction `RF`. Like densify's `curve.csv`, the whole-contact
//! force is `F = |RF_z| / share = 4 |RF_z|` at `h/R = 2|u_z|/R`, scaled by
//! the `K2` of densify's power-law fit of the material. Both curves are
//! interpolated linearly (CalculiX's from `F = 0` at `h = 0`) at
//! `h/R = 0.1` and 0.2 and must agree within 5 %.
//!
//! Measured (lead, K2 = 20.26 MPa): `F/(K2R²)` at `h/R = 0.1` densify
//! 0.4310, CalculiX 0.4303 (−0.2 %); at 0.2, 0.7246 and 0.7142
//! (−1.4 %). CalculiX takes 52 increments (`Δ(h/R) ≤ 0.004`,
//! [`densify_fem::export::MAX_INCREMENT`]) in 20 to 35 s on one core,
//! densify 19 in 0.8 s.
//!
//! Not asserted (2 to 4 minutes of CalculiX each): the three SC cells to
//! their stops on the same coarse mesh, densify / CalculiX at
//! `h/R = 0.1, 0.2, 0.3` and the stop: simple 0.4310 / 0.4307,
//! 0.7246 / 0.7211, 0.9574 / 0.9486, at 0.6 1.6669 / 1.6450 (−1.3 %);
//! die 0.4310 / 0.4313, 0.7321 / 0.7307, 0.9878 / 0.9816, at 0.6
//! 2.0016 / 1.9702 (−1.6 %); hydrostatic (to ρ = 0.95, `h/R = 0.360`)
//! 0.4252 / 0.4238, 0.8349 / 0.8478 (+1.5 %), 1.6481 / 1.6479; and
//! `fem_models/bcc_hydro.toml` (to ρ = 0.95, `h/R = 0.211`, 40 s of
//! CalculiX), the (111) contact 0.4228 / 0.4244 at `h/R = 0.1`,
//! 1.0050 / 1.0027 at 0.2.
//!
//! Without `ccx` on the PATH the test prints a NOTICE and passes, unless
//! `DENSIFY_REQUIRE_TOOLS=1`, when it fails.

use densify_fem::export::{plane_name, write_inp};
use densify_fem::output::interpolate;
use densify_fem::run::{run, RunOptions};
use densify_fem::unit_cell::UnitCell;
use densify_mesh::models::{committed_mesh, Level, Model};
use densify_mesh::read_msh;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

const X_END: f64 = 0.2;
const COMPARED: [f64; 2] = [0.1, 0.2];

/// Whether `ccx` can be started; when not, a NOTICE (or, with
/// `DENSIFY_REQUIRE_TOOLS=1`, a failure: `densify_mesh::tools`).
fn ccx_or_notice(test: &str) -> bool {
    // `ccx -v` prints the version and exits with 201: only the start counts.
    let found = Command::new("ccx").arg("-v").output().is_ok();
    if !found {
        densify_mesh::tools::not_run(
            test,
            "ccx (CalculiX) is not on the PATH (apt install calculix-ccx)",
        );
    }
    found
}

/// One `*NODE PRINT` increment of a plate: step time, displacement of its
/// first node and total reaction force.
#[derive(Debug, Clone, Copy)]
struct Printed {
    time: f64,
    u: [f64; 3],
    rf: [f64; 3],
}

/// The three numbers after the blank line that follows line `i` of `lines`.
fn vector_after(lines: &[&str], i: usize, skip: usize) -> [f64; 3] {
    let line = lines[i + 1..]
        .iter()
        .find(|l| !l.trim().is_empty())
        .expect("a data line after the header");
    let v: Vec<f64> = line
        .split_whitespace()
        .skip(skip)
        .map(|s| s.parse().unwrap())
        .collect();
    [v[0], v[1], v[2]]
}

/// The increments of node set `set` in a CalculiX `.dat` (module docs).
fn parse_dat(text: &str, set: &str) -> Vec<Printed> {
    let lines: Vec<&str> = text.lines().collect();
    let time_of = |l: &str| -> f64 { l.split_whitespace().last().unwrap().parse().unwrap() };
    let mut out = Vec::new();
    let mut u = None;
    for (i, l) in lines.iter().enumerate() {
        let l = l.trim();
        if l.starts_with(&format!("displacements (vx,vy,vz) for set {set} and time")) {
            // Node lines: the node number, then vx vy vz.
            u = Some(vector_after(&lines, i, 1));
        } else if l.starts_with(&format!("total force (fx,fy,fz) for set {set} and time")) {
            out.push(Printed {
                time: time_of(l),
                u: u.take().expect("displacements before the total force"),
                rf: vector_after(&lines, i, 0),
            });
        }
    }
    out
}

/// Linear interpolation of `(x, y)` points (from `(0, 0)`) at `x`.
fn at(points: &[(f64, f64)], x: f64) -> Option<f64> {
    let mut prev = (0.0, 0.0);
    for &p in points {
        if p.0 >= x {
            return Some(prev.1 + (p.1 - prev.1) * (x - prev.0) / (p.0 - prev.0));
        }
        prev = p;
    }
    None
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn calculix_finds_densify_force_on_the_coarse_simple_cell() {
    if !ccx_or_notice("calculix_finds_densify_force_on_the_coarse_simple_cell") {
        return;
    }
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models/sc_simple.toml");
    let mesh_path = committed_mesh(Model::EighthSphere, Level::Coarse).expect("committed level");
    let mut cell = UnitCell::read(&model, None, Some(&mesh_path)).unwrap();
    assert_eq!(
        cell.mesh.tets.len(),
        read_msh(&mesh_path).unwrap().tets.len()
    );
    cell.x_end = X_END;
    let tmp = tempfile::tempdir().unwrap();

    // densify.
    let opts = RunOptions {
        out_dir: tmp.path().join("densify"),
        snapshot_every: 0,
    };
    let densify = run(&cell, &opts, &mut |_| {}).unwrap();
    assert!(densify.summary.completed, "{}", densify.summary.stop_reason);
    let scale = densify.summary.k2 * cell.radius * cell.radius;

    // CalculiX.
    let dir = tmp.path().join("ccx");
    write_inp(&dir.join("sc_simple.inp"), &cell).unwrap();
    let started = Instant::now();
    let out = Command::new("ccx")
        .args(["-i", "sc_simple"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let seconds = started.elapsed().as_secs_f64();
    let log = String::from_utf8_lossy(&out.stdout);
    let tail: String = log.lines().rev().take(30).collect::<Vec<_>>().join("\n");
    assert!(
        log.contains("Job finished") && !log.contains("*ERROR"),
        "ccx failed ({}):\n{tail}",
        out.status
    );
    let dat = std::fs::read_to_string(dir.join("sc_simple.dat")).unwrap();
    let k = cell.force_plane;
    let printed = parse_dat(&dat, &format!("{}_NODES", plane_name(&cell, k)));
    let head: String = dat.lines().take(4).collect::<Vec<_>>().join("\n");
    let last = printed
        .last()
        .unwrap_or_else(|| panic!("no increments in the .dat:\n{head}"));
    assert!((last.time - 1.0).abs() < 1e-6, "ccx stopped at {last:?}");
    let n = cell.normals[k];
    let share = cell.planes[k].share;
    let ccx: Vec<(f64, f64)> = printed
        .iter()
        .map(|p| {
            let u = n.x * p.u[0] + n.y * p.u[1] + n.z * p.u[2];
            let rf = n.x * p.rf[0] + n.y * p.rf[1] + n.z * p.rf[2];
            let x = -2.0 * u / cell.radius;
            // The plates follow the step time (export docs, step 5).
            assert!((x - p.time * X_END).abs() < 1e-6, "{p:?}");
            (x, -rf / share / scale)
        })
        .collect();
    println!(
        "ccx: {} increments, {seconds:.1} s; densify: {} increments, {:.2} s",
        ccx.len(),
        densify.points.len(),
        densify.summary.wall_time_s
    );
    for x in COMPARED {
        let d = interpolate(&densify.points, x, |p| p.force_scaled).unwrap();
        let c = at(&ccx, x).unwrap();
        println!(
            "h/R = {x}: F/(K2R^2) densify {d:.4}, CalculiX {c:.4} ({:+.1} %)",
            100.0 * (c / d - 1.0)
        );
        assert!((c - d).abs() < 0.05 * d, "h/R = {x}: densify {d}, ccx {c}");
    }
}
