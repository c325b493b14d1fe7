//! Plastic incompressibility on the lead SC simple cell (default mesh, over
//! the model's whole path to h/R = 1.0): with `det Fp = 1` the volume changes only elastically, so
//! (a) at every Gauss point `ln det F = p/K` (p the Kirchhoff mean stress,
//! K the bulk modulus: Hencky's volumetric law), and (b) the sphere's volume
//! change obeys `|ΔV/V| ≤ 1.01 · max |p|/K` (the factor bounds
//! `exp(|p|/K) − 1` for `|p|/K < 0.02`).

use densify_fem::newton::solve_path;
use densify_fem::tet10::Tet10;
use densify_fem::unit_cell::UnitCell;
use std::path::Path;

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn plastic_flow_changes_the_volume_only_elastically() {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models/sc_simple.toml");
    let cell = UnitCell::read(&model, None, None).unwrap();
    let mut problem = cell.problem().unwrap();
    let v0 = problem.reference_volume();
    let mut checked = 0;
    let (mut worst_identity, mut worst_ratio, mut max_dv): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut max_eps_p: f64 = 0.0;
    let out = solve_path(
        &mut problem,
        &|x| cell.offsets(x),
        cell.x_end,
        &cell.solver,
        &mut |rec, p, st| {
            let k = p.model.bulk;
            let mut p_max: f64 = 0.0;
            for ((el, conn), s) in p.elements.iter().zip(&p.connectivity).zip(&st.states) {
                let ue = conn.map(|n| [st.u[3 * n], st.u[3 * n + 1], st.u[3 * n + 2]]);
                let r = Tet10::response(el, &p.model, &ue, s, false).unwrap();
                for (g, tau) in r.tau.iter().enumerate() {
                    let j = el.deformation_gradient(g, &ue).determinant();
                    let pm = tau.trace() / 3.0;
                    worst_identity = worst_identity.max((j.ln() - pm / k).abs());
                    p_max = p_max.max(pm.abs());
                }
            }
            let dv = (rec.volume / v0 - 1.0).abs();
            assert!(p_max / k < 0.02, "{}", p_max / k);
            worst_ratio = worst_ratio.max(dv / (p_max / k));
            max_dv = max_dv.max(dv);
            max_eps_p = max_eps_p.max(rec.max_eps_p);
            checked += 1;
        },
    );
    assert!(
        out.stop == densify_fem::newton::Stop::Completed,
        "{}",
        out.stop
    );
    println!(
        "{checked} states to h/R = {}: max eps_p {max_eps_p:.3}, max |dV/V| {max_dv:.2e}, \
         max |dV/V| / (max|p|/K) {worst_ratio:.3}, max |ln J - p/K| {worst_identity:.1e}",
        cell.x_end
    );
    assert!(cell.x_end >= 1.0, "the model runs the paper's range");
    assert!(max_eps_p > 0.3, "plastic flow expected: {max_eps_p}");
    assert!(worst_identity < 1e-9, "{worst_identity}");
    assert!(worst_ratio <= 1.01, "{worst_ratio}");
}
