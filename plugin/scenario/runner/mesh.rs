//! Triangle meshes for world-space obstacles, read from Wavefront OBJ files: the subset of
//! `v x y z` vertex lines and `f a b c …` face lines (polygons are fanned into triangles;
//! `a/b/c` forms use the vertex index; negative indices count from the end, as in OBJ). Other
//! lines (normals, texture coordinates, groups, materials, comments) are ignored.

use crate::rig::gate;
use std::path::Path;

/// Most vertices or triangles a mesh obstacle may have (a larger file is refused).
pub const MAX_MESH_ELEMENTS: usize = 1_000_000;

/// A triangle mesh in the file's coordinates \[m\].
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions \[m\].
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// The OBJ line (from 1) of each vertex, for errors found after parsing.
    pub vertex_lines: Vec<usize>,
}

/// Parses OBJ `text` (a leading UTF-8 byte-order mark skipped; `\n` or `\r\n` line ends);
/// errors name the line.
pub fn parse_obj(text: &str) -> Result<TriangleMesh, String> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut vertices = Vec::new();
    let mut vertex_lines = Vec::new();
    let mut triangles = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let at = |m: String| format!("line {}: {m}", n + 1);
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    let t = it.next().ok_or_else(|| at("a vertex needs x y z".into()))?;
                    *c = t
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| at(format!("`{t}` is not a finite number")))?;
                    gate::scalar(*c).map_err(&at)?;
                }
                vertices.push(p);
                vertex_lines.push(n + 1);
            }
            Some("f") => {
                let mut idx = Vec::new();
                for t in it {
                    let first = t.split('/').next().unwrap_or("");
                    let i: i64 = first
                        .parse()
                        .map_err(|_| at(format!("`{t}` is not a vertex index")))?;
                    let k = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        vertices.len() as i64 + i
                    } else {
                        -1
                    };
                    if k < 0 || k >= vertices.len() as i64 {
                        return Err(at(format!(
                            "vertex index {i} outside the {} vertices read so far",
                            vertices.len()
                        )));
                    }
                    idx.push(k as u32);
                }
                if idx.len() < 3 {
                    return Err(at("a face needs at least 3 vertices".into()));
                }
                for w in 1..idx.len() - 1 {
                    triangles.push([idx[0], idx[w], idx[w + 1]]);
                }
            }
            _ => {}
        }
        if vertices.len() > MAX_MESH_ELEMENTS || triangles.len() > MAX_MESH_ELEMENTS {
            return Err(at(format!(
                "more than {MAX_MESH_ELEMENTS} vertices or triangles"
            )));
        }
    }
    if triangles.is_empty() {
        return Err("no faces (`f` lines)".into());
    }
    Ok(TriangleMesh {
        vertices,
        triangles,
        vertex_lines,
    })
}

/// Reads and parses the OBJ file at `path`: a regular file of at most
/// [`super::MAX_SCENARIO_FILE_BYTES`]; errors start with the path.
pub(super) fn read_obj(path: &Path) -> Result<TriangleMesh, String> {
    let bad = |m: String| format!("{}: {m}", path.display());
    let meta = std::fs::metadata(path).map_err(|e| bad(e.to_string()))?;
    if !meta.is_file() || meta.len() > super::MAX_SCENARIO_FILE_BYTES {
        return Err(bad(format!(
            "not a regular file of at most {} bytes",
            super::MAX_SCENARIO_FILE_BYTES
        )));
    }
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    parse_obj(&text).map_err(bad)
}

#[cfg(test)]
mod tests {
    use super::parse_obj;

    #[test]
    fn quads_are_fanned_and_bad_lines_are_named() {
        let m = parse_obj(
            "# q\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 -1//1\n",
        )
        .unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(
            parse_obj("v 0 0\n").unwrap_err(),
            "line 1: a vertex needs x y z"
        );
        assert!(parse_obj("v 0 0 0\nf 1 2 3\n")
            .unwrap_err()
            .starts_with("line 2: vertex index 2"));
        assert!(parse_obj("v 0 0 nan\n")
            .unwrap_err()
            .contains("not a finite number"));
        assert_eq!(parse_obj("v 0 0 0\n").unwrap_err(), "no faces (`f` lines)");
    }
}
