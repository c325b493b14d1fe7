//! `densify dem` end to end through the binary: `--material` takes K2 and
//! n2 from the material's power-law fit (Eq. 2) and the S2 cap from its bulk
//! modulus; a written VTK state alone rebuilds the run's radical cells; a
//! run restarts bit for bit from its `start_packing.csv`; the commands
//! create their output folders.

mod common;

use common::{densify, stderr};
use densify_dem::{cell_volumes, Domain, Spheres, Vec3};
use std::path::Path;

const COPPER: &str = "calibration/materials/copper_ofhc.toml";

/// The `F_wall_over_K2R2` column of a run's `harthong/curve.csv`.
fn wall_forces(out: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(out.join("harthong/curve.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "F_wall_over_K2R2")
        .unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect()
}

/// A hydrostatic SC-lattice compaction to ρ = 0.9 with `extra` arguments.
fn sc_run(out: &Path, extra: &[&str]) -> (Vec<f64>, String) {
    let dir = out.to_str().unwrap();
    let mut args = vec![
        "dem",
        "compaction",
        "--packing",
        "sc",
        "--rho-max",
        "0.9",
        "--out",
        dir,
    ];
    args.extend_from_slice(extra);
    let o = densify(&args);
    let log = stderr(&o);
    assert!(o.status.success(), "{log}");
    (wall_forces(out), log)
}

#[test]
fn a_material_file_sets_the_power_law_of_the_run() {
    // K2 and n2 as `densify material fit-power` prints them (4 decimals).
    let fit = densify(&["material", "fit-power", COPPER]);
    assert!(fit.status.success());
    let text = String::from_utf8(fit.stdout).unwrap();
    let value = |key: &str| -> String {
        let line = text.lines().find(|l| l.starts_with(key)).unwrap();
        line[key.len()..]
            .split_whitespace()
            .next()
            .unwrap()
            .to_string()
    };
    let (k2, n2) = (value("K2 = "), value("n2 = "));
    let tmp = tempfile::tempdir().unwrap();
    let (material, log) = sc_run(&tmp.path().join("material"), &["--material", COPPER]);
    let (explicit, _) = sc_run(&tmp.path().join("explicit"), &["--k2", &k2, "--n2", &n2]);
    let (lead, _) = sc_run(&tmp.path().join("lead"), &[]);
    // Below the S2 cap, the curve depends on K2 and n2 alone.
    assert!(log.contains("S2 cap used 0 times"), "{log}");
    assert_eq!(material.len(), explicit.len());
    let last = |v: &[f64]| *v.last().unwrap();
    let rel = (last(&material) / last(&explicit) - 1.0).abs();
    assert!(rel < 1e-3, "--material vs --k2 {k2} --n2 {n2}: {rel}");
    // And it is not the default (lead's n2 = 0.24).
    let rel_lead = (last(&material) / last(&lead) - 1.0).abs();
    assert!(rel_lead > 0.02, "copper vs lead defaults: {rel_lead}");
}

#[test]
fn a_material_file_excludes_the_explicit_power_law() {
    for flag in ["--k2", "--n2", "--cap"] {
        let o = densify(&[
            "dem",
            "compaction",
            "--packing",
            "sc",
            "--material",
            COPPER,
            flag,
            "1",
        ]);
        assert_eq!(o.status.code(), Some(2), "{flag}");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(
            stderr.contains("--material") && stderr.contains(flag),
            "{stderr}"
        );
    }
}

/// Run `densify args`, asserting success; the standard error.
fn ok(args: &[&str]) -> String {
    let o = densify(args);
    let log = stderr(&o);
    assert!(o.status.success(), "{args:?}: {log}");
    log
}

/// A short Harthong compaction of a small jammed polydisperse start, with
/// `extra` arguments.
fn small_run(out: &Path, boundary: &str, extra: &[&str]) {
    // Starts whose relaxations are short: 12 spheres with walls (jammed at
    // rho = 0.41), 10 periodic (0.62).
    let (n, seed, rho_max) = match boundary {
        "walls" => ("12", "2", "0.43"),
        _ => ("10", "0", "0.635"),
    };
    let dir = out.to_str().unwrap().to_string();
    let mut args = vec![
        "dem",
        "compaction",
        "--n",
        n,
        "--seed",
        seed,
        "--spread",
        "0.2",
        "--rho-max",
        rho_max,
        "--out",
        &dir,
    ];
    args.extend_from_slice(extra);
    ok(&args);
}

/// The values of the first `DataArray` named `name` (`""`: the points) of a
/// VTK XML file, read with nothing but string search.
fn vtp_array(text: &str, name: &str) -> Vec<f64> {
    let body = if name.is_empty() {
        let p = &text[text.find("<Points>").unwrap()..];
        &p[p.find("<DataArray").unwrap()..]
    } else {
        &text[text.find(&format!("Name=\"{name}\"")).unwrap()..]
    };
    let values = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
    values
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// The `file` attributes of the collection's `DataSet`s with `part`.
fn pvd_files(text: &str, part: &str) -> Vec<String> {
    text.lines()
        .filter(|l| l.contains(&format!("part=\"{part}\"")))
        .map(|l| {
            let f = &l[l.find("file=\"").unwrap() + 6..];
            f[..f.find('"').unwrap()].to_string()
        })
        .collect()
}

/// The domain of a state file's `box` and `periodic` field data.
fn state_domain(text: &str) -> Domain {
    let b = vtp_array(text, "box");
    let (lo, hi) = (Vec3::new(b[0], b[2], b[4]), Vec3::new(b[1], b[3], b[5]));
    match vtp_array(text, "periodic").as_slice() {
        [0.0] => Domain::walls(lo, hi),
        [1.0] => Domain::periodic(lo, hi),
        other => panic!("periodic = {other:?}"),
    }
}

/// Every state of a walled and a periodic run, parsed from its file alone
/// (centres, radii, box, periodic flag), rebuilds radical cells whose
/// ρ_i = V_sphere / V_cell is the `rho` the run recorded, to 1e-9.
#[test]
fn a_written_state_alone_rebuilds_the_run_densities() {
    let tmp = tempfile::tempdir().unwrap();
    for boundary in ["walls", "periodic"] {
        let out = tmp.path().join(boundary);
        small_run(&out, boundary, &["--boundary", boundary, "--vtk"]);
        let vtk = out.join("harthong/vtk");
        let pvd = std::fs::read_to_string(vtk.join("states.pvd")).unwrap();
        let (states, walls) = (pvd_files(&pvd, "0"), pvd_files(&pvd, "1"));
        let curve = std::fs::read_to_string(out.join("harthong/curve.csv")).unwrap();
        assert_eq!(states.len(), curve.lines().count() - 1);
        assert_eq!(walls.len(), states.len());
        assert!(states.len() > 3, "{boundary}: {} states", states.len());
        let mut worst = 0.0f64;
        for (state, wall) in states.iter().zip(&walls) {
            let text = std::fs::read_to_string(vtk.join(state)).unwrap();
            let domain = state_domain(&text);
            assert_eq!(domain.is_periodic(), boundary == "periodic");
            let wall_text = std::fs::read_to_string(vtk.join(wall)).unwrap();
            assert_eq!(state_domain(&wall_text), domain, "{wall}");
            let positions: Vec<Vec3> = vtp_array(&text, "")
                .chunks(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect();
            let (radii, rho) = (vtp_array(&text, "radius"), vtp_array(&text, "rho"));
            assert_eq!((radii.len(), rho.len()), (positions.len(), positions.len()));
            for x in &positions {
                let inside = (0..3).all(|a| domain.lo[a] <= x[a] && x[a] <= domain.hi[a]);
                assert!(inside, "{state}: centre {x:?} outside the box");
            }
            let spheres = Spheres {
                positions: &positions,
                radii: &radii,
                domain: &domain,
            };
            let volumes = cell_volumes(spheres).unwrap();
            for ((v, r), rho) in volumes.iter().zip(&radii).zip(&rho) {
                let rebuilt = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / v;
                worst = worst.max((rebuilt / rho - 1.0).abs());
            }
        }
        eprintln!(
            "{boundary}: {} states, max relative rho error {worst:.2e}",
            states.len()
        );
        assert!(worst < 1e-9, "{boundary}: {worst:e}");
    }
}

/// A run from the `start_packing.csv` another run wrote repeats it bit for
/// bit (curve and contact appearances), with walls and periodic.
#[test]
fn a_run_restarts_bit_for_bit_from_its_start_packing() {
    let tmp = tempfile::tempdir().unwrap();
    for boundary in ["walls", "periodic"] {
        let first = tmp.path().join(boundary).join("first");
        small_run(&first, boundary, &["--boundary", boundary]);
        let start = first.join("start_packing.csv");
        let again = tmp.path().join(boundary).join("again");
        // The boundary comes from the file.
        small_run(&again, boundary, &["--packing", start.to_str().unwrap()]);
        for file in [
            "start_packing.csv",
            "harthong/curve.csv",
            "harthong/contacts.csv",
        ] {
            let a = std::fs::read(first.join(file)).unwrap();
            let b = std::fs::read(again.join(file)).unwrap();
            assert!(a == b, "{boundary}: {file} differs");
        }
        let text = std::fs::read_to_string(&start).unwrap();
        assert!(
            text.contains(&format!("# boundary = {boundary}\n")),
            "{text}"
        );
    }
}

#[test]
fn a_bad_packing_file_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("bad.csv");
    std::fs::write(
        &path,
        "# format = densify-packing 1\n# boundary = walls\n# lo = 0 0 0\n# hi = 1 1 1\n\
         x,y,z,radius\n0.5,0.5,0.5,-0.19\n",
    )
    .unwrap();
    let (p, out) = (path.to_str().unwrap(), tmp.path().to_str().unwrap());
    let o = densify(&["dem", "compaction", "--packing", p, "--out", out]);
    assert_eq!(o.status.code(), Some(2));
    let expected =
        format!("--packing {p}: line 6: sphere 0: radius = `-0.19`: must be a positive number");
    assert!(stderr(&o).contains(&expected), "{}", stderr(&o));
    let missing = tmp.path().join("none.csv");
    let m = missing.to_str().unwrap();
    let o = densify(&["dem", "compaction", "--packing", m, "--out", out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains(&format!("--packing {m}: ")),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_packing_file_and_another_boundary_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("sc.csv");
    std::fs::write(
        &path,
        "# format = densify-packing 1\n# boundary = periodic\n# lo = 0 0 0\n# hi = 1 1 1\n\
         x,y,z,radius\n0.5,0.5,0.5,0.5\n",
    )
    .unwrap();
    let (p, out) = (path.to_str().unwrap(), tmp.path().to_str().unwrap());
    let o = densify(&[
        "dem",
        "compaction",
        "--packing",
        p,
        "--boundary",
        "walls",
        "--out",
        out,
    ]);
    assert_eq!(o.status.code(), Some(2));
    let expected = format!("--boundary walls: the packing file {p} has boundary = periodic");
    assert!(stderr(&o).contains(&expected), "{}", stderr(&o));
}

/// `dem compaction --out` and `dem bench --out` create missing folders.
#[test]
fn dem_commands_create_their_output_folders() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("a/b/c");
    let dir = out.to_str().unwrap();
    ok(&[
        "dem",
        "compaction",
        "--packing",
        "sc",
        "--rho-max",
        "0.6",
        "--out",
        dir,
    ]);
    for file in ["start_packing.csv", "force.png", "harthong/curve.csv"] {
        assert!(out.join(file).is_file(), "{file}");
    }
    let table = tmp.path().join("d/e/bench.csv");
    let t = table.to_str().unwrap();
    let args = [
        "dem",
        "bench",
        "--sizes",
        "15",
        "--threads",
        "1",
        "--repeats",
        "1",
    ];
    ok(&[&args[..], &["--cell-tol", "0", "--out", t]].concat());
    let text = std::fs::read_to_string(&table).unwrap();
    assert!(text.starts_with("spheres,threads,"), "{text}");
    assert_eq!(text.lines().count(), 2);
}

/// `densify dem export-lammps` writes the LAMMPS case of a start (data
/// file, state with the start's densities and preloaded contacts, law.toml,
/// input script compressing to --rho-max) and refuses a --rho-max at or
/// below the start's density, naming the flag and the value.
#[test]
fn export_lammps_writes_the_case_of_a_start() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("case");
    let o = densify(&[
        "dem",
        "export-lammps",
        "--packing",
        "sc",
        "--mode",
        "die",
        "--rho-max",
        "0.8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    let data = read("data.lmp");
    let n: usize = data
        .lines()
        .find(|l| l.ends_with(" atoms"))
        .and_then(|l| l.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(n >= 1 && data.lines().filter(|l| l.split(' ').count() == 7).count() == n);
    let state = read("state.txt");
    assert!(state.contains(&format!("\natoms {n}\n")), "{state}");
    // The SC lattice at ρ = π/6 touches everywhere: every contact listed closed at h = 0.
    let contacts: Vec<&str> = state
        .lines()
        .skip_while(|l| !l.starts_with("contacts"))
        .skip(1)
        .collect();
    assert!(
        !contacts.is_empty() && contacts.iter().any(|c| c.ends_with(" 1")),
        "{state}"
    );
    let script = read("in.lmp");
    assert!(
        script.contains("fix compact all deform 1 z final"),
        "{script}"
    );
    assert!(
        script.contains("pair_style densify harthong law.toml k2 20.5 cap"),
        "{script}"
    );
    let law = densify_law::LawFile::read(&out.join("law.toml")).unwrap();
    assert_eq!(
        law.coefficients,
        densify_law::HarthongCoefficients::paper(0.24).into()
    );

    let o = densify(&[
        "dem",
        "export-lammps",
        "--packing",
        "sc",
        "--rho-max",
        "0.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--rho-max 0.5: must exceed the start density"),
        "{}",
        stderr(&o)
    );
}

/// A random 15-sphere compaction to ρ = 0.6 with `extra` arguments.
fn random_run(out: &Path, extra: &[&str]) -> std::process::Output {
    let dir = out.to_str().unwrap();
    let mut args = vec![
        "dem",
        "compaction",
        "--seed",
        "2",
        "--rho-max",
        "0.6",
        "--out",
        dir,
    ];
    args.extend_from_slice(extra);
    densify(&args)
}

#[test]
fn the_form_of_a_law_file_sets_the_pair_density_of_the_run() {
    // The same coefficients as eq10 and as eq10-neighbourhood: the second
    // runs as `--pair-density neighbourhood` does, and differs from the
    // first on a random packing (on a lattice the rules agree).
    let tmp = tempfile::tempdir().unwrap();
    let law = |form: &str| {
        let p = tmp.path().join(format!("{form}.toml"));
        let c = "alpha1 = 0.83\nbeta1 = 1.96\ngamma1 = 4.72\ndelta1 = 8.0\nalpha2 = 13.2";
        std::fs::write(&p, format!("form = \"{form}\"\n[coefficients]\n{c}\n")).unwrap();
        p.to_str().unwrap().to_string()
    };
    let (eq10, nbr) = (law("eq10"), law("eq10-neighbourhood"));
    let curve = |name: &str, extra: &[&str]| {
        let out = tmp.path().join(name);
        let o = random_run(&out, extra);
        assert!(o.status.success(), "{}", stderr(&o));
        wall_forces(&out)
    };
    let by_form = curve("form", &["--coeffs", &nbr]);
    let by_flag = curve(
        "flag",
        &["--coeffs", &eq10, "--pair-density", "neighbourhood"],
    );
    let mean = curve("mean", &["--coeffs", &eq10]);
    assert_eq!(by_form, by_flag);
    assert!(by_form.len() > 10);
    let last = |c: &[f64]| *c.last().unwrap();
    assert!(
        (last(&by_form) / last(&mean) - 1.0).abs() > 1e-3,
        "{} vs {}",
        last(&by_form),
        last(&mean)
    );
}

#[test]
fn a_law_file_of_an_unknown_form_is_refused_naming_the_file_and_field() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("law_from_the_future.toml");
    let c = "alpha1 = 0.83\nbeta1 = 1.96\ngamma1 = 4.72\ndelta1 = 8.0\nalpha2 = 13.2";
    std::fs::write(&p, format!("form = \"eq12\"\n[coefficients]\n{c}\n")).unwrap();
    let o = random_run(&tmp.path().join("out"), &["--coeffs", p.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(!o.status.success());
    assert!(
        e.contains("law_from_the_future.toml") && e.contains("`form` = \"eq12\""),
        "{e}"
    );
}

#[test]
fn export_lammps_refuses_a_law_form_the_plugin_does_not_form() {
    let tmp = tempfile::tempdir().unwrap();
    let eq10 = "alpha1 = 0.83\nbeta1 = 1.96\ngamma1 = 4.72\ndelta1 = 8.0\nalpha2 = 13.2";
    let pd = "a = 7.5\nm = 0.1\nb = -6.7\nc = 4.4\nalpha2 = 19\nc2 = 0.78";
    for (form, c) in [("eq10-neighbourhood", eq10), ("power-decay", pd)] {
        let p = tmp.path().join(format!("{form}_law.toml"));
        std::fs::write(&p, format!("form = \"{form}\"\n[coefficients]\n{c}\n")).unwrap();
        let out = tmp.path().join("case");
        let o = densify(&[
            "dem",
            "export-lammps",
            "--packing",
            "sc",
            "--coeffs",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert!(!o.status.success());
        assert!(
            e.contains(&format!("{form}_law.toml")) && e.contains(&format!("`form` = \"{form}\"")),
            "{e}"
        );
    }
}

#[test]
fn dem_compaction_follows_a_power_decay_law_file() {
    // With m = c = c2 = 0 the form is Eq. 10 with gamma1 = 0 (S1 = a e^{bx}):
    // on the touching SC lattice (no preload) the same run bit for bit;
    // with c2 = 0.8 a softer one (S2 fades with the approach).
    let tmp = tempfile::tempdir().unwrap();
    let write = |name: &str, text: String| {
        let p = tmp.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let eq10 = write(
        "eq10.toml",
        "[coefficients]\nalpha1 = 2.0\nbeta1 = 1.5\ngamma1 = 0.0\ndelta1 = 8.0\nalpha2 = 13.2\n"
            .into(),
    );
    let pd = |c2: f64| {
        write(
            &format!("pd_{c2}.toml"),
            format!(
                "form = \"power-decay\"\nform_version = 1\n[coefficients]\n\
                 a = 2.0\nm = 0.0\nb = 1.5\nc = 0.0\nalpha2 = 13.2\nc2 = {c2}\n"
            ),
        )
    };
    let curve = |name: &str, coeffs: &str| {
        let out = tmp.path().join(name);
        let o = densify(&[
            "dem",
            "compaction",
            "--packing",
            "sc",
            "--rho-max",
            "0.7",
            "--coeffs",
            coeffs,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        wall_forces(&out)
    };
    let (a, b, decayed) = (
        curve("eq10", &eq10),
        curve("pd", &pd(0.0)),
        curve("decayed", &pd(0.8)),
    );
    assert!(a.len() > 10);
    assert_eq!(a, b);
    let last = |c: &[f64]| *c.last().unwrap();
    assert!(
        last(&decayed) < last(&b) * (1.0 - 1e-3),
        "{} vs {}",
        last(&decayed),
        last(&b)
    );
}

/// `dem compaction --engine lammps` names a missing `lmp` or plugin (exit
/// code 2) before running anything.
#[test]
fn compaction_on_lammps_names_a_missing_lmp_or_plugin() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let base = [
        "dem",
        "compaction",
        "--packing",
        "sc",
        "--rho-max",
        "0.6",
        "--engine",
        "lammps",
        "--out",
        out.to_str().unwrap(),
    ];
    let with = |extra: &[&str]| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        densify(&args)
    };
    let o = with(&["--lmp", "/nonexistent/lmp"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("/nonexistent/lmp: not found"),
        "{}",
        stderr(&o)
    );
    // An existing program in place of lmp: the plugin is checked next.
    let o = with(&[
        "--lmp",
        "/bin/sh",
        "--plugin",
        "/nonexistent/densify_lammps.so",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("/nonexistent/densify_lammps.so: no such plugin"),
        "{}",
        stderr(&o)
    );
    // The case was written for the user to inspect.
    assert!(out.join("harthong/in.lmp").is_file());
    let o = with(&["--strain-per-step", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--strain-per-step 0: must lie in (0, 0.01)"));
}
