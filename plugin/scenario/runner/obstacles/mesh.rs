//! A fixed triangle mesh in world coordinates (`kind = "mesh"`), read from a Wavefront OBJ
//! file when the scenario is loaded ([`crate::scenario::runner::mesh`]: `v` and `f` lines).
//!
//! Parameters: `file`, the OBJ file relative to the scenario file; `scale` \[-\], the scale of
//! the file's coordinates to metres (default 1, > 0); `offset` \[m\], a translation added to
//! every scaled vertex (world frame, default 0, within the world's reach); `friction` \[-\], the Coulomb
//! coefficient of the contact (default 0, ≥ 0; the contact's, not averaged with the end
//! effector's).
//!
//! Every placed vertex must lie within the world's reach and at least one triangle must have
//! a non-zero area in `f32` ([`crate::rig::gate`]). At t = 0 the mesh must not intersect the
//! end effector. Limitations: fixed only; at most
//! [`crate::scenario::runner::mesh::MAX_MESH_ELEMENTS`] vertices or triangles.

use super::{vector, FieldCheck, ObstacleKind, Site};
use crate::rig::gate;
use crate::scenario::error::ScenarioError;
use crate::scenario::runner::mesh::{read_obj, TriangleMesh};
use rapier3d::prelude::{Pose, SharedShape};
use serde::Deserialize;
use std::path::Path;

/// A fixed triangle mesh in world coordinates, read from a Wavefront OBJ file (`v` and `f`
/// lines; `runner::mesh`), scaled by `scale` (default 1) and then moved by `offset` \[m\].
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    /// OBJ file, relative to the scenario file.
    pub file: String,
    /// Translation added to every (scaled) vertex, world frame \[m\] (default 0).
    pub offset: Option<[f64; 3]>,
    /// Scale of the file's coordinates to metres \[-\] (default 1), > 0.
    pub scale: Option<f64>,
    /// Coulomb friction coefficient \[-\] (default 0).
    pub friction: Option<f64>,
}

impl Mesh {
    /// The file's vertices scaled and moved \[m\], as handed to Rapier.
    fn placed(&self, m: &TriangleMesh) -> Vec<[f64; 3]> {
        let (k, d) = (self.scale.unwrap_or(1.0), self.offset.unwrap_or([0.0; 3]));
        m.vertices
            .iter()
            .map(|p| [p[0] * k + d[0], p[1] * k + d[1], p[2] * k + d[2]])
            .collect()
    }

    /// The loaded mesh `m` through the numeric gate: `scale` and `offset` first, then every
    /// vertex as written within the world's reach (else `file`, with the OBJ line), then as
    /// placed (`scale` named when the scaled vertex is already beyond it, else `offset`), then at least one triangle of non-zero area in
    /// Rapier's `f32` (else `file`: the mesh is no surface).
    pub(crate) fn check_geometry(
        &self,
        at: &FieldCheck<'_>,
        m: &TriangleMesh,
    ) -> Result<(), ScenarioError> {
        self.check(at)?;
        // A vertex beyond reach as written in the file: the file is at fault, at its line.
        for (i, v) in m.vertices.iter().enumerate() {
            if let Some(Err(msg)) = v.iter().map(|&c| gate::position(c)).find(Result::is_err) {
                let line = m.vertex_lines.get(i).copied().unwrap_or(0);
                return Err(at.invalid("file", format!("{}: line {line}: {msg}", self.file)));
            }
        }
        let k = self.scale.unwrap_or(1.0);
        let placed = self.placed(m);
        if let Err(msg) = gate::vertices(&placed) {
            let scaled = m.vertices.iter().flatten().map(|c| c * k);
            let key = if scaled.map(gate::position).any(|r| r.is_err()) {
                "scale"
            } else {
                "offset"
            };
            return Err(at.invalid(key, format!("{}: {msg}", self.file)));
        }
        gate::triangles(&placed, &m.triangles)
            .map_err(|msg| at.invalid("file", format!("{}: {msg}", self.file)))
    }

    /// Pose and shape of the loaded triangles `mesh`, scaled and moved.
    fn solid(&self, mesh: Option<&TriangleMesh>) -> Result<(Pose, SharedShape), String> {
        let m = mesh.ok_or("mesh not loaded")?;
        let verts = self.placed(m).iter().map(vector).collect();
        let shape = SharedShape::trimesh(verts, m.triangles.clone())
            .map_err(|e| format!("the mesh is not a valid triangle mesh: {e:?}"))?;
        Ok((Pose::IDENTITY, shape))
    }
}

impl ObstacleKind for Mesh {
    fn check(&self, at: &FieldCheck<'_>) -> Result<(), ScenarioError> {
        if let Some(o) = &self.offset {
            at.each("offset", o, gate::position)?;
        }
        if let Some(k) = self.scale {
            at.gate("scale", k, gate::positive)?;
        }
        at.friction(self.friction)
    }

    fn load_mesh(
        &self,
        at: &FieldCheck<'_>,
        base: &Path,
    ) -> Result<Option<TriangleMesh>, ScenarioError> {
        let m = read_obj(&base.join(&self.file)).map_err(|m| at.invalid("file", m))?;
        self.check_geometry(at, &m)?;
        Ok(Some(m))
    }

    fn check_start(&self, site: &Site<'_>, mesh: Option<&TriangleMesh>) -> Result<(), String> {
        let (pose, shape) = self.solid(mesh)?;
        site.check_solid_start(&pose, &*shape)
    }

    fn build(&self, site: &mut Site<'_>, mesh: Option<&TriangleMesh>) -> Result<(), String> {
        let (pose, shape) = self.solid(mesh)?;
        site.fixed_solid(pose, shape, self.friction);
        Ok(())
    }
}
