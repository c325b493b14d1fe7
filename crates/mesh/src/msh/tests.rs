//! Reader tests on hand-written files whose edge midpoints are known.

use super::*;
use crate::element::TET10_EDGES;

/// Corners of the reference tetrahedron and gmsh's documented TET10 edge
/// order: node 4 on (0,1), 5 (1,2), 6 (2,0), 7 (3,0), 8 (3,2), 9 (3,1).
fn gmsh_tet10_points() -> Vec<[f64; 3]> {
    let c = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let gmsh_edges = [[0, 1], [1, 2], [2, 0], [3, 0], [3, 2], [3, 1]];
    let mut p = c.to_vec();
    for [a, b] in gmsh_edges {
        p.push(std::array::from_fn(|i| 0.5 * (c[a][i] + c[b][i])));
    }
    p
}

/// MSH 4.1 ASCII: one TET10 (node tags 101..110, listed in reverse) in
/// volume 1, its bottom TRI6 (gmsh nodes 0,2,1,6,5,4) on surface 7.
fn msh41_one_tet() -> String {
    let p = gmsh_tet10_points();
    let mut s = String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
    s += "$PhysicalNames\n2\n2 3 \"bottom\"\n3 4 \"solid\"\n$EndPhysicalNames\n";
    s += "$Entities\n0 0 1 1\n7 0 0 0 1 1 0 1 3 0\n1 0 0 0 1 1 1 1 4 1 7\n$EndEntities\n";
    s += "$Nodes\n1 10 101 110\n3 1 0 10\n";
    for k in (0..10).rev() {
        s += &format!("{}\n", 101 + k);
    }
    for k in (0..10).rev() {
        s += &format!("{} {} {}\n", p[k][0], p[k][1], p[k][2]);
    }
    s += "$EndNodes\n$Elements\n2 2 1 2\n";
    s += "2 7 9 1\n1 101 103 102 107 106 105\n";
    s += "3 1 11 1\n2 101 102 103 104 105 106 107 108 109 110\n$EndElements\n";
    s
}

/// The same mesh in MSH 2.2 ASCII (physical tag first, then entity tag).
fn msh22_one_tet() -> String {
    let p = gmsh_tet10_points();
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
    s += "$PhysicalNames\n2\n2 3 \"bottom\"\n3 4 \"solid\"\n$EndPhysicalNames\n";
    s += "$Nodes\n10\n";
    for (k, x) in p.iter().enumerate() {
        s += &format!("{} {} {} {}\n", 101 + k, x[0], x[1], x[2]);
    }
    s += "$EndNodes\n$Elements\n3\n";
    s += "1 15 2 0 1 101\n";
    s += "2 9 2 3 7 101 103 102 107 106 105\n";
    s += "3 11 2 4 1 101 102 103 104 105 106 107 108 109 110\n$EndElements\n";
    s
}

fn parse(s: &str) -> Result<Mesh, MshError> {
    parse_msh(Path::new("test.msh"), s.as_bytes())
}

/// Every project edge node `4 + k` sits at the midpoint of `TET10_EDGES[k]`.
fn assert_project_order(m: &Mesh) {
    let t = m.tets[0];
    for (k, &[a, b]) in TET10_EDGES.iter().enumerate() {
        let mid: [f64; 3] = std::array::from_fn(|i| 0.5 * (m.nodes[t[a]][i] + m.nodes[t[b]][i]));
        assert_eq!(m.nodes[t[4 + k]], mid, "edge node {}", 4 + k);
    }
}

#[test]
fn msh41_ascii_is_converted_to_project_order() {
    let m = parse(&msh41_one_tet()).unwrap();
    assert_eq!((m.nodes.len(), m.tets.len(), m.tris.len()), (10, 1, 1));
    assert_project_order(&m);
    assert_eq!(m.group("solid").unwrap().dim, GroupDim::Volume);
    assert_eq!(m.group("bottom").unwrap().tag, 3);
    let face = m.surface_faces("bottom").unwrap()[0];
    assert_eq!(
        face.map(|n| m.nodes[n]),
        [0, 2, 1, 6, 5, 4].map(|k| gmsh_tet10_points()[k])
    );
}

#[test]
fn msh22_ascii_matches_msh41() {
    let a = parse(&msh41_one_tet()).unwrap();
    let b = parse(&msh22_one_tet()).unwrap();
    assert_project_order(&b);
    let coords = |m: &Mesh| m.tets[0].map(|n| m.nodes[n]);
    assert_eq!(coords(&a), coords(&b));
    assert_eq!(
        a.groups.keys().collect::<Vec<_>>(),
        b.groups.keys().collect::<Vec<_>>()
    );
}

#[test]
fn linear_tets_are_promoted_with_shared_midpoints() {
    // Two TET4 sharing the face (1,2,3): 9 distinct edges, 5 + 9 nodes.
    let s = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n5\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n5 1 1 1\n\
             $EndNodes\n$Elements\n2\n1 4 2 1 1 1 2 3 4\n2 4 2 1 1 5 3 2 4\n$EndElements\n";
    let m = parse(s).unwrap();
    assert_eq!((m.nodes.len(), m.tets.len()), (14, 2));
    assert_project_order(&m);
    assert!(m.groups.contains_key("physical_3d_1"));
}

#[test]
fn unused_nodes_are_dropped() {
    let s = msh22_one_tet().replace("$Nodes\n10\n", "$Nodes\n11\n999 7 7 7\n");
    let m = parse(&s).unwrap();
    assert_eq!(m.nodes.len(), 10);
    assert!(!m.nodes.contains(&[7.0, 7.0, 7.0]));
}

fn error_of(s: &str) -> String {
    parse(s).unwrap_err().to_string()
}

#[test]
fn truncated_file_names_the_field_and_offset() {
    let s = msh41_one_tet();
    let cut = &s[..s.find("$EndElements").unwrap() - 8];
    let e = error_of(cut);
    assert!(e.contains("test.msh: line") && e.contains("byte"), "{e}");
    assert!(e.contains("nodeTag") || e.contains("end of file"), "{e}");
}

#[test]
fn unknown_element_type_is_reported_with_its_line() {
    let e = error_of(&msh41_one_tet().replace("3 1 11 1\n", "3 1 5 1\n"));
    let line = 1 + msh41_one_tet()
        .lines()
        .position(|l| l == "3 1 11 1")
        .unwrap();
    assert!(
        e.contains("`elementType` = 5") && e.contains(&format!("line {line} ")),
        "{e}"
    );
    let bad = msh22_one_tet().replace("3 11 2 4", "3 17 2 4");
    let line = 1 + bad.lines().position(|l| l.starts_with("3 17")).unwrap();
    let e = error_of(&bad);
    assert!(
        e.contains("`elm-type` = 17") && e.contains(&format!("line {line} ")),
        "{e}"
    );
}

#[test]
fn missing_nodes_section_is_an_error() {
    let s = msh41_one_tet();
    let no_nodes = format!(
        "{}{}",
        &s[..s.find("$Nodes").unwrap()],
        &s[s.find("$Elements").unwrap()..]
    );
    assert!(error_of(&no_nodes).contains("missing `$Nodes`"));
}

#[test]
fn bad_number_and_wrong_counts_are_errors() {
    let e = error_of(&msh41_one_tet().replace("0 0 0\n$EndNodes", "0 0 x1\n$EndNodes"));
    assert!(e.contains("`z`") && e.contains("`x1`"), "{e}");
    let e = error_of(&msh41_one_tet().replace("$Elements\n2 2 1 2", "$Elements\n2 3 1 2"));
    assert!(e.contains("`numElements` = 3"), "{e}");
    let e = error_of(&msh41_one_tet().replace("109 110\n", "109 999\n"));
    assert!(e.contains("node tag 999"), "{e}");
}

#[test]
fn unsupported_versions_are_named() {
    assert!(error_of("$MeshFormat\n4.0 0 8\n$EndMeshFormat\n").contains("`4.0`"));
    assert!(error_of("$MeshFormat\n2.2 1 8\n$EndMeshFormat\n").contains("2.2 binary"));
    assert!(error_of("hello").contains("expected `$MeshFormat`"));
}

#[test]
fn unknown_sections_are_skipped() {
    let s = msh41_one_tet() + "$NodeData\n1\n\"u\"\n$EndNodeData\n";
    assert_eq!(parse(&s).unwrap().tets.len(), 1);
}

#[test]
fn binary_msh41_reads_like_ascii() {
    let ascii = parse(&msh41_one_tet()).unwrap();
    let binary = parse_msh(Path::new("b.msh"), &binary_one_tet()).unwrap();
    assert_eq!(ascii, binary);
}

/// [`msh41_one_tet`] in MSH 4.1 binary, assembled value by value after the
/// format description (size_t = 8 bytes, int = 4, double = 8).
fn binary_one_tet() -> Vec<u8> {
    let mut b: Vec<u8> = b"$MeshFormat\n4.1 1 8\n".to_vec();
    let size = |b: &mut Vec<u8>, v: u64| b.extend(v.to_le_bytes());
    let int = |b: &mut Vec<u8>, v: i32| b.extend(v.to_le_bytes());
    let real = |b: &mut Vec<u8>, v: f64| b.extend(v.to_le_bytes());
    int(&mut b, 1);
    b.extend(
        b"\n$EndMeshFormat\n$PhysicalNames\n2\n2 3 \"bottom\"\n3 4 \"solid\"\n$EndPhysicalNames\n",
    );
    b.extend(b"$Entities\n");
    [0, 0, 1, 1].into_iter().for_each(|n| size(&mut b, n));
    for (tag, phys, bound) in [(7, 3, None), (1, 4, Some(7))] {
        int(&mut b, tag);
        (0..6).for_each(|_| real(&mut b, 0.0));
        size(&mut b, 1);
        int(&mut b, phys);
        size(&mut b, bound.iter().count() as u64);
        bound.into_iter().for_each(|t| int(&mut b, t));
    }
    b.extend(b"\n$EndEntities\n$Nodes\n");
    [1, 10, 101, 110].into_iter().for_each(|n| size(&mut b, n));
    [3, 1, 0].into_iter().for_each(|n| int(&mut b, n));
    size(&mut b, 10);
    (0..10).rev().for_each(|k| size(&mut b, 101 + k));
    let p = gmsh_tet10_points();
    (0..10)
        .rev()
        .for_each(|k| p[k].iter().for_each(|&x| real(&mut b, x)));
    b.extend(b"\n$EndNodes\n$Elements\n");
    [2, 2, 1, 2].into_iter().for_each(|n| size(&mut b, n));
    [2, 7, 9].into_iter().for_each(|n| int(&mut b, n));
    size(&mut b, 1);
    [1, 101, 103, 102, 107, 106, 105]
        .into_iter()
        .for_each(|n| size(&mut b, n));
    [3, 1, 11].into_iter().for_each(|n| int(&mut b, n));
    size(&mut b, 1);
    (0..11).for_each(|k| size(&mut b, if k == 0 { 2 } else { 100 + k }));
    b.extend(b"\n$EndElements\n");
    b
}
