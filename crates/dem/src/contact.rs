//! Contacts and their laws: the incremental Harthong law (Eqs. 6–10), Storåkers
//! (Eq. 14), and linear and Hertz springs for generating packings.
//!
//! # History
//! A contact is a candidate pair (sphere–sphere through a periodic shift, or
//! sphere–wall) carrying its state: approach `h`, normal force `F`, the pair
//! density ρ_ij of its last update, the detection density ρ0_ij, and the load
//! step and packing density at which it was created.
//!
//! # The incremental Harthong update
//! With `R` the pair radius (for equal spheres the sphere radius; in general
//! `2 r_i r_j/(r_i + r_j)`; for a wall, the sphere radius), an update from
//! `(h, ρ)` to `(h', ρ')`:
//! 1. If `h' < 0`, the contact is open: `F = 0` (Eq. 7) and its history is
//!    cleared, so a later re-detection stores a new ρ0.
//! 2. If it was open (or new), it is *detected* now and the increment starts
//!    from `h = 0`; ρ0 is the pair density where h crossed zero, interpolated
//!    linearly between the last open update and this one (ρ' for a new
//!    candidate), so detection does not lag by a step.
//! 3. `F ← max(0, F + S(h_m, ρ_m) (h' − h))` (Eq. 6), with S of Eq. 10 at the
//!    midpoint `h_m = (h + h')/2`, `ρ_m = (ρ + ρ')/2`, which makes the update
//!    second-order accurate along a smooth path. The S2 cap of the law is
//!    applied there and every capped evaluation is reported. The force never
//!    turns tensile.
//!
//! Steps 1–3 are `densify_law::contact_update`, the one update the LAMMPS
//! plugin also calls. Storåkers, linear and Hertz are total laws `F(h)`; they
//! ignore ρ.
//! The wall contact is the mirror image of a sphere contact (docs/design.md §2):
//! `h = 2δ`, pair radius `R = r_i`, Storåkers' `R0 = R/2`, `ρ_ij = ρ_i`.

use crate::cell_list::Shift;
use densify_law::{
    ContactState, Harthong, HarthongCoefficients, LawCoefficients, LawConstants, NormalLaw,
    Storakers,
};

/// A normal contact law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactLaw {
    /// Eq. 10, incremental (Eq. 6), in N with `K2` in MPa.
    Harthong { law: Harthong, k2: f64 },
    /// Eq. 14 with `R0 = R/2`.
    Storakers(Storakers),
    /// `F = k h` (k in N/mm), for packing generation.
    Linear { stiffness: f64 },
    /// `F = (4/3) E* √R0 h^{3/2}` with `R0 = R/2` (E* in MPa), for generation.
    Hertz { modulus: f64 },
}

impl ContactLaw {
    /// The Harthong law of `coefficients` (Eq. 10 or `power-decay`) for the
    /// material of `constants` (its K2 and S2 cap).
    pub fn harthong(constants: &LawConstants, coefficients: impl Into<LawCoefficients>) -> Self {
        ContactLaw::Harthong {
            law: constants.harthong(coefficients),
            k2: constants.k2,
        }
    }

    /// Eq. 10 with the paper's coefficients (Eq. 11) at the material's n2.
    pub fn paper(constants: &LawConstants) -> Self {
        Self::harthong(constants, HarthongCoefficients::paper(constants.n2))
    }

    /// Storåkers' law (Eq. 14) for the material's K2 and n2.
    pub fn storakers(constants: &LawConstants) -> Self {
        ContactLaw::Storakers(constants.storakers())
    }

    /// Whether the law needs the per-sphere densities (radical cells) at every step.
    pub fn needs_density(&self) -> bool {
        matches!(self, ContactLaw::Harthong { .. })
    }

    /// The stress scale of the scaled outputs `F/(K2 R²)`: K2, or 1 for the
    /// generation laws.
    pub fn stress_scale(&self) -> f64 {
        match self {
            ContactLaw::Harthong { k2, .. } => *k2,
            ContactLaw::Storakers(s) => s.k2,
            ContactLaw::Linear { .. } | ContactLaw::Hertz { .. } => 1.0,
        }
    }

    /// A short name for files and logs.
    pub fn name(&self) -> &'static str {
        match self {
            ContactLaw::Harthong { .. } => "harthong",
            ContactLaw::Storakers(_) => "storakers",
            ContactLaw::Linear { .. } => "linear",
            ContactLaw::Hertz { .. } => "hertz",
        }
    }
}

/// The other side of a contact with sphere `i`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Partner {
    /// Sphere `j` seen through the periodic image `shift`.
    Sphere { j: usize, shift: Shift },
    /// Wall `w` (0..6, see [`crate::Domain::wall_gap`]).
    Wall(usize),
}

/// A contact with its history (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    pub i: usize,
    pub partner: Partner,
    /// Pair radius R of Eq. 10.
    pub radius: f64,
    /// Approach h of the last update (negative: open).
    pub h: f64,
    /// Normal force (N) of one whole contact.
    pub force: f64,
    /// Pair density of the last update.
    pub rho: f64,
    /// Pair density at detection (Eq. 10's ρ0_ij).
    pub rho0: f64,
    /// Whether the contact is closed (`h ≥ 0` since its detection).
    pub active: bool,
    /// Load step and packing density at detection.
    pub created_step: usize,
    pub created_rho: f64,
}

/// The outcome of one update (stiffness, capped, detected).
pub use densify_law::Update;

/// When and where an update happens: for the detection record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moment {
    pub step: usize,
    pub packing_rho: f64,
}

impl Contact {
    /// A new open candidate.
    pub fn new(i: usize, partner: Partner, radius: f64) -> Self {
        Contact {
            i,
            partner,
            radius,
            h: f64::NEG_INFINITY,
            force: 0.0,
            rho: 0.0,
            rho0: 0.0,
            active: false,
            created_step: 0,
            created_rho: 0.0,
        }
    }

    /// Update to approach `h` at pair density `rho` (module docs). Steps 1–3
    /// are the law crate's ([`densify_law::contact_update`]), shared with the
    /// LAMMPS plugin; linear and Hertz pass their total rule to it.
    pub fn update(&mut self, law: &ContactLaw, h: f64, rho: f64, at: Moment) -> Update {
        let r = self.radius;
        let mut state = self.state();
        let u = match law {
            ContactLaw::Harthong { law, k2 } => {
                NormalLaw::Harthong { law: *law, k2: *k2 }.update(&mut state, r, h, rho)
            }
            ContactLaw::Storakers(s) => NormalLaw::Storakers(*s).update(&mut state, r, h, rho),
            ContactLaw::Linear { stiffness } => {
                state.advance(h, rho, |_, h, _| (stiffness * h, *stiffness, false))
            }
            ContactLaw::Hertz { modulus } => state.advance(h, rho, |_, h, _| {
                let r0 = r / 2.0;
                let force = 4.0 / 3.0 * modulus * r0.sqrt() * (h * h.sqrt());
                (force, 2.0 * modulus * (r0 * h).sqrt(), false)
            }),
        };
        self.set_state(state);
        if u.detected {
            self.created_step = at.step;
            self.created_rho = at.packing_rho;
        }
        u
    }

    /// The law-level state of the contact.
    pub fn state(&self) -> ContactState {
        ContactState {
            h: self.h,
            force: self.force,
            rho: self.rho,
            rho0: self.rho0,
            closed: self.active,
        }
    }

    fn set_state(&mut self, s: ContactState) {
        (self.h, self.force, self.rho, self.rho0, self.active) =
            (s.h, s.force, s.rho, s.rho0, s.closed);
    }

    /// Step 2: close the contact at h = 0 with ρ0 = ρ.
    fn detect(&mut self, rho: f64, at: Moment) {
        let mut state = self.state();
        state.detect(rho);
        self.set_state(state);
        self.created_step = at.step;
        self.created_rho = at.packing_rho;
    }

    /// Start a closed contact at approach `h` as if it had been loaded in
    /// simple compression at its detection density (S2 = 0): for the Harthong
    /// law `F = K2 R² ∫₀ˣ S1` ([`Harthong::s1_integral`]; Eq. 12:
    /// `α1/β1 (e^{β1 x} − 1) + γ1/δ1 (1 − e^{−δ1 x})`). Used when a law takes
    /// over a generated packing.
    pub fn preload(&mut self, law: &ContactLaw, h: f64, rho: f64, at: Moment) {
        self.detect(rho, at);
        if let ContactLaw::Harthong { law: hl, k2 } = law {
            let scaled = hl.s1_integral(h / self.radius);
            self.force = scaled * k2 * self.radius * self.radius;
            self.h = h;
        } else {
            self.update(law, h, rho, at);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use densify_law::{integrate_path, CellPath, HarthongCoefficients, StiffnessCap};

    const AT: Moment = Moment {
        step: 3,
        packing_rho: 0.6,
    };

    fn harthong() -> ContactLaw {
        ContactLaw::Harthong {
            law: Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::None),
            k2: 20.5,
        }
    }

    fn pair() -> Contact {
        Contact::new(
            0,
            Partner::Sphere {
                j: 1,
                shift: [0; 3],
            },
            0.5,
        )
    }

    #[test]
    fn open_contacts_carry_no_force_and_forget_their_history() {
        let mut c = pair();
        assert!(c.update(&harthong(), 0.01, 0.6, AT).detected);
        assert!(c.force > 0.0 && c.rho0 == 0.6);
        c.update(&harthong(), -0.001, 0.6, AT);
        assert_eq!((c.force, c.active), (0.0, false));
        // Re-detected half-way between the open and the closed update.
        let u = c.update(&harthong(), 0.001, 0.7, AT);
        assert!(u.detected && (c.rho0 - 0.65).abs() < 1e-14);
    }

    #[test]
    fn detection_interpolates_rho0_to_the_touching_instant() {
        let mut c = pair();
        c.update(&harthong(), -0.001, 0.60, AT);
        c.update(&harthong(), 0.003, 0.64, AT);
        assert!((c.rho0 - 0.61).abs() < 1e-14, "{}", c.rho0);
    }

    #[test]
    fn detection_records_step_density_and_rho0() {
        let mut c = pair();
        c.update(&harthong(), 0.0, 0.55, AT);
        assert_eq!((c.created_step, c.created_rho, c.rho0), (3, 0.6, 0.55));
        assert_eq!(c.force, 0.0);
    }

    #[test]
    fn first_increment_is_s_times_h_from_zero() {
        // Detected at h' = 0.01 R: F = S(h'/2) h' with S1 only (ρ = ρ0).
        let mut c = pair();
        let law = harthong();
        let ContactLaw::Harthong { law: hl, k2 } = law else {
            unreachable!()
        };
        c.update(&law, 0.005, 0.6, AT);
        let expected = hl.s1(0.005) * k2 * 0.5 * 0.005;
        assert!((c.force - expected).abs() < 1e-14 * expected.max(1.0));
    }

    /// Many small increments along the SC hydrostatic path reproduce the
    /// law crate's quadrature to 1e-5.
    /// The `power-decay` form with lead-like coefficients.
    fn power_decay() -> ContactLaw {
        ContactLaw::Harthong {
            law: Harthong::new(
                densify_law::PowerDecayCoefficients::from_array([
                    7.55, 0.096, -6.7, 4.36, 19.1, 0.785,
                ]),
                StiffnessCap::None,
            ),
            k2: 20.5,
        }
    }

    #[test]
    fn increments_along_a_path_reproduce_the_integral() {
        for (law, path) in [
            (harthong(), CellPath::ScHydro),
            (power_decay(), CellPath::ScHydro),
            (power_decay(), CellPath::ScDie),
        ] {
            let r = 0.19;
            let mut c = Contact::new(0, Partner::Wall(0), r);
            let n = 2000;
            let x_end = path.x_at_rho(0.95).unwrap();
            for k in 0..=n {
                let x = x_end * k as f64 / n as f64;
                c.update(&law, x * r, path.rho(x), AT);
            }
            let ContactLaw::Harthong { law: hl, k2 } = law else {
                unreachable!()
            };
            let reference = integrate_path(&hl, path, &[x_end], 0.99).unwrap().points[0].force;
            let f = c.force / (k2 * r * r);
            assert!(
                (f - reference).abs() < 1e-5 * reference,
                "{path}: {f} vs {reference}"
            );
        }
    }

    #[test]
    fn preload_matches_the_simple_compression_integral() {
        for law in [power_decay(), harthong()] {
            let ContactLaw::Harthong { law: hl, k2 } = law else {
                unreachable!()
            };
            let mut c = pair();
            c.preload(&law, 0.05, 0.6, AT);
            let reference = integrate_path(&hl, CellPath::Simple, &[0.1], 0.99)
                .unwrap()
                .points[0]
                .force;
            assert!((c.force / (k2 * 0.25) - reference).abs() < 1e-9 * reference);
        }
        let law = harthong();
        let mut c = pair();
        c.preload(&law, 0.05, 0.6, AT);
        assert!(c.active && c.h == 0.05);
    }

    #[test]
    fn total_laws_by_hand() {
        let mut c = pair();
        c.update(&ContactLaw::Linear { stiffness: 3.0 }, 0.1, 0.0, AT);
        assert!((c.force - 0.3).abs() < 1e-15);
        let u = c.update(&ContactLaw::Hertz { modulus: 100.0 }, 0.01, 0.0, AT);
        // R0 = 0.25: F = 4/3 · 100 · 0.5 · 0.001 = 0.0666…, k = 2 · 100 · √0.0025 = 10
        assert!((c.force - 0.2 / 3.0).abs() < 1e-14 && (u.stiffness - 10.0).abs() < 1e-12);
        let s = Storakers { k2: 20.5, n2: 0.24 };
        c.update(&ContactLaw::Storakers(s), 0.1, 0.0, AT);
        assert_eq!(c.force, s.force(0.25, 0.1));
    }

    #[test]
    fn the_cap_is_reported() {
        let law = ContactLaw::Harthong {
            law: Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::Scaled(1.0)),
            k2: 20.5,
        };
        let mut c = pair();
        c.update(&law, 0.0, 0.5, AT);
        // Midpoint ρ = 0.7495: S2/(K2 R) = 13.2 · 0.2495² / 0.2505 = 3.28 > 1.
        assert!(c.update(&law, 0.1, 0.999, AT).capped);
    }
}
