//! Relative-density paths of the unit cells (docs/design.md §2, §6).
//!
//! A path gives the relative density ρ of the cell as a function of the scaled
//! approach `x = h/R` of the contact being followed; the law integrated along
//! it is the analytic counterpart of an FE unit-cell curve.
//!
//! | path        | cell volume                                 | ρ(x)                          |
//! |-------------|---------------------------------------------|-------------------------------|
//! | `simple`    | unbounded (an isolated contact)             | 0                             |
//! | `sc-die`    | (2R − h)(2R)², Eq. 4                        | (4π/3) / (4 (2 − x))          |
//! | `sc-hydro`  | (2R − h)³, Eq. 3                            | (4π/3) / (2 − x)³             |
//! | `bcc-hydro` | a³/2, a = 4Rλ/√3, λ = 1 − x/2               | π√3 / (8 λ³)                  |
//!
//! In the BCC lattice the 8 nearest neighbours (primary contacts, at 2Rλ) touch
//! at λ = 1 and the 6 second neighbours (secondary contacts, at a = 4Rλ/√3) are
//! apart; [`CellPath::secondary_overlap`] gives their approach by the
//! centre-distance criterion (Eq. 7).

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// A unit-cell loading path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellPath {
    /// Simple compression of an isolated contact (ρ = 0).
    Simple,
    /// Die compaction of the simple cubic cell (Eq. 4).
    ScDie,
    /// Hydrostatic compaction of the simple cubic cell (Eq. 3).
    ScHydro,
    /// Hydrostatic compaction of the body-centred cubic lattice.
    BccHydro,
}

impl CellPath {
    pub const ALL: [CellPath; 4] = [
        CellPath::Simple,
        CellPath::ScDie,
        CellPath::ScHydro,
        CellPath::BccHydro,
    ];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            CellPath::Simple => "simple",
            CellPath::ScDie => "sc-die",
            CellPath::ScHydro => "sc-hydro",
            CellPath::BccHydro => "bcc-hydro",
        }
    }

    /// Relative density ρ = V_sphere / V_cell at `x = h/R` (table above).
    pub fn rho(self, x: f64) -> f64 {
        let v_sphere = 4.0 * PI / 3.0; // in units of R³
        match self {
            CellPath::Simple => 0.0,
            CellPath::ScDie => v_sphere / ((2.0 - x) * 4.0),
            CellPath::ScHydro => v_sphere / (2.0 - x).powi(3),
            CellPath::BccHydro => PI * 3f64.sqrt() / (8.0 * Self::lattice_factor(x).powi(3)),
        }
    }

    /// Initial density ρ(0), which is also the density ρ0 at which the
    /// followed contact is detected: 0, π/6, π/6 and π√3/8.
    pub fn rho0(self) -> f64 {
        self.rho(0.0)
    }

    /// The `x = h/R` at which the path reaches density `rho`, or `None` when it
    /// never does (simple compression, or `rho` below the initial density).
    pub fn x_at_rho(self, rho: f64) -> Option<f64> {
        if self == CellPath::Simple || rho < self.rho0() || rho <= 0.0 {
            return None;
        }
        let v_sphere = 4.0 * PI / 3.0;
        Some(match self {
            CellPath::Simple => unreachable!("handled above"),
            CellPath::ScDie => 2.0 - v_sphere / (4.0 * rho),
            CellPath::ScHydro => 2.0 - (v_sphere / rho).cbrt(),
            CellPath::BccHydro => 2.0 * (1.0 - (PI * 3f64.sqrt() / (8.0 * rho)).cbrt()),
        })
    }

    /// BCC lattice factor λ = 1 − x/2: primary neighbours at 2Rλ. Defined for
    /// every path for convenience, meaningful for [`CellPath::BccHydro`].
    pub fn lattice_factor(x: f64) -> f64 {
        1.0 - x / 2.0
    }

    /// Scaled approach `h/R` of a secondary (second-neighbour) BCC contact by the
    /// centre-distance criterion: centres at a = 4Rλ/√3, so h/R = 2 − 4λ/√3;
    /// negative means apart. `None` for the other paths.
    pub fn secondary_overlap(self, x: f64) -> Option<f64> {
        (self == CellPath::BccHydro).then(|| 2.0 - 4.0 * Self::lattice_factor(x) / 3f64.sqrt())
    }
}

impl fmt::Display for CellPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for CellPath {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                format!("unknown path `{s}` (expected one of: simple, sc-die, sc-hydro, bcc-hydro)")
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_densities() {
        assert_eq!(CellPath::Simple.rho0(), 0.0);
        assert!((CellPath::ScDie.rho0() - PI / 6.0).abs() < 1e-15);
        assert!((CellPath::ScHydro.rho0() - PI / 6.0).abs() < 1e-15);
        assert!((CellPath::BccHydro.rho0() - PI * 3f64.sqrt() / 8.0).abs() < 1e-15);
    }

    #[test]
    fn sc_hydro_is_dense_at_the_papers_overlap() {
        // docs/design.md §6: ρ = 1 at h/R ≈ 0.388.
        let x = CellPath::ScHydro.x_at_rho(1.0).unwrap();
        assert!((x - 0.388).abs() < 1e-3, "{x}");
    }

    #[test]
    fn x_at_rho_inverts_rho() {
        for path in [CellPath::ScDie, CellPath::ScHydro, CellPath::BccHydro] {
            for rho in [0.7, 0.8, 0.95] {
                let x = path.x_at_rho(rho).unwrap();
                assert!((path.rho(x) - rho).abs() < 1e-13, "{path} {rho}");
            }
        }
        assert_eq!(CellPath::Simple.x_at_rho(0.9), None);
        assert_eq!(CellPath::ScHydro.x_at_rho(0.3), None);
    }

    #[test]
    fn bcc_secondary_contacts_touch_only_past_full_density() {
        // Paper §4: criterion (7) puts the secondary contact at ρ > 1.
        let p = CellPath::BccHydro;
        assert!(p.secondary_overlap(0.0).unwrap() < 0.0);
        // λ = √3/2 ⇒ x = 2 − √3.
        let x_touch = 2.0 - 3f64.sqrt();
        assert!(p.secondary_overlap(x_touch).unwrap().abs() < 1e-14);
        assert!(p.rho(x_touch) > 1.0);
        assert_eq!(CellPath::ScHydro.secondary_overlap(0.1), None);
    }

    #[test]
    fn names_parse_back_and_unknown_names_are_listed() {
        for p in CellPath::ALL {
            assert_eq!(p.name().parse::<CellPath>().unwrap(), p);
        }
        let e = "fcc".parse::<CellPath>().unwrap_err();
        assert!(e.contains("`fcc`") && e.contains("sc-hydro"));
    }
}
