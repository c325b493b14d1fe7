//! One contact's normal-force update: the state a contact carries between
//! updates and the rule that advances it, shared by densify's DEM
//! (crates/dem/src/contact.rs) and the LAMMPS plugin (through the C ABI of
//! crates/law-capi).
//!
//! # State
//! A contact carries its approach `h` (mm, negative when open), its normal
//! force `F` (N, of one whole contact), the pair density `ρ` of its last
//! update, the detection density `ρ0` and whether it is closed. A new
//! candidate is [`ContactState::NEW`]: open, `h = −∞`.
//!
//! # The update (docs/design.md §3)
//! From `(h, ρ)` to `(h', ρ')` with pair radius `R`:
//! 1. If `h' < 0` the contact is open: `F = 0` (Eq. 7) and it is marked open,
//!    so a later closing stores a new ρ0; `h ← h'`, `ρ ← ρ'`.
//! 2. If it was open (or new), it is *detected* now and the increment starts
//!    from `h = 0`, `F = 0`; ρ0 is the pair density where h crossed zero,
//!    interpolated linearly between the last open update and this one,
//!    `ρ0 = ρ + (ρ' − ρ) (−h)/(h' − h)` (ρ' for a new candidate).
//! 3. The force rule of the law:
//!    - Harthong (Eq. 6, incremental): `F ← max(0, F + S (h' − h))` with `S`
//!      of Eq. 10 at the midpoint `h_m = (h + h')/2`, `ρ_m = (ρ + ρ')/2`,
//!      `S = K2 R · S/(K2 R)(h_m/R, ρ_m, ρ0)` and the law's S2 cap, flagged
//!      when it applied;
//!    - Storåkers (Eq. 14, total): `F = F(R0 = R/2, h')`, `S = dF/dh`;
//!    - any other total law passed to [`ContactState::advance`].
//! 4. `h ← h'`, `ρ ← ρ'`.
//!
//! The reported stiffness is the `S` (N/mm) the step used (Harthong) or the
//! tangent at `h'` (total laws); it is 0 for an open contact.

use crate::{Harthong, Storakers};

/// What a contact carries between updates (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactState {
    /// Approach of the last update (mm; negative: open, −∞: never updated).
    pub h: f64,
    /// Normal force of one whole contact (N).
    pub force: f64,
    /// Pair density of the last update.
    pub rho: f64,
    /// Pair density at detection (Eq. 10's ρ0).
    pub rho0: f64,
    /// Whether the contact is closed (`h ≥ 0` since its detection).
    pub closed: bool,
}

/// The outcome of one update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Update {
    /// The stiffness S = dF/dh the update used (N/mm).
    pub stiffness: f64,
    /// Whether the S2 cap replaced Eq. 13.
    pub capped: bool,
    /// Whether the contact was detected (closed) by this update.
    pub detected: bool,
}

/// A normal law at the level of one contact, with its stress scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NormalLaw {
    /// Eq. 10, incremental (Eq. 6); `k2` in MPa.
    Harthong { law: Harthong, k2: f64 },
    /// Eq. 14 with `R0 = R/2`.
    Storakers(Storakers),
}

impl ContactState {
    /// A new open candidate.
    pub const NEW: ContactState = ContactState {
        h: f64::NEG_INFINITY,
        force: 0.0,
        rho: 0.0,
        rho0: 0.0,
        closed: false,
    };

    /// Steps 1, 2 and 4 of the module docs around the force rule `rule` of
    /// step 3, called with the state after detection, `h'` and `ρ'`; it
    /// returns `(F, S, capped)`.
    pub fn advance(
        &mut self,
        h: f64,
        rho: f64,
        rule: impl FnOnce(&ContactState, f64, f64) -> (f64, f64, bool),
    ) -> Update {
        let mut out = Update {
            stiffness: 0.0,
            capped: false,
            detected: false,
        };
        if h < 0.0 {
            self.closed = false;
            self.force = 0.0;
            self.h = h;
            self.rho = rho;
            return out;
        }
        if !self.closed {
            let touch = self.density_at_touch(h, rho);
            self.detect(touch);
            out.detected = true;
        }
        let (force, stiffness, capped) = rule(self, h, rho);
        self.force = force;
        out.stiffness = stiffness;
        out.capped = capped;
        self.h = h;
        self.rho = rho;
        out
    }

    /// Close the contact at `h = 0`, `F = 0` with `ρ0 = ρ = rho` (step 2).
    pub fn detect(&mut self, rho: f64) {
        self.closed = true;
        self.h = 0.0;
        self.force = 0.0;
        self.rho = rho;
        self.rho0 = rho;
    }

    /// The pair density where the approach crossed zero, interpolated
    /// linearly from the last open update `(h < 0, ρ)` to `(h' ≥ 0, ρ')`;
    /// ρ' for a new candidate.
    fn density_at_touch(&self, h: f64, rho: f64) -> f64 {
        if self.h.is_finite() && self.h < 0.0 {
            self.rho + (rho - self.rho) * (-self.h / (h - self.h))
        } else {
            rho
        }
    }
}

impl NormalLaw {
    /// Update `state` to approach `h` at pair density `rho` for a contact of
    /// pair radius `radius` (module docs, steps 1–4).
    pub fn update(&self, state: &mut ContactState, radius: f64, h: f64, rho: f64) -> Update {
        let r = radius;
        match self {
            NormalLaw::Harthong { law, k2 } => state.advance(h, rho, |s, h, rho| {
                let st = law.stiffness(0.5 * (s.h + h) / r, 0.5 * (s.rho + rho), s.rho0);
                let stiffness = st.total() * k2 * r;
                let force = (s.force + stiffness * (h - s.h)).max(0.0);
                (force, stiffness, st.capped)
            }),
            NormalLaw::Storakers(law) => state.advance(h, rho, |_, h, _| {
                (law.force(r / 2.0, h), law.stiffness(r / 2.0, h), false)
            }),
        }
    }

    /// The stress scale K2 (MPa) of the scaled outputs.
    pub fn k2(&self) -> f64 {
        match self {
            NormalLaw::Harthong { k2, .. } => *k2,
            NormalLaw::Storakers(s) => s.k2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HarthongCoefficients, StiffnessCap};

    fn lead() -> NormalLaw {
        NormalLaw::Harthong {
            law: Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::None),
            k2: 20.5,
        }
    }

    #[test]
    fn opening_clears_the_force_and_a_reclosing_stores_a_new_rho0() {
        let mut s = ContactState::NEW;
        assert!(lead().update(&mut s, 0.5, 0.01, 0.6).detected);
        assert!(s.force > 0.0 && s.rho0 == 0.6 && s.closed);
        let u = lead().update(&mut s, 0.5, -0.001, 0.62);
        assert_eq!((s.force, s.closed, u.stiffness), (0.0, false, 0.0));
        // Re-detected a tenth of the way from the open to the closed update.
        let u = lead().update(&mut s, 0.5, 0.009, 0.72);
        assert!(u.detected && (s.rho0 - 0.63).abs() < 1e-14, "{}", s.rho0);
    }

    #[test]
    fn the_first_increment_is_s_at_the_midpoint_times_h() {
        let NormalLaw::Harthong { law, k2 } = lead() else {
            unreachable!()
        };
        let (r, h) = (0.5, 0.004);
        let mut s = ContactState::NEW;
        let u = lead().update(&mut s, r, h, 0.6);
        // By hand: S/(K2 R) at x = h/(2R) with ρ = ρ0 is S1 alone.
        let want = law.s1(h / (2.0 * r)) * k2 * r;
        assert!((u.stiffness - want).abs() < 1e-14 * want);
        assert!((s.force - want * h).abs() < 1e-14 * want);
    }

    #[test]
    fn a_second_increment_adds_s_with_s2_at_the_midpoint_density() {
        let NormalLaw::Harthong { law, k2 } = lead() else {
            unreachable!()
        };
        let r = 0.5;
        let mut s = ContactState::NEW;
        lead().update(&mut s, r, 0.0, 0.6);
        let f0 = s.force;
        lead().update(&mut s, r, 0.02, 0.7);
        // Midpoint x = 0.02, ρ = 0.65, ρ0 = 0.6: S2/(K2R) = 13.2 · 0.05² / 0.35.
        let s2 = 13.2 * 0.05 * 0.05 / 0.35;
        let want = f0 + (law.s1(0.02) + s2) * k2 * r * 0.02;
        assert!((s.force - want).abs() < 1e-13 * want, "{} {want}", s.force);
    }

    #[test]
    fn unloading_never_turns_the_force_tensile() {
        let mut s = ContactState::NEW;
        lead().update(&mut s, 0.5, 0.02, 0.6);
        let before = s.force;
        // Back to h = 0 with S2 > 0 at the midpoint: F + S Δh < 0 without the floor.
        let u = lead().update(&mut s, 0.5, 0.0, 0.9);
        assert!(before > 0.0 && before - u.stiffness * 0.02 < 0.0);
        assert!(s.closed && s.force == 0.0);
    }

    #[test]
    fn storakers_is_the_total_law_at_half_the_pair_radius() {
        let law = Storakers { k2: 20.5, n2: 0.24 };
        let mut s = ContactState::NEW;
        let u = NormalLaw::Storakers(law).update(&mut s, 5.0, 0.5, 0.0);
        assert_eq!(s.force, law.force(2.5, 0.5));
        assert_eq!(u.stiffness, law.stiffness(2.5, 0.5));
    }

    #[test]
    fn the_cap_is_flagged() {
        let law = NormalLaw::Harthong {
            law: Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::Scaled(1.0)),
            k2: 20.5,
        };
        let mut s = ContactState::NEW;
        law.update(&mut s, 0.5, 0.0, 0.5);
        let u = law.update(&mut s, 0.5, 0.1, 0.999);
        assert!(u.capped);
        let mut fresh = ContactState::NEW;
        assert!(!law.update(&mut fresh, 0.5, 0.1, 0.5).capped);
    }
}
