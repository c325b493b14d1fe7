//! Running an exported case ([`crate::lammps`]) in LAMMPS and reading its
//! thermo output back as `curve.csv` rows (docs/design.md §12).
//!
//! 1. [`write_case`] writes the four files of [`crate::lammps::case_files`]
//!    into a folder;
//! 2. [`run`] starts the wheel's `lmp` there (through `mpiexec -n N` for
//!    more than one rank) with the plugin, keeps its screen output in `screen.txt`
//!    and its log in `log.lammps`; a missing program or plugin, or a
//!    LAMMPS error (its `ERROR` line forwarded), is a [`LammpsError`];
//! 3. [`parse_thermo`] reads the thermo rows of the run (the columns of
//!    [`crate::lammps::THERMO`], by name) and [`records`] turns each into a
//!    [`crate::Record`] with the quantities densify's `curve.csv` has, plus
//!    the kinetic-to-elastic energy ratio of the state; [`curve_csv`] writes
//!    densify's `curve.csv` with one more column, `ke_over_elastic`.
//!
//! # A row
//! - `rho`, `F_wall_over_K2R2`, `Fx/Fy/Fz_over_K2R2`: ρ and the axis forces
//!   (walls: the mean of the two walls of the axis; periodic: virial stress ×
//!   face area) of the script;
//! - `h_max_over_R`, `h_av_over_R`, `contacts`: over the closed pairs and
//!   the closed wall contacts (h = 2δ); `h_max_pair_over_R`,
//!   `h_av_pair_over_R` over the pairs;
//! - `unbalanced`: densify's ratio, the mean norm of the net contact force
//!   of the atoms (before the damping) over the mean force of the closed
//!   contacts; `ke_over_elastic`: the kinetic energy over the elastic energy
//!   of the closed contacts, Σ F²/(2S) (walls F²/(4S), half of the mirror
//!   pair): the energy they would give back on unloading at their stiffness;
//! - `iterations`: the time steps since the previous row; `capped`: closed
//!   contacts whose last update applied the S2 cap; `wall_balance` and
//!   `newton` (|Σ net contact forces − wall forces| / Σ F) as densify's;
//!   `step`: the time step.

use crate::{LoadMode, Record, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Why a LAMMPS run gave no curve.
#[derive(Debug, thiserror::Error)]
pub enum LammpsError {
    #[error("{program}: not found on PATH ({hint})")]
    NotFound { program: String, hint: &'static str },
    #[error("{path}: {why}")]
    Plugin { path: PathBuf, why: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("LAMMPS failed in {dir} (see {log}): {message}")]
    Failed {
        dir: PathBuf,
        log: PathBuf,
        message: String,
    },
    #[error("{log}: {why}")]
    Output { log: PathBuf, why: String },
}

/// How to run LAMMPS.
#[derive(Debug, Clone, PartialEq)]
pub struct Runner {
    /// The `lmp` program (the wheel's launcher by default).
    pub lmp: PathBuf,
    /// The `mpiexec` program, used for more than one rank.
    pub mpiexec: PathBuf,
    pub ranks: usize,
    /// The plugin, `densify_lammps.so` (lammps/build.sh).
    pub plugin: PathBuf,
}

const HINT: &str = "python3 -m pip install lammps==2025.7.22.4.0 mpich==4.3.2";

/// `program` itself if it names a path, else its first match on PATH.
pub fn find_program(program: &Path) -> Option<PathBuf> {
    if program.components().count() > 1 {
        return program.is_file().then(|| program.to_path_buf());
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// Step 1: the files of a case into `dir` (created).
pub fn write_case(dir: &Path, files: &[(&str, String)]) -> Result<(), LammpsError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| LammpsError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    for (name, text) in files {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(io(&path))?;
    }
    Ok(())
}

/// Step 2: run `in.lmp` in `dir`; returns the log's text.
pub fn run(dir: &Path, runner: &Runner, extra: &[(&str, String)]) -> Result<String, LammpsError> {
    let lmp = find_program(&runner.lmp).ok_or_else(|| LammpsError::NotFound {
        program: runner.lmp.display().to_string(),
        hint: HINT,
    })?;
    if !runner.plugin.is_file() {
        return Err(LammpsError::Plugin {
            path: runner.plugin.clone(),
            why: "no such plugin (build it with lammps/build.sh)".into(),
        });
    }
    let plugin = std::fs::canonicalize(&runner.plugin).map_err(|source| LammpsError::Io {
        path: runner.plugin.clone(),
        source,
    })?;
    let mut cmd = if runner.ranks > 1 {
        let mpiexec = find_program(&runner.mpiexec).ok_or_else(|| LammpsError::NotFound {
            program: runner.mpiexec.display().to_string(),
            hint: HINT,
        })?;
        let mut c = Command::new(mpiexec);
        c.arg("-n").arg(runner.ranks.to_string()).arg(&lmp);
        c
    } else {
        Command::new(&lmp)
    };
    cmd.current_dir(dir)
        .args(["-in", "in.lmp", "-log", "log.lammps", "-var", "plugin"])
        .arg(&plugin);
    for (name, value) in extra {
        cmd.arg("-var").arg(name).arg(value);
    }
    let out = cmd.output().map_err(|source| LammpsError::Io {
        path: lmp.clone(),
        source,
    })?;
    let screen =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    let _ = std::fs::write(dir.join("screen.txt"), &screen);
    let log_path = dir.join("log.lammps");
    let log = std::fs::read_to_string(&log_path).unwrap_or_default();
    let error = screen
        .lines()
        .chain(log.lines())
        .find(|l| l.starts_with("ERROR"))
        .map(str::to_string);
    if !out.status.success() || error.is_some() {
        let message = error.unwrap_or_else(|| {
            let tail: Vec<&str> = screen.lines().rev().take(5).collect();
            format!(
                "exit status {}: {}",
                out.status,
                tail.into_iter().rev().collect::<Vec<_>>().join(" | ")
            )
        });
        return Err(LammpsError::Failed {
            dir: dir.to_path_buf(),
            log: log_path,
            message,
        });
    }
    Ok(log)
}

/// One thermo row, by column name.
pub type Thermo = HashMap<String, f64>;

/// Step 3: the thermo rows of the log's run with the script's columns.
pub fn parse_thermo(log: &str) -> Vec<Thermo> {
    let mut rows = Vec::new();
    let mut header: Option<Vec<String>> = None;
    for line in log.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.first() == Some(&"Step") && words.contains(&"v_rho") {
            header = Some(words.iter().map(|w| w.to_string()).collect());
            continue;
        }
        let Some(names) = &header else { continue };
        let values: Vec<f64> = words.iter().filter_map(|w| w.parse().ok()).collect();
        if values.len() == names.len() && words.len() == names.len() {
            rows.push(names.iter().cloned().zip(values).collect());
        } else {
            header = None;
        }
    }
    rows
}

/// A LAMMPS state: densify's record and the energy ratio.
#[derive(Debug, Clone, PartialEq)]
pub struct LammpsRecord {
    pub record: Record,
    pub ke_over_elastic: f64,
}

/// Step 3: the rows as records (module docs) for `mode`, mean radius
/// `r_mean` and `n` atoms.
pub fn records(
    rows: &[Thermo],
    mode: LoadMode,
    r_mean: f64,
    n: usize,
    log: &Path,
) -> Result<Vec<LammpsRecord>, LammpsError> {
    let mut out = Vec::with_capacity(rows.len());
    let mut last_step = None;
    for row in rows {
        let get = |name: &str| {
            row.get(name).copied().ok_or_else(|| LammpsError::Output {
                log: log.to_path_buf(),
                why: format!("thermo column {name} missing"),
            })
        };
        let walls: Vec<f64> = (1..=6)
            .map(|k| get(&format!("f_walls[{k}]")))
            .collect::<Result<_, _>>()?;
        let (n_wall, h_wall, h_wall_max, e_wall, capped_wall) = (
            get("f_walls[7]")?,
            get("f_walls[8]")?,
            get("f_walls[9]")?,
            get("f_walls[10]")?,
            get("f_walls[11]")?,
        );
        let (h_pair, f_pair, n_pair, e_pair, capped_pair) = (
            get("c_pairs[1]")?,
            get("c_pairs[2]")?,
            get("c_pairs[3]")?,
            get("c_pairs[4]")?,
            get("c_pairs[5]")?,
        );
        // An empty list reduces to -BIG.
        let h_pair_max = get("c_hpair")?.max(0.0);
        let net_sum = get("c_net[1]")?;
        let net = Vec3([get("c_net[2]")?, get("c_net[3]")?, get("c_net[4]")?]);
        let axis = Vec3([get("v_Fx")?, get("v_Fy")?, get("v_Fz")?]);
        let axes = mode.axes();
        let wall_force = axes.iter().map(|&a| axis[a]).sum::<f64>() / axes.len() as f64;
        let step = get("Step")? as usize;
        let contacts = n_pair + n_wall;
        let sum_f = f_pair + walls.iter().sum::<f64>();
        let unbalanced = if contacts > 0.0 && sum_f > 0.0 {
            net_sum / n.max(1) as f64 / (sum_f / contacts)
        } else {
            0.0
        };
        // The walls push the atoms inwards: wall 2a along +e_a, 2a + 1 along −e_a.
        let on_atoms = Vec3([0, 1, 2].map(|a| walls[2 * a] - walls[2 * a + 1]));
        let newton = if sum_f > 0.0 {
            (net - on_atoms).norm() / sum_f
        } else {
            0.0
        };
        let wall_balance = (0..3)
            .map(|a| {
                let (lo, hi) = (walls[2 * a], walls[2 * a + 1]);
                if lo + hi > 0.0 {
                    (lo - hi).abs() / (0.5 * (lo + hi))
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max);
        let mean = |s: f64, k: f64| if k > 0.0 { s / k } else { 0.0 };
        let elastic = e_pair + e_wall;
        let ke = get("KinEng")?;
        let record = Record {
            step,
            rho: get("v_rho")?,
            wall_force,
            axis_force: axis,
            h_max: h_pair_max.max(h_wall_max) / r_mean,
            h_av: mean(h_pair + h_wall, contacts) / r_mean,
            h_max_pair: h_pair_max / r_mean,
            h_av_pair: mean(h_pair, n_pair) / r_mean,
            contacts: contacts.round() as usize,
            unbalanced,
            iterations: step - last_step.unwrap_or(step),
            capped: (capped_pair + capped_wall).round() as usize,
            wall_balance,
            newton,
        };
        last_step = Some(step);
        out.push(LammpsRecord {
            record,
            ke_over_elastic: if elastic > 0.0 { ke / elastic } else { 0.0 },
        });
    }
    Ok(out)
}

/// densify's `curve.csv` of the records, with `ke_over_elastic` appended.
pub fn curve_csv(records: &[LammpsRecord], k2: f64, r_mean: f64) -> String {
    let plain: Vec<Record> = records.iter().map(|r| r.record.clone()).collect();
    let text = crate::output::curve_csv(&plain, k2, r_mean);
    let mut lines = text.lines();
    let mut s = format!("{},ke_over_elastic\n", lines.next().unwrap_or_default());
    for (line, r) in lines.zip(records) {
        s.push_str(&format!("{line},{:e}\n", r.ke_over_elastic));
    }
    s
}

/// What a benchmark run measures (`densify dem bench --engine lammps`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BenchCase {
    /// The densify plugin's case ([`crate::lammps::input_script`]) with the
    /// radical cells of this code every this many steps.
    Densify(crate::lammps::Cells, u64),
    /// LAMMPS's own `granular hertz/material` (E = 10 GPa, ν = 0.435, no
    /// tangential force) on the same packing, box motion and integrator:
    /// the engine's ceiling.
    Hertz,
}

/// The input script of [`BenchCase::Hertz`] for the case files' `data.lmp`.
pub fn hertz_script(packing: &crate::Packing, script: &crate::lammps::Script) -> String {
    let full = crate::lammps::input_script(packing, script);
    let keep = |l: &&str| {
        !(l.starts_with("plugin")
            || l.contains("densify")
            || l.contains("voronoi")
            || l.starts_with("pair_coeff")
            || l.starts_with("variable r atom")
            || l.starts_with("fix walls"))
    };
    let mut out = String::new();
    for line in full.lines().filter(keep) {
        if line.starts_with("thermo_style") {
            out.push_str("thermo_style custom step v_rho ke\n");
        } else if line.starts_with("compute pl")
            || line.starts_with("compute pairs")
            || line.starts_with("compute hpair")
            || line.starts_with("compute net")
            || line.starts_with("variable fnet")
            || line.starts_with("variable F")
        {
            continue;
        } else if line.starts_with("fix contact") {
            out.push_str("comm_modify vel yes\n");
            out.push_str(
                "pair_style granular\npair_coeff * * hertz/material 1e4 0.0 0.435 tangential linear_nohistory 0.0 0.0\n",
            );
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// The timing of a run from its log: wall seconds of the loop, steps,
/// atoms, and the average seconds of the Pair and Modify sections (the
/// radical cells run in Modify, inside fix densify/store).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    pub seconds: f64,
    pub steps: u64,
    pub atoms: u64,
    pub pair: f64,
    pub modify: f64,
}

/// [`Timing`] of the last run of `log`.
pub fn parse_timing(log: &str) -> Option<Timing> {
    let loop_line = log.lines().rev().find(|l| l.starts_with("Loop time of"))?;
    let w: Vec<&str> = loop_line.split_whitespace().collect();
    // Loop time of T on P procs for S steps with N atoms
    let seconds = w.get(3)?.parse().ok()?;
    let steps = w.get(8)?.parse().ok()?;
    let atoms = w.get(11)?.parse().ok()?;
    let section = |name: &str| -> Option<f64> {
        let line = log
            .lines()
            .rev()
            .find(|l| l.split('|').next().is_some_and(|h| h.trim() == name))?;
        line.split('|').nth(2)?.trim().parse().ok()
    };
    Some(Timing {
        seconds,
        steps,
        atoms,
        pair: section("Pair")?,
        modify: section("Modify")?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log(values: &[(&str, f64)]) -> String {
        let names: Vec<&str> = values.iter().map(|v| v.0).collect();
        let row: Vec<String> = values.iter().map(|v| v.1.to_string()).collect();
        format!(
            "LAMMPS (22 Jul 2025)\n   {}\n   {}\nLoop time of 1 on 1 procs\n",
            names.join(" "),
            row.join(" ")
        )
    }

    #[test]
    fn a_thermo_row_gives_densify_s_columns() {
        let mut v: Vec<(String, f64)> = vec![
            ("Step".into(), 100.0),
            ("v_rho".into(), 0.7),
            ("v_F_wall_over_K2R2".into(), 0.0),
            ("v_Fx".into(), 3.0),
            ("v_Fy".into(), 5.0),
            ("v_Fz".into(), 7.0),
            ("KinEng".into(), 0.5),
        ];
        // Walls: x 2 and 4 (balance 2/3), y 5 and 5, z 7 and 7.
        for (k, f) in [2.0, 4.0, 5.0, 5.0, 7.0, 7.0].iter().enumerate() {
            v.push((format!("f_walls[{}]", k + 1), *f));
        }
        // 6 wall contacts, Σh 0.6, largest 0.2, energy 1, 1 capped.
        for (k, x) in [6.0, 0.6, 0.2, 1.0, 1.0].iter().enumerate() {
            v.push((format!("f_walls[{}]", k + 7), *x));
        }
        // 4 pairs: Σh 0.2, ΣF 10, energy 4, 2 capped; largest h 0.1.
        for (k, x) in [0.2, 10.0, 4.0, 4.0, 2.0].iter().enumerate() {
            v.push((format!("c_pairs[{}]", k + 1), *x));
        }
        v.push(("c_hpair".into(), 0.1));
        // Σ|f| 2 over 2 atoms; net (−2, 0, 0) = the walls' push 2 − 4: Newton holds.
        for (k, x) in [2.0, -2.0, 0.0, 0.0].iter().enumerate() {
            v.push((format!("c_net[{}]", k + 1), *x));
        }
        let pairs: Vec<(&str, f64)> = v.iter().map(|(a, b)| (a.as_str(), *b)).collect();
        let rows = parse_thermo(&log(&pairs));
        assert_eq!(rows.len(), 1);
        let r = records(&rows, LoadMode::Hydrostatic, 0.5, 2, Path::new("log"))
            .unwrap()
            .remove(0);
        let rec = &r.record;
        assert_eq!(rec.wall_force, 5.0);
        assert_eq!(rec.contacts, 10);
        // Σ F = 10 + 30 over 10 contacts: mean 4; mean |net| 1.
        assert_eq!(rec.unbalanced, 0.25);
        assert!((rec.h_max - 0.4).abs() < 1e-15 && (rec.h_av - 0.16).abs() < 1e-15);
        assert!((rec.h_av_pair - 0.1).abs() < 1e-15 && rec.h_max_pair == 0.2);
        assert_eq!(rec.newton, 0.0);
        assert!((rec.wall_balance - 2.0 / 3.0).abs() < 1e-15);
        assert_eq!(rec.capped, 3);
        assert_eq!(r.ke_over_elastic, 0.1);
        let die = records(&rows, LoadMode::Die, 0.5, 2, Path::new("log")).unwrap();
        assert_eq!(die[0].record.wall_force, 7.0);
        let csv = curve_csv(&[r], 2.0, 0.5);
        let mut lines = csv.lines();
        let header = lines.next().unwrap();
        assert!(
            header.starts_with(crate::output::CURVE_HEADER) && header.ends_with(",ke_over_elastic")
        );
        // F_wall 5 / (2 · 0.25) = 10.
        assert!(lines.next().unwrap().starts_with("0.7,10,"), "{csv}");
    }

    #[test]
    fn the_timing_is_read_from_the_last_loop() {
        let log = "Loop time of 9 on 1 procs for 1 steps with 1 atoms\n\
            Loop time of 2.5 on 2 procs for 100 steps with 864 atoms\n\
            Section |  min time  |  avg time  |  max time  |%varavg| %total\n\
            Pair    | 0.9        | 1          | 1.1        |   1.0 | 40.00\n\
            Modify  | 1.2        | 1.25       | 1.3        |   1.0 | 50.00\n";
        let t = parse_timing(log).unwrap();
        assert_eq!(
            t,
            Timing {
                seconds: 2.5,
                steps: 100,
                atoms: 864,
                pair: 1.0,
                modify: 1.25
            }
        );
        assert_eq!(parse_timing("no run"), None);
    }

    #[test]
    fn rows_of_other_runs_and_warnings_are_not_read() {
        let text = "   Step v_rho\n  0 0.5\nWARNING: x\n   Step Temp\n 5 1\n   Step v_rho\n 10 0.6\n 20 0.7\nLoop";
        let rows = parse_thermo(text);
        let rho: Vec<f64> = rows.iter().map(|r| r["v_rho"]).collect();
        assert_eq!(rho, [0.5, 0.6, 0.7]);
    }
}
