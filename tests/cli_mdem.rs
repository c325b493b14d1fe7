//! `densify mdem compaction` end to end through the binary: the files of a
//! run (the DEM's curve columns, the per-contact table, the ParaView series,
//! run.json, the start as a packing file), a rerun from that start file
//! repeating the curve byte for byte (and read by `densify dem`), and the
//! errors that name the flag and value.

mod common;

use common::{densify, stderr};
use std::path::Path;

const LEAD: &str = "calibration/materials/lead.toml";

/// The arguments of `densify mdem compaction` of `packing` and `material`
/// to `rho_max` into `out`.
fn mdem_args<'a>(
    out: &'a Path,
    packing: &'a str,
    material: &'a str,
    rho_max: &'a str,
) -> [&'a str; 10] {
    [
        "mdem",
        "compaction",
        "--packing",
        packing,
        "--material",
        material,
        "--rho-max",
        rho_max,
        "--out",
        out.to_str().unwrap(),
    ]
}

fn mdem(out: &Path, packing: &str, rho_max: &str) -> std::process::Output {
    densify(&mdem_args(out, packing, LEAD, rho_max))
}

#[test]
fn mdem_compaction_writes_its_files_and_reruns_from_its_start_file() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("nested/a");
    let o = mdem(&a, "sc", "0.56");
    assert!(o.status.success(), "{}", stderr(&o));
    let curve = std::fs::read_to_string(a.join("curve.csv")).unwrap();
    let header = curve.lines().next().unwrap();
    assert!(
        header.starts_with("rho,F_wall_over_K2R2,h_max_over_R,h_av_over_R,contacts,"),
        "{header}"
    );
    for col in [
        "max_penetration_over_R",
        "volume_change",
        "max_moment_ratio",
    ] {
        assert!(header.split(',').any(|h| h == col), "{col} in {header}");
    }
    let last: Vec<f64> = curve
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!((last[0] - 0.56).abs() < 1e-9, "last rho {}", last[0]);
    assert_eq!(last[4], 6.0, "one sphere touches the six walls");
    let contacts = std::fs::read_to_string(a.join("contacts.csv")).unwrap();
    let states = curve.lines().count() - 1;
    // contacts.csv has a row for each contact the curve counts, per state
    // (the first state's faintest wall contacts may be below the count).
    let counted: f64 = curve
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(4).unwrap().parse::<f64>().unwrap())
        .sum();
    assert_eq!(
        (contacts.lines().count() - 1) as f64,
        counted,
        "a contacts.csv row per counted contact"
    );
    assert!(
        counted >= 5.0 * states as f64,
        "{counted} contacts in {states} states"
    );
    let pvd = std::fs::read_to_string(a.join("snapshots.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), states);
    assert!(a
        .join(format!("snapshots/step_{:04}.vtu", states - 1))
        .exists());
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["completed"], true);
    assert_eq!(run["spheres"], 1);
    assert!(run["max_net_force_ratio"].as_f64().unwrap() < 1e-6);
    // The start file reproduces the run.
    let start = a.join("start_packing.csv");
    let b = dir.path().join("b");
    let o = mdem(&b, start.to_str().unwrap(), "0.56");
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(curve, std::fs::read_to_string(b.join("curve.csv")).unwrap());
    // The DEM reads the same start.
    let d = dir.path().join("dem");
    let o = densify(&[
        "dem",
        "compaction",
        "--packing",
        start.to_str().unwrap(),
        "--material",
        LEAD,
        "--rho-max",
        "0.56",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn mdem_compaction_refuses_bad_input_naming_flag_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let o = mdem(&out, "sc", "0.5");
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("--rho-max 0.5") && e.contains("0.5236"), "{e}");
    let o = densify(&[
        "mdem",
        "compaction",
        "--packing",
        "sc",
        "--material",
        "calibration/materials/no_such.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no_such.toml"), "{}", stderr(&o));
    // A solver file's bad field is named with the file, its table and the
    // value, before any mesh is loaded.
    for (text, expected) in [
        ("[packing]\npenalty = -1.0\n", "field packing.penalty = -1"),
        ("[packing]\ndrg = 1e-4\n", "unknown field `drg`"),
        (
            "[newton]\nmax_iterations = 0\n",
            "field newton.max_iterations = 0",
        ),
        ("[newton]\ndamping = -0.5\n", "field newton.damping = -0.5"),
        (
            "[linear]\nfactor_reuse = \"sometimes\"\n",
            "field linear.factor_reuse",
        ),
    ] {
        let file = dir.path().join("solver.toml");
        std::fs::write(&file, text).unwrap();
        let o = densify(&[
            "mdem",
            "compaction",
            "--packing",
            "sc",
            "--material",
            LEAD,
            "--solver",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        let e = stderr(&o);
        assert!(
            e.contains(&format!("{}: ", file.display())) && e.contains(expected),
            "{text:?}: {e}"
        );
    }
    let o = densify(&["mdem", "bench", "--cases", "sc2x2"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--cases sc2x2: expected three counts"),
        "{}",
        stderr(&o)
    );
}

/// A run stopped from outside resumes from its checkpoint to the same
/// files as an uninterrupted run (curve and contact tables byte for byte,
/// one VTU per state), and a checkpoint refuses a resume with another
/// material, naming the file and the field.
#[test]
fn an_interrupted_mdem_run_resumes_from_its_checkpoint_to_the_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let straight = dir.path().join("straight");
    let o = mdem(&straight, "sc", "0.56");
    assert!(o.status.success(), "{}", stderr(&o));
    let curve = std::fs::read_to_string(straight.join("curve.csv")).unwrap();
    let states = curve.lines().count() - 1;
    assert!(states >= 4, "{states} states");
    // Stop a second run once it has written two states (wherever the kill
    // lands, the checkpoint is that of a converged state).
    let cut = dir.path().join("cut");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_densify"))
        .args(mdem_args(&cut, "sc", LEAD, "0.56"))
        .current_dir(common::repo_root())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while started.elapsed().as_secs() < 120 {
        let rows = std::fs::read_to_string(cut.join("curve.csv")).map_or(0, |c| c.lines().count());
        if rows >= 3 && cut.join("checkpoint.json").exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().ok();
    child.wait().unwrap();
    let resume = |material: &str| {
        let mut args = mdem_args(&cut, "sc", material, "0.56").to_vec();
        args.push("--resume");
        densify(&args)
    };
    let o = resume("calibration/materials/copper_ofhc.toml");
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("checkpoint.json") && e.contains("model.material"),
        "{e}"
    );
    let o = resume(LEAD);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        curve,
        std::fs::read_to_string(cut.join("curve.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read_to_string(straight.join("contacts.csv")).unwrap(),
        std::fs::read_to_string(cut.join("contacts.csv")).unwrap()
    );
    let pvd = std::fs::read_to_string(cut.join("snapshots.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), states);
    // The resumed run's cost counts the stopped process's too.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cut.join("run.json")).unwrap()).unwrap();
    let (this, all) = (
        json["wall_seconds"].as_f64().unwrap(),
        json["wall_seconds_all_processes"].as_f64().unwrap(),
    );
    assert!(all > this && this > 0.0, "{all} s in all, {this} s resumed");
}

/// The value of column `column` of a curve.csv text at `rho`, by linear
/// interpolation between the rows around it (written here, apart from
/// `densify_dem::validation`, to check the command's table).
fn column_at(text: &str, column: &str, rho: f64) -> f64 {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let c = header.iter().position(|h| *h == column).unwrap();
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().unwrap(), f[c].parse().unwrap())
        })
        .collect();
    let k = rows
        .windows(2)
        .position(|w| w[0].0 <= rho && rho <= w[1].0)
        .unwrap_or_else(|| panic!("rho {rho} outside the curve"));
    let ((r0, v0), (r1, v1)) = (rows[k], rows[k + 1]);
    v0 + (rho - r0) / (r1 - r0) * (v1 - v0)
}

/// `densify mdem compare` on one sphere in a box: the DEM of each law
/// from the run's start file, and a table whose DEM/MDEM − 1 is the ratio
/// of the two curve files at each density; a material other than the
/// run's is refused naming run.json and K2.
#[test]
fn mdem_compare_tables_each_law_against_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let o = mdem(&run, "sc", "0.56");
    assert!(o.status.success(), "{}", stderr(&o));
    let run_s = run.to_str().unwrap();
    let args = [
        "mdem",
        "compare",
        "--run",
        run_s,
        "--material",
        LEAD,
        "--at",
        "0.54,0.55,0.9",
        "--from",
        "0.54",
    ];
    let o = densify(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = run.join("compare");
    let mdem_curve = std::fs::read_to_string(run.join("curve.csv")).unwrap();
    let table = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    let mut lines = table.lines();
    assert_eq!(
        lines.next().unwrap(),
        "rho,MDEM_F_wall_over_K2R2,paper_F_wall_over_K2R2,paper_rel_diff,\
         storakers_F_wall_over_K2R2,storakers_rel_diff"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3);
    for (row, rho) in rows.iter().zip([0.54, 0.55]) {
        let m = column_at(&mdem_curve, "F_wall_over_K2R2", rho);
        assert!((row[1].parse::<f64>().unwrap() - m).abs() < 1e-5 * m);
        for (k, law) in ["paper", "storakers"].iter().enumerate() {
            let dem = std::fs::read_to_string(out.join(law).join("curve.csv")).unwrap();
            let d = column_at(&dem, "F_wall_over_K2R2", rho) / m - 1.0;
            let got: f64 = row[3 + 2 * k].parse().unwrap();
            assert!((got - d).abs() < 1e-5, "{law} at {rho}: {got} against {d}");
        }
    }
    // ρ 0.9 is past the run: empty fields, not a number made up.
    assert_eq!(rows[2][1..], ["", "", "", "", ""]);
    let valid = std::fs::read_to_string(out.join("valid_to.csv")).unwrap();
    assert_eq!(valid.lines().count(), 3, "{valid}");
    assert!(out.join("force.png").exists() && out.join("compare.md").exists());
    let h = std::fs::read_to_string(out.join("overlaps.csv")).unwrap();
    assert_eq!(h.lines().count(), 4, "MDEM and two laws: {h}");
    // Two runs (here the same one twice): the summary's mean, smallest and
    // largest of each law are that run's DEM/MDEM − 1.
    let summary = dir.path().join("summary");
    let both = format!("{run_s},{run_s}");
    let o = densify(&[
        "mdem",
        "compare",
        "--run",
        &both,
        "--material",
        LEAD,
        "--at",
        "0.54,0.55,0.9",
        "--from",
        "0.54",
        "--out",
        summary.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let over = std::fs::read_to_string(summary.join("summary.csv")).unwrap();
    let over: Vec<Vec<&str>> = over
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(over.len(), 6, "three densities, two laws");
    for (row, line) in over.iter().take(4).zip([(0, 3), (0, 5), (1, 3), (1, 5)]) {
        let single: f64 = rows[line.0][line.1].parse().unwrap();
        assert_eq!(row[2], "2");
        for k in 3..6 {
            let v: f64 = row[k].parse().unwrap();
            assert!((v - single).abs() < 2e-6, "{row:?} against {single}");
        }
    }
    assert_eq!(over[4][2..], ["0", "", "", ""]);
    // Another material's K2 is refused.
    let mut wrong = args;
    wrong[5] = "calibration/materials/copper_ofhc.toml";
    let o = densify(&wrong);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("run.json has K2 ="), "{}", stderr(&o));
    let o = densify(&[
        "mdem",
        "compare",
        "--run",
        "no/such/run",
        "--material",
        LEAD,
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no/such/run/curve.csv"),
        "{}",
        stderr(&o)
    );
}

/// `mdem diff`: a run whose force is 1.05 times another's differs by +5 %
/// at every density both reach, and the fields past either run are empty.
#[test]
fn mdem_diff_tables_one_run_against_another() {
    let dir = tempfile::tempdir().unwrap();
    for (name, scale, top) in [("a", 1.0, 0.9), ("b", 1.05, 0.8)] {
        let run = dir.path().join(name);
        std::fs::create_dir_all(&run).unwrap();
        let mut text = String::from("rho,F_wall_over_K2R2\n");
        for k in 0..=10 {
            let rho = 0.5 + (top - 0.5) * k as f64 / 10.0;
            text.push_str(&format!("{rho},{}\n", scale * 20.0 * rho * rho));
        }
        std::fs::write(run.join("curve.csv"), text).unwrap();
    }
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let o = densify(&[
        "mdem",
        "diff",
        "--run",
        a.to_str().unwrap(),
        "--against",
        b.to_str().unwrap(),
        "--at",
        "0.6,0.7,0.85",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let rows: Vec<Vec<&str>> = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    for row in &rows[..2] {
        let d: f64 = row[3].parse().unwrap();
        assert!((d - 0.05).abs() < 1e-3, "{out}");
    }
    assert_eq!(rows[2][2..], ["", ""], "{out}");
    let o = densify(&[
        "mdem",
        "diff",
        "--run",
        a.to_str().unwrap(),
        "--against",
        "nowhere",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nowhere/curve.csv"), "{}", stderr(&o));
}
