//! The start packing shared by `densify dem compaction` and `densify mdem
//! compaction`: a touching lattice, the DEM's random sequential addition
//! then jamming, or a packing file ([`densify_dem::packing_file`]), so that
//! a DEM and an MDEM run of one packing start from identical centres.

use crate::CliError;
use clap::Args;
use densify_dem::{
    jam, lattice, packing_file, random_sequential, BoundaryKind, JamOptions, Lattice, Packing,
};
use std::path::PathBuf;

/// The start packing named by `--packing`.
#[derive(Clone, Debug, PartialEq)]
pub enum PackingArg {
    /// Random sequential addition, then jamming.
    Random,
    /// A touching lattice.
    Lattice(Lattice),
    /// A packing file.
    File(PathBuf),
}

/// `--packing`: `random`, `sc`, `bcc`, `fcc`, or else the path of a packing file.
pub fn parse_packing(s: &str) -> Result<PackingArg, String> {
    match s {
        "" => Err("expected random, sc, bcc, fcc or the path of a packing file".into()),
        "random" => Ok(PackingArg::Random),
        "sc" | "bcc" | "fcc" => Ok(PackingArg::Lattice(s.parse()?)),
        _ => Ok(PackingArg::File(PathBuf::from(s))),
    }
}

/// The options that choose the start packing.
#[derive(Args, Clone, Debug)]
pub struct StartArgs {
    /// The start: random (jammed), sc, bcc, fcc, or the path of a packing
    /// file (e.g. the start_packing.csv of an earlier run: centres, radii,
    /// box and boundary come from it).
    #[arg(long, default_value = "random", value_parser = parse_packing)]
    pub packing: PackingArg,
    /// Number of spheres of a random packing.
    #[arg(long, default_value_t = 15)]
    pub n: usize,
    /// Seed of the random packing (the first one with --seeds).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Sphere radius (mm).
    #[arg(long, default_value_t = 0.19)]
    pub radius: f64,
    /// Relative radius spread of a random packing, radii in R(1 ± spread).
    #[arg(long, default_value_t = 0.0)]
    pub spread: f64,
    /// Lattice cube cells per axis.
    #[arg(long, default_value_t = 1)]
    pub cells: usize,
    /// Unbalanced-force ratio of the relaxations of the jammed random start.
    #[arg(long, default_value_t = 1e-3)]
    pub jam_tol: f64,
    /// Jamming pressure: mean wall force over k R of the soft linear springs.
    #[arg(long, default_value_t = JamOptions::default().pressure)]
    pub jam_pressure: f64,
    /// Overshoot factor of the jamming (compress to this times the pressure,
    /// then expand back to it); 1 stops at the first crossing.
    #[arg(long, default_value_t = 1.0)]
    pub jam_overshoot: f64,
}

fn input(flag: &str, value: impl std::fmt::Display, why: &str) -> CliError {
    CliError::Input(format!("{flag} {value}: {why}"))
}

impl StartArgs {
    /// `--packing random --n n --seed seed --radius radius` with the other
    /// options at their defaults (a test checks them against the parser's).
    pub fn random(n: usize, seed: u64, radius: f64) -> Self {
        Self {
            packing: PackingArg::Random,
            n,
            seed,
            radius,
            spread: 0.0,
            cells: 1,
            jam_tol: 1e-3,
            jam_pressure: JamOptions::default().pressure,
            jam_overshoot: 1.0,
        }
    }

    /// Each option in its range; errors name the flag and the value.
    pub fn check(&self) -> Result<(), CliError> {
        if !(self.radius > 0.0 && self.radius.is_finite()) {
            return Err(input("--radius", self.radius, "must be > 0"));
        }
        if self.packing == PackingArg::Random && self.n == 0 {
            return Err(input("--n", self.n, "must be >= 1"));
        }
        if self.cells == 0 {
            return Err(input("--cells", self.cells, "must be >= 1"));
        }
        if !(self.jam_tol > 0.0 && self.jam_tol < 1.0) {
            return Err(input("--jam-tol", self.jam_tol, "must lie in (0, 1)"));
        }
        if !(self.jam_pressure > 0.0 && self.jam_pressure < 1.0) {
            return Err(input(
                "--jam-pressure",
                self.jam_pressure,
                "must lie in (0, 1)",
            ));
        }
        if !(self.jam_overshoot >= 1.0 && self.jam_overshoot <= 1e3) {
            return Err(input(
                "--jam-overshoot",
                self.jam_overshoot,
                "must lie in [1, 1000]",
            ));
        }
        Ok(())
    }

    /// The start packing with boundary `b` (`boundary_given`: it was asked
    /// for, and a packing file must then have it) and random seed `seed`,
    /// and a line that describes it.
    pub fn packing(
        &self,
        b: BoundaryKind,
        boundary_given: bool,
        seed: u64,
    ) -> Result<(Packing, String), CliError> {
        let kind = match &self.packing {
            PackingArg::Lattice(kind) => *kind,
            PackingArg::File(path) => {
                let p = packing_file::read(path)
                    .map_err(|e| CliError::Input(format!("--packing {e}")))?;
                if boundary_given && b != p.domain.kind {
                    return Err(CliError::Input(format!(
                        "--boundary {b}: the packing file {} has boundary = {}",
                        path.display(),
                        p.domain.kind
                    )));
                }
                let note = format!(
                    "packing file {}: {} spheres, {}, rho = {:.4}",
                    path.display(),
                    p.len(),
                    p.domain.kind,
                    p.density()
                );
                return Ok((p, note));
            }
            PackingArg::Random => {
                let rsa = random_sequential(self.n, self.radius, self.spread, 0.15, b, seed)
                    .map_err(CliError::input)?;
                let jam_options = JamOptions {
                    tolerance: self.jam_tol,
                    pressure: self.jam_pressure,
                    overshoot: self.jam_overshoot,
                    ..JamOptions::default()
                };
                let j = jam(rsa, jam_options)?;
                let note = format!(
                    "seed {seed}: jammed start at rho = {:.4} ({} steps)",
                    j.rho, j.steps
                );
                return Ok((j.packing, note));
            }
        };
        let p = lattice(kind, self.radius, [self.cells; 3], b)
            .map_err(|e| CliError::Input(format!("--packing {} --boundary {}: {e}", kind, b)))?;
        let note = format!(
            "{kind} lattice, {} spheres, rho = {:.4}",
            p.len(),
            p.density()
        );
        Ok((p, note))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        start: StartArgs,
    }

    /// `StartArgs::random` is what the parser makes of `--n --seed --radius`.
    #[test]
    fn random_has_the_parser_defaults() {
        let parsed = Cli::try_parse_from(["x", "--n", "9", "--seed", "4", "--radius", "0.2"])
            .unwrap()
            .start;
        let made = StartArgs::random(9, 4, 0.2);
        assert_eq!(format!("{parsed:?}"), format!("{made:?}"));
    }
}
