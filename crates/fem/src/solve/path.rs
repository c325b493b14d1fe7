//! The load path: follow `t` from 0 to `t_end` in increments, each solved by
//! [`super::newton`], and record every converged state.
//!
//! The load parameter `t` (for the unit cells `t = h/R`) sets the plane
//! offsets; what else a model does at a load level and records per step is
//! its [`PathModel`] ([`MovingPlanes`]: planes at `offsets(t)`, nothing
//! else).
//!
//! # Algorithm ([`follow_path`])
//! 1. Propose `t_{n+1}` ([`super::stepping`]), predict `u` and the model's
//!    extra unknowns by the Lagrange polynomial of degree `predictor_order`
//!    through the last converged states (1: `u = u_n + (Δt/Δt_prev)(u_n −
//!    u_{n−1})`, linear extrapolation), set the load
//!    ([`PathModel::set_load`]), and continue each Gauss point's plastic flow
//!    along the previous increment (`flow_continuation`;
//!    [`crate::return_map`], "Flow continuation"), which makes the return
//!    second order on turning strain paths. The first increment has no
//!    history: its predictor is the model's ([`PathModel::first_predictor`],
//!    e.g. a packing's affine motion), else the body at rest.
//! 2. Newton from the predictor ([`super::newton`]), its factorisations in
//!    `factor_precision` on the first attempt at an increment and in `f64`
//!    on every retry.
//! 3. On convergence stop if the model refuses the state
//!    ([`PathModel::admissible`]), else commit `u`, the extra unknowns, the
//!    Gauss-point states, the step record and the model's
//!    ([`PathModel::record`]), show them to the observer (with the model's
//!    displacement, [`PathModel::displacement`]), and let
//!    [`super::stepping`] grow the next increment.
//! 4. On failure (too many iterations, a non-finite residual, an inverted
//!    element, a singular tangent) drop the factorisation, tell the caller
//!    ([`PathHooks`]), halve the increment and retry from step 1; below
//!    `min_step` stop with the load back at the last converged level,
//!    keeping every converged step, and report why.

use super::linear::FactorPrecision;
use super::linear::LinearSolver;
use super::newton::{Equations, Newton, Timings};
use super::settings::SolverSettings;
use super::stepping::{StepControl, Stop};
use crate::assembly::{Evaluation, Problem};
use crate::contact::PlaneContact;
use crate::return_map::PlasticState;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::time::Instant;

/// Converged displacement and Gauss-point states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Global displacement, 3 per node (zero on eliminated DOFs), mm.
    pub u: Vec<f64>,
    pub states: Vec<[PlasticState; 4]>,
}

impl State {
    /// The undeformed state of `problem`: no displacement, virgin Gauss points.
    pub fn at_rest(problem: &Problem) -> Self {
        Self {
            u: vec![0.0; 3 * problem.nodes.len()],
            states: vec![[PlasticState::default(); 4]; problem.elements.len()],
        }
    }
}

/// Where a path stands after a converged increment, enough to go on from
/// there as if it had not stopped ([`follow_path_from`]): the load level and
/// the next increment of the control, the converged state and extra
/// unknowns, the earlier converged states the predictor extrapolates from,
/// and the model's own memory ([`PathModel::memory`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Resume {
    pub t: f64,
    /// The next attempt's increment ([`StepControl::step`]).
    pub dt: f64,
    pub state: State,
    pub extra: Vec<f64>,
    /// `(t, u, extra)` of the converged states before this one, oldest first.
    pub history: Vec<(f64, Vec<f64>, Vec<f64>)>,
    /// [`PathModel::memory`] at this state.
    pub model: serde_json::Value,
}

/// One converged increment.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StepRecord {
    /// Load parameter at the end of the increment.
    pub t: f64,
    /// Newton iterations of the converged attempt.
    pub iterations: usize,
    /// `‖R‖` at each iteration of the converged attempt.
    pub residuals: Vec<f64>,
    /// Failed attempts before this one (cut-backs).
    pub cutbacks: usize,
    /// The tried load and the reason of each failed attempt before this one.
    pub rejected: Vec<(f64, String)>,
    /// Factorizations that fell back from `LDLᵀ` to LU (a zero pivot).
    pub lu_fallbacks: usize,
    /// Per plane: reaction, max penetration, active points.
    pub planes: Vec<PlaneContact>,
    /// Largest equivalent plastic strain at a Gauss point.
    pub max_eps_p: f64,
    /// Current volume of the body, mm³.
    pub volume: f64,
}

/// Result of [`solve_path`].
#[derive(Debug, Clone)]
pub struct PathOutcome {
    pub steps: Vec<StepRecord>,
    pub stop: Stop,
    pub state: State,
    /// Newton iterations over all attempts, including failed ones.
    pub total_iterations: usize,
    pub timings: Timings,
}

impl PathOutcome {
    /// A path that could not start, for `reason`.
    fn not_started(state: State, reason: String) -> Self {
        Self {
            steps: Vec::new(),
            stop: Stop::Failed { t: 0.0, reason },
            state,
            total_iterations: 0,
            timings: Timings::default(),
        }
    }
}

/// What a path starts from: the body at rest and the linear solver with its
/// symbolic analysis; the outcome to return when the analysis fails.
fn path_start(problem: &Problem) -> Result<(State, LinearSolver), Box<PathOutcome>> {
    let state = State::at_rest(problem);
    match LinearSolver::new(problem) {
        Ok(solver) => Ok((state, solver)),
        Err(reason) => Err(Box::new(PathOutcome::not_started(state, reason))),
    }
}

/// A model the path driver follows: the equations at every load level
/// ([`Equations`]: the residual, the tangent and its solves, the extra
/// unknowns), how the load sets them, and what a converged state records.
pub trait PathModel: Equations {
    /// What a converged step records besides its [`StepRecord`].
    type Record;

    /// Put the load at level `t` (the planes' offsets) with the extra
    /// unknowns `extra`.
    fn set_load(&mut self, t: f64, extra: &[f64]);

    /// The record of the converged iterate `(u, extra)` whose evaluation is
    /// `eval`.
    fn record(&mut self, u: &[f64], extra: &[f64], eval: &Evaluation) -> Self::Record;

    /// Whether the converged state of `record` lies where the model holds
    /// (`Err`: why not). The path then ends before that state with
    /// [`Stop::Refused`], keeping the states before it (its outcome's state
    /// and the last checkpoint are the last accepted state's; the model's
    /// own memory, which [`Self::record`] updated, is the refused state's,
    /// and nothing goes on from it). Default: every state.
    fn admissible(&self, record: &Self::Record) -> Result<(), String> {
        let _ = record;
        Ok(())
    }

    /// The predictor of the first increment, to the load `t`, which has no
    /// converged history to extrapolate (`None`: the body at rest).
    fn first_predictor(&self, t: f64) -> Option<Vec<f64>> {
        let _ = t;
        None
    }

    /// See the predictor `u` of the attempt at the load just set, before
    /// Newton starts from it (a packing anchors its drag there).
    fn predicted(&mut self, u: &[f64]) {
        let _ = u;
    }

    /// After a converged solve at `u`: whether the model moved the anchor of
    /// a regularising force to `u` (a packing's drag) and wants the
    /// equations solved again from there, so that the force relaxes away
    /// (a proximal-point iteration). Never by default.
    fn reanchor(&mut self, u: &[f64]) -> bool {
        let _ = u;
        false
    }

    /// The displacement an observer sees and the path returns for the
    /// converged `(u, extra)`, when it is not `u` itself.
    fn displacement(&self, u: &[f64], extra: &[f64]) -> Option<Vec<f64>> {
        let _ = (u, extra);
        None
    }

    /// What the model remembers of the converged states besides `(u,
    /// extra)` and the Gauss points (a packing's contact faces and drag
    /// anchors), for a [`Resume`]. Nothing by default.
    fn memory(&self) -> serde_json::Value {
        serde_json::Value::Null
    }

    /// Take back the [`Self::memory`] of a [`Resume`]; an error names what
    /// does not fit this model.
    fn restore(&mut self, memory: &serde_json::Value) -> Result<(), String> {
        let _ = memory;
        Ok(())
    }
}

/// What sees every converged step's [`Resume`] (to write a checkpoint).
pub type Checkpointer<'o> = dyn FnMut(&Resume) + 'o;

/// What sees every rejected attempt as it happens, before the retry or the
/// stop: the model, the load the attempt tried and why it failed.
pub type OnRejected<'o, M> = dyn FnMut(&M, f64, &str) + 'o;

/// What a path tells its caller besides the converged steps its
/// [`Observer`] sees; each hook is optional ([`Default`]: none).
pub struct PathHooks<'h, M: ?Sized> {
    /// Every converged step's [`Resume`]; without it none is built.
    pub checkpoint: Option<&'h mut Checkpointer<'h>>,
    /// Every rejected attempt (progress through long increments, whose
    /// cut-backs the [`StepRecord`] reports only once one converges).
    pub rejected: Option<&'h mut OnRejected<'h, M>>,
}

impl<M: ?Sized> Default for PathHooks<'_, M> {
    fn default() -> Self {
        Self {
            checkpoint: None,
            rejected: None,
        }
    }
}

/// What sees every converged step: its record, the model's record `R`, the
/// problem and the state.
pub type Observer<'o, R> = dyn FnMut(&StepRecord, &R, &Problem, &State) + 'o;

/// Follow the load of `model` from 0 to `t_end` (module docs); `observer`
/// sees every converged step with the model's record.
pub fn follow_path<M: PathModel + ?Sized>(
    model: &mut M,
    t_end: f64,
    settings: &SolverSettings,
    observer: &mut Observer<'_, M::Record>,
) -> PathOutcome {
    follow_path_from(model, t_end, settings, observer, None, PathHooks::default())
}

/// [`follow_path`] from the converged state `resume` of an earlier run of
/// the same model and settings (`None`: from the start), telling `hooks`
/// of every converged step's [`Resume`] and every rejected attempt. A
/// resumed path repeats the uninterrupted one bit for bit; its outcome
/// holds the steps after the resumed state only.
pub fn follow_path_from<M: PathModel + ?Sized>(
    model: &mut M,
    t_end: f64,
    settings: &SolverSettings,
    observer: &mut Observer<'_, M::Record>,
    resume: Option<Resume>,
    mut hooks: PathHooks<'_, M>,
) -> PathOutcome {
    let started = Instant::now();
    let (mut state, solver) = match path_start(model.problem()) {
        Ok(start) => start,
        Err(outcome) => return *outcome,
    };
    let mut newton = Newton::new(settings, solver, model.problem());
    let mut rejected = Vec::new();
    let mut extra = vec![0.0; model.extra_unknowns()];
    let mut steps = Vec::new();
    let mut control = StepControl::new(settings, t_end);
    // The last converged states before the current one: (t, u, extra).
    let mut history: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::new();
    if let Some(r) = resume {
        let fits = r.state.u.len() == state.u.len()
            && r.state.states.len() == state.states.len()
            && r.extra.len() == extra.len()
            && r.history
                .iter()
                .all(|(_, u, x)| u.len() == state.u.len() && x.len() == extra.len());
        let restored = if fits {
            model.restore(&r.model)
        } else {
            Err(format!(
                "the resumed state has {} displacements and {} elements, the model {} and {}",
                r.state.u.len(),
                r.state.states.len(),
                state.u.len(),
                state.states.len()
            ))
        };
        if let Err(reason) = restored {
            return PathOutcome::not_started(state, format!("resume: {reason}"));
        }
        control = StepControl::resumed(settings, t_end, r.t, r.dt);
        (state, extra, history) = (r.state, r.extra, r.history);
        model.set_load(r.t, &extra);
    }
    let stop = loop {
        let Some(t_next) = control.propose() else {
            break Stop::Completed;
        };
        let t = control.t;
        let step = t_next - t;
        let order = settings.predictor_order;
        let first = history.is_empty().then(|| model.first_predictor(t_next));
        let u_pred = match first.flatten() {
            Some(u) => u,
            None => extrapolate(
                &history
                    .iter()
                    .map(|(t, u, _)| (*t, &u[..]))
                    .collect::<Vec<_>>(),
                (t, &state.u),
                t_next,
                order,
            ),
        };
        let extra_pred = extrapolate(
            &history
                .iter()
                .map(|(t, _, x)| (*t, &x[..]))
                .collect::<Vec<_>>(),
            (t, &extra),
            t_next,
            order,
        );
        model.set_load(t_next, &extra_pred);
        model.predicted(&u_pred);
        newton.solver.precision = attempt_precision(settings, control.cutbacks);
        let ratio = history.last().map(|(t_prev, _, _)| (t - t_prev) / step);
        let start = starting_states(model.problem(), &state.states, settings, ratio);
        let solved = start.and_then(|start| {
            let mut c = newton.solve(model, u_pred, extra_pred, &start)?;
            while model.reanchor(&c.u) {
                let again = newton.solve(model, c.u.clone(), c.extra.clone(), &start)?;
                c = c.then(again);
            }
            Ok(c)
        });
        match solved {
            Ok(c) => {
                let factorizations = c.factorizations;
                let model_record = model.record(&c.u, &c.extra, &c.eval);
                if let Err(reason) = model.admissible(&model_record) {
                    model.set_load(t, &extra);
                    break Stop::Refused { t: t_next, reason };
                }
                let record = StepRecord {
                    t: t_next,
                    iterations: c.residuals.len() - 1,
                    residuals: c.residuals,
                    cutbacks: control.cutbacks,
                    rejected: std::mem::take(&mut rejected),
                    lu_fallbacks: c.lu_fallbacks,
                    max_eps_p: c.eval.max_eps_p(),
                    planes: c.eval.planes,
                    volume: c.eval.volume,
                };
                history.push((
                    t,
                    std::mem::replace(&mut state.u, c.u),
                    std::mem::replace(&mut extra, c.extra),
                ));
                if history.len() > 2 {
                    history.remove(0);
                }
                state.states = c.eval.states;
                match model.displacement(&state.u, &extra) {
                    None => observer(&record, &model_record, model.problem(), &state),
                    Some(u) => {
                        let shown = State {
                            u,
                            states: state.states.clone(),
                        };
                        observer(&record, &model_record, model.problem(), &shown);
                    }
                }
                control.accept(
                    t_next,
                    record.iterations <= settings.easy_iterations
                        || factorizations <= settings.easy_factorizations,
                );
                steps.push(record);
                if let Some(write) = hooks.checkpoint.as_deref_mut() {
                    write(&Resume {
                        t: control.t,
                        dt: control.step(),
                        state: state.clone(),
                        extra: extra.clone(),
                        history: history.clone(),
                        model: model.memory(),
                    });
                }
            }
            Err(reason) => {
                newton.solver.invalidate();
                rejected.push((t_next, reason.clone()));
                if let Some(tell) = hooks.rejected.as_deref_mut() {
                    tell(&*model, t_next, &reason);
                }
                if let Err(stop) = control.reject(t_next, &reason) {
                    model.set_load(t, &extra);
                    break stop;
                }
            }
        }
    };
    if let Some(u) = model.displacement(&state.u, &extra) {
        state.u = u;
    }
    newton.timings.total = started.elapsed().as_secs_f64();
    PathOutcome {
        steps,
        stop,
        state,
        total_iterations: newton.iterations,
        timings: Timings {
            factorizations: newton.factorizations,
            ..newton.timings
        },
    }
}

/// The model of a body between planes that move with the load and nothing
/// else (every unit cell whose rigid modes the symmetry planes remove; a
/// test's cube): the plane offsets at `t` are `offsets(t)`, no extra
/// unknowns, nothing recorded besides the [`StepRecord`].
pub struct MovingPlanes<'a> {
    pub problem: &'a mut Problem,
    pub offsets: &'a dyn Fn(f64) -> Vec<f64>,
}

impl Equations for MovingPlanes<'_> {
    fn problem(&self) -> &Problem {
        self.problem
    }
}

impl PathModel for MovingPlanes<'_> {
    type Record = ();

    fn set_load(&mut self, t: f64, _extra: &[f64]) {
        set_offsets(self.problem, &(self.offsets)(t));
    }

    fn record(&mut self, _u: &[f64], _extra: &[f64], _eval: &Evaluation) {}
}

/// [`follow_path`] for [`MovingPlanes`]: `offsets(t)` gives the plane
/// offsets at `t`; `observer` sees every converged step.
pub fn solve_path(
    problem: &mut Problem,
    offsets: &dyn Fn(f64) -> Vec<f64>,
    t_end: f64,
    settings: &SolverSettings,
    observer: &mut dyn FnMut(&StepRecord, &Problem, &State),
) -> PathOutcome {
    follow_path(
        &mut MovingPlanes { problem, offsets },
        t_end,
        settings,
        &mut |record, (), problem, state| observer(record, problem, state),
    )
}

/// The factor precision of an attempt at an increment: the settings' on the
/// first attempt, `f64` on every retry after a cut-back (step 4), so that
/// an increment `f32` corrections fail to converge is retried, halved, as
/// with `f64` throughout.
fn attempt_precision(settings: &SolverSettings, cutbacks: usize) -> FactorPrecision {
    if cutbacks == 0 {
        settings.factor_precision
    } else {
        FactorPrecision::Double
    }
}

/// Step 1's flow continuation: the Gauss-point states an increment starts
/// from, given `ratio = Δtₙ/Δtₙ₊₁` of the previous increment to this one
/// (`None` for the first): [`Problem::continued_states`] by
/// `c = 1/(r (r + 2))` ([`crate::return_map`], "Flow continuation").
fn starting_states<'a>(
    problem: &Problem,
    states: &'a [[PlasticState; 4]],
    settings: &SolverSettings,
    ratio: Option<f64>,
) -> Result<Cow<'a, [[PlasticState; 4]]>, String> {
    match ratio {
        Some(r) if settings.flow_continuation => problem
            .continued_states(states, 1.0 / (r * (r + 2.0)))
            .map(Cow::Owned)
            .map_err(|e| format!("flow continuation: {e}")),
        _ => Ok(Cow::Borrowed(states)),
    }
}

/// Step 1: the Lagrange polynomial through the last converged states
/// (`history`, oldest first, then the current `(t, u)`), of degree at most
/// `order`, evaluated at `t_next`.
fn extrapolate(
    history: &[(f64, &[f64])],
    current: (f64, &[f64]),
    t_next: f64,
    order: usize,
) -> Vec<f64> {
    let k = order.min(history.len());
    let pts: Vec<(f64, &[f64])> = history[history.len() - k..]
        .iter()
        .copied()
        .chain(std::iter::once(current))
        .collect();
    let weights: Vec<f64> = (0..pts.len())
        .map(|i| {
            (0..pts.len())
                .filter(|&j| j != i)
                .map(|j| (t_next - pts[j].0) / (pts[i].0 - pts[j].0))
                .product()
        })
        .collect();
    (0..current.1.len())
        .map(|g| pts.iter().zip(&weights).map(|((_, v), w)| w * v[g]).sum())
        .collect()
}

fn set_offsets(problem: &mut Problem, offsets: &[f64]) {
    for (plane, &d) in problem.planes.iter_mut().zip(offsets) {
        plane.offset = d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The box of [`crate::testing::free_box`] pressed by its six planes at
    /// offset `0.49 − t` (its record: `t`), which refuses its first
    /// evaluation at a load above `refuse_evaluation_above` (once) and every
    /// converged state above `refuse_state_above`.
    struct PressedBox {
        problem: Problem,
        t: f64,
        refuse_evaluation_above: f64,
        refused: bool,
        refuse_state_above: f64,
    }

    impl PressedBox {
        fn new(refuse_evaluation_above: f64, refuse_state_above: f64) -> Self {
            Self {
                problem: crate::testing::free_box().0,
                t: 0.0,
                refuse_evaluation_above,
                refused: false,
                refuse_state_above,
            }
        }
    }

    impl Equations for PressedBox {
        fn problem(&self) -> &Problem {
            &self.problem
        }

        fn evaluate(
            &mut self,
            u: &[f64],
            _extra: &[f64],
            old: &[[PlasticState; 4]],
            tangent: bool,
        ) -> Result<Evaluation, String> {
            if self.t > self.refuse_evaluation_above && !self.refused {
                self.refused = true;
                return Err("refused once".into());
            }
            self.problem
                .evaluate(u, old, tangent)
                .map_err(|e| e.to_string())
        }
    }

    impl PathModel for PressedBox {
        type Record = f64;

        fn set_load(&mut self, t: f64, _extra: &[f64]) {
            self.t = t;
            set_offsets(&mut self.problem, &[0.49 - t; 6]);
        }

        fn record(&mut self, _u: &[f64], _extra: &[f64], _eval: &Evaluation) -> f64 {
            self.t
        }

        fn admissible(&self, t: &f64) -> Result<(), String> {
            if *t > self.refuse_state_above {
                return Err(format!("load {t} above {}", self.refuse_state_above));
            }
            Ok(())
        }
    }

    /// Increments of 0.01 for [`PressedBox`].
    fn steps_of_0_01() -> SolverSettings {
        SolverSettings {
            initial_step: 0.01,
            max_step: 0.01,
            landmark_spacing: 0.01,
            ..SolverSettings::default()
        }
    }

    /// Step 3: a refused state ends the path before it, at its load and
    /// with the model's reason; the states before it are kept, and the
    /// outcome's state, the observer's last one and the last checkpoint are
    /// the last accepted state.
    #[test]
    fn a_refused_state_ends_the_path_before_it() {
        let mut model = PressedBox::new(f64::INFINITY, 0.015);
        let settings = steps_of_0_01();
        let mut seen = Vec::new();
        let mut checkpoints = Vec::new();
        let outcome = follow_path_from(
            &mut model,
            0.03,
            &settings,
            &mut |r, _, _, st| seen.push((r.t, st.u.clone())),
            None,
            PathHooks {
                checkpoint: Some(&mut |r: &Resume| checkpoints.push(r.t)),
                ..Default::default()
            },
        );
        match &outcome.stop {
            Stop::Refused { t, reason } => {
                assert!((t - 0.02).abs() < 1e-12, "{t}");
                assert!(reason.contains("above 0.015"), "{reason}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(seen.len(), 1);
        assert!((seen[0].0 - 0.01).abs() < 1e-12);
        assert_eq!(outcome.steps.len(), 1);
        assert_eq!(checkpoints.len(), 1);
        assert_eq!(outcome.state.u, seen[0].1);
        assert!(seen[0].1.iter().any(|v| *v != 0.0), "the box deformed");
    }

    /// Step 4: the rejection hook hears a failed attempt when it fails,
    /// with the load the model was at, and the next converged step's record
    /// holds the same rejection; the checkpoint hook sees every converged
    /// step.
    #[test]
    fn the_hooks_hear_each_rejection_as_it_happens_and_each_converged_step() {
        let mut model = PressedBox::new(0.012, f64::INFINITY);
        let settings = steps_of_0_01();
        let heard = std::cell::RefCell::new(Vec::new());
        let mut converged = Vec::new();
        let mut checkpoints = Vec::new();
        let outcome = follow_path_from(
            &mut model,
            0.03,
            &settings,
            &mut |r, _, _, _| converged.push((r.t, heard.borrow().len())),
            None,
            PathHooks {
                checkpoint: Some(&mut |r: &Resume| checkpoints.push(r.t)),
                rejected: Some(&mut |m: &PressedBox, t, reason: &str| {
                    heard.borrow_mut().push((t, m.t, reason.to_owned()))
                }),
            },
        );
        let heard = heard.into_inner();
        assert_eq!(outcome.stop, Stop::Completed, "{:?}", outcome.stop);
        assert_eq!(heard.len(), 1, "{heard:?}");
        let (t, at, reason) = &heard[0];
        assert!((t - 0.02).abs() < 1e-12 && at == t, "{heard:?}");
        assert_eq!(reason, "refused once");
        let records: Vec<_> = outcome.steps.iter().map(|r| r.rejected.clone()).collect();
        assert_eq!(records[0], vec![], "before the refusal");
        assert_eq!(records[1], vec![(*t, reason.clone())], "{records:?}");
        // The refusal was heard before the step after it converged.
        assert_eq!(converged[0].1, 0);
        assert_eq!(converged[1].1, 1);
        let ts: Vec<f64> = outcome.steps.iter().map(|r| r.t).collect();
        assert_eq!(checkpoints, ts);
    }

    #[test]
    fn extrapolation_is_exact_for_polynomials_of_its_order() {
        // f(t) = 2 − 3t + 5t² sampled at t = 0, 0.1, 0.3; extrapolated to 0.45.
        let f = |t: f64| 2.0 - 3.0 * t + 5.0 * t * t;
        let (f0, f1, f3) = ([f(0.0)], [f(0.1)], [f(0.3)]);
        let history: [(f64, &[f64]); 2] = [(0.0, &f0), (0.1, &f1)];
        let at = |order| extrapolate(&history, (0.3, &f3), 0.45, order)[0];
        assert!((at(2) - f(0.45)).abs() < 1e-12, "quadratic");
        let linear = f3[0] + (0.15 / 0.2) * (f3[0] - f1[0]);
        assert!((at(1) - linear).abs() < 1e-12, "through the last two");
        assert_eq!(at(0), f3[0]);
        // Degree capped by the history: none yet gives the current state.
        assert_eq!(extrapolate(&[], (0.3, &f3), 0.45, 2)[0], f3[0]);
    }
}
