//! Increment control of a load path `t: 0 → t_end`: where the next attempt
//! ends, how the increment grows and when the path gives up.
//!
//! # Algorithm ([`StepControl`])
//! 1. [`StepControl::propose`]: `t_{n+1} = min(t_n + Δt, t_end)`, and not
//!    beyond the next multiple of `landmark_spacing` (a curve read there
//!    needs no interpolation); none once `t_end` is reached
//!    ([`Stop::Completed`]). The first `Δt` is `initial_step`.
//! 2. [`StepControl::accept`]: after a converged increment,
//!    `Δt ← min(1.5 Δt, Δt_max)` if it was easy (at most `easy_iterations`
//!    Newton iterations or `easy_factorizations` factorisations).
//! 3. [`StepControl::reject`]: after a failed attempt,
//!    `Δt ← (t_{n+1} − t_n)/2`; below `Δt_min` the path stops at `t_n`
//!    ([`Stop::Failed`], naming the last failure).

use super::settings::SolverSettings;

/// How a path ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// `t_end` was reached.
    Completed,
    /// No increment above `min_step` converged from `t`.
    Failed { t: f64, reason: String },
    /// The state converged at `t` lies outside what the model holds
    /// ([`crate::solve::path::PathModel::admissible`]); the path ends
    /// before it.
    Refused { t: f64, reason: String },
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Completed => write!(f, "completed"),
            Stop::Failed { t, reason } => {
                write!(f, "no convergence beyond t = {t:.6}: {reason}")
            }
            Stop::Refused { t, reason } => {
                write!(f, "the state at t = {t:.6} is refused: {reason}")
            }
        }
    }
}

/// Steps 1, 3 and 4's control of the increments, shared with
/// [`crate::free_sphere::solve_path`]: the load level of the next attempt,
/// `Δt ← min(1.5 Δt, Δt_max)` after an easy increment, halving after a
/// failed attempt and the stop below `Δt_min`.
pub struct StepControl<'s> {
    settings: &'s SolverSettings,
    t_end: f64,
    /// The last converged load level.
    pub t: f64,
    dt: f64,
    /// Failed attempts at the current increment so far.
    pub cutbacks: usize,
}

impl<'s> StepControl<'s> {
    pub fn new(settings: &'s SolverSettings, t_end: f64) -> Self {
        Self {
            settings,
            t_end,
            t: 0.0,
            dt: settings.initial_step,
            cutbacks: 0,
        }
    }

    /// The control of a path resumed at the converged level `t` with the
    /// next increment `dt` ([`Self::step`] of the run that stopped there),
    /// at most the `max_step` of `settings` (a resume may lower it).
    pub fn resumed(settings: &'s SolverSettings, t_end: f64, t: f64, dt: f64) -> Self {
        Self {
            t,
            dt: dt.min(settings.max_step),
            ..Self::new(settings, t_end)
        }
    }

    /// The increment the next attempt proposes (before the end and the
    /// landmarks cut it).
    pub fn step(&self) -> f64 {
        self.dt
    }

    /// `t_{n+1} = min(t_n + Δt, t_end)`, and not beyond the next multiple of
    /// `landmark_spacing`; `None` once `t_end` is reached.
    pub fn propose(&self) -> Option<f64> {
        if self.t >= self.t_end * (1.0 - 1e-12) {
            return None;
        }
        let mut t_next = (self.t + self.dt).min(self.t_end);
        let s = self.settings.landmark_spacing;
        if s > 0.0 {
            t_next = t_next.min(((self.t / s + 1e-9).floor() + 1.0) * s);
        }
        Some(t_next)
    }

    /// The increment to `t_next` converged; it was `easy` when it took few
    /// iterations (or factorisations).
    pub fn accept(&mut self, t_next: f64, easy: bool) {
        if easy {
            self.dt = (1.5 * self.dt).min(self.settings.max_step);
        }
        (self.t, self.cutbacks) = (t_next, 0);
    }

    /// The attempt at `t_next` failed for `reason`: halve the increment, or
    /// the failure to report once it would fall below `min_step`.
    pub fn reject(&mut self, t_next: f64, reason: &str) -> Result<(), Stop> {
        self.dt = 0.5 * (t_next - self.t);
        self.cutbacks += 1;
        if self.dt < self.settings.min_step {
            return Err(Stop::Failed {
                t: self.t,
                reason: format!(
                    "increment {:.3e} below min_step {:.3e} at t = {t_next:.6}; last failure: {reason}",
                    self.dt, self.settings.min_step
                ),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> SolverSettings {
        SolverSettings {
            initial_step: 0.02,
            max_step: 0.04,
            min_step: 0.004,
            landmark_spacing: 0.05,
            ..SolverSettings::default()
        }
    }

    #[test]
    fn increments_stop_at_landmarks_and_the_end() {
        let s = settings();
        let mut c = StepControl::new(&s, 0.12);
        let mut levels = Vec::new();
        while let Some(t) = c.propose() {
            levels.push(t);
            c.accept(t, true);
        }
        // 0.02, then 0.03 (1.5×) to the landmark 0.05, then 0.04 (capped)
        // to 0.09, then the end.
        let want = [0.02, 0.05, 0.09, 0.10, 0.12];
        assert_eq!(levels.len(), want.len(), "{levels:?}");
        for (a, b) in levels.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{levels:?}");
        }
    }

    #[test]
    fn a_failed_attempt_halves_and_fails_below_min_step() {
        let s = settings();
        let mut c = StepControl::new(&s, 1.0);
        let t = c.propose().unwrap();
        assert!(c.reject(t, "diverged").is_ok());
        assert_eq!((c.propose(), c.cutbacks), (Some(0.01), 1));
        assert!(c.reject(0.01, "diverged").is_ok());
        match c.reject(0.005, "diverged again") {
            Err(Stop::Failed { t, reason }) => {
                assert_eq!(t, 0.0);
                assert!(
                    reason.contains("below min_step") && reason.contains("diverged again"),
                    "{reason}"
                );
            }
            other => panic!("{other:?}"),
        }
        c.accept(0.0025, false);
        assert_eq!(c.cutbacks, 0, "a converged increment resets the count");
    }

    /// A path resumed with a lower `max_step` than the run that wrote the
    /// increment proposes at most the new one; with the same settings it
    /// goes on with the increment it was given.
    #[test]
    fn a_resumed_path_keeps_to_its_own_max_step() {
        let s = settings();
        let c = StepControl::resumed(&s, 1.0, 0.3, 0.035);
        assert_eq!(c.propose(), Some(0.3 + 0.035));
        let lower = SolverSettings {
            max_step: 0.01,
            ..settings()
        };
        let c = StepControl::resumed(&lower, 1.0, 0.3, 0.035);
        assert_eq!(c.step(), 0.01);
        assert!((c.propose().unwrap() - 0.31).abs() < 1e-15);
    }
}
