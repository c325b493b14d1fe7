//! MSH 4.1 sections (ASCII and binary share one reader: the cursor decides
//! how `size_t`, `int` and `double` values are read).

use super::cursor::Cursor;
use super::{
    element_shape, read_physical_names, MshError, Physicals, Raw, RawElement, SUPPORTED_TYPES,
};

/// Read the sections after `$MeshFormat`'s `4.1 <type> 8`.
pub(super) fn read(c: &mut Cursor, binary: bool) -> Result<Raw, MshError> {
    c.binary = binary;
    if binary {
        c.start_binary_data()?;
        let one = c.int("endianness check")?;
        if one != 1 {
            return Err(c.error(format!(
                "binary endianness check is {one}, not 1 (big-endian file?)"
            )));
        }
    }
    c.expect("$EndMeshFormat")?;
    let mut raw = Raw::default();
    while !c.at_end() {
        let at = c.here();
        match c.token("section name")? {
            "$PhysicalNames" => read_physical_names(c, &mut raw)?,
            "$Entities" => entities(c, &mut raw)?,
            "$Nodes" => nodes(c, &mut raw)?,
            "$Elements" => elements(c, &mut raw)?,
            s if s.starts_with('$') => c.skip_section(&s[1..])?,
            s => {
                return Err(c.error_at(
                    at,
                    format!("expected a section such as `$Nodes`, found `{s}`"),
                ))
            }
        }
    }
    Ok(raw)
}

/// `$Entities`: the physical tags of every point, curve, surface and volume.
fn entities(c: &mut Cursor, raw: &mut Raw) -> Result<(), MshError> {
    c.start_binary_data()?;
    let counts = [
        c.count("numPoints", 5)?,
        c.count("numCurves", 5)?,
        c.count("numSurfaces", 5)?,
        c.count("numVolumes", 5)?,
    ];
    for (dim, &n) in counts.iter().enumerate() {
        for _ in 0..n {
            let tag = c.int("entityTag")?;
            for _ in 0..if dim == 0 { 3 } else { 6 } {
                c.real("entity coordinates")?;
            }
            let nphys = c.count("numPhysicalTags", 1)?;
            let phys = (0..nphys)
                .map(|_| c.int("physicalTag"))
                .collect::<Result<Vec<_>, _>>()?;
            if dim > 0 {
                let nb = c.count("numBoundingEntities", 1)?;
                for _ in 0..nb {
                    c.int("boundingEntityTag")?;
                }
            }
            raw.entities.insert((dim as i32, tag), phys);
        }
    }
    c.expect("$EndEntities")
}

/// `$Nodes`: blocks of node tags followed by their coordinates.
fn nodes(c: &mut Cursor, raw: &mut Raw) -> Result<(), MshError> {
    c.start_binary_data()?;
    let at = c.here();
    let blocks = c.count("numEntityBlocks", 4)?;
    let total = c.count("numNodes", 4)?;
    c.size("minNodeTag")?;
    c.size("maxNodeTag")?;
    raw.nodes.reserve(total);
    for _ in 0..blocks {
        let dim = c.int("entityDim")?;
        c.int("entityTag")?;
        let parametric = c.int("parametric")?;
        let n = c.count("numNodesInBlock", 4)?;
        let tags = (0..n)
            .map(|_| Ok((c.here(), c.size("nodeTag")?)))
            .collect::<Result<Vec<_>, MshError>>()?;
        let extra = if parametric == 1 { dim.clamp(0, 3) } else { 0 };
        for (offset, tag) in tags {
            let x = [c.real("x")?, c.real("y")?, c.real("z")?];
            for _ in 0..extra {
                c.real("parametric coordinate")?;
            }
            raw.nodes.push((tag, x, offset));
        }
    }
    if raw.nodes.len() != total {
        let msg = format!(
            "`numNodes` = {total}, but the blocks hold {}",
            raw.nodes.len()
        );
        return Err(c.error_at(at, msg));
    }
    raw.seen_nodes = true;
    c.expect("$EndNodes")
}

/// `$Elements`: blocks of one element type on one entity.
fn elements(c: &mut Cursor, raw: &mut Raw) -> Result<(), MshError> {
    c.start_binary_data()?;
    let at = c.here();
    let blocks = c.count("numEntityBlocks", 4)?;
    let total = c.count("numElements", 2)?;
    c.size("minElementTag")?;
    c.size("maxElementTag")?;
    let before = raw.elements.len();
    for _ in 0..blocks {
        let block_at = c.here();
        let dim = c.int("entityDim")?;
        let entity = c.int("entityTag")?;
        let etype = c.int("elementType")?;
        let shape = element_shape(etype).filter(|s| s.0 == dim).ok_or_else(|| {
            c.error_at(
                block_at,
                format!("`elementType` = {etype} on a {dim}-D entity is not supported; supported: {SUPPORTED_TYPES}"),
            )
        })?;
        let n = c.count("numElementsInBlock", 1 + shape.1)?;
        for _ in 0..n {
            let offset = c.here();
            c.size("elementTag")?;
            let mut nodes = [0u64; 10];
            for slot in nodes.iter_mut().take(shape.1) {
                *slot = c.size("nodeTag")?;
            }
            raw.elements.push(RawElement {
                etype,
                offset,
                physicals: Physicals::Entity(entity),
                nodes,
            });
        }
    }
    let read = raw.elements.len() - before;
    if read != total {
        return Err(c.error_at(
            at,
            format!("`numElements` = {total}, but the blocks hold {read}"),
        ));
    }
    raw.seen_elements = true;
    c.expect("$EndElements")
}
