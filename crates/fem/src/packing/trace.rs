//! A Newton trace of a packing run (`densify mdem compaction --newton-trace
//! FILE`): one line per evaluation, to find out why an increment does not
//! converge.
//!
//! Each line (columns in the header) gives, for the evaluation at the load
//! `t`:
//! * `res`: `‖R‖`, N; `net` and `net_sphere`: the largest net residual
//!   force on one sphere (the sum of its equations' residuals per axis),
//!   which a rigid translation of that sphere removes, and its sphere;
//!   `local`: the largest residual norm of one sphere after its net force is
//!   spread over its equations, i.e. what deformation must remove;
//! * `active`, `entered`, `left`, `switched`: slave points with a penetration,
//!   and those that entered, left or changed their master face since the
//!   previous evaluation (the contact's active set);
//! * `plastic`, `flips`: Gauss points whose εp grows in this increment, and
//!   those that changed between loading and not since the previous
//!   evaluation;
//! * `du_max`, `du_sphere`: the largest nodal displacement change since the
//!   previous evaluation / R̄ and its sphere; `dc_max`: the largest change of a
//!   sphere's pin-`A` displacement / R̄ (its translation);
//! * `gmres`: GMRES iterations of the coupled solves since the previous
//!   evaluation (the correction that led here; [`super::coupled`]);
//! * `neg_pivots`: negative pivots of the held coupled factor (the factor
//!   that proposed the correction that led here), the tangent's negative
//!   eigenvalues (with the stabilisation and the continuation, without
//!   the translation shift; [`crate::solve::linear::LinearSolver::negative_pivots`]);
//!   empty without one;
//! * `switches`: the first four points that changed their master face, as
//!   `i-j:pass/slave face/point:old>new`.
//!
//! The lines are diagnostics, not results: nothing reads them back.

use super::model::Sphere;
use crate::assembly::{Evaluation, Problem};
use crate::return_map::PlasticState;
use std::collections::HashMap;
use std::io::Write;

/// The contact's active set: `((pair i, j), (pass, slave face, point)) →
/// master face`.
pub type ActiveSet = HashMap<((usize, usize), (usize, usize, usize)), usize>;

/// The trace's writer and what the previous evaluation left.
pub struct NewtonTrace {
    out: Box<dyn Write + Send + Sync>,
    evaluations: usize,
    previous: Option<(Vec<f64>, ActiveSet, Vec<bool>)>,
    /// GMRES iterations counted at the previous evaluation.
    gmres: usize,
}

impl NewtonTrace {
    /// A trace into `out`, its header written.
    pub fn new(mut out: Box<dyn Write + Send + Sync>) -> std::io::Result<Self> {
        writeln!(
            out,
            "eval,t,tangent,res,net,net_sphere,local,active,entered,left,switched,plastic,flips,du_max,du_sphere,dc_max,gmres,neg_pivots,switches"
        )?;
        Ok(Self {
            out,
            evaluations: 0,
            previous: None,
            gmres: 0,
        })
    }

    /// The line of one evaluation `e` at `(t, u)` from the Gauss-point
    /// states `old`, with the contact's active set `active` and the GMRES
    /// iterations so far `gmres`. Write errors end the trace silently (it is
    /// a diagnostic).
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &mut self,
        problem: &Problem,
        spheres: &[Sphere],
        r_bar: f64,
        t: f64,
        u: &[f64],
        old: &[[PlasticState; 4]],
        e: &Evaluation,
        active: ActiveSet,
        gmres: usize,
        negative_pivots: Option<usize>,
        tangent: bool,
    ) {
        self.evaluations += 1;
        let res = crate::assembly::norm(&e.residual);
        let (mut net, mut net_sphere, mut local) = (0.0_f64, 0, 0.0_f64);
        let mut du = (0.0_f64, 0);
        let mut dc = 0.0_f64;
        for (s, sp) in spheres.iter().enumerate() {
            let mut seen = std::collections::BTreeMap::new();
            for n in sp.nodes.clone() {
                for k in 0..3 {
                    if let Some(eq) = problem.dofs.equation(3 * n + k) {
                        seen.entry(eq).or_insert(k);
                    }
                }
            }
            let mut f = [0.0; 3];
            let mut count = [0usize; 3];
            for (&eq, &k) in &seen {
                f[k] += e.residual[eq];
                count[k] += 1;
            }
            let norm = f.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm > net {
                (net, net_sphere) = (norm, s);
            }
            let rest: f64 = seen
                .iter()
                .map(|(&eq, &k)| (e.residual[eq] - f[k] / count[k].max(1) as f64).powi(2))
                .sum();
            local = local.max(rest.sqrt());
            if let Some((pu, _, _)) = &self.previous {
                for n in sp.nodes.clone() {
                    let d = (0..3)
                        .map(|k| (u[3 * n + k] - pu[3 * n + k]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    if d > du.0 {
                        du = (d, s);
                    }
                }
                let a = sp.pins.a;
                let d = (0..3)
                    .map(|k| (u[3 * a + k] - pu[3 * a + k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                dc = dc.max(d);
            }
        }
        let plastic: Vec<bool> = e
            .states
            .iter()
            .zip(old)
            .flat_map(|(new, old)| (0..4).map(move |q| new[q].eps_p > old[q].eps_p))
            .collect();
        let (mut entered, mut left, mut switched, mut flips) = (0, 0, 0, 0);
        let mut switches = Vec::new();
        if let Some((_, pa, pp)) = &self.previous {
            for (key, face) in &active {
                match pa.get(key) {
                    None => entered += 1,
                    Some(f) if f != face => {
                        switched += 1;
                        let ((i, j), (p, sf, q)) = key;
                        switches.push((format!("{i}-{j}:{p}/{sf}/{q}:{f}>{face}"), *key));
                    }
                    _ => {}
                }
            }
            switches.sort_by_key(|(_, k)| *k);
            left = pa.keys().filter(|k| !active.contains_key(k)).count();
            flips = plastic.iter().zip(pp).filter(|(a, b)| a != b).count();
        }
        let _ = writeln!(
            self.out,
            "{},{t:.9},{},{res:.4e},{net:.4e},{net_sphere},{local:.4e},{},{entered},{left},{switched},{},{flips},{:.3e},{},{:.3e},{},{},{}",
            self.evaluations,
            u8::from(tangent),
            active.len(),
            plastic.iter().filter(|&&p| p).count(),
            du.0 / r_bar,
            du.1,
            dc / r_bar,
            gmres - self.gmres,
            negative_pivots.map_or(String::new(), |n| n.to_string()),
            switches
                .iter()
                .take(4)
                .map(|(s, _)| s.as_str())
                .collect::<Vec<_>>()
                .join(" "),
        );
        let _ = self.out.flush();
        self.previous = Some((u.to_vec(), active, plastic));
        self.gmres = gmres;
    }
}
