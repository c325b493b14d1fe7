//! The committed meshes of `fem_models/meshes/`: groups, quality and
//! volume/area against the exact sphere, and the TET10 edge-node placement.

use densify_mesh::element::TET10_EDGES;
use densify_mesh::models::{
    self, committed_levels, committed_mesh, read_manifest, MeshParams, COMMITTED_RADIUS,
};
use densify_mesh::{quality, read_msh, Level, Mesh, Model};

fn committed(model: Model, level: Level) -> Mesh {
    read_msh(committed_mesh(model, level).unwrap()).unwrap()
}

/// Volume bound per level: curved TET10 make the default mesh exact to 0.1 %.
fn volume_bound(level: Level) -> f64 {
    match level {
        Level::Coarse => 5e-3,
        Level::Default => 1e-3,
        Level::Fine => 5e-4,
    }
}

#[test]
fn committed_meshes_have_their_groups_and_pass_the_quality_check() {
    for model in Model::ALL {
        for &level in committed_levels(model) {
            let m = committed(model, level);
            let names: Vec<&str> = m.groups.keys().map(String::as_str).collect();
            let mut want = model.groups().to_vec();
            want.sort_unstable();
            assert_eq!(names, want, "{model:?} {level:?}");
            let r = quality::check(&m);
            let e = r.errors(model, COMMITTED_RADIUS);
            let (lo, hi) = r.scaled_jacobian_range();
            println!(
                "{} {}: {} nodes, {} TET10, {} TRI6, volume error {:.2e}, sphere area error {:.2e}, \
                 plane area error {:?}, scaled Jacobian {lo:.3}..{hi:.3}",
                model.name(), level.name(), r.nodes, r.tets, r.tris, e.volume, e.sphere_area, e.plane_area
            );
            r.validate(0.1).unwrap();
            assert!(
                e.volume.abs() < volume_bound(level),
                "{model:?} {level:?} {e:?}"
            );
            assert!(
                e.sphere_area.abs() < 2.0 * volume_bound(level),
                "{model:?} {level:?} {e:?}"
            );
            assert!(
                e.plane_area.unwrap_or(0.0).abs() < 2.0 * volume_bound(level),
                "{e:?}"
            );
        }
    }
}

#[test]
fn committed_meshes_match_the_manifest() {
    let manifest = read_manifest().unwrap();
    // Exactly one entry per committed mesh, in `regenerate`'s order.
    let want: Vec<(Model, Level)> = Model::ALL
        .into_iter()
        .flat_map(|m| committed_levels(m).iter().map(move |&l| (m, l)))
        .collect();
    let have: Vec<(Model, Level)> = manifest.meshes.iter().map(|e| (e.model, e.level)).collect();
    assert_eq!(have, want);
    for entry in &manifest.meshes {
        assert_eq!(
            entry.file,
            format!("{}_{}.msh", entry.model.name(), entry.level.name())
        );
        assert_eq!(entry.radius, COMMITTED_RADIUS, "{}", entry.file);
        let m = committed(entry.model, entry.level);
        assert_eq!(
            (m.nodes.len(), m.tets.len()),
            (entry.nodes, entry.tets),
            "{}",
            entry.file
        );
        for (name, &n) in &entry.groups {
            assert_eq!(m.groups[name].elements.len(), n, "{} {name}", entry.file);
        }
    }
}

#[test]
fn edge_nodes_sit_near_their_own_edge_midpoint() {
    // Independent of the ordering tables' source: on gmsh's curved mesh,
    // project node 4+k must be closer to the midpoint of TET10_EDGES[k]
    // than to any other edge midpoint of its element.
    let m = committed(Model::EighthSphere, Level::Default);
    for t in &m.tets {
        let mid = |[a, b]: [usize; 2]| -> [f64; 3] {
            std::array::from_fn(|i| 0.5 * (m.nodes[t[a]][i] + m.nodes[t[b]][i]))
        };
        for (k, &e) in TET10_EDGES.iter().enumerate() {
            let d = |p: [f64; 3]| {
                (0..3)
                    .map(|i| (m.nodes[t[4 + k]][i] - p[i]).powi(2))
                    .sum::<f64>()
            };
            let own = d(mid(e));
            assert!(
                TET10_EDGES.iter().all(|&o| o == e || d(mid(o)) > own),
                "edge {k}"
            );
        }
    }
}

#[test]
fn eighth_sphere_planes_and_surface_are_where_they_should_be() {
    let m = committed(Model::EighthSphere, Level::Default);
    for (g, axis) in [("sym_x", 0), ("sym_y", 1), ("sym_z", 2)] {
        assert!(
            m.surface_nodes(g)
                .unwrap()
                .iter()
                .all(|&n| m.nodes[n][axis].abs() < 1e-9),
            "{g}"
        );
    }
    for n in m.surface_nodes("surface").unwrap() {
        let r = m.nodes[n].iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(
            (r - COMMITTED_RADIUS).abs() < 1e-6,
            "node {n} at r = {r}: not curved onto the sphere"
        );
    }
}

#[test]
fn load_uses_the_committed_coarse_eighth_sphere() {
    // At R = 2 gmsh itself makes another mesh (378 TET10 with 4.15.2), so
    // equal counts show the committed R = 5 file was scaled, without gmsh.
    let c = committed(Model::EighthSphere, Level::Coarse);
    let m = models::load(Model::EighthSphere, &MeshParams::new(2.0, Level::Coarse)).unwrap();
    assert_eq!((m.nodes.len(), m.tets.len()), (c.nodes.len(), c.tets.len()));
    let (_, hi) = m.bounding_box().unwrap();
    assert!(hi.iter().all(|&h| (h - 2.0).abs() < 1e-9), "{hi:?}");
}
